"""`drivengas sweep`: sweep files, seeds, chunked replicas on a LocalCluster, lost workers."""

import json
import os
import shutil
import signal
import sys
import time
import tomllib

import numpy as np
import pytest
import xarray as xr
from typer.testing import CliRunner

from drivengas import io
from drivengas.cli import app
from drivengas.sweep import (
    SweepError,
    dask_client,
    default_drift,
    load_sweep,
    merge_sweep,
    pair_distances,
    point_dir,
    replica_dir,
    replica_seed,
    run_sweep,
    sweep_from_mapping,
)

pytest.importorskip("distributed")

LAYOUT_A = [
    {"shape": "disk", "x": 12.0, "y": 18.0, "radius": 3.0},
    {"shape": "disk", "x": 24.0, "y": 18.0, "radius": 3.0},
]
LAYOUT_B = [
    {"shape": "disk", "x": 10.0, "y": 18.0, "radius": 3.0},
    {"shape": "ellipse", "x": 26.0, "y": 18.0, "a": 3.0, "b": 2.0, "theta": 30.0},
]
SWEEP_TOML = """
replicas = 2
chunk_collisions_per_particle = 20

[base.system]
n_particles = 200
box = 36.0
[base.run]
equilibration = 20
collisions_per_particle = 80
interval = 10
sample_every = 2
structure_every = 5

[grid]
"system.alpha" = [0.8]
intruders = [
  [{shape = "disk", x = 12.0, y = 18.0, radius = 3.0},
   {shape = "disk", x = 24.0, y = 18.0, radius = 3.0}],
  [{shape = "disk", x = 10.0, y = 18.0, radius = 3.0},
   {shape = "ellipse", x = 26.0, y = 18.0, a = 3.0, b = 2.0, theta = 30.0}],
]
"""
runner = CliRunner()


@pytest.fixture(scope="module")
def sweep_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("sweepfile") / "sweep.toml"
    path.write_text(SWEEP_TOML)
    return path


@pytest.fixture(scope="module")
def client():
    with dask_client(workers=2, dashboard_address=None) as c:
        yield c


@pytest.fixture(scope="module")
def clean_run(sweep_file, client, tmp_path_factory):
    out = tmp_path_factory.mktemp("clean")
    sweep = load_sweep(sweep_file)
    report = run_sweep(sweep, out, client)
    return sweep, out, report, merge_sweep(sweep, out)


def test_sweep_file_grid_and_coordinates(sweep_file):
    sweep = load_sweep(sweep_file)
    assert [a.key for a in sweep.axes] == ["system.alpha", "intruders"]
    assert [a.dim for a in sweep.axes] == ["alpha", "intruders"]
    assert len(sweep.points) == 2 and sweep.replicas == 2
    assert sweep.points[1].config.intruders[1].shape == "ellipse"
    assert sweep.axes[1].label(1).startswith("disk (10, 18) r=3; ellipse (26, 18)")
    # TOML dotted keys in [grid] mean the same as quoted ones
    dotted = sweep_from_mapping(
        {
            "base": {"system": {"n_particles": 50, "box": 30.0}, "intruders": []},
            "grid": {"system": {"phi": [0.1]}},
        }
    )
    assert dotted.axes[0].key == "system.phi" and dotted.points[0].config.n_particles == 29


def test_seeds_stable():
    # pinned: the derivation must not change between versions, runs or machines
    assert replica_seed("x", 0, 0) == 9171691255938419241
    assert replica_seed("x", 1, 0) != replica_seed("x", 0, 0)
    assert replica_seed("y", 0, 0) != replica_seed("x", 0, 0)
    assert replica_seed("x", 0, 1) != replica_seed("x", 0, 0)
    sweep = sweep_from_mapping({"base": {"system": {"n_particles": 100}}, "replicas": 3})
    point = sweep.points[0]
    seeds = [point.replica_config(r).seed for r in range(3)]
    assert len(set(seeds)) == 3 and all(0 <= s < 2**63 for s in seeds)
    again = sweep_from_mapping({"base": {"system": {"n_particles": 100}}, "replicas": 3})
    assert [again.points[0].replica_config(r).seed for r in range(3)] == seeds
    # the same state point in another grid gets the same seeds
    grid = sweep_from_mapping(
        {"base": {"system": {"n_particles": 100}}, "grid": {"system.alpha": [0.7, 0.8]}}
    )
    assert grid.points[1].replica_config(0).seed == seeds[0]
    assert grid.points[0].replica_config(0).seed != seeds[0]


