"""drivengas reproduce: the plan, the replica statistics, and a small reproduction end to end."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from typer.testing import CliRunner

from drivengas import io
from drivengas.analysis.statistics import few_intervals_note
from drivengas.cli import app
from drivengas.md.runner import RESULT_NAME
from drivengas.reproduce import ReproduceError, Setup, analysis, plan, reproduce
from drivengas.reproduce.plan import MIN_INTERVALS, PAPER_INTERVALS, plan_reproduction, studies
from drivengas.sweep import replica_dir

SMALL = Setup(
    box=60.0,
    n_particles=270,
    intruder_radius=3.0,
    distance=9.0,
    distances=(12.0,),
    phis=(0.4,),
    ellipse_a=3.0,
    ellipse_b=1.5,
    orientations=((0.0, 0.0), (90.0, 90.0)),
    dts=(0.4,),
    replicas=2,
    reference_replicas=3,
    equilibration=50.0,
    interval=25.0,
    theory_points=6,
)


# --------------------------------------------------------------------------- the plan


def _naive_collisions(setup: Setup, cpp: float) -> float:
    """Collisions of a plan counted replica by replica, shared replicas once."""
    seen = {}
    for sweep in studies(setup, cpp, cpp).values():
        for point in sweep.points:
            for r in range(sweep.replicas):
                weight = 1.0 if point.config.noise else plan.UNDRIVEN_COST
                n = point.config.n_particles
                seen[(point.digest, r)] = weight * n / 2 * (cpp + setup.equilibration)
    return sum(seen.values())


def test_reference_state_is_shared_by_the_studies():
    sweeps = studies(Setup(), 1000.0, 500.0)
    reference = sweeps["reference"].points[0].digest
    for name in ("distance", "phi", "dt"):
        assert reference in {p.digest for p in sweeps[name].points}, name
    assert reference not in {p.digest for p in sweeps["ellipse"].points}
    assert sweeps["reference"].replicas == Setup().reference_replicas
    # the paper's phi = 0.2356 is N = 3000 in L = 200 R: one point, not two
    assert Setup().particle_numbers().count(3000) == 1


def test_plan_cost_matches_a_replica_by_replica_count():
    p = plan_reproduction(SMALL, budget_minutes=3.0, rate=2e5, workers=2)
    assert p.collisions == pytest.approx(_naive_collisions(SMALL, p.collisions_per_particle))
    assert p.collisions_per_particle % SMALL.interval == 0
    # 6 driven points x 2 replicas, one more reference replica, 3 equilibrium points x 2,
    # 3 alpha_wall points (the fourth is the reference) x 2
    assert p.runs == 2 * 6 + 1 + 3 * 2 + 3 * 2
    assert not p.short
    # the plan fits the budget (less the reserve) at the assumed efficiency
    assert p.minutes * 60 <= 3.0 * 60 - plan.RESERVE_SECONDS


def test_plan_grows_with_budget_and_workers_up_to_the_paper():
    lengths = [
        plan_reproduction(SMALL, b, 2e5, w).collisions_per_particle
        for b, w in ((2, 1), (4, 1), (4, 2), (8, 2))
    ]
    assert lengths == sorted(lengths) and lengths[0] < lengths[-1]
    huge = plan_reproduction(SMALL, 1e6, 2e5, 2)
    assert huge.reference_intervals >= PAPER_INTERVALS
    assert huge.reference_intervals < PAPER_INTERVALS + SMALL.reference_replicas
    assert huge.paper_fraction == pytest.approx(huge.reference_intervals / PAPER_INTERVALS)


def test_too_small_a_budget_runs_the_shortest_plan_and_says_so():
    p = plan_reproduction(SMALL, 0.01, 2e5, 2)
    assert p.short
    assert p.collisions_per_particle == MIN_INTERVALS * SMALL.interval
    assert "below the shortest plan" in p.describe(SMALL)


@pytest.mark.parametrize(
    ("budget", "rate", "workers"), [(0.0, 1e5, 1), (-1.0, 1e5, 1), (1.0, 0.0, 1), (1.0, 1e5, 0)]
)
def test_plan_rejects_bad_input(budget, rate, workers):
    with pytest.raises(ValueError):
        plan_reproduction(SMALL, budget, rate, workers)


def test_setup_round_trips_through_json():
    assert Setup.from_dict(json.loads(json.dumps(SMALL.to_dict()))) == SMALL


# --------------------------------------------------------------------------- statistics


def test_combine_replicas_against_a_loop():
    rng = np.random.default_rng(1)
    values = rng.normal(size=(4, 3))
    errors = rng.uniform(0.1, 0.5, size=(4, 3))
    values[2, 1] = np.nan  # a replica that did not finish
    mean, err, chi2, n = analysis.combine_replicas(values, errors)
    for i in range(4):
        ok = [j for j in range(3) if np.isfinite(values[i, j])]
        m = sum(values[i, j] for j in ok) / len(ok)
        assert mean[i] == pytest.approx(m)
        assert err[i] == pytest.approx(math.sqrt(sum(errors[i, j] ** 2 for j in ok)) / len(ok))
        assert chi2[i] == pytest.approx(sum(((values[i, j] - m) / errors[i, j]) ** 2 for j in ok))
        assert n[i] == len(ok)


def test_sign_change():
    x = np.array([0.3, 0.1, 0.2, 0.4])
    y = np.array([-1.0, 3.0, 1.0, -2.0])
    root = analysis.sign_change(x, y, np.full(4, 0.1))
    assert root["phi_c"] == pytest.approx(0.25) and root["between"] == [0.2, 0.3]
    assert root["significant"]
    # the neighbours are within 2 sigma, the outer points not: the change is between those
    wide = analysis.sign_change(x, y, np.full(4, 0.6))
    assert wide["significant"] and wide["between"] == [0.1, 0.4]
    assert wide["phi_c"] == pytest.approx(0.25)
    assert analysis.sign_change(x, y, np.full(4, 1.1))["phi_c"] is None
    assert analysis.sign_change(x, np.abs(y), np.ones(4)) is None


def test_hats_interpolate_linearly_in_ln_k_and_stop_at_the_last_node():
    nodes = np.array([0.03, 0.05, 0.08, 0.2, 0.3])
    k = np.geomspace(0.03, 0.5, 400)
    basis = np.array([analysis.log_hat(nodes, i)(k) for i in range(nodes.size)])
    inside = k <= nodes[-1]
    np.testing.assert_allclose(basis.sum(axis=0)[inside], 1.0, atol=1e-12)  # partition of unity
    assert np.all(basis[:, ~inside] == 0.0)  # the theory's part begins above the last node
    values = 2.0 + 3.0 * np.log(nodes)  # linear in ln k: reproduced exactly
    np.testing.assert_allclose((values @ basis)[inside], (2.0 + 3.0 * np.log(k))[inside])
    np.testing.assert_allclose(
        [analysis.log_hat(nodes, i)(nodes) for i in range(nodes.size)], np.eye(5)
    )


def test_measured_structure_force_gives_the_theory_for_the_theorys_structure():
    """Runs whose S_nn, S_nT are the theory's: the recipe gives the theory's force."""
    from drivengas.config import load_config
    from drivengas.theory import hydro

    config = load_config()  # the reference state, two intruders
    coeffs = hydro.HydroCoefficients.from_state(analysis.gas_phi(config), config.alpha)
    k = np.sort(np.unique(np.round(np.hypot(*np.meshgrid(np.arange(8), np.arange(8))), 9)))[1:]
    k = 2.0 * np.pi * k / config.box[0]  # the box's shells up to 2 pi x 7 sqrt(2) / L
    snn, snt = hydro.closed_form_structure_factors(k, coeffs)

    def run(scale_err):
        return xr.Dataset(
            {
                "S_nn": ("k", snn), "S_nn_err": ("k", scale_err * 0.02 * snn),
                "S_nT": ("k", snt), "S_nT_err": ("k", scale_err * 0.02 * np.abs(snt)),
            },
            coords={"k": k},
        )  # fmt: skip

    one = analysis.measured_structure_force([run(1.0)], config=config)
    assert k[one["nodes"] - 1] <= analysis.MEASURED_K_CUT < k[one["nodes"]]
    assert one["force"] == pytest.approx(one["theory"], rel=5e-3)
    assert one["force"] == pytest.approx(one["theory_interpolated"], rel=1e-12)
    assert 0.0 < one["theory_above_cut"] < one["theory"]
    two = analysis.measured_structure_force([run(1.0), run(1.0)], config=config)
    assert two["force"] == pytest.approx(one["force"], rel=1e-12)
    assert two["force_err"] == pytest.approx(one["force_err"] / np.sqrt(2), rel=1e-9)
    noisier = analysis.measured_structure_force([run(3.0)], config=config)
    # the config stored in a result is used when none is given
    stored = run(1.0).assign_attrs(config_toml=config.to_toml())
    assert analysis.measured_structure_force([stored])["force"] == one["force"]
    assert noisier["force_err"] == pytest.approx(3.0 * one["force_err"], rel=1e-9)
    with pytest.raises(ValueError, match="structure factors"):
        analysis.measured_structure_force([xr.Dataset()], config=config)


def test_reading_support_counts_shared_points_once():
    def table(digests, mean, theory, chi2, replicas):
        return xr.Dataset(
            {
                "force_antisymmetric": ("point", mean),
                "force_antisymmetric_err": ("point", np.full(len(mean), 0.5)),
                "force_antisymmetric_chi2": ("point", chi2),
                "n_replicas": ("point", replicas),
                "point_digest": ("point", np.array(digests, dtype=object)),
                "theory_force": (("reading", "point"), theory),
            },
            coords={"reading": ["a", "b"]},
        )

    # "p" is shared: the first table (all its 4 replicas) counts, the second not
    first = table(["p", "q"], [1.0, 2.0], np.array([[1.0, 2.0], [0.0, 0.0]]), [6.0, 3.0], [4, 2])
    second = table(["p"], [1.0], np.array([[1.0], [0.0]]), [0.1], [2])
    tables = {"one": first, "two": second}
    support = analysis.reading_support(tables)
    assert support["a"]["chi2"] == 0.0 and support["a"]["points"] == 2
    assert support["b"]["chi2"] == pytest.approx((1 / 0.5) ** 2 + (2 / 0.5) ** 2)
    scatter = analysis.replica_scatter(tables)
    assert scatter["dof"] == 3 + 1 and scatter["chi2"] == 9.0
    assert scatter["scale"] == pytest.approx(1.5)
    scaled = analysis.reading_support(tables, error_scale=scatter["scale"])
    assert scaled["b"]["chi2"] == pytest.approx(support["b"]["chi2"] / 1.5**2)
    # scatter smaller than the errors: errors are never shrunk
    assert analysis.replica_scatter({"two": second})["scale"] == 1.0


# --------------------------------------------------------------------------- end to end


def _never() -> None:
    raise AssertionError("a finished reproduction must not start a cluster")


@pytest.fixture(scope="module")
def small_reproduction(tmp_path_factory):
    from drivengas.sweep import dask_client

    out = tmp_path_factory.mktemp("reproduce")
    # below the shortest plan, which runs when asked for
    numbers = reproduce(out, 0.05, lambda: dask_client(workers=2), setup=SMALL, allow_short=True)
    return out, numbers


def test_small_reproduction_writes_report_figures_and_data(small_reproduction):
    out, numbers = small_reproduction
    assert numbers["plan"]["short"]  # 3 s of budget: the shortest plan, said so
    text = (out / "report.md").read_text()
    assert "below the shortest plan" in text
    assert "| F_0 = F_B,x, reference state | 0.015" in text
    assert "| a2 about each cell's own flow and temperature |" in text
    # the reference replicas sample S(k): the recipe fed it is reported
    assert "| the theory's recipe fed the simulated S_nn, S_nT (k R <= 0.3;" in text
    assert math.isfinite(numbers["reference"]["force_measured_structure_err"])
    for name, path in numbers["figures"].items():
        assert (out / path).stat().st_size > 10_000, name
        assert f"]({path})" in text
    assert set(numbers["figures"]) == {
        "fig2_reference", "fig3a_force_vs_distance", "fig3b_force_vs_phi",
        "fig5_force_vs_eccentricity", "fig6_force_vs_orientation", "fig7_orientation_map",
        "structure_factors", "pressure_integrand", "bath_step", "profiles_reference",
        "boundary_alpha_wall",
    }  # fmt: skip

    def refuse(constant):
        raise ValueError(f"{constant} in report.json")

    stored = json.loads((out / "report.json").read_text(), parse_constant=refuse)  # strict JSON
    assert stored["reference"] == io.json_ready(numbers["reference"])
    assert not numbers["failures"]
    assert numbers["reference"]["replicas"] == SMALL.reference_replicas
    assert len(numbers["distance"]) == 2 and len(numbers["phi"]) == 2 and len(numbers["dt"]) == 2
    assert set(numbers["support"]) == {"raw", "matched"}
    assert set(numbers["support"]["raw"]) == {"leading", "full", "nonequilibrium"}
    matched = numbers["support"]["matched"]
    assert matched["full"]["observable"] == "force_antisymmetric"
    assert matched["leading"]["observable"] == "force_nonequilibrium"
    # equilibrium partners exist for the reference, distance and phi points (not ellipses)
    assert matched["leading"]["points"] == 3 and numbers["support"]["raw"]["full"]["points"] == 5
    # replica scatter check: reference 3 replicas, 4 more force points of 2 (dt left out)
    assert numbers["error_check"]["dof"] == 2 + 4 * 1
    assert "chi^2 / dof" in text
    # 4 intervals per replica: every error bar says so, nothing is decided, no phi_c
    assert numbers["reference"]["intervals_per_replica"] == MIN_INTERVALS
    assert text.count(few_intervals_note(MIN_INTERVALS)) == text.count(" ± ") > 10
    assert not numbers["decision"]["decided"] and numbers["decision"]["reading"] is None
    assert numbers["verdict"].startswith("Not enough statistics to decide between")
    assert "supports" not in numbers["verdict"] and numbers["verdict"] in text
    for root in (numbers["phi_c"]["simulation"], numbers["phi_c"]["simulation_nonequilibrium"]):
        assert root is None or root["phi_c"] is None


def test_report_numbers_follow_from_the_stored_replicas(small_reproduction):
    out, numbers = small_reproduction
    sweeps = plan.studies(SMALL, numbers["plan"]["collisions_per_particle"],
                          numbers["plan"]["chunk_collisions_per_particle"])  # fmt: skip
    point = sweeps["reference"].points[0]
    means, errors = [], []
    for r in range(SMALL.reference_replicas):
        with xr.open_dataset(replica_dir(out / "store", point, r) / RESULT_NAME) as ds:
            means.append(ds.attrs["force_antisymmetric"])
            errors.append(ds.attrs["force_antisymmetric_err"])
    ref = numbers["reference"]
    assert ref["force_antisymmetric"] == pytest.approx(np.mean(means))
    assert ref["force_antisymmetric_err"] == pytest.approx(
        math.sqrt(sum(e**2 for e in errors)) / len(errors)
    )
    # theory at the same state, recomputed
    config = point.config
    assert ref["theory"]["leading"] == pytest.approx(analysis.theory_force(config, "leading"))
    table = io.read_dataset(out / "data" / "table_distance.nc")
    assert list(table["distance"].values) == [9.0, 12.0]
    # the shared reference point carries all its replicas in every study
    assert table["n_replicas"].values[0] == SMALL.reference_replicas
    assert table["force_antisymmetric"].values[0] == pytest.approx(ref["force_antisymmetric"])
    assert numbers["distance"][0]["force_antisymmetric"] == pytest.approx(np.mean(means))
    # the equilibrium partner of the reference: elastic, undriven, T = 1, same layout
    partner = sweeps["equilibrium_distance"].points[0]
    assert partner.config.alpha == 1.0 and partner.config.noise == 0.0
    assert partner.config.intruders == config.intruders
    eq = []
    for r in range(SMALL.replicas):
        with xr.open_dataset(replica_dir(out / "store", partner, r) / RESULT_NAME) as ds:
            eq.append(ds.attrs["force_antisymmetric"])
    t_s = ref["temperature"]
    assert 0.8 < ref["collision_temperature"] < t_s  # the colliding pairs' energy, below T_s
    assert "| T_coll / T_MF, the colliding pairs'" in (out / "report.md").read_text()
    assert ref["force_equilibrium"] == pytest.approx(t_s * np.mean(eq))
    assert ref["force_nonequilibrium"] == pytest.approx(
        ref["force_antisymmetric"] - t_s * np.mean(eq)
    )


def test_rerun_reuses_everything_and_guards_its_plan(small_reproduction):
    out, numbers = small_reproduction
    again = reproduce(out, 0.05, _never, setup=SMALL)
    for key in ("reference", "distance", "phi", "ellipse", "dt", "support", "phi_c"):
        assert again[key] == numbers[key], key
    assert again["invocations"] == numbers["invocations"] + 1
    assert again["total_wall_minutes"] > numbers["total_wall_minutes"]
    with pytest.raises(ReproduceError, match="--budget 0.05"):
        reproduce(out, 1.0, _never, setup=SMALL)
    with pytest.raises(ReproduceError, match="other state points"):
        reproduce(out, 0.05, _never, setup=Setup())


def test_cli_reports_bad_options_and_foreign_plans(small_reproduction, tmp_path):
    out, _ = small_reproduction
    runner = CliRunner()
    result = runner.invoke(app, ["reproduce", "--budget", "0"])
    assert result.exit_code == 2 and "--budget = 0" in result.output
    afile = tmp_path / "file"
    afile.write_text("")
    result = runner.invoke(app, ["reproduce", "--out", str(afile)])
    assert result.exit_code == 2 and "not a directory" in result.output
    # OUT holds the small setup's plan: the paper's default setup is refused, nothing run
    result = runner.invoke(app, ["reproduce", "--out", str(out), "--budget", "0.05"])
    assert result.exit_code == 2 and "other state points" in result.output


def test_plan_json_is_complete(small_reproduction):
    out, numbers = small_reproduction
    stored = json.loads((out / "plan.json").read_text())
    assert Setup.from_dict(stored["setup"]) == SMALL
    assert stored["plan"] == numbers["plan"]
    assert Path(out / "store" / "points").is_dir()


def test_collisional_noise_changes_the_theory_only(small_reproduction, tmp_path):
    out, numbers = small_reproduction
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    noisy = reproduce(copy, 0.05, _never, setup=SMALL, collisional_noise=True)
    assert noisy["collisional_noise"] is True and numbers["collisional_noise"] is False
    ref, noisy_ref = numbers["reference"], noisy["reference"]
    for key in ("force_antisymmetric", "force_x", "temperature", "intervals"):
        assert noisy_ref[key] == ref[key], key  # the same simulations
    assert noisy_ref["theory"]["leading"] == pytest.approx(ref["theory"]["leading"], rel=1e-9)
    assert noisy_ref["theory"]["nonequilibrium"] != ref["theory"]["nonequilibrium"]
    assert (
        noisy["phi_c"]["theory"]["nonequilibrium"] != numbers["phi_c"]["theory"]["nonequilibrium"]
    )
    assert "`--collisional-noise`; not in the paper" in (copy / "report.md").read_text()
    assert "no `--collisional-noise`" in (out / "report.md").read_text()
    theory = xr.open_dataset(copy / "data" / "theory_distance.nc")
    assert int(theory.attrs["collisional_noise"]) == 1
    # the command line takes the flag (and then refuses the foreign plan, as without it)
    result = CliRunner().invoke(
        app, ["reproduce", "--out", str(out), "--budget", "0.05", "--collisional-noise"]
    )
    assert result.exit_code == 2 and "other state points" in result.output


def test_cli_json_and_table_of_a_finished_reproduction(small_reproduction, tmp_path, monkeypatch):
    from drivengas.reproduce.plan import SUITES
    from drivengas.reproduce.report import boundary_text
    from drivengas.reproduce.run import TIMING_NAME

    out, numbers = small_reproduction
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    monkeypatch.setitem(SUITES, "paper", lambda: SMALL)  # the command's study, made small
    args = ["reproduce", "--out", str(copy), "--budget", "0.05"]
    earlier = len(json.loads((copy / TIMING_NAME).read_text()))  # other tests rerun it too
    result = CliRunner().invoke(app, [*args, "--json"])
    assert result.exit_code == 0, result.output

    def refuse(constant):
        raise ValueError(f"{constant} in the JSON")

    printed = json.loads(result.stdout, parse_constant=refuse)  # strict JSON, jq reads it
    assert printed["report"] == str(copy / "report.md")
    for key in ("reference", "distance", "phi", "ellipse", "dt", "phi_c", "verdict"):
        assert printed[key] == json.loads(io.dump_json(numbers[key])), key
    assert printed["invocations"] == earlier + 1
    # the table of the same numbers (the reproduction itself is what the call above ran, and
    # gave these numbers)
    import drivengas.reproduce

    monkeypatch.setattr(drivengas.reproduce, "reproduce", lambda *a, **k: numbers)
    table = CliRunner().invoke(app, args)
    assert table.exit_code == 0, table.output
    assert numbers["alpha_wall"]["rows"]
    for row in numbers["alpha_wall"]["rows"]:
        assert f"(F_B - F_A)/2 at alpha_wall = {row['alpha_wall']:g}" in table.stdout
    assert numbers["verdict"] in table.stdout
    assert boundary_text(numbers["alpha_wall"]) in table.stdout
    assert "Enskog chi" in table.stdout  # g(2R) of the reference beside Enskog's


def test_cli_ctrl_c_exits_130_saying_how_to_continue(tmp_path, monkeypatch):
    import drivengas.reproduce

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(drivengas.reproduce, "reproduce", interrupted)
    out = tmp_path / "o"
    result = CliRunner().invoke(app, ["reproduce", "--out", str(out)])
    assert result.exit_code == 130, result.output
    assert result.stderr.strip().splitlines()[-1] == (
        f"Interrupted: finished replicas and checkpoints are in {out}; run the same "
        "command again to continue."
    )
