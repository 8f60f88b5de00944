"""drivengas reproduce --study finite_size: the force against the box size, in 2D and 3D."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import xarray as xr
from typer.testing import CliRunner

from drivengas.cli import app
from drivengas.md.runner import RESULT_NAME
from drivengas.reproduce import ReproduceError, analysis, plan, reproduce
from drivengas.reproduce.outlook import size_dependence, size_text
from drivengas.reproduce.plan import FiniteSizeSetup, SphereSetup, plan_reproduction, studies
from drivengas.sweep import replica_dir

TINY = FiniteSizeSetup(
    phi=0.2, alpha=0.5, box_2d=30.0, radius_2d=3.0, distance_2d=9.0, box_3d=12.0,
    radius_3d=1.5, distance_3d=4.0, multiples=(1, 2), replicas=2, equilibration=10.0,
    interval=5.0, theory_points=4,
)  # fmt: skip


def _never() -> None:
    raise AssertionError("a finished reproduction must not start a cluster")


def test_one_study_per_box_at_fixed_phi_and_distance():
    sweeps = studies(FiniteSizeSetup(), 100.0, 100.0)
    assert set(sweeps) == {f"{d}d_x{m}" for d in (2, 3) for m in (1, 2, 4)}
    for d, (base, distance) in ((2, (45.0, 15.0)), (3, (15.0, 5.0))):
        phis = []
        for m in (1, 2, 4):
            config = sweeps[f"{d}d_x{m}"].points[0].config
            assert config.dimensions == d and config.box == (base * m,) * d
            a, b = config.intruders
            assert b.x - a.x == distance and a.y == b.y == 0.5 * base * m
            phis.append(analysis.gas_phi(config))
        # N rounded: the gas's fraction within half a particle of 0.2 in every box
        assert phis == pytest.approx([0.2] * 3, abs=0.01)
    # N fills the free area or volume at phi: 16 x the base box's free area in the 4x
    # square (less the disks' share), 64 x its free volume in the 4x cube
    n = {k: s.points[0].config.n_particles for k, s in sweeps.items()}
    free_2d = [(45.0 * m) ** 2 - 2 * math.pi * 25.0 for m in (1, 4)]
    free_3d = [(15.0 * m) ** 3 - 2 * 4 / 3 * math.pi * 8.0 for m in (1, 4)]
    assert n["2d_x4"] == round(0.2 * free_2d[1] / math.pi) and n["2d_x1"] == round(
        0.2 * free_2d[0] / math.pi
    )
    assert n["3d_x4"] == round(0.2 * free_3d[1] / (4 / 3 * math.pi))
    assert n["3d_x1"] == round(0.2 * free_3d[0] / (4 / 3 * math.pi))
    assert 16 < n["2d_x4"] / n["2d_x1"] < 18 and 64 < n["3d_x4"] / n["3d_x1"] < 66


def test_the_plan_weighs_2d_collisions_at_their_cost():
    rate, budget = 3e5, 60.0
    p = plan_reproduction(FiniteSizeSetup(), budget, rate, 2)
    sweeps = list(studies(FiniteSizeSetup(), 50.0, 50.0).values())
    naive = 0.0
    for sweep in sweeps:
        config = sweep.points[0].config
        weight = 1.0 if config.dimensions == 3 else plan.TWO_D_COST
        naive += sweep.replicas * config.n_particles * weight / 2
    assert p.collisions == pytest.approx(naive * (p.collisions_per_particle + 200.0))
    assert p.runs == 12 and not p.short
    # the whole study fits an hour on 2 workers
    assert p.minutes * 60 <= budget * 60 - plan.RESERVE_SECONDS


def test_size_dependence_claims_only_beyond_three_standard_errors():
    def rows(f_small, f_large, err, intervals=200):
        return [
            {"box": 10.0, "force_antisymmetric": f_small, "force_antisymmetric_err": err,
             "intervals": intervals, "n_replicas": 2, "theory": {"a": 0.0}},
            {"box": 40.0, "force_antisymmetric": f_large, "force_antisymmetric_err": err,
             "intervals": intervals, "n_replicas": 2, "theory": {"a": 0.05}},
        ]  # fmt: skip

    dep = size_dependence(rows(0.01, 0.06, 0.01), ["a"])
    assert dep["difference"] == pytest.approx(0.05)
    assert dep["difference_err"] == pytest.approx(math.sqrt(2) * 0.01)
    assert dep["sigmas"] == pytest.approx(0.05 / (math.sqrt(2) * 0.01)) and dep["resolved"]
    assert dep["theory"]["a"] == pytest.approx(0.05)
    assert dep["theory_sigmas"]["a"] == pytest.approx(dep["sigmas"])
    assert "resolved: 3.5 standard errors" in size_text(2, dep)
    close = size_dependence(rows(0.01, 0.05, 0.01), ["a"])  # 2.8 sigma
    assert not close["resolved"] and "not resolved" in size_text(3, close)
    # far apart but from too few intervals: not resolved
    assert not size_dependence(rows(0.0, 1.0, 0.01, intervals=8), ["a"])["resolved"]


@pytest.fixture(scope="module")
def tiny_reproduction(tmp_path_factory):
    from drivengas.sweep import dask_client

    out = tmp_path_factory.mktemp("finite_size")
    numbers = reproduce(out, 0.05, lambda: dask_client(workers=2), setup=TINY, allow_short=True)
    return out, numbers


def test_tiny_finite_size_reproduction_end_to_end(tiny_reproduction):
    out, numbers = tiny_reproduction
    assert numbers["study"] == "finite_size" and numbers["plan"]["short"]
    text = (out / "report.md").read_text()
    assert "the force against the box size" in text
    assert set(numbers["figures"]) == {"force_vs_box"}
    assert (out / numbers["figures"]["force_vs_box"]).stat().st_size > 10_000
    p = numbers["plan"]
    sweeps = studies(TINY, p["collisions_per_particle"], p["chunk_collisions_per_particle"])
    for d in (2, 3):
        boxes = numbers[f"boxes_{d}d"]
        assert [b["box"] for b in boxes] == [TINY.geometry(d)[0] * m for m in (1, 2)]
        for box, m in zip(boxes, (1, 2), strict=True):
            point = sweeps[f"{d}d_x{m}"].points[0]
            means, errors = [], []
            for r in range(TINY.replicas):
                with xr.open_dataset(replica_dir(out / "store", point, r) / RESULT_NAME) as ds:
                    means.append(ds.attrs["force_antisymmetric"])
                    errors.append(ds.attrs["force_antisymmetric_err"])
            assert box["force_antisymmetric"] == pytest.approx(np.mean(means))
            assert box["theory"]["leading"] == pytest.approx(
                analysis.theory_force(point.config, "leading")
            )
        dep = numbers[f"size_dependence_{d}d"]
        assert dep["difference"] == pytest.approx(
            boxes[1]["force_antisymmetric"] - boxes[0]["force_antisymmetric"]
        )
        assert size_text(d, dep) in text
        assert not dep["resolved"]  # 4 intervals per replica never resolve anything
    assert json.loads((out / "plan.json").read_text())["study"] == "finite_size"


def test_rerun_resumes_and_other_studies_are_refused(tiny_reproduction):
    out, numbers = tiny_reproduction
    again = reproduce(out, 0.05, _never, setup=TINY)
    assert again["boxes_3d"] == numbers["boxes_3d"] and again["invocations"] == 2
    with pytest.raises(ReproduceError, match="--study finite_size, not --study three_dimensions"):
        reproduce(out, 0.05, _never, setup=SphereSetup())
    with pytest.raises(ReproduceError, match="other state points"):
        reproduce(out, 0.05, _never, setup=FiniteSizeSetup())
    result = CliRunner().invoke(app, ["reproduce", "--out", str(out), "--budget", "0.05"])
    assert result.exit_code == 2
    assert "planned for --study finite_size, not --study paper" in result.output


def test_cli_bad_study_value_exits_2(tmp_path):
    result = CliRunner().invoke(app, ["reproduce", "--study", "", "--out", str(tmp_path / "o")])
    assert result.exit_code == 2 and "Error: --study =  is not one of" in result.output
    assert not (tmp_path / "o").exists()


def test_cli_prints_the_box_sizes_and_their_verdicts(tiny_reproduction, monkeypatch, tmp_path):
    import drivengas.reproduce

    _, numbers = tiny_reproduction
    asked = {}

    def fake(*args, **kwargs):
        asked.update(kwargs)
        return numbers

    monkeypatch.setattr(drivengas.reproduce, "reproduce", fake)
    result = CliRunner().invoke(
        app, ["reproduce", "--study", "finite_size", "--out", str(tmp_path / "o")],
        env={"COLUMNS": "300"},
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    assert asked["setup"] == FiniteSizeSetup()
    for d in (2, 3):
        assert size_text(d, numbers[f"size_dependence_{d}d"])[:30] in result.output
        assert f"{d}D, L = {TINY.geometry(d)[0]:g} R: (F_B - F_A)/2" in result.output
