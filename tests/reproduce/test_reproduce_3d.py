"""drivengas reproduce --study three_dimensions: two spheres, planned, run, resumed, refused."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import xarray as xr
from typer.testing import CliRunner

from drivengas.cli import app
from drivengas.md.runner import RESULT_NAME
from drivengas.reproduce import ReproduceError, Setup, analysis, plan, reproduce
from drivengas.reproduce.plan import MIN_INTERVALS, SphereSetup, plan_reproduction, studies
from drivengas.sweep import replica_dir

TINY = SphereSetup(
    box=25.0, eta=0.15, intruder_radius=2.0, distance=5.0, distances=(6.0,), etas=(0.1,),
    replicas=2, reference_replicas=3, equilibration=10.0, interval=5.0, theory_points=4,
)  # fmt: skip


def _never() -> None:
    raise AssertionError("a finished reproduction must not start a cluster")


# --------------------------------------------------------------------------- the plan


def test_the_studies_share_the_reference_state_of_two_spheres():
    sweeps = studies(TINY, 100.0, 50.0)
    ref = sweeps["reference"].points[0].config
    assert ref.dimensions == 3 and ref.structure_every == 0
    assert [s.shape for s in ref.intruders] == ["sphere", "sphere"]
    a, b = ref.intruders
    assert (b.x - a.x, b.y - a.y, b.z - a.z) == (5.0, 0.0, 0.0)
    # N from the gas's own volume fraction, outside the two spheres
    free = 25.0**3 - 2 * 4 / 3 * math.pi * 2.0**3
    assert ref.n_particles == round(0.15 * free / (4 / 3 * math.pi))
    assert analysis.gas_phi(ref) == pytest.approx(0.15, abs=0.5 * 4 / 3 * math.pi / free)
    digest = sweeps["reference"].points[0].digest
    for name in ("distance", "phi"):
        assert digest in {p.digest for p in sweeps[name].points}, name
    # 3 reference replicas, 1 more distance point and 1 more density point of 2 each, and
    # the equilibrium partners of the 3 points (the reference's shared by both studies)
    assert set(sweeps) == {"reference", "distance", "phi", "equilibrium_distance",
                           "equilibrium_phi"}  # fmt: skip
    assert len(plan.unique_runs(list(sweeps.values()))) == 3 + 2 + 2 + 3 * 2
    partner = sweeps["equilibrium_distance"].points[0].config
    assert partner.alpha == 1.0 and partner.noise == 0.0 and partner.temperature == 1.0
    assert partner.intruders == ref.intruders and partner.n_particles == ref.n_particles


def test_the_plan_fills_the_budget_without_the_papers_cap():
    rate = 3e5
    p = plan_reproduction(TINY, 1e4, rate, 2)
    # no cap at the paper's 10^4 intervals: the budget alone sets the run length
    assert p.reference_intervals > 100 * plan.PAPER_INTERVALS
    assert "paper" not in p.describe(TINY)
    costs = plan.run_costs(TINY, list(studies(TINY, 5.0, 5.0).values()))
    assert p.collisions == pytest.approx(sum(costs) / 2 * (p.collisions_per_particle + 10.0))
    assert plan_reproduction(TINY, 0.01, rate, 2).short


def test_the_3d_reference_state_is_the_declared_one():
    from drivengas import reference

    setup = SphereSetup()
    config = studies(setup, 100.0, 100.0)["reference"].points[0].config
    assert config.box == (reference.BOX_3D,) * 3
    assert config.alpha == reference.ALPHA_3D
    assert analysis.gas_phi(config) == pytest.approx(reference.ETA_3D, abs=1e-3)
    for reading, value in reference.FORCE_3D_THEORY.items():
        assert analysis.theory_force(config, reading) == pytest.approx(value, rel=0.01), reading


def test_theory_force_of_spheres_is_the_sphere_calculators():
    from drivengas.geometry import Box
    from drivengas.theory import hydro
    from drivengas.theory.spheres import sphere_forces

    config = studies(TINY, 100.0, 100.0)["reference"].points[0].config
    box, shapes = config.geometry()
    coeffs = hydro.HydroCoefficients.from_state(analysis.gas_phi(config), 0.5, dimensions=3)
    direct = sphere_forces(list(shapes), Box.cube(25.0), coeffs, "leading")[1, 0]
    assert analysis.theory_force(config, "leading") == pytest.approx(direct, rel=1e-9)


def test_setups_round_trip_through_json():
    assert SphereSetup.from_dict(json.loads(json.dumps(TINY.to_dict()))) == TINY


# --------------------------------------------------------------------------- end to end


@pytest.fixture(scope="module")
def tiny_reproduction(tmp_path_factory):
    from drivengas.sweep import dask_client

    out = tmp_path_factory.mktemp("reproduce3d")
    numbers = reproduce(out, 0.05, lambda: dask_client(workers=2), setup=TINY, allow_short=True)
    return out, numbers


def test_tiny_3d_reproduction_writes_report_figures_and_data(tiny_reproduction):
    out, numbers = tiny_reproduction
    assert numbers["study"] == "three_dimensions" and numbers["plan"]["short"]
    text = (out / "report.md").read_text()
    assert "two spheres" in text and "below the shortest plan" in text
    assert set(numbers["figures"]) == {"force_vs_distance_3d", "force_vs_phi_3d"}
    for path in numbers["figures"].values():
        assert (out / path).stat().st_size > 10_000 and f"]({path})" in text
    assert json.loads((out / "plan.json").read_text())["study"] == "three_dimensions"
    stored = json.loads((out / "report.json").read_text())
    assert stored["study"] == "three_dimensions"
    ref = numbers["reference"]
    assert ref["replicas"] == 3 and ref["intervals_per_replica"] == MIN_INTERVALS
    assert len(numbers["distance"]) == 2 and len(numbers["phi"]) == 2
    assert set(numbers["support"]) == {"leading", "full", "nonequilibrium"}
    assert numbers["support"]["leading"]["points"] == 3  # reference, D_AB = 6, eta = 0.1
    assert numbers["verdict"] in text


def test_3d_numbers_follow_from_the_stored_replicas(tiny_reproduction):
    out, numbers = tiny_reproduction
    p = numbers["plan"]
    sweeps = studies(TINY, p["collisions_per_particle"], p["chunk_collisions_per_particle"])
    point = sweeps["reference"].points[0]
    means, errors = [], []
    for r in range(TINY.reference_replicas):
        with xr.open_dataset(replica_dir(out / "store", point, r) / RESULT_NAME) as ds:
            means.append(ds.attrs["force_antisymmetric"])
            errors.append(ds.attrs["force_antisymmetric_err"])
    ref = numbers["reference"]
    assert ref["force_antisymmetric"] == pytest.approx(np.mean(means))
    err = math.sqrt(sum(e**2 for e in errors)) / len(errors)
    assert ref["force_antisymmetric_err"] == pytest.approx(err)
    leading = analysis.theory_force(point.config, "leading")
    assert ref["theory"]["leading"] == pytest.approx(leading)
    assert ref["theory_sigmas"]["leading"] == pytest.approx(abs(leading) / err)
    # the reference row of the distance study carries all the reference replicas
    assert numbers["distance"][0]["n_replicas"] == TINY.reference_replicas
    # its equilibrium partner's force, at the driven gas's T_s, is subtracted
    eq = []
    for r in range(TINY.replicas):
        partner = sweeps["equilibrium_distance"].points[0]
        with xr.open_dataset(replica_dir(out / "store", partner, r) / RESULT_NAME) as ds:
            eq.append(ds.attrs["force_antisymmetric"])
    t_s = ref["temperature"]
    assert ref["force_equilibrium"] == pytest.approx(t_s * np.mean(eq))
    assert ref["force_nonequilibrium"] == pytest.approx(
        ref["force_antisymmetric"] - t_s * np.mean(eq)
    )
    assert numbers["decision"]["comparison"] == "matched"
    assert numbers["support"]["leading"]["observable"] == "force_nonequilibrium"
    assert numbers["comparisons"]["raw"]["support"]["leading"]["observable"] == (
        "force_antisymmetric"
    )


def test_rerun_resumes_and_a_foreign_study_is_refused(tiny_reproduction, tmp_path):
    out, numbers = tiny_reproduction
    again = reproduce(out, 0.05, _never, setup=TINY)
    assert again["reference"] == numbers["reference"]
    assert again["invocations"] == numbers["invocations"] + 1
    with pytest.raises(ReproduceError, match="--study three_dimensions, not --study paper"):
        reproduce(out, 0.05, _never, setup=Setup())
    with pytest.raises(ReproduceError, match="--budget 0.05"):
        reproduce(out, 1.0, _never, setup=TINY)
    # a killed run: one replica's result lost, it is run again to the same bits
    p = numbers["plan"]
    sweeps = studies(TINY, p["collisions_per_particle"], p["chunk_collisions_per_particle"])
    point = sweeps["reference"].points[0]
    lost = replica_dir(out / "store", point, 1) / RESULT_NAME
    before = float(xr.open_dataset(lost).attrs["force_antisymmetric"])
    lost.unlink()
    from drivengas.sweep import dask_client

    resumed = reproduce(out, 0.05, lambda: dask_client(workers=1), setup=TINY)
    assert float(xr.open_dataset(lost).attrs["force_antisymmetric"]) == before
    assert resumed["reference"] == numbers["reference"]


def test_cli_study_option(tiny_reproduction, tmp_path):
    out, _ = tiny_reproduction
    runner = CliRunner()
    result = runner.invoke(app, ["reproduce", "--study", "four_dimensions", "--out",
                                 str(tmp_path / "o")])  # fmt: skip
    lines = [line for line in result.output.splitlines() if line.startswith("Error:")]
    assert result.exit_code == 2 and len(lines) == 1
    assert (
        "--study = four_dimensions is not one of paper, three_dimensions, finite_size" in lines[0]
    )
    assert "Traceback" not in result.output and not (tmp_path / "o").exists()
    # OUT planned for three_dimensions: --study finite_size is refused, nothing run
    result = runner.invoke(app, ["reproduce", "--out", str(out), "--budget", "0.05",
                                 "--study", "finite_size"])  # fmt: skip
    assert result.exit_code == 2
    assert "planned for --study three_dimensions, not --study finite_size" in result.output


def test_cli_prints_the_3d_summary(tiny_reproduction, monkeypatch, tmp_path):
    import drivengas.reproduce

    _, numbers = tiny_reproduction
    asked = {}

    def fake(*args, **kwargs):
        asked.update(kwargs)
        return numbers

    monkeypatch.setattr(drivengas.reproduce, "reproduce", fake)
    result = CliRunner().invoke(
        app, ["reproduce", "--study", "three_dimensions", "--out", str(tmp_path / "o")],
        env={"COLUMNS": "300"},
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    assert isinstance(asked["setup"], SphereSetup) and asked["setup"] == SphereSetup()
    assert "--study three_dimensions" in asked["command"]
    assert "(F_B - F_A)/2 at the 3D reference" in result.output
    assert numbers["verdict"][:40] in result.output


def test_a_budget_below_the_shortest_plan_is_refused_naming_one_that_works(tmp_path, monkeypatch):
    import re
    from contextlib import contextmanager

    from drivengas.reproduce import run
    from drivengas.reproduce.plan import Calibration

    class FakeClient:
        def wait_for_workers(self, n):
            pass

        def scheduler_info(self):
            return {"workers": {"tcp://a": {}, "tcp://b": {}}}

    @contextmanager
    def client():
        yield FakeClient()

    monkeypatch.setattr(run, "calibrate", lambda *a: Calibration(rate=3e5, task_seconds=0.2))
    out = tmp_path / "out"
    with pytest.raises(ReproduceError, match="is below the shortest plan") as refused:
        reproduce(out, 0.5, client, setup=SphereSetup())
    assert not out.exists()  # nothing written
    named = float(re.search(r"give --budget ([0-9.]+) or more", str(refused.value)).group(1))
    assert named > 0.5
    assert not plan_reproduction(SphereSetup(), named, 3e5, 2, 0.0, 0.2).short
    assert plan_reproduction(SphereSetup(), 0.5, 3e5, 2, 0.0, 0.2).short
