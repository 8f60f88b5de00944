"""drivengas reproduce: the gas at the intruders and the force against the intruders' boundary."""

from __future__ import annotations

import math

import numpy as np
import pytest
import xarray as xr
from matplotlib.figure import Figure

from drivengas.analysis.statistics import MIN_INTERVALS_FOR_ERRORS
from drivengas.reproduce import Setup, analysis, report
from drivengas.reproduce.plan import studies, unique_runs

# --------------------------------------------------------------------------- the plan


def test_plan_has_the_alpha_wall_study_at_the_reference_state():
    setup = Setup()
    sweeps = studies(setup, 1000.0, 500.0)
    study = sweeps["alpha_wall"]
    assert [p.config.alpha_wall for p in study.points] == [0.6, 0.8, 0.9, 1.0]
    assert study.replicas == setup.replicas
    # alpha_wall = alpha is the reference state itself: the same replicas, not new ones
    reference = sweeps["reference"].points[0]
    assert reference.config.alpha_wall == setup.alpha == 0.8
    assert reference.digest in {p.digest for p in study.points}
    for point in study.points:  # only the gas-intruder restitution differs
        assert point.config.alpha == reference.config.alpha
        assert point.config.intruders == reference.config.intruders
        assert point.config.n_particles == reference.config.n_particles


def test_the_study_adds_its_own_points_only():
    with_study = studies(Setup(), 1000.0, 500.0)
    without = studies(Setup(alpha_walls=()), 1000.0, 500.0)
    for name, sweep in without.items():
        if name != "alpha_wall":  # every other study is unchanged
            assert [p.digest for p in sweep.points] == [
                p.digest for p in with_study[name].points
            ], name
    assert len(without["alpha_wall"].points) == 1  # the reference alone: nothing new runs
    added = len(unique_runs(list(with_study.values()))) - len(unique_runs(list(without.values())))
    assert added == 3 * Setup().replicas


def test_setup_keeps_its_alpha_walls_and_reads_a_setup_stored_without_them():
    setup = Setup(alpha_walls=(0.5, 1.0), extra={"system.alpha_wall": 0.7})
    assert Setup.from_dict(setup.to_dict()) == setup
    assert setup.alpha_wall_values() == [0.5, 0.7, 1.0]
    old = Setup().to_dict()
    del old["alpha_walls"]
    assert Setup.from_dict(old) == Setup()


# --------------------------------------------------------------------------- synthetic replicas


def _run(rng: np.random.Generator, density_scale: float = 1.0, t_s: float = 1.1) -> xr.Dataset:
    """A fake replica result with the profile variables the reproduction reads."""
    d = np.array([1.25, 1.75, 2.25])
    n = density_scale * rng.uniform(0.05, 0.1, size=(2, d.size))
    t = rng.uniform(0.9, 1.2, size=(2, d.size))
    x = np.linspace(-20.0, 19.5, 80)
    r = np.arange(1.9, 3.0, 0.02)
    dims = ("intruder", "surface_distance")
    return xr.Dataset(
        {
            "density_profile": (dims, n, {"units": "1/R^2"}),
            "density_profile_err": (dims, rng.uniform(0.001, 0.003, size=n.shape)),
            "temperature_profile": (dims, t, {"units": "T_MF"}),
            "temperature_profile_err": (dims, rng.uniform(0.01, 0.03, size=t.shape)),
            "surface_bin_area": (dims, np.ones_like(n)),
            "axis_density": ("axis_position", rng.uniform(0.05, 0.1, x.size)),
            "axis_density_err": ("axis_position", np.full(x.size, 0.01)),
            "axis_temperature": ("axis_position", rng.uniform(0.9, 1.2, x.size)),
            "axis_temperature_err": ("axis_position", np.full(x.size, 0.02)),
            "axis_bin_area": ("axis_position", np.ones(x.size)),
            "pair_correlation": ("r", 1.0 + np.exp(-(r - 2.0))),
            "pair_correlation_err": ("r", np.full(r.size, 0.01)),
        },
        coords={
            "intruder": ["A", "B"],
            "surface_distance": d,
            "surface_distance_lower": ("surface_distance", d - 0.25),
            "surface_distance_upper": ("surface_distance", d + 0.25),
            "axis_position": x,
            "r": r,
        },
        attrs={
            "phi_gas": 0.24, "temperature": t_s, "temperature_err": 0.01,
            "contact_value": float(rng.uniform(1.3, 1.4)), "contact_value_err": 0.02,
            "contact_value_enskog": 1.35,
        },
    )  # fmt: skip