def test_clean_run_merged(clean_run):
    sweep, out, report, ds = clean_run
    assert report.finished == 4 and report.tasks == 4 * 5 and not report.failures
    assert report.collisions == 4 * 100 * 200 // 2
    assert ds["temperature"].dims == ("alpha", "intruders")
    assert ds["force_x_replica"].dims == ("alpha", "intruders", "replica")
    assert ds["intruders_description"].values[0] == "disk (12, 18) r=3; disk (24, 18) r=3"
    # D_AB beside each layout: 24 - 12 and 26 - 10
    assert ds["intruders_distance"].values.tolist() == [12.0, 16.0]
    assert ds["intruders_distance"].attrs["units"] == "R"
    assert pair_distances([LAYOUT_A, LAYOUT_A[:1]]) is None  # not every layout is a pair
    three_d = [{"shape": "sphere", "x": 1.0, "y": 2.0, "z": 3.0}, {"x": 4.0, "y": 6.0, "z": 15.0}]
    assert pair_distances([three_d]).tolist() == [13.0]
    assert np.all(ds["n_replicas"].values == 2)
    values = ds["temperature_replica"].values
    expected_err = values.std(axis=-1, ddof=1) / np.sqrt(2)
    np.testing.assert_allclose(ds["temperature_err"].values, expected_err)
    np.testing.assert_allclose(ds["temperature"].values, values.mean(axis=-1))
    assert ds["temperature"].attrs["units"] == "T_MF"
    stored = io.read_dataset(out / "sweep.nc")
    xr.testing.assert_identical(stored.drop_attrs(), ds.drop_attrs())
    for point in sweep.points:
        for r in range(2):
            directory = replica_dir(out, point, r)
            assert (directory / "result.nc").exists()
            assert (directory / "checkpoint.npz").exists()  # kept: a longer run extends it


def test_lost_worker_and_killed_sweep_give_the_clean_result(clean_run, client, tmp_path):
    sweep, clean_out, _, clean = clean_run
    out = tmp_path / "out"
    events = []

    class DriverKilled(Exception):
        pass

    def chaos(progress):
        events.append(progress.tasks_done)
        if len(events) == 3:
            # SIGKILL a worker in the middle of a task: the scheduler reschedules it
            busy = [w for w, keys in client.processing().items() if keys]
            pids = client.run(os.getpid)
            os.kill(pids[busy[0] if busy else next(iter(pids))], signal.SIGKILL)
        if len(events) == 9:
            raise DriverKilled  # the sweep itself dies halfway

    with pytest.raises(DriverKilled):
        run_sweep(sweep, out, client, progress=chaos)
    # some replicas are half done: checkpoints, no result
    assert any(
        (replica_dir(out, p, r) / "checkpoint.npz").exists() for p in sweep.points for r in range(2)
    )
    client.wait_for_workers(2, timeout=60)
    time.sleep(1.0)  # let the tasks orphaned by the dead driver finish their chunk
    report = run_sweep(sweep, out, client)
    assert not report.failures and report.finished + report.skipped == 4
    merged = merge_sweep(sweep, out)
    xr.testing.assert_identical(clean.drop_attrs(), merged.drop_attrs())
    for point in sweep.points:
        for r in range(2):
            a = io.read_dataset(replica_dir(clean_out, point, r) / "result.nc")
            b = io.read_dataset(replica_dir(out, point, r) / "result.nc")
            xr.testing.assert_identical(a.drop_attrs(), b.drop_attrs())


