"""drivengas reproduce: when a verdict, a phi_c and a budget are claimed, on synthetic tables."""

from __future__ import annotations

import math
import re
from contextlib import contextmanager

import numpy as np
import pytest
import xarray as xr
from typer.testing import CliRunner

from drivengas.analysis.statistics import MIN_INTERVALS_FOR_ERRORS, few_intervals_note
from drivengas.cli import app
from drivengas.reproduce import Setup, analysis, plan, report, run
from drivengas.reproduce.plan import Calibration, plan_reproduction, studies

READINGS = ["a", "b"]


def table(
    mean,
    err,
    theory,
    per_replica=40,
    replicas=2,
    digests=None,
    extra=None,
    phi=None,
):
    """A study table as analysis.study_table builds it, for the variables the verdicts read."""
    mean = np.asarray(mean, dtype=float)
    n = mean.size
    data = {
        "force_antisymmetric": ("point", mean),
        "force_antisymmetric_err": ("point", np.broadcast_to(np.asarray(err, float), n).copy()),
        "force_antisymmetric_chi2": ("point", np.full(n, float(replicas - 1))),
        "n_replicas": ("point", np.full(n, replicas)),
        "intervals": ("point", np.full(n, per_replica * replicas, dtype=np.int64)),
        "point_digest": (
            "point",
            np.array(digests or [f"p{j}" for j in range(n)], dtype=object),
        ),
        "theory_force": (("reading", "point"), np.asarray(theory, dtype=float)),
    }
    for name, (values, errors) in (extra or {}).items():
        data[name] = ("point", np.asarray(values, dtype=float))
        data[f"{name}_err"] = ("point", np.broadcast_to(np.asarray(errors, float), n).copy())
    coords = {
        "reading": READINGS[: np.shape(theory)[0]],
        "distance": ("point", np.full(n, 30.0)),
        "phi_gas": ("point", np.linspace(0.1, 0.6, n) if phi is None else np.asarray(phi)),
        "theta_a": ("point", np.full(n, np.nan)),
        "theta_b": ("point", np.full(n, np.nan)),
    }
    return xr.Dataset(data, coords=coords)


# --------------------------------------------------------------------------- separation


def test_separation_is_the_gap_of_the_predictions_in_standard_errors():
    # a predicts 1.0, b 0.0; the simulated value does not enter the gap
    pairs = analysis.reading_separation({"s": table([0.3], 0.25, [[1.0], [0.0]])})
    (pair,) = pairs
    assert pair["readings"] == ["a", "b"] and pair["points"] == 1
    assert pair["separation"] == pytest.approx(1.0 / 0.25)
    assert pair["resolved"]  # 4 > 3 standard errors, 40 intervals per replica
    assert pair["factor"] == pytest.approx(max((3 / 4) ** 2, MIN_INTERVALS_FOR_ERRORS / 40))


def test_separation_below_three_errors_says_how_many_intervals_would_do():
    (pair,) = analysis.reading_separation({"s": table([0.3], 0.5, [[1.0], [0.0]])})
    assert pair["separation"] == pytest.approx(2.0) and not pair["resolved"]
    # the error 0.5 at 40 intervals shrinks as 1/sqrt(n): it is 1/3 (gap 1 = 3 errors) at
    n_exact = 40 * (0.5 / (1.0 / 3.0)) ** 2
    assert pair["intervals_per_replica_needed"] == math.ceil(n_exact) == 90
    assert pair["intervals_per_replica"] == 40


def test_exactly_three_errors_is_not_enough():
    (pair,) = analysis.reading_separation({"s": table([0.0], 0.25, [[0.75], [0.0]])})
    assert pair["separation"] == pytest.approx(3.0) and not pair["resolved"]


def test_few_intervals_never_resolve_however_far_apart():
    (pair,) = analysis.reading_separation({"s": table([0.0], 0.01, [[1.0], [0.0]], per_replica=8)})
    assert pair["separation"] == pytest.approx(100.0)
    assert not pair["resolved"]
    assert pair["intervals_per_replica_needed"] == MIN_INTERVALS_FOR_ERRORS