def test_pooled_profiles_are_the_replicas_combined():
    rng = np.random.default_rng(3)
    runs = [_run(rng) for _ in range(3)]
    pooled = analysis.pool_profiles(runs)
    for name in ("density_profile", "temperature_profile", "axis_density", "pair_correlation"):
        values = np.stack([run[name].values for run in runs])
        errors = np.stack([run[f"{name}_err"].values for run in runs])
        np.testing.assert_allclose(pooled[name].values, values.mean(axis=0))
        np.testing.assert_allclose(
            pooled[f"{name}_err"].values, np.sqrt((errors**2).sum(axis=0)) / 3
        )
    g = [run.attrs["contact_value"] for run in runs]
    assert pooled.attrs["contact_value"] == pytest.approx(np.mean(g))
    assert pooled.attrs["contact_value_err"] == pytest.approx(math.sqrt(3 * 0.02**2) / 3)
    assert pooled.attrs["n_replicas"] == 3
    # a run holding a series under a summary name: the summary attribute is combined
    series = [run.assign(temperature=("sample", [5.0, 6.0])) for run in runs]
    assert analysis.pool_profiles(series).attrs["temperature"] == pytest.approx(1.1)
    contact = analysis.contact_profiles(runs)
    np.testing.assert_allclose(contact["density"], pooled["density_profile"].values[:, 0])
    np.testing.assert_allclose(contact["temperature_err"],
                               pooled["temperature_profile_err"].values[:, 0])  # fmt: skip
    assert list(contact["range"]) == [1.0, 1.5]
    assert analysis.pool_profiles([xr.Dataset()]) is None


def _table(forces: list[float], errors: list[float], intervals_per_replica: int = 40) -> xr.Dataset:
    """A boundary-study table over alpha_wall = 0.6, 0.8, 0.9, 1.0 (point order shuffled)."""
    aw = [0.9, 0.6, 1.0, 0.8]
    n = len(aw)
    return xr.Dataset(
        {
            "force_antisymmetric": ("point", forces),
            "force_antisymmetric_err": ("point", errors),
            "force_x": ("point", forces),
            "force_x_err": ("point", errors),
            "temperature": ("point", np.full(n, 1.1)),
            "temperature_err": ("point", np.full(n, 0.01)),
            "n_replicas": ("point", np.full(n, 2)),
            "intervals": ("point", np.full(n, 2 * intervals_per_replica)),
            "theory_force": (
                ("reading", "point"),
                np.array([[0.02] * n, [-1.5] * n, [0.016] * n]),
            ),  # fmt: skip
        },
        coords={
            "alpha_wall": ("point", aw),
            "phi_gas": ("point", np.full(n, 0.24)),
            "reading": ["leading", "full", "nonequilibrium"],
        },  # fmt: skip
    )


def test_contact_profiles_enter_the_table_point_by_point():
    rng = np.random.default_rng(5)
    runs = [[_run(rng, density_scale=s) for _ in range(2)] for s in (1.0, 2.0, 3.0, 4.0)]
    table = analysis.add_contact_profiles(_table([0.1] * 4, [0.01] * 4), runs)
    for j, point_runs in enumerate(runs):
        first = np.stack([run["density_profile"].values[:, 0] for run in point_runs])
        np.testing.assert_allclose(table["contact_density"].values[j], first.mean(axis=0))
    assert table["contact_density"].dims == ("point", "intruder")
    assert table["contact_density_gas"].values[0] == pytest.approx(0.24 / math.pi)
    # a point without profiles has NaN there, the others are kept
    missing = analysis.add_contact_profiles(_table([0.1] * 4, [0.01] * 4), [runs[0], [], [], []])
    assert np.all(np.isfinite(missing["contact_density"].values[0]))
    assert np.all(np.isnan(missing["contact_temperature"].values[1:]))


def test_boundary_dependence_claims_only_beyond_three_standard_errors():
    # order of the table: alpha_wall 0.9, 0.6, 1.0, 0.8
    forces, errors = [0.105, 0.02, 0.10, 0.099], [0.004, 0.005, 0.003, 0.004]
    out = analysis.boundary_dependence(_table(forces, errors))
    rows = {r["alpha_wall"]: r for r in out["rows"]}
    assert [r["alpha_wall"] for r in out["rows"]] == [0.6, 0.8, 0.9, 1.0]
    f1, e1 = 0.10, 0.003
    for aw, f, e in ((0.9, 0.105, 0.004), (0.6, 0.02, 0.005), (0.8, 0.099, 0.004)):
        row = rows[aw]
        assert row["difference"] == pytest.approx(f - f1)
        assert row["sigmas"] == pytest.approx(abs(f - f1) / math.hypot(e, e1))
        assert row["ratio"] == pytest.approx(f / f1)
        assert row["ratio_err"] == pytest.approx(f / f1 * math.sqrt((e / f) ** 2 + (e1 / f1) ** 2))
    assert rows[0.6]["differs"]  # 12.8 standard errors
    assert not rows[0.9]["differs"] and not rows[0.8]["differs"]  # 1 and 0.2
    assert out["depends"] and out["reliable"]
    assert out["elastic_sigmas"] == pytest.approx(f1 / e1)
    text = report.boundary_text(out)
    assert "depends on the gas-intruder boundary: at alpha_wall = 0.6 it differs" in text
    assert "times the elastic-wall force" in text
    # the same gap with errors 5 times larger: within 3 standard errors, nothing claimed
    wide = analysis.boundary_dependence(_table(forces, [5 * e for e in errors]))
    assert not wide["depends"] and not any(r["differs"] for r in wide["rows"])
    assert "No dependence on alpha_wall is resolved" in report.boundary_text(wide)
    # the Birge ratio scales the comparison, not the quoted error
    scaled = analysis.boundary_dependence(_table(forces, errors), error_scale=5.0)
    assert not scaled["depends"]
    assert scaled["rows"][0]["force_err"] == out["rows"][0]["force_err"]
    assert scaled["rows"][0]["sigmas"] == pytest.approx(out["rows"][0]["sigmas"] / 5.0)