def test_rerun_skips_done_work(clean_run, client, sweep_file):
    sweep, out, _, clean = clean_run
    report = run_sweep(sweep, out, client)
    assert report.skipped == 4 and report.tasks == 0 and report.collisions == 0
    result = runner.invoke(app, ["sweep", str(sweep_file), "--out", str(out), "--json"])
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    assert summary["skipped"] == 4 and summary["tasks"] == 0 and summary["failed"] == 0
    xr.testing.assert_identical(io.read_dataset(out / "sweep.nc").drop_attrs(), clean.drop_attrs())


def test_a_longer_run_extends_every_replica_to_the_bits_of_a_sweep_that_long(
    clean_run, client, tmp_path
):
    sweep, clean_out, _, short = clean_run
    longer_toml = SWEEP_TOML.replace(
        "collisions_per_particle = 80", "collisions_per_particle = 120"
    )
    longer_file = tmp_path / "longer.toml"
    longer_file.write_text(longer_toml)
    longer = load_sweep(longer_file)
    # the same state points and seeds at any length: the length is not part of a point
    assert [p.digest for p in longer.points] == [p.digest for p in sweep.points]
    assert longer.points[0].replica_config(1).seed == sweep.points[0].replica_config(1).seed
    out = tmp_path / "extended"
    shutil.copytree(clean_out, out)
    report = run_sweep(longer, out, client)
    # 140 of 20 collisions per particle a chunk, from the 100 done: two chunks a replica
    assert report.finished == 4 and report.skipped == 0 and report.tasks == 4 * 2
    assert not report.failures
    assert report.collisions == 4 * 40 * 200 // 2
    extended = merge_sweep(longer, out)
    fresh_out = tmp_path / "fresh"
    run_sweep(longer, fresh_out, client)
    fresh = merge_sweep(longer, fresh_out)
    xr.testing.assert_identical(fresh.drop_attrs(), extended.drop_attrs())
    assert not np.array_equal(extended["temperature_replica"], short["temperature_replica"])
    for point in longer.points:
        for r in range(2):
            a = io.read_dataset(replica_dir(fresh_out, point, r) / "result.nc")
            b = io.read_dataset(replica_dir(out, point, r) / "result.nc")
            xr.testing.assert_identical(a.drop_attrs(), b.drop_attrs())
    stored = (point_dir(out, longer.points[0]) / "config.toml").read_text()
    assert "collisions_per_particle = 120" in stored


def test_a_shorter_run_or_a_result_without_checkpoint_is_refused_before_anything_runs(
    clean_run, client, tmp_path
):
    _, clean_out, _, _ = clean_run
    out = tmp_path / "store"
    shutil.copytree(clean_out, out)
    before = {p: p.stat().st_mtime_ns for p in out.rglob("*") if p.is_file()}
    shorter = sweep_from_mapping(
        tomllib.loads(
            SWEEP_TOML.replace("collisions_per_particle = 80", "collisions_per_particle = 40")
        )
    )
    with pytest.raises(SweepError, match=r"collisions_per_particle = 40 .*cannot be shortened"):
        run_sweep(shorter, out, client)
    # a result whose checkpoint is gone cannot be extended
    longer = sweep_from_mapping(
        tomllib.loads(
            SWEEP_TOML.replace("collisions_per_particle = 80", "collisions_per_particle = 120")
        )
    )
    (replica_dir(out, longer.points[1], 0) / "checkpoint.npz").unlink()
    del before[replica_dir(out, longer.points[1], 0) / "checkpoint.npz"]
    with pytest.raises(
        SweepError, match=r"collisions_per_particle = 80, not 120, and no checkpoint"
    ):
        run_sweep(longer, out, client)
    assert {p: p.stat().st_mtime_ns for p in out.rglob("*") if p.is_file()} == before
    # merged at 120, the results of 80 are not this sweep's
    assert merge_sweep(longer, out, write=False)["n_replicas"].values.sum() == 0


