"""The measured run and `drivengas simulate`: results, checkpoints, resume, bad input."""

import json
import os
import signal

import numpy as np
import pytest
import xarray as xr
from typer.testing import CliRunner

from drivengas import io
from drivengas.cli import app
from drivengas.config import load_config
from drivengas.md.runner import RunInterrupted, run_simulation

SMALL = [
    "system.n_particles=300",
    "system.box=40.0",
    'intruders=[{shape="disk", x=12.0, y=20.0, radius=3.0},'
    ' {shape="disk", x=24.0, y=20.0, radius=3.0}]',
    "run.equilibration=20",
    "run.collisions_per_particle=100",
    "run.interval=10",
    "run.sample_every=2",
    "run.structure_every=2",
    "run.structure_k_max=1.0",
]
SUMMARY_KEYS = (
    "temperature", "t_mf", "z", "collision_frequency", "a2", "collisions",
    "collisions_per_particle", "force_x", "force_x_err", "force_y", "force_y_err",
    "wall_seconds", "collisions_per_second", "collision_temperature", "compile_seconds",
)  # fmt: skip
runner = CliRunner()


@pytest.fixture(scope="module")
def small_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    return out, run_simulation(load_config(assignments=SMALL), out)


def test_summary_and_file(small_run):
    out, result = small_run
    for key in SUMMARY_KEYS:
        assert key in result.summary
    s = result.summary
    assert s["intervals"] == 10
    assert s["compile_seconds"] >= 0.0  # kept out of wall_seconds
    assert s["measured_collisions_per_particle"] == pytest.approx(100, rel=0.01)
    assert abs(s["energy_balance"]) < 1e-9 * s["n_particles"] * 10
    assert 0.8 < s["temperature"] < 1.4  # steady T near T_MF (T_s > T_MF by fluctuations)
    for key in ("temperature", "z", "collision_frequency"):
        assert 0 < s[f"{key}_err"] < 0.1 * s[key], key
    assert 0 < s["a2_err"] < 0.05
    ds = io.read_dataset(out / "result.nc")
    assert ds["force"].attrs["units"] == "T_MF/R"
    assert ds["force"].shape == (10, 2, 2)
    assert "config_toml" in ds.attrs and "drivengas_version" in ds.attrs
    assert np.all(np.isfinite(ds["S_nn"].values))
    assert ds["temperature"].attrs["units"] == "T_MF"
    # local a2 at the cell sizes that fit twice in the 40 R box; near 0 for this short run
    assert list(ds["cell_size"].values) == [10.0, 20.0]
    assert np.all(np.abs(ds["a2_local"].values) < 0.1)
    assert np.all(ds["a2_local_err"].values > 0)
    assert s["a2_local"] == ds["a2_local"].values[0] and s["a2_local_cell"] == 10.0


def test_every_number_in_the_result_file_has_units_and_every_error_a_name(small_run):
    """outputs.md's promise: units on every numeric variable and coordinate, long_name on labels."""
    out, _ = small_run
    ds = io.read_dataset(out / "result.nc")
    for name, var in ds.variables.items():
        if var.dtype.kind in "fiu":
            assert var.attrs.get("units"), name
        else:
            assert var.attrs.get("long_name"), name
        if str(name).endswith("_err"):
            assert var.attrs.get("long_name", "").startswith("standard error"), name


def test_same_seed_same_bits(small_run, tmp_path):
    _, first = small_run
    again = run_simulation(load_config(assignments=SMALL), tmp_path)
    xr.testing.assert_identical(first.dataset.drop_attrs(), again.dataset.drop_attrs())
    other = run_simulation(load_config(assignments=[*SMALL, "run.seed=5"]))
    assert not np.array_equal(other.dataset["force"].values, first.dataset["force"].values)


def test_interrupt_and_resume_bit_identical(small_run, tmp_path):
    _, uninterrupted = small_run
    config = load_config(assignments=SMALL)
    steps = []

    def interrupt_at_step_17(progress):
        steps.append(progress.step)
        if progress.step == 17:
            os.kill(os.getpid(), signal.SIGINT)

    with pytest.raises(RunInterrupted):
        run_simulation(config, tmp_path, progress=interrupt_at_step_17)
    assert (tmp_path / "checkpoint.npz").exists()
    assert not (tmp_path / "result.nc").exists()
    resumed = run_simulation(config, tmp_path, resume=True)
    xr.testing.assert_identical(uninterrupted.dataset.drop_attrs(), resumed.dataset.drop_attrs())
    with pytest.raises(ValueError, match="different configuration"):
        run_simulation(load_config(assignments=[*SMALL, "run.seed=3"]), tmp_path, resume=True)