def test_separation_takes_the_best_point_and_the_error_scale():
    t = table([0.0, 0.0, 0.0], [0.5, 0.1, 0.2], [[1.0, 1.0, 1.0], [0.0, 0.9, 0.0]])
    # gaps / errors: 2, 1, 5: the third point tells them apart
    (pair,) = analysis.reading_separation({"s": t})
    assert pair["separation"] == pytest.approx(5.0) and pair["resolved"]
    assert pair["max_separation"] == pytest.approx(5.0)
    assert pair["point"] == analysis.point_label(t, 2)
    (scaled,) = analysis.reading_separation({"s": t}, error_scale=2.0)
    assert scaled["separation"] == pytest.approx(2.5) and not scaled["resolved"]


def test_identical_predictions_can_never_be_told_apart():
    (pair,) = analysis.reading_separation({"s": table([0.1, 0.2], 0.1, [[0.5, 0.7], [0.5, 0.7]])})
    assert pair["separation"] == 0.0 and not pair["resolved"]
    assert pair["factor"] is None and pair["intervals_per_replica_needed"] is None


def test_readings_compared_with_different_observables_predict_the_same_quantity():
    # a against F, b against F - F_eq: b predicts F = theory_b + F_eq
    f, f_eq_removed = 0.40, 0.10  # F and F minus the equilibrium force
    t = table(
        [f], 0.05, [[0.30], [0.05]],
        extra={"force_nonequilibrium": ([f_eq_removed], [0.08])},
    )  # fmt: skip
    (pair,) = analysis.reading_separation(
        {"s": t}, {"a": "force_antisymmetric", "b": "force_nonequilibrium"}
    )
    predicted_f_by_b = 0.05 + (f - f_eq_removed)
    assert pair["separation"] == pytest.approx(abs(0.30 - predicted_f_by_b) / 0.08)


def test_a_shared_point_counts_once_from_the_first_table():
    first = table([0.0], 0.1, [[1.0], [0.0]], digests=["ref"])
    second = table([0.0, 0.0], [1.0, 0.5], [[1.0, 1.0], [0.0, 0.0]], digests=["ref", "q"])
    (pair,) = analysis.reading_separation({"one": first, "two": second})
    assert pair["points"] == 2
    assert pair["separation"] == pytest.approx(10.0)  # the reference's 0.1, not 1.0


# --------------------------------------------------------------------------- the verdict


def _decide(tables):
    support = analysis.reading_support(tables)
    separation = analysis.reading_separation(tables)
    return support, separation, analysis.decide_reading(support, separation)


def test_a_reading_is_named_when_the_data_tell_it_apart_and_prefer_it():
    # the simulation sits on a; b is 5 standard errors away at two points
    tables = {"s": table([1.0, 2.0], 0.2, [[1.0, 2.0], [0.0, 1.0]])}
    support, separation, decision = _decide(tables)
    assert decision["decided"] and decision["reading"] == "a"
    text = run._verdict(support, separation, decision)
    assert text.startswith("The simulation supports the `a` reading")
    assert "not enough statistics" not in text.lower()


def test_no_verdict_when_the_predictions_are_within_three_errors():
    # the data favour a (chi^2 0 against 2.25 per point) but 1.5 errors is no separation
    tables = {"s": table([1.0, 2.0], 0.2, [[1.0, 2.0], [1.3, 2.3]], per_replica=50)}
    support, separation, decision = _decide(tables)
    assert not decision["decided"] and decision["reading"] is None
    assert decision["best"] == "a" and decision["unresolved"] == ["b"]
    text = run._verdict(support, separation, decision)
    assert "Not enough statistics to decide between `a` and `b`" in text
    assert "supports" not in text
    needed = math.ceil(50 * (3.0 / 1.5) ** 2)  # errors shrink as 1/sqrt(intervals)
    assert decision["intervals_per_replica_needed"] == needed
    assert f"about {needed} intervals per replica" in text and "(now 50)" in text


def test_no_verdict_from_too_few_intervals():
    tables = {"s": table([1.0, 2.0], 0.01, [[1.0, 2.0], [0.0, 1.0]], per_replica=4)}
    support, separation, decision = _decide(tables)
    assert not decision["decided"]
    text = run._verdict(support, separation, decision)
    assert "Not enough statistics" in text and "4 intervals each" in text
    assert f"about {MIN_INTERVALS_FOR_ERRORS} intervals per replica" in text