def test_the_run_length_is_not_a_grid_key():
    for key in ("run.collisions_per_particle", "run.checkpoint_minutes"):
        with pytest.raises(SweepError, match=rf"grid.{key} cannot be a grid key"):
            sweep_from_mapping({"base": {"system": {"n_particles": 50}}, "grid": {key: [1, 2]}})


def test_failed_task_reported_while_the_rest_go_on(clean_run, client, tmp_path):
    sweep, clean_out, _, _ = clean_run
    out = tmp_path / "out"
    # a corrupt checkpoint of replica 1 of point 0: that task fails (after retries)
    bad = replica_dir(out, sweep.points[0], 1) / "checkpoint.npz"
    bad.parent.mkdir(parents=True)
    bad.write_bytes(b"not a checkpoint")
    report = run_sweep(sweep, out, client, retries=1)
    assert report.finished == 3 and len(report.failures) == 1
    failure = report.failures[0]
    assert failure["replica"] == 1 and failure["point"]["system.alpha"] == "0.8"
    assert "CheckpointError" in failure["error"] and "not an .npz archive" in failure["error"]
    merged = merge_sweep(sweep, out)
    assert merged["n_replicas"].values.tolist() == [[1, 2]]
    assert np.isnan(merged["temperature_replica"].values[0, 0, 1])
    # one replica left at point 0: its error is that replica's block error
    assert (
        merged["temperature_err"].values[0, 0] == merged["temperature_replica_err"].values[0, 0, 0]
    )


@pytest.mark.parametrize(
    ("text", "word"),
    [
        ("replica = 2\n", "replica"),
        ("replicas = 0\n", "replicas"),
        ("chunk_collisions_per_particle = -1\n", "chunk_collisions_per_particle"),
        ('[grid]\n"system.nope" = [1]\n', "system.nope"),
        ('[grid]\n"system.alpha" = 0.8\n', "system.alpha"),
        ('[grid]\n"system.alpha" = [0.8, 1.5]\n', "system.alpha = 1.5"),
        ('base = "missing.toml"\n', "missing.toml"),
        ("[base.system]\nalpha = 'high'\n", "system.alpha"),
        ("replicas = [\n", "not valid TOML"),
        ("base = 5\n", "base = 5 must be a config table or a file name"),
        ("grid = 5\n", "grid = 5 must be a table"),
        ("[grid]\nintruders = [1, 2]\n", "grid.intruders must be a list of intruder layouts"),
        ('[grid]\n"system.phi" = [0.2]\n"system.n_particles" = [100]\n', "not both"),
    ],
)
def test_bad_sweep_file_exit_2(tmp_path, text, word):
    path = tmp_path / "s.toml"
    path.write_text(text)
    out = tmp_path / "o"
    result = runner.invoke(app, ["sweep", str(path), "--out", str(out)])
    assert result.exit_code == 2, result.output
    assert word in result.stderr and "Traceback" not in result.output
    assert not out.exists()
    with pytest.raises(SweepError):
        load_sweep(path)


def test_bad_options_exit_2(sweep_file, tmp_path):
    out = str(tmp_path / "o")
    for args, word in [
        (["--scheduler", "tcp://x:1", "--slurm"], "--scheduler"),
        (["--workers", "0"], "--workers = 0"),
        (["--slurm-option", "queue=x"], "--slurm-option"),
        (["--scheduler", "tcp://x:1", "--workers", "2"], "--workers applies to the local"),
        (["--slurm", "--slurm-option", "queue"], "--slurm-option 'queue' must look like key=value"),
    ]:
        result = runner.invoke(app, ["sweep", str(sweep_file), "--out", out, *args])
        assert result.exit_code == 2 and word in result.stderr, result.output
        assert not (tmp_path / "o").exists()