def test_resume_checkpoint_without_newer_measurements(small_run, tmp_path):
    """A checkpoint of an older version (no local a2, no approach sum) resumes bit for bit."""
    import pickle
    from pathlib import Path

    from drivengas.md.checkpoint import read_legacy_checkpoint

    _, uninterrupted = small_run
    config = load_config(assignments=SMALL)
    # the pickled checkpoint of an older drivengas at step 40 (tests/md/data)
    legacy = Path(__file__).parent / "data" / "legacy-checkpoint.pkl"
    path = tmp_path / "checkpoint.pkl"
    payload = read_legacy_checkpoint(legacy)
    for name in ("local_m4", "local_m2sq", "step_approach", "step_approach_collisions"):
        del payload["accumulators"].__dict__[name]
    payload["state"]["accum"] = payload["state"]["accum"][:4]  # before the approach sum
    path.write_bytes(pickle.dumps(payload))
    resumed = run_simulation(config, tmp_path, resume=True, trust_legacy_checkpoint=True)
    # what the older version did not measure covers the resumed part only
    later = {"cell_size", "surface_distance", "axis_position", "r", "surface_angle"}

    def measured_then(ds):
        newer = [v for v in ds.variables if later & set(ds[v].dims)] + ["torque"]
        return ds.drop_vars(newer).drop_attrs()

    xr.testing.assert_identical(
        measured_then(uninterrupted.dataset), measured_then(resumed.dataset)
    )
    # from the resumed part
    assert np.all(np.isfinite(resumed.dataset["a2_local"].values))
    t_coll = resumed.summary["collision_temperature"]
    assert 0.5 < t_coll < 1.5 and t_coll != uninterrupted.summary["collision_temperature"]


def test_cli_json(tmp_path):
    args = ["simulate", "--out", str(tmp_path / "o"), "--json"]
    for item in SMALL:
        args += ["--set", item]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    for key in SUMMARY_KEYS:
        assert key in summary
    again = runner.invoke(app, args)
    assert again.exit_code == 2 and "--resume" in again.stderr


def test_cli_json_is_strict(tmp_path):
    """No NaN in the JSON (jq refuses it): an undriven run has no theory a2, so null."""
    args = ["simulate", "--out", str(tmp_path / "o"), "--json", "--set", "bath.noise=0.0"]
    for item in SMALL:
        args += ["--set", item]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output

    def refuse(constant):
        raise ValueError(f"{constant} in the JSON")

    summary = json.loads(result.stdout, parse_constant=refuse)
    assert summary["a2_theory"] is None
    assert isinstance(summary["a2_local"], float)


@pytest.mark.parametrize(
    ("setting", "word"),
    [
        ("system.alpha=1.5", "system.alpha"),
        ("system.nope=1", "system.nope"),
        ("bath.dt=0", "bath.dt"),
    ],
)
def test_cli_bad_config_writes_nothing(tmp_path, setting, word):
    out = tmp_path / "o"
    result = runner.invoke(app, ["simulate", "--out", str(out), "--set", setting])
    assert result.exit_code == 2
    assert word in result.stderr and "Traceback" not in result.output
    assert not out.exists()


def test_cli_config_file_errors(tmp_path):
    bad = tmp_path / "c.toml"
    bad.write_text("[system]\nalpha = 'high'\n")
    result = runner.invoke(app, ["simulate", str(bad), "--out", str(tmp_path / "o")])
    assert result.exit_code == 2 and "system.alpha" in result.stderr
    listing = runner.invoke(app, ["config"])
    assert listing.exit_code == 0 and "bath.dt" in listing.stdout