def test_told_apart_but_favouring_neither_is_no_verdict():
    # the simulation halfway between predictions 4 errors apart: chi^2 equal
    tables = {"s": table([0.5], 0.125, [[1.0], [0.0]])}
    support, separation, decision = _decide(tables)
    assert separation[0]["resolved"]
    assert not decision["decided"] and decision["unfavoured"] == ["b"]
    text = run._verdict(support, separation, decision)
    assert "favour neither" in text and "supports" not in text


def test_readings_that_all_miss_the_data_are_said_to_miss_it():
    # both predictions 5-7 errors from a simulation with too few intervals to decide
    tables = {"s": table([-0.075, -0.05], 0.019, [[0.030, 0.05], [0.066, 0.08]], per_replica=4)}
    support, separation, decision = _decide(tables)
    assert not decision["decided"] and support[decision["best"]]["p_value"] < 0.01
    text = run._verdict(support, separation, decision)
    assert text.startswith("No reading is consistent with the simulation at p > 0.01")
    assert "`a`" in text and "`b`" in text and "Not enough statistics" in text


def test_no_points_no_verdict():
    tables = {"s": table([np.nan], np.nan, [[1.0], [0.0]])}
    support, separation, decision = _decide(tables)
    assert decision["best"] is None and not decision["decided"]
    assert "no reading can be judged" in run._verdict(support, separation, decision)


# --------------------------------------------------------------------------- phi_c


def _interpolated_root(x0, y0, x1, y1):
    return x0 + (x1 - x0) * y0 / (y0 - y1)


def test_phi_c_from_a_significant_sign_change():
    x = np.array([0.1, 0.3, 0.5, 0.7])
    y = np.array([0.5, 0.3, -0.2, -0.6])
    root = analysis.sign_change(x, y, np.full(4, 0.05), intervals_per_replica=np.full(4, 40))
    assert root["significant"]
    assert root["phi_c"] == pytest.approx(_interpolated_root(0.3, 0.3, 0.5, -0.2))
    assert root["between"] == [0.3, 0.5]
    assert root["sigmas"] == pytest.approx([6.0, 4.0])


def test_no_phi_c_when_a_neighbour_is_within_two_errors():
    x = np.array([0.1, 0.3, 0.5])
    y = np.array([0.5, 0.3, -0.09])
    root = analysis.sign_change(x, y, np.full(3, 0.05), intervals_per_replica=np.full(3, 40))
    assert not root["significant"] and root["phi_c"] is None
    assert root["between"] == [0.3, 0.5]
    assert root["sigmas"] == pytest.approx([6.0, 1.8])
    # exactly two errors from zero is not beyond two
    edge = analysis.sign_change(x, np.array([0.5, 0.3, -0.1]), np.full(3, 0.05))
    assert not edge["significant"]


def test_no_phi_c_from_too_few_intervals():
    x = np.array([0.1, 0.3, 0.5])
    y = np.array([0.5, 0.3, -0.5])
    few = analysis.sign_change(x, y, np.full(3, 0.01), intervals_per_replica=np.full(3, 4))
    assert few["phi_c"] is None and few["intervals_per_replica"] == 4
    enough = np.full(3, MIN_INTERVALS_FOR_ERRORS)
    assert analysis.sign_change(x, y, np.full(3, 0.01), intervals_per_replica=enough)["significant"]


def test_a_sign_change_across_noisy_points_is_bracketed_by_the_clear_ones():
    x = np.array([0.1, 0.2, 0.3, 0.4, 0.5])
    y = np.array([1.0, 0.05, -0.04, 0.03, -1.0])  # three points within the noise of 0.1
    root = analysis.sign_change(x, y, np.full(5, 0.1))
    assert root["significant"] and root["between"] == [0.1, 0.5]
    assert 0.1 < root["phi_c"] < 0.5


def test_no_sign_change_no_phi_c():
    assert analysis.sign_change(np.arange(3.0), np.array([1.0, 0.5, 0.1]), np.ones(3)) is None


