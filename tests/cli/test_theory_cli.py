"""``drivengas theory``: every layout that fits gives a force, the labels say what they are."""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest
from typer.testing import CliRunner

from drivengas.cli import app
from drivengas.config import load_config
from drivengas.geometry import MAX_GAS_PHI, SHAPES, SHAPES_3D, Box
from drivengas.theory import hydro
from drivengas.theory.force import REFERENCE_PHI, STRUCTURES, intruder_forces, pair_layout
from drivengas.theory.transition import beyond_fluid_range, transition_densities

runner = CliRunner()

GRID = [str(t) for t in range(0, 181, 15)]
# The layouts a bracketed root search for the contact distance could not handle.
MIRROR_PAIRS = [("0", "90"), ("90", "0"), ("30", "150"), ("75", "105"), ("10", "170")]
# Brute force: N_BOUNDARY points per boundary resolve the contact distance to
# ~(pi a / N_BOUNDARY)^2 / b relative; layouts within MARGIN of contact are skipped.
N_BOUNDARY = 4000
MARGIN = 0.01
# The contact distance the CLI prints (6 digits) against the brute force's bisection.
PRINTED = 2e-3
# Forces through the CLI and from the library: the same computation.
SAME = 1e-12


def run(*args: str):
    return runner.invoke(app, list(args))


def run_json(*args: str) -> dict:
    result = run(*args, "--json")
    assert result.exit_code == 0, result.output
    return json.loads(result.stdout)


def library_force(a: float, b: float, theta_a: float, theta_b: float, distance=30.0):
    box = Box.square(200.0)
    layout = pair_layout(
        distance,
        box,
        "ellipse",
        a=a,
        b=b,
        theta_a=math.radians(theta_a),
        theta_b=math.radians(theta_b),
    )
    coeffs = hydro.HydroCoefficients.from_state(REFERENCE_PHI, 0.8)
    return intruder_forces(layout, box, coeffs)[1]


def _boundary(a, b, theta, x=0.0):
    t = np.linspace(0.0, 2 * math.pi, N_BOUNDARY, endpoint=False)
    u, v = a * np.cos(t), b * np.sin(t)
    c, s = math.cos(theta), math.sin(theta)
    return np.column_stack((x + c * u - s * v, s * u + c * v))


def _inside(a, b, theta, x, pts):
    c, s = math.cos(theta), math.sin(theta)
    dx, dy = pts[:, 0] - x, pts[:, 1]
    return ((c * dx + s * dy) / a) ** 2 + ((-s * dx + c * dy) / b) ** 2 < 1.0


def brute_force_overlap(a, b, theta_a, theta_b, distance):
    """Whether ellipse A at 0 and B at (distance, 0) share a point (boundary samples, both ways)."""
    ta, tb = math.radians(theta_a), math.radians(theta_b)
    return bool(
        _inside(a, b, tb, distance, _boundary(a, b, ta)).any()
        or _inside(a, b, ta, 0.0, _boundary(a, b, tb, distance)).any()
    )


def brute_force_contact(a, b, theta_a, theta_b):
    """Contact distance along x by bisection on the brute-force overlap."""
    lo, hi = 0.0, 2.0 * a + 1.0
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if brute_force_overlap(a, b, theta_a, theta_b, mid) else (lo, mid)
    return 0.5 * (lo + hi)


def test_whole_orientation_grid_gives_a_force():
    """All 169 (theta_A, theta_B) of the 15-degree grid, paper's ellipses at D_AB = 30 R."""
    for ta in GRID:
        for tb in GRID:
            out = run_json(
                "theory", "force", "--shape", "ellipse", "--theta-a", ta, "--theta-b", tb
            )
            expected = library_force(10.0, 5.0, float(ta), float(tb))
            assert np.all(np.isfinite(expected)), (ta, tb)
            assert out["force_x"] == pytest.approx(expected[0], rel=SAME), (ta, tb)


@pytest.mark.parametrize(("a", "b"), [(10.0, 5.0), (12.0, 4.0)])
@pytest.mark.parametrize(("ta", "tb"), [*MIRROR_PAIRS, ("45", "135"), ("15", "60"), ("120", "0")])
def test_mirror_layouts_give_the_librarys_force(a, b, ta, tb):
    out = run_json(
        "theory", "force", "--shape", "ellipse", "--a", f"{a:g}", "--b", f"{b:g}",
        "--theta-a", ta, "--theta-b", tb,
    )  # fmt: skip
    expected = library_force(a, b, float(ta), float(tb))
    assert out["force_x"] == pytest.approx(expected[0], rel=SAME)
    assert out["force_y"] == pytest.approx(expected[1], rel=SAME, abs=1e-15)


