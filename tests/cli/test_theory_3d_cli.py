"""``drivengas theory force|transition|figures --dimensions 3``: spheres, the same keys as 2D."""

from __future__ import annotations

import json
import math

import pytest
from typer.testing import CliRunner

from drivengas.cli import app
from drivengas.geometry import Box, Sphere
from drivengas.geometry import phi_gas as gas_fraction
from drivengas.theory import hard_spheres, hydro, spheres
from drivengas.theory.force import REFERENCE_PHI
from drivengas.theory.transition import transition_densities

runner = CliRunner()
# Forces through the CLI and from the library: the same computation.
SAME = 1e-12


def run(*args: str):
    return runner.invoke(app, list(args))


def run_json(*args: str) -> dict:
    result = run(*args, "--json")
    assert result.exit_code == 0, result.output
    return json.loads(result.stdout)


SMALL = ["--box", "60", "--distance", "14", "--intruder-radius", "5"]


@pytest.mark.parametrize("structure", ["leading", "nonequilibrium"])
def test_force_between_spheres_is_the_librarys(structure):
    out = run_json(
        "theory", "force", "--dimensions", "3", "--phi", "0.3", "--structure", structure, *SMALL
    )
    box = Box.cube(60.0)
    pair = spheres.sphere_pair(14.0, box, 5.0)
    c = hydro.HydroCoefficients.from_state(0.3, 0.8, dimensions=3)
    ref = spheres.sphere_forces(pair, box, c, structure)
    assert out["dimensions"] == 3 and out["shape"] == "sphere"
    assert out["force_x"] == pytest.approx(ref[1, 0], rel=SAME)
    assert out["force_a_x"] == pytest.approx(-out["force_x"], rel=SAME)
    assert out["force_y"] == out["force_z"] == out["force_a_y"] == out["force_a_z"] == 0.0
    assert out["force_x"] > 0  # repulsive: A < 0 in the hard-sphere fluid
    assert out["force_units"] == "T_MF/R"
    assert out["k_max"] == pytest.approx(hydro.hydrodynamic_cutoff(c), rel=SAME)
    assert out["k_perp"] == pytest.approx(2 * math.pi / 60.0, rel=SAME)
    assert out["mean_free_path"] == pytest.approx(float(hard_spheres.mean_free_path(0.3)))
    # phi_gas: the equivalent N spheres spread over the volume outside the intruders
    n = 0.3 * 60.0**3 / (4.0 / 3.0 * math.pi)
    assert out["n_particles_equivalent"] == pytest.approx(n, rel=SAME)
    assert out["phi_gas"] == pytest.approx(gas_fraction(n, box, pair), rel=SAME)
    assert out["phi_gas"] > 0.3
    assert out["beyond_fluid_range"] is False
    assert out["intruder_radius"] == 5.0 and out["box"] == 60.0 and out["distance"] == 14.0


def test_shape_sphere_is_the_3d_default_and_the_table_has_three_components():
    implicit = run_json("theory", "force", "--dimensions", "3", *SMALL)
    explicit = run_json("theory", "force", "--dimensions", "3", "--shape", "sphere", *SMALL)
    assert implicit == explicit
    table = run("theory", "force", "--dimensions", "3", *SMALL)
    assert table.exit_code == 0, table.output
    assert "force on B, z" in table.stdout and "volume fraction" in table.stdout


def test_2d_force_names_its_dimensions():
    out = run_json("theory", "force", "--box", "100", "--distance", "25")
    assert out["dimensions"] == 2 and out["shape"] == "disk"


def test_noise_sets_the_3d_mean_field_temperature():
    out = run_json("theory", "force", "--dimensions", "3", "--noise", "0.5", *SMALL)
    assert out["t_mf"] == pytest.approx(float(hard_spheres.t_mf(REFERENCE_PHI, 0.8, 0.5)))