def test_the_phi_c_text_shows_a_value_only_when_significant():
    shown = report.phi_c_text(
        {"phi_c": 0.4321, "between": [0.3, 0.5], "significant": True, "sigmas": [6.0, 4.0],
         "intervals_per_replica": 40}
    )  # fmt: skip
    assert "0.432" in shown
    hidden = report.phi_c_text(
        {"phi_c": None, "between": [0.1016, 0.2394], "significant": False, "sigmas": [0.8, 1.2],
         "intervals_per_replica": 4}
    )  # fmt: skip
    assert "no phi_c" in hidden and "not significant" in hidden
    assert "4 intervals per replica" in hidden
    assert "no sign change" in report.phi_c_text(None)


def _phi_figure(root):
    phis = np.linspace(0.05, 0.7, 12)
    theory = xr.Dataset(
        {"force": (("structure", "phi"), np.vstack([0.5 - phis, 0.4 - phis]))},
        coords={"structure": ["leading", "nonequilibrium"], "phi": phis},
    )
    t = table([0.2, 0.1, -0.1], 0.05, [[0.4, 0.2, -0.1], [0.3, 0.1, -0.2]], phi=[0.1, 0.3, 0.5])
    t = t.assign(force_x=t["force_antisymmetric"], force_x_err=t["force_antisymmetric_err"])
    phi_c = {"simulation": root, "theory": {"leading": 0.5, "nonequilibrium": 0.4}}
    return report.figure_force_curve(t, theory, "phi", "phi_gas", "a note", phi_c=phi_c)


def test_the_figure_marks_phi_c_only_when_significant():
    significant = {"phi_c": 0.4, "between": [0.3, 0.5], "significant": True,
                   "sigmas": [2.5, 2.5], "intervals_per_replica": 40}  # fmt: skip
    fig = _phi_figure(significant)
    labels = [label for ax in fig.axes for label in ax.get_legend_handles_labels()[1]]
    assert any(label.startswith("simulation $\\phi_c$") for label in labels)
    hidden = dict(significant, phi_c=None, significant=False)
    fig = _phi_figure(hidden)
    labels = [label for ax in fig.axes for label in ax.get_legend_handles_labels()[1]]
    assert not any(label.startswith("simulation $\\phi_c$") for label in labels)
    assert "not significant" in fig._suptitle.get_text()


def test_the_force_panels_show_every_simulated_point_with_its_error_bar():
    """The y range of `leading` and `nonequilibrium` spans what is drawn, F_B,x too."""
    phis = np.linspace(0.05, 0.7, 12)
    theory = xr.Dataset(
        {"force": (("structure", "phi"), np.vstack([0.05 - 0.1 * phis, 0.04 - 0.1 * phis]))},
        coords={"structure": ["leading", "nonequilibrium"], "phi": phis},
    )
    t = table([0.02, 0.01, -0.01], 0.005, [[0.02, 0.01, 0.0]] * 2, phi=[0.1, 0.3, 0.5])
    # F_B,x alone scatters more: one point far below the rest
    t = t.assign(force_x=("point", [0.03, -0.4, 0.0]), force_x_err=("point", [0.01, 0.12, 0.01]))
    fig = report.figure_force_curve(t, theory, "phi", "phi_gas", "a note")
    for ax in fig.axes:
        low, high = ax.get_ylim()
        assert low <= -0.4 - 0.12 and high >= 0.03 + 0.01


# --------------------------------------------------------------------------- the budget


def _least_seconds(setup, rate, workers, task_seconds, spent):
    """The shortest plan's wall time, counted replica by replica (shared replicas once)."""
    seen = {}
    cpp = plan.MIN_INTERVALS * setup.interval
    for sweep in studies(setup, cpp, cpp).values():
        for point in sweep.points:
            for r in range(sweep.replicas):
                weight = 1.0 if point.config.noise else plan.UNDRIVEN_COST
                seen[(point.digest, r)] = weight * point.config.n_particles / 2
    collisions = sum(seen.values()) * (cpp + setup.equilibration)
    simulation = collisions / (rate * workers * plan.EFFICIENCY)
    overhead = plan.CHUNKS_PER_REPLICA * len(seen) * task_seconds / workers
    return spent + plan.RESERVE_SECONDS + overhead + simulation