def test_points_of_an_older_default_are_named(tmp_path, capsys):
    """A stored point that differs only in a key the sweep file leaves unset is reported."""
    import dataclasses

    from drivengas.cli.sweep import _warn_default_drift

    base = {"system": {"n_particles": 200, "box": 36.0}, "intruders": []}
    sweep = sweep_from_mapping({"replicas": 1, "base": base, "grid": {"system.alpha": [0.8, 0.9]}})
    old_point = sweep.points[1]
    old_config = dataclasses.replace(old_point.config, dt=0.1)  # as under the old default
    assert old_point.config.dt != 0.1
    stored = tmp_path / "points" / "0123456789abcdef"
    (stored / "replica-0").mkdir(parents=True)
    (stored / "config.toml").write_text(old_config.to_toml())
    (stored / "replica-0" / "result.nc").write_bytes(b"")
    (point_dir(tmp_path, sweep.points[0]) / "replica-0").mkdir(parents=True)  # our own point
    (point_dir(tmp_path, sweep.points[0]) / "config.toml").write_text(sweep.points[0].toml)
    (found,) = default_drift(sweep, tmp_path)
    assert found["keys"] == {"bath.dt": (0.1, old_point.config.dt)}
    assert found["point"] == {"system.alpha": "0.9"} and found["finished"] == 1
    _warn_default_drift(sweep, tmp_path, tmp_path / "sweep.toml")
    err = capsys.readouterr().err
    assert "bath.dt = 0.1" in err and "If a default has changed" in err
    # a sweep that sets bath.dt asked for the difference: nothing to say
    gridded = sweep_from_mapping(
        {"base": base, "grid": {"system.alpha": [0.9], "bath.dt": [0.2, 0.4]}}
    )
    assert default_drift(gridded, tmp_path) == []
    assert default_drift(sweep, tmp_path / "nowhere") == []


def test_dimension_names_do_not_clash():
    sweep = sweep_from_mapping(
        {
            "base": {"system": {"n_particles": 100}},
            "grid": {"system.temperature": [1.0], "bath.noise": [0.5], "system.alpha": [0.8]},
        }
    )
    assert [a.dim for a in sweep.axes] == ["system_temperature", "bath_noise", "alpha"]


def test_slurm_without_dask_jobqueue(sweep_file, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "dask_jobqueue", None)  # import fails as if not installed
    result = runner.invoke(app, ["sweep", str(sweep_file), "--slurm", "--out", str(tmp_path)])
    assert result.exit_code == 2 and "dask-jobqueue" in result.stderr


def test_cli_on_a_running_scheduler(clean_run, client, sweep_file, tmp_path):
    _, _, _, clean = clean_run
    out = tmp_path / "o"
    args = ["sweep", str(sweep_file), "--out", str(out), "--json"]
    result = runner.invoke(app, [*args, "--scheduler", client.scheduler.address])
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    assert summary["finished"] == 4 and summary["failed"] == 0
    assert summary["collisions_per_second"] > 0
    xr.testing.assert_identical(io.read_dataset(out / "sweep.nc").drop_attrs(), clean.drop_attrs())


FAKE_SBATCH = """#!/usr/bin/env bash
# sbatch stand-in: run the job script here, in its own process group, as a node would
dir="$(dirname "$0")"
id=$(( $(cat "$dir/next_id" 2>/dev/null || echo 100) + 1 ))
echo "$id" > "$dir/next_id"
cp "${@: -1}" "$dir/job-$id.sh"
setsid bash "$dir/job-$id.sh" > "$dir/job-$id.log" 2>&1 < /dev/null &
echo $! > "$dir/job-$id.pid"
echo "Submitted batch job $id"
"""
FAKE_SCANCEL = """#!/usr/bin/env bash
dir="$(dirname "$0")"
for id in "$@"; do
  kill -- -"$(cat "$dir/job-$id.pid")" 2>/dev/null
  echo "$id" >> "$dir/cancelled"
done
exit 0
"""