def test_chunked_run_bit_identical(small_run, tmp_path):
    """Stopping at until_step and resuming, chunk after chunk, changes no bit of the results."""
    from drivengas.md.runner import Unfinished

    _, uninterrupted = small_run
    config = load_config(assignments=SMALL)
    total = 60  # (20 + 100) / 2 steps
    outputs = []
    for target in (7, 7, 30, 59, 200):
        outputs.append(
            run_simulation(
                config, tmp_path, resume=(tmp_path / "checkpoint.npz").exists(), until_step=target
            )
        )
        if target < total:
            assert isinstance(outputs[-1], Unfinished)
            assert outputs[-1].step == target and outputs[-1].total_steps == total
            assert not (tmp_path / "result.nc").exists()
    resumed = outputs[-1]
    assert not isinstance(resumed, Unfinished)
    xr.testing.assert_identical(uninterrupted.dataset.drop_attrs(), resumed.dataset.drop_attrs())
    assert resumed.summary["collisions"] == uninterrupted.summary["collisions"]
    with pytest.raises(ValueError, match="out_dir"):
        run_simulation(config, until_step=3)


def _cli_args(out, *extra, settings=()):
    args = ["simulate", "--out", str(out), *extra]
    for item in [*SMALL, *settings]:
        args += ["--set", item]
    return args


def _steps_then(monkeypatch, steps, action):
    """The run loop as usual for ``steps`` steps, then ``action()`` in the next one's engine call.

    The steps are counted from the engine's compilation on, which comes after
    the melt of the initial state (itself an engine run).
    """
    from drivengas.md.simulation import Simulation

    run, compile_ = Simulation.run, Simulation.compile
    calls = []

    def counted_compile(self):
        calls.clear()
        return compile_(self)

    def counted_run(self, *args, **kwargs):
        calls.append(1)
        if len(calls) == steps + 1:
            action()
        return run(self, *args, **kwargs)

    monkeypatch.setattr(Simulation, "compile", counted_compile)
    monkeypatch.setattr(Simulation, "run", counted_run)


def test_cli_ctrl_c_exits_130_and_resume_finishes_the_same_run(small_run, tmp_path, monkeypatch):
    _, uninterrupted = small_run
    out = tmp_path / "o"
    with monkeypatch.context() as patch:
        _steps_then(patch, 25, lambda: os.kill(os.getpid(), signal.SIGINT))
        stopped = runner.invoke(app, _cli_args(out))
    assert stopped.exit_code == 130, stopped.output
    assert "Interrupted: stopped at step 26 of 60; checkpoint: " in stopped.stderr
    assert "Continue with --resume." in stopped.stderr and "Traceback" not in stopped.output
    assert sorted(p.name for p in out.iterdir()) == ["checkpoint.npz"]
    resumed = runner.invoke(app, _cli_args(out, "--resume"))
    assert resumed.exit_code == 0, resumed.output
    xr.testing.assert_identical(
        uninterrupted.dataset.drop_attrs(), io.read_dataset(out / "result.nc").drop_attrs()
    )


def test_cli_engine_failure_exits_1_and_keeps_the_state(tmp_path, monkeypatch):
    from drivengas.md.checkpoint import read_checkpoint

    def collapse():
        raise RuntimeError("inelastic collapse: two disks collide without end")

    out = tmp_path / "o"
    _steps_then(monkeypatch, 12, collapse)
    result = runner.invoke(app, _cli_args(out))
    assert result.exit_code == 1, result.output
    assert result.stderr.strip().splitlines()[-1] == (
        "Error: inelastic collapse: two disks collide without end"
    )
    assert "Traceback" not in result.output
    assert not (out / "result.nc").exists()
    # the state at the failure, for inspection, beside the last regular checkpoint
    failed = read_checkpoint(out / "failed-checkpoint.npz")
    assert failed.run["step"] == 12
    assert failed.config_toml == load_config(assignments=SMALL).to_toml()


def test_cli_resume_without_a_checkpoint_is_refused(tmp_path):
    out = tmp_path / "o"
    for directory_exists in (False, True):
        if directory_exists:
            out.mkdir()
        result = runner.invoke(app, _cli_args(out, "--resume"))
        assert result.exit_code == 2, result.output
        assert f"--resume: there is no checkpoint.npz in {str(out)!r}" in result.stderr
        assert not out.exists() or not any(out.iterdir())


def test_cli_says_when_the_run_length_is_not_whole_intervals(tmp_path):
    args = _cli_args(tmp_path / "o", "--json", settings=["run.collisions_per_particle=25"])
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    assert (
        "Note: run.collisions_per_particle = 25 is 2 whole intervals of run.interval = 10: "
        "the run measures 20 collisions per particle"
    ) in result.stderr
    assert json.loads(result.stdout)["intervals"] == 2