def test_the_shortest_budget_is_the_shortest_plan_with_its_fixed_costs():
    setup, rate, workers, task, spent = Setup(), 8e5, 2, 0.4, 12.0
    p = plan_reproduction(setup, 0.5, rate, workers, spent, task)
    assert p.short
    least = _least_seconds(setup, rate, workers, task, spent)
    assert p.shortest_budget_minutes == math.ceil(plan.BUDGET_MARGIN * least / 6.0) / 10.0
    # the named budget works, and a budget below the shortest plan's cost does not
    assert not plan_reproduction(setup, p.shortest_budget_minutes, rate, workers, spent, task).short
    assert plan_reproduction(setup, 0.99 * least / 60.0, rate, workers, spent, task).short
    assert f"give --budget {p.shortest_budget_minutes:g} or more" in p.refusal(setup)
    # the tasks' overhead is part of the planned minutes
    without = plan_reproduction(setup, 0.5, rate, workers, spent, 0.0)
    assert p.minutes - without.minutes == pytest.approx(p.tasks * task / workers / 60.0)


class _FakeClient:
    def wait_for_workers(self, n):
        self.n = n

    def scheduler_info(self):
        return {"workers": {"tcp://a": {}, "tcp://b": {}}}


def test_cli_refuses_a_budget_below_the_shortest_plan(tmp_path, monkeypatch):
    import drivengas.sweep

    rate, task = 8e5, 0.4
    calibrated = []

    def fake_calibrate(setup, client, workers):
        calibrated.append(workers)
        return Calibration(rate=rate, task_seconds=task)

    @contextmanager
    def fake_dask_client(*args, **kwargs):
        yield _FakeClient()

    def no_sweep(*args, **kwargs):
        raise AssertionError("a refused budget must not run any study")

    monkeypatch.setattr(run, "calibrate", fake_calibrate)
    monkeypatch.setattr(run, "run_sweep", no_sweep)
    monkeypatch.setattr(drivengas.sweep, "dask_client", fake_dask_client)
    out = tmp_path / "out"
    result = CliRunner().invoke(
        app, ["reproduce", "--out", str(out), "--budget", "0.5", "--workers", "2"]
    )
    assert result.exit_code == 2, result.output
    assert calibrated == [2]
    assert "Traceback" not in result.output
    lines = [line for line in result.output.splitlines() if line.startswith("Error:")]
    assert len(lines) == 1 and "--budget = 0.5 min is below the shortest plan" in lines[0]
    named = float(re.search(r"give --budget ([0-9.]+) or more", lines[0]).group(1))
    # the minimum: this invocation's few seconds before planning, plus the shortest plan
    low = math.ceil(plan.BUDGET_MARGIN * _least_seconds(Setup(), rate, 2, task, 0.0) / 6) / 10
    high = math.ceil(plan.BUDGET_MARGIN * _least_seconds(Setup(), rate, 2, task, 5.0) / 6) / 10
    assert low <= named <= high
    assert not out.exists()  # nothing written


def test_console_prints_the_few_intervals_note_beside_every_error(monkeypatch, tmp_path):
    import drivengas.reproduce

    ref = {
        "force_x": 0.05, "force_x_err": 0.02, "force_antisymmetric": 0.02,
        "force_antisymmetric_err": 0.01, "temperature": 1.04, "temperature_err": 0.01,
        "intervals": 32, "replicas": 8, "intervals_per_replica": 4,
    }  # fmt: skip
    numbers = {
        "reference": ref, "wall_minutes": 1.0, "total_wall_minutes": 1.0, "invocations": 1,
        "phi_c": {"theory": {"leading": 0.57},
                  "simulation": {"phi_c": None, "between": [0.1, 0.24], "significant": False,
                                 "sigmas": [0.5, 1.0], "intervals_per_replica": 4}},
        "verdict": "Not enough statistics to decide between `a` and `b`.", "failures": [],
    }  # fmt: skip
    monkeypatch.setattr(drivengas.reproduce, "reproduce", lambda *a, **k: numbers)
    result = CliRunner().invoke(
        app, ["reproduce", "--out", str(tmp_path / "o")], env={"COLUMNS": "400"}
    )
    assert result.exit_code == 0, result.output
    errors = [line for line in result.output.splitlines() if "+-" in line]
    assert len(errors) == 3  # F_B,x, (F_B - F_A)/2, T_s / T_MF
    assert all(few_intervals_note(4) in line for line in errors)
    assert "no phi_c" in result.output and "Not enough statistics to decide" in result.output
