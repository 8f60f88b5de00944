"""The drivengas command: its contract (names, JSON keys, exit codes)."""

import json
import math
import subprocess
import sys

import numpy as np
import pytest
from typer.testing import CliRunner

from drivengas import io
from drivengas.cli import app
from drivengas.cli.common import pm_text as _pm_text
from drivengas.geometry import Box
from drivengas.theory import hydro
from drivengas.theory.force import REFERENCE_PHI, intruder_forces, pair_layout
from drivengas.theory.transition import leading_transition_density, transition_densities

runner = CliRunner()


def run_json(*args: str) -> dict:
    result = runner.invoke(app, [*args, "--json"])
    assert result.exit_code == 0, result.output
    return json.loads(result.stdout)


@pytest.mark.parametrize("structure", ["leading", "full", "nonequilibrium"])
def test_force_json_matches_library(structure):
    out = run_json("theory", "force", "--structure", structure)
    for key in ("force_x", "force_y", "phi", "alpha", "structure", "t_mf"):
        assert key in out
    assert out["phi"] == pytest.approx(3000 * np.pi / 200**2)
    assert out["structure"] == structure
    box = Box.square(200.0)
    coeffs = hydro.HydroCoefficients.from_state(REFERENCE_PHI, 0.8)
    expected = intruder_forces(pair_layout(30.0, box), box, coeffs, structure)
    assert out["force_x"] == pytest.approx(expected[1, 0], rel=1e-12)
    assert out["force_y"] == pytest.approx(0.0, abs=1e-15)


def test_force_table_has_units():
    result = runner.invoke(app, ["theory", "force"])
    assert result.exit_code == 0
    assert "T_MF/R" in result.stdout and "force on B" in result.stdout


def test_ellipse_options_and_degrees():
    out = run_json(
        "theory", "force", "--shape", "ellipse", "--a", "10", "--b", "5",
        "--theta-a", "90", "--theta-b", "90",
    )  # fmt: skip
    box = Box.square(200.0)
    coeffs = hydro.HydroCoefficients.from_state(REFERENCE_PHI, 0.8)
    layout = pair_layout(30.0, box, "ellipse", a=10, b=5, theta_a=np.pi / 2, theta_b=np.pi / 2)
    assert out["force_x"] == pytest.approx(intruder_forces(layout, box, coeffs)[1, 0], rel=1e-12)


def test_noise_sets_t_mf_not_the_scaled_force():
    base = run_json("theory", "force")
    scaled = run_json("theory", "force", "--noise", "2.5")
    assert base["t_mf"] == pytest.approx(1.0)
    assert scaled["t_mf"] != pytest.approx(1.0)
    assert scaled["force_x"] == pytest.approx(base["force_x"], rel=1e-12)


def test_collisional_noise_option_changes_only_what_c22_reaches():
    base = run_json("theory", "force")
    noisy = run_json("theory", "force", "--collisional-noise")
    assert base["collisional_noise"] is False and noisy["collisional_noise"] is True
    box = Box.square(200.0)
    coeffs = hydro.HydroCoefficients.from_state(REFERENCE_PHI, 0.8, collisional_noise=True)
    expected = intruder_forces(pair_layout(30.0, box), box, coeffs)[1, 0]
    assert noisy["force_x"] == pytest.approx(expected, rel=1e-12)
    assert noisy["force_x"] != pytest.approx(base["force_x"], rel=1e-3)
    # the 1/k^2 reading comes from the momentum noise alone
    lead = [
        run_json("theory", "force", "--structure", "leading", *flag)["force_x"]
        for flag in ([], ["--collisional-noise"])
    ]
    assert lead[1] == pytest.approx(lead[0], rel=1e-12)


@pytest.mark.parametrize(
    ("args", "names"),
    [
        (["--alpha", "1.5"], "--alpha"),
        (["--alpha", "0"], "--alpha"),
        (["--phi", "0.8"], "--phi"),
        (["--phi", "-0.1"], "--phi"),
        (["--structure", "half"], "--structure"),
        (["--shape", "ellipse", "--a", "3", "--b", "5"], "--a"),
        (["--distance", "19"], "--distance"),
        (["--box", "15"], "--box"),
        (["--a", "12"], "--a"),
        (["--intruder-radius", "-1"], "--intruder-radius"),
    ],
)
def test_bad_input_exit_2_with_message(args, names):
    result = runner.invoke(app, ["theory", "force", *args])
    assert result.exit_code == 2
    assert names in result.stderr
    assert "Traceback" not in result.output


def test_transition_json():
    out = run_json("theory", "transition", "--alpha", "0.8", "--structure", "leading")
    assert out["phi_c"] == pytest.approx(leading_transition_density(), abs=1e-6)
    assert run_json("theory", "transition", "--structure", "full")["phi_c"] is None
    plain = run_json("theory", "transition")
    noisy = run_json("theory", "transition", "--collisional-noise")
    assert (plain["collisional_noise"], noisy["collisional_noise"]) == (False, True)
    assert noisy["phi_c"] == pytest.approx(
        transition_densities(collisional_noise=True)[0], abs=1e-9
    )
    assert noisy["phi_c"] != pytest.approx(plain["phi_c"], abs=1e-4)
    result = runner.invoke(app, ["theory", "transition", "--alpha", "2"])
    assert result.exit_code == 2 and "--alpha" in result.stderr


def test_figures_writes_netcdf_and_png(tmp_path):
    result = runner.invoke(
        app, ["theory", "figures", "--out", str(tmp_path), "--only", "fig5_force_vs_eccentricity"]
    )
    assert result.exit_code == 0, result.output
    ds = io.read_dataset(tmp_path / "fig5_force_vs_eccentricity.nc")
    assert ds["force"].attrs["units"] == "T_MF/R"
    assert "drivengas_version" in ds.attrs
    png = (tmp_path / "fig5_force_vs_eccentricity.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    assert ds.attrs["collisional_noise"] == 0
    noisy = runner.invoke(
        app,
        ["theory", "figures", "--out", str(tmp_path / "noisy"), "--only", "structure_factors",
         "--collisional-noise"],
    )  # fmt: skip
    assert noisy.exit_code == 0, noisy.output
    assert (
        io.read_dataset(tmp_path / "noisy" / "structure_factors.nc").attrs["collisional_noise"] == 1
    )
    bad = runner.invoke(app, ["theory", "figures", "--out", str(tmp_path), "--only", "fig99"])
    assert bad.exit_code == 2 and "--only" in bad.stderr


def test_python_dash_m():
    proc = subprocess.run(
        [sys.executable, "-m", "drivengas", "theory", "force", "--json"],
        capture_output=True,
        text=True,
        check=True,
    )
    assert json.loads(proc.stdout)["force_x"] > 0


@pytest.mark.parametrize(
    ("value", "error", "text"),
    [
        (1.61503, 0.0016, "1.6150 +- 0.0016"),  # the value to the error's 2nd digit
        (-0.05454, 0.13, "-0.05 +- 0.13"),
        (343.2, 23.1, "343 +- 23"),
        (2.5, None, "2.5"),
        (1.0, 1.6e-16, "1 +- 2e-16"),  # round-off: not 17 decimals
        (1.6150312345678, 1e-13, "1.615031235 +- 1e-13"),
        (2.5, math.nan, "2.5"),  # too short a run for an error
        (math.nan, 1.0, "n/a"),
        (None, None, "n/a"),
    ],
)
def test_value_with_error_text(value, error, text):
    assert _pm_text({"q": value, "q_err": error}, "q") == text