@pytest.mark.parametrize(
    "args,words",
    [
        (["--dimensions", "4"], ["--dimensions = 4", "2 or 3"]),
        (["--dimensions", "1", "--shape", "sphere"], ["--dimensions = 1", "2 or 3"]),
        (["--dimensions", "3", "--shape", "ellipse"], ["--shape = 'ellipse'", "spheroids"]),
        (["--dimensions", "3", "--shape", "disk"], ["--shape = 'disk'", "sphere"]),
        (["--shape", "sphere"], ["--shape = 'sphere'", "--dimensions 3"]),
        (["--dimensions", "3", "--phi", "0.5"], ["--phi = 0.5", "0.494", "hard-sphere fluid"]),
        (["--dimensions", "3", "--phi", "0"], ["--phi = 0", "0.494"]),
        (["--dimensions", "3", "--distance", "20"], ["--distance = 20", "contact", "> 20 R"]),
        (["--dimensions", "3", "--box", "45"], ["--box = 45", "> 50 R"]),
        (["--dimensions", "3", "--a", "3"], ["--a and --b", "ellipse"]),
        (["--dimensions", "3", "--alpha", "1.5"], ["--alpha = 1.5"]),
        (["--dimensions", "3", "--structure", "mine"], ["--structure = 'mine'"]),
    ],
)
def test_bad_3d_input_is_one_error_line(args, words):
    result = run("theory", "force", *args, "--json")
    assert result.exit_code == 2
    message = result.stderr.strip()
    assert message.startswith("Error: ") and "\n" not in message, message
    for word in words:
        assert word in message, message
    assert result.stdout == ""


def test_transition_between_spheres_is_the_librarys():
    out = run_json("theory", "transition", "--dimensions", "3", *SMALL)
    box = Box.cube(60.0)
    ref = transition_densities(
        0.8, 14.0, "nonequilibrium", box, spheres.sphere_pair(14.0, box, 5.0), dimensions=3
    )
    assert out["all_phi_c"] == ref
    assert out["phi_c"] == (ref[0] if ref else None)
    assert out["dimensions"] == 3
    assert out["fluid_limit_phi"] == hard_spheres.MAX_PHI
    assert out["beyond_fluid_range"] is False
    table = run("theory", "transition", "--dimensions", "3", *SMALL)
    assert table.exit_code == 0 and f"{hard_spheres.MAX_PHI:g}]" in table.stdout


@pytest.mark.parametrize(
    "args,words",
    [
        (["--dimensions", "5"], ["--dimensions = 5", "2 or 3"]),
        (["--dimensions", "3", "--distance", "19.5"], ["--distance = 19.5", "contact"]),
    ],
)
def test_bad_transition_input_is_one_error_line(args, words):
    result = run("theory", "transition", *args, "--json")
    assert result.exit_code == 2
    message = result.stderr.strip()
    assert message.startswith("Error: ") and "\n" not in message
    for word in words:
        assert word in message, message


def test_figures_in_3d(tmp_path):
    result = run(
        "theory", "figures", "--dimensions", "3", "--out", str(tmp_path),
        "--only", "force_vs_distance_3d",
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    import xarray as xr

    with xr.open_dataset(tmp_path / "force_vs_distance_3d.nc", engine="h5netcdf") as ds:
        assert ds.attrs["dimensions"] == 3
        d = float(ds["distance"][10])
        box = Box.cube(200.0)
        c = hydro.HydroCoefficients.from_state(REFERENCE_PHI, 0.8, dimensions=3)
        ref = spheres.sphere_forces(spheres.sphere_pair(d, box, 10.0), box, c, "nonequilibrium")
        got = float(ds["force"].sel(structure="nonequilibrium")[10])
        assert got == pytest.approx(ref[1, 0], rel=SAME)
    assert (tmp_path / "force_vs_distance_3d.png").read_bytes()[:4] == b"\x89PNG"


def test_figures_refuse_a_2d_figure_in_3d(tmp_path):
    result = run(
        "theory", "figures", "--dimensions", "3", "--out", str(tmp_path),
        "--only", "fig5_force_vs_eccentricity",
    )  # fmt: skip
    assert result.exit_code == 2
    message = result.stderr.strip()
    assert "--only = 'fig5_force_vs_eccentricity'" in message and "force_vs_phi_3d" in message
    assert not any(tmp_path.iterdir())
    bad = run("theory", "figures", "--dimensions", "7", "--out", str(tmp_path))
    assert bad.exit_code == 2 and "--dimensions = 7" in bad.stderr


def test_sphere_layout_in_the_library_matches_the_cli_pair():
    a, b = spheres.sphere_pair(14.0, Box.cube(60.0), 5.0)
    assert a == Sphere(23.0, 30.0, 30.0, 5.0) and b == Sphere(37.0, 30.0, 30.0, 5.0)