def test_eccentric_grid_sample_gives_a_force():
    """a = 12 R, b = 4 R: every third orientation of the grid for each intruder."""
    for ta in GRID[::3]:
        for tb in GRID[1::3]:
            out = run_json(
                "theory", "force", "--shape", "ellipse", "--a", "12", "--b", "4",
                "--theta-a", ta, "--theta-b", tb,
            )  # fmt: skip
            assert math.isfinite(out["force_x"]), (ta, tb)


def test_random_layouts_near_contact_against_brute_force():
    """Apart (by brute force): a finite force; overlapping: exit 2 naming A, B and the contact."""
    rng = np.random.default_rng(1927)
    seen = {"apart": 0, "overlap": 0}
    while min(seen.values()) < 6:
        b = rng.uniform(2.0, 8.0)
        a = b * rng.uniform(1.0, 2.5)
        ta, tb = (round(float(t), 3) for t in rng.uniform(0.0, 180.0, size=2))
        # between the inscribed circles' contact 2b and the projections' 2a
        distance = round(float(rng.uniform(2.0 * b, 2.0 * a + 0.5)), 4)
        contact = brute_force_contact(a, b, ta, tb)
        if abs(distance / contact - 1.0) < MARGIN:
            continue
        args = [
            "theory", "force", "--shape", "ellipse", "--a", repr(a), "--b", repr(b),
            "--theta-a", repr(ta), "--theta-b", repr(tb), "--distance", repr(distance),
        ]  # fmt: skip
        result = run(*args, "--json")
        if distance > contact:
            assert result.exit_code == 0, (args, result.output)
            assert math.isfinite(json.loads(result.stdout)["force_x"])
            seen["apart"] += 1
        else:
            assert result.exit_code == 2, (args, result.output)
            message = result.stderr.strip()
            assert message.startswith("Error: --distance") and "\n" not in message
            assert "intruders A and B" in message
            printed = float(re.search(r"must be > ([0-9.eE+-]+) R", message).group(1))
            assert printed == pytest.approx(contact, rel=PRINTED)
            assert result.stdout == ""
            seen["overlap"] += 1


def test_touching_pair_is_refused_and_the_box_names_its_smallest_side():
    # a + b = 15 R: A's tip touches B's side exactly
    touch = run("theory", "force", "--shape", "ellipse", "--theta-b", "90", "--distance", "15")
    assert touch.exit_code == 2
    assert "intruders A and B" in touch.stderr and "must be > 15 R" in touch.stderr
    # across the periodic boundary the gap is L - D_AB, which needs L > 15.5 + 15
    small = run(
        "theory", "force", "--shape", "ellipse", "--theta-b", "90", "--distance", "15.5",
        "--box", "30.4",
    )  # fmt: skip
    assert small.exit_code == 2
    assert "--box = 30.4" in small.stderr and "must be > 30.5 R" in small.stderr
    out = run_json(
        "theory", "force", "--shape", "ellipse", "--theta-b", "90", "--distance", "15.5",
        "--box", "30.6",
    )  # fmt: skip
    assert math.isfinite(out["force_x"])


def test_phi_gas_is_the_reference_runs():
    out = run_json("theory", "force")
    config = load_config()  # the reference run: 3000 disks, two disks of 10 R, 200 R box
    box, shapes = config.geometry()
    phi_gas = config.n_particles * math.pi / (box.area - sum(s.area for s in shapes))
    assert out["phi"] == pytest.approx(config.n_particles * math.pi / box.area, rel=SAME)
    assert out["phi_gas"] == pytest.approx(phi_gas, rel=SAME)
    assert out["phi_gas"] == pytest.approx(0.2394, abs=5e-5)  # the README's number
    ellipses = run_json("theory", "force", "--shape", "ellipse", "--phi", "0.3", "--box", "150")
    assert ellipses["phi_gas"] == pytest.approx(
        0.3 * 150**2 / (150**2 - 2 * math.pi * 10 * 5), rel=SAME
    )
    table = run("theory", "force")
    assert table.exit_code == 0
    assert "phi_gas" in table.stdout and f"{phi_gas:.6g}" in table.stdout


def test_phi_help_says_which_phi_the_theory_uses():
    text = " ".join(run("theory", "force", "--help").stdout.split())
    assert "phi_gas" in text and "system.phi" in text
    assert "[default: 0.2356]" in text
    config = load_config()
    box, shapes = config.geometry()
    phi_gas = config.n_particles * math.pi / (box.area - sum(s.area for s in shapes))
    assert f"{phi_gas:.4f} at system.phi = 0.2356" in text