def test_cli_on_slurm_through_dask_jobqueue(clean_run, sweep_file, tmp_path, monkeypatch):
    # The whole --slurm path, dask-jobqueue included, with sbatch and scancel
    # stand-ins that run the generated job script on this machine.
    pytest.importorskip("dask_jobqueue")
    _, _, _, clean = clean_run
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    for name, text in (("sbatch", FAKE_SBATCH), ("scancel", FAKE_SCANCEL)):
        (bin_dir / name).write_text(text)
        (bin_dir / name).chmod(0o755)
    monkeypatch.setenv("PATH", f"{bin_dir}{os.pathsep}{os.environ['PATH']}")
    out = tmp_path / "o"
    args = ["sweep", str(sweep_file), "--out", str(out), "--json", "--slurm", "--workers", "1",
            "--slurm-option", "queue=test", "--slurm-option", 'walltime="00:10:00"']  # fmt: skip
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["finished"] == 4
    xr.testing.assert_identical(io.read_dataset(out / "sweep.nc").drop_attrs(), clean.drop_attrs())
    script = (bin_dir / "job-101.sh").read_text()
    assert "#SBATCH -p test" in script and "#SBATCH -t 00:10:00" in script
    assert "export OPENBLAS_NUM_THREADS=1" in script  # the workers' environment
    assert (bin_dir / "cancelled").read_text().split() == ["101"]  # the job is ended


def test_local_workers_leave_ctrl_c_to_the_parent():
    """The local cluster's workers ignore SIGINT (no traceback each); the parent keeps its own."""
    import signal

    before = signal.getsignal(signal.SIGINT)
    with dask_client(workers=1) as c:  # (the dashboard on a free port)
        assert signal.getsignal(signal.SIGINT) is before
        assert c.submit(signal.getsignal, signal.SIGINT, pure=False).result() == signal.SIG_IGN


def test_cli_names_each_failed_replica_and_exits_1(clean_run, client, sweep_file, tmp_path):
    import shutil

    sweep, clean_out, _, _ = clean_run
    out = tmp_path / "o"
    shutil.copytree(clean_out, out)
    # replica 1 of point 1 to run again, from a corrupt checkpoint: it fails, the rest is done
    replica = replica_dir(out, sweep.points[1], 1)
    (replica / "result.nc").unlink()
    (replica / "checkpoint.npz").write_bytes(b"not a checkpoint")
    args = ["sweep", str(sweep_file), "--out", str(out), "--json"]
    result = runner.invoke(app, [*args, "--scheduler", client.scheduler.address])
    assert result.exit_code == 1, result.output
    summary = json.loads(result.stdout)  # the summary is written all the same
    assert summary["failed"] == 1 and summary["skipped"] == 3
    (line,) = [line for line in result.stderr.splitlines() if line.startswith("Failed: ")]
    seed = replica_seed(sweep.points[1].identity, 1, sweep.base_seed)
    assert summary["failures"][0]["seed"] == seed
    assert line.startswith(f"Failed: {sweep.describe(sweep.points[1])} replica 1 (seed {seed}): ")
    assert "CheckpointError" in line and "not an .npz archive" in line
    assert "Traceback" not in result.output


def test_cli_ctrl_c_exits_130_saying_how_to_continue(sweep_file, tmp_path, monkeypatch):
    from drivengas.cli import sweep as cli_sweep

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(cli_sweep, "_run_sweep", interrupted)
    out = tmp_path / "o"
    result = runner.invoke(app, ["sweep", str(sweep_file), "--out", str(out)])
    assert result.exit_code == 130, result.output
    assert result.stderr.strip().splitlines()[-1] == (
        f"Interrupted: finished replicas and checkpoints are in {out}; run the same "
        "command again to continue."
    )


def test_cli_on_a_scheduler_that_does_not_answer(sweep_file, tmp_path):
    import socket

    import dask

    with socket.socket() as probe:  # a port nobody listens on
        probe.bind(("127.0.0.1", 0))
        address = f"tcp://127.0.0.1:{probe.getsockname()[1]}"
    out = tmp_path / "o"
    with dask.config.set({"distributed.comm.timeouts.connect": "1s"}):
        result = runner.invoke(
            app, ["sweep", str(sweep_file), "--out", str(out), "--scheduler", address]
        )
    assert result.exit_code == 2, result.output
    assert f"Error: --scheduler = {address!r}: no Dask scheduler answers" in result.stderr
    assert "Traceback" not in result.output
    assert not (out / "points").exists()