def test_boundary_dependence_needs_reliable_errors_and_a_clear_elastic_force():
    short = MIN_INTERVALS_FOR_ERRORS - 1
    out = analysis.boundary_dependence(_table([0.105, 0.02, 0.10, 0.099],
                                              [0.004, 0.005, 0.003, 0.004], short))  # fmt: skip
    assert rows_differ(out) == [] and not out["reliable"]
    text = report.boundary_text(out)
    assert f"{short} intervals each, too few for reliable errors" in text
    assert f"only {short} intervals" in text  # every error bar says so
    # elastic force within 3 errors of zero: no fraction of it is quoted
    zero = analysis.boundary_dependence(_table([0.105, 0.02, 0.005, 0.099], [0.004] * 4))
    assert zero["elastic_sigmas"] < 3
    assert "no fraction of it is quoted" in report.boundary_text(zero)
    assert "times the elastic-wall force" not in report.boundary_text(zero)


def rows_differ(out: dict) -> list[float]:
    return [r["alpha_wall"] for r in out["rows"] if r["differs"]]


# --------------------------------------------------------------------------- figures, report


def test_figures_are_drawn():
    rng = np.random.default_rng(7)
    pooled = analysis.pool_profiles([_run(rng), _run(rng)])
    assert isinstance(report.figure_profiles(pooled, "note"), Figure)
    runs = [[_run(rng)] for _ in range(4)]
    table = analysis.add_contact_profiles(_table([0.1, 0.05, 0.11, 0.09], [0.01] * 4), runs)
    fig = report.figure_boundary(table, "note")
    assert isinstance(fig, Figure) and len(fig.axes) == 3
    fig.canvas.draw()  # renders without error


def _report(boundary: dict) -> dict:
    """The smallest report.json mapping markdown renders."""
    theory = {"leading": 0.02, "full": -1.5, "nonequilibrium": 0.016}
    reference = {
        "theory": theory, "intervals_per_replica": 40, "intervals": 80, "replicas": 2,
        "collisions": 1e6, "force_x": 0.1, "force_x_err": 0.01, "force_antisymmetric": 0.1,
        "force_antisymmetric_err": 0.01, "force_sd": 0.3, "temperature": 1.1,
        "temperature_err": 0.01, "a2": 0.01, "a2_err": 0.001, "a2_theory": 0.012, "z": 1.6,
        "z_err": 0.01, "z_enskog": 1.6, "contact_value": 1.36, "contact_value_err": 0.01,
        "contact_value_enskog": 1.35,
    }  # fmt: skip
    return {
        "reference": reference, "budget_minutes": 1.0, "total_wall_minutes": 1.0,
        "invocations": 1, "plan_text": "a plan.", "setup": {"distance": 30.0,
        "equilibrium": False}, "phi_c": {"simulation": None, "theory": {}}, "ellipse": [],
        "error_check": {"chi2_per_dof": 1.0, "dof": 2, "scale": 1.0}, "support": {},
        "verdict": "A verdict.", "figures": {"boundary_alpha_wall":
        "figures/boundary_alpha_wall.png"}, "distance": [], "phi": [], "dt": [],
        "command": "drivengas reproduce", "alpha_wall": boundary,
    }  # fmt: skip


def test_markdown_has_the_boundary_section_and_the_contact_value():
    rng = np.random.default_rng(9)
    runs = [[_run(rng)] for _ in range(4)]
    table = analysis.add_contact_profiles(
        _table([0.105, 0.02, 0.10, 0.099], [0.004, 0.005, 0.003, 0.004]), runs
    )
    from drivengas.reproduce.run import _boundary_numbers

    boundary = _boundary_numbers(table, 1.0)
    assert boundary["theory"]["nonequilibrium"] == 0.016
    row = next(r for r in boundary["rows"] if r["alpha_wall"] == 0.6)
    j = int(np.flatnonzero(table["alpha_wall"].values == 0.6)[0])
    assert row["contact_density_b"] == pytest.approx(table["contact_density"].values[j, 1])
    text = report.markdown(_report(boundary))
    assert "## The intruders' boundary: the force against alpha_wall" in text
    lines = [line for line in text.splitlines() if line.startswith("| 0.6 |")]
    n_gas = 0.24 / math.pi
    assert len(lines) == 1 and f"{row['contact_density_a'] / n_gas:.3f} ± " in lines[0]
    assert "(differs)" in lines[0]
    assert report.boundary_text(boundary) in text
    assert "| g(2R), the gas's pair correlation at contact |  | 1.3600 ± 0.0100 |" in text
    assert "1.3500 (Enskog chi" in text
    assert "![boundary_alpha_wall](figures/boundary_alpha_wall.png)" in text