@pytest.mark.parametrize(
    "command",
    [
        ["theory", "force"],
        ["theory", "transition"],
        ["theory", "figures"],
        ["simulate"],
        ["sweep"],
        ["reproduce"],
        ["config"],
    ],
)
def test_help_prints_no_long_floats(command):
    result = run(*command, "--help")
    assert result.exit_code == 0
    assert not re.search(r"\d\.\d{5,}", result.stdout), result.stdout


def test_help_lists_shape_and_structure_choices():
    force_help = run("theory", "force", "--help").stdout
    assert f"[{'|'.join((*SHAPES, *SHAPES_3D))}]" in force_help
    assert f"[{'|'.join(STRUCTURES)}]" in force_help
    assert f"[{'|'.join(STRUCTURES)}]" in run("theory", "transition", "--help").stdout


def test_unknown_shape_is_one_error_line():
    result = run("theory", "force", "--shape", "triangle")
    assert result.exit_code == 2
    assert result.stderr.strip() == f"Error: --shape = 'triangle' is not one of {', '.join(SHAPES)}"


def test_beyond_fluid_range_function():
    assert not beyond_fluid_range(MAX_GAS_PHI)
    assert beyond_fluid_range(MAX_GAS_PHI + 1e-6)
    assert not beyond_fluid_range(0.44)


def test_transition_beyond_the_fluid_is_flagged_and_warned():
    result = run("theory", "transition", "--alpha", "0.95", "--distance", "50", "--json")
    assert result.exit_code == 0, result.output
    out = json.loads(result.stdout)
    roots = transition_densities(0.95, 50.0)
    assert out["all_phi_c"] == pytest.approx(roots, abs=1e-9)
    assert out["phi_c"] > MAX_GAS_PHI  # 0.731: past the hard-disk fluid
    assert out["beyond_fluid_range"] is True
    assert out["all_beyond_fluid_range"] == [r > MAX_GAS_PHI for r in out["all_phi_c"]]
    assert out["fluid_limit_phi"] == MAX_GAS_PHI
    warning = result.stderr.strip()
    assert warning.startswith("Warning: phi_c = ") and "beyond the hard-disk fluid" in warning
    assert f"{out['phi_c']:.4f}" in warning
    table = run("theory", "transition", "--alpha", "0.95", "--distance", "50")
    assert table.exit_code == 0
    assert "beyond the fluid range" in table.stdout and "WARNING" in table.stdout
    assert table.stderr.startswith("Warning: ")


def test_transition_inside_the_fluid_is_not_flagged():
    result = run("theory", "transition", "--json")
    out = json.loads(result.stdout)
    assert out["phi_c"] < MAX_GAS_PHI
    assert out["beyond_fluid_range"] is False and out["all_beyond_fluid_range"] == [False]
    assert result.stderr == ""
    none = run_json("theory", "transition", "--structure", "full")
    assert none["phi_c"] is None
    assert none["beyond_fluid_range"] is False and none["all_beyond_fluid_range"] == []


def test_figures_refuse_to_overwrite(tmp_path):
    (tmp_path / "structure_factors.png").write_bytes(b"mine")
    (tmp_path / "unrelated.nc").write_bytes(b"other")
    args = ["theory", "figures", "--out", str(tmp_path), "--only", "structure_factors"]
    refused = run(*args)
    assert refused.exit_code == 2
    message = refused.stderr.strip()
    assert message.startswith("Error: --out") and "\n" not in message
    assert "structure_factors.png" in message and "--overwrite" in message
    assert "structure_factors.nc" not in message and "unrelated" not in message
    assert (tmp_path / "structure_factors.png").read_bytes() == b"mine"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["structure_factors.png", "unrelated.nc"]
    done = run(*args, "--overwrite")
    assert done.exit_code == 0, done.output
    assert (tmp_path / "structure_factors.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (tmp_path / "structure_factors.nc").exists()
    again = run(*args)
    assert again.exit_code == 2
    assert "structure_factors.nc" in again.stderr and "structure_factors.png" in again.stderr


def test_force_beyond_the_fluid_range_is_flagged():
    from drivengas.geometry import MAX_GAS_PHI

    runner = CliRunner()
    inside = runner.invoke(app, ["theory", "force", "--phi", "0.5", "--json"])
    beyond = runner.invoke(app, ["theory", "force", "--phi", f"{MAX_GAS_PHI + 0.02:g}", "--json"])
    assert inside.exit_code == 0 and beyond.exit_code == 0
    assert json.loads(inside.stdout)["beyond_fluid_range"] is False
    assert json.loads(beyond.stdout)["beyond_fluid_range"] is True
    assert "Warning: --phi" in beyond.stderr and "Warning" not in inside.stderr
