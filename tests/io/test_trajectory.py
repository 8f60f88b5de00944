"""Trajectories in GSD: what gsd.hoomd and freud read, frames complete or absent, resume."""

import math
import os
import signal
import struct
import subprocess
import sys
import textwrap
import time
import tracemalloc
from types import SimpleNamespace

import gsd.fl
import gsd.hoomd
import numpy as np
import pytest
from scipy.spatial import cKDTree
from typer.testing import CliRunner

from drivengas import io
from drivengas.cli import app
from drivengas.config import ConfigError, load_config
from drivengas.geometry import Disk, Ellipse
from drivengas.md.runner import build_simulation
from drivengas.trajectory import (
    TRAJECTORY_NAME,
    TrajectoryError,
    TrajectoryWriter,
    complete_frames,
    from_gsd_frame,
    intruder_types,
    intruders_of,
    read_trajectory,
    snapshot_steps,
    to_gsd_frame,
)

L = 40.0
SMALL = [
    "system.n_particles=200",
    f"system.box={L}",
    'intruders=[{shape="disk", x=12.0, y=20.0, radius=3.0},'
    ' {shape="ellipse", x=28.0, y=20.0, a=5.0, b=2.5, theta=30.0}]',
]
FRAMES = 6
COLLISIONS_PER_FRAME = 300


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    """Six frames of a driven gas around a disk and an ellipse, with what the run knew."""
    config = load_config(assignments=SMALL)
    sim = build_simulation(config)
    box, shapes = config.geometry()
    path = tmp_path_factory.mktemp("traj") / TRAJECTORY_NAME
    record = {"positions": [], "velocities": [], "time": [], "collisions": []}
    done = 0
    with TrajectoryWriter(path, box, shapes, metadata={"alpha": 0.8}) as out:
        for _ in range(FRAMES):
            done += sim.run(collisions=COLLISIONS_PER_FRAME).collisions
            out.write_frame(sim)
            record["positions"].append(sim.positions())
            record["velocities"].append(sim.velocities())
            record["time"].append(sim.time)
            record["collisions"].append(done)
    return path, shapes, record


def test_gsd_hoomd_reads_n_box_types_and_logs(written):
    path, shapes, record = written
    with gsd.hoomd.open(path) as traj:
        assert len(traj) == FRAMES
        for i, frame in enumerate(traj):
            assert frame.particles.N == 202
            assert frame.configuration.dimensions == 2
            np.testing.assert_array_equal(frame.configuration.box, [L, L, 0, 0, 0, 0])
            assert frame.particles.types == ["gas", "disk_intruder", "ellipse_intruder"]
            assert np.bincount(frame.particles.typeid).tolist() == [200, 1, 1]
            assert frame.configuration.step == record["collisions"][i]
            assert frame.log["drivengas/collisions"][0] == record["collisions"][i]
            assert frame.log["drivengas/time"][0] == pytest.approx(record["time"][i], rel=1e-15)
            assert frame.log["drivengas/alpha"][0] == 0.8  # first frame's, carried
            pos = frame.particles.position
            assert np.all(pos[:, 2] == 0) and np.all(frame.particles.velocity[:, 2] == 0)
            assert np.all((pos[:, :2] >= -L / 2) & (pos[:, :2] < L / 2))
            # the centred frame: x_gsd = x - L/2, to single precision
            d = pos[:200, :2] - (record["positions"][i] - L / 2)
            assert np.abs(d - L * np.round(d / L)).max() < 2e-5
            np.testing.assert_allclose(
                frame.particles.velocity[:200, :2], record["velocities"][i], rtol=1e-6, atol=1e-6
            )
            np.testing.assert_allclose(pos[200, :2], [12.0 - L / 2, 0.0], atol=1e-6)
            np.testing.assert_allclose(pos[201, :2], [28.0 - L / 2, 0.0], atol=1e-6)
        last = traj[-1]
        assert last.particles.type_shapes == [
            {"type": "Sphere", "diameter": 2.0},
            {"type": "Sphere", "diameter": 6.0},
            {"type": "Ellipsoid", "a": 5.0, "b": 2.5, "c": 2.5},
        ]
        np.testing.assert_allclose(last.particles.diameter[-2:], [6.0, 10.0])
        q = last.particles.orientation
        np.testing.assert_allclose(q[:201], [[1, 0, 0, 0]] * 201)
        half = math.radians(30.0) / 2
        np.testing.assert_allclose(q[201], [math.cos(half), 0, 0, math.sin(half)], rtol=1e-6)


def _disk_points_inside(ellipse, centres, radius, n=72):
    """Whether any of n points on circles of ``radius`` about ``centres`` lies in ``ellipse``."""
    angles = np.linspace(0, 2 * np.pi, n, endpoint=False)
    ring = radius * np.column_stack([np.cos(angles), np.sin(angles)])
    points = (centres[:, None, :] + ring[None]).reshape(-1, 2)
    return ellipse.contains(points).reshape(len(centres), n).any(axis=1)


def test_no_overlaps_in_any_frame(written):
    path, _, _ = written
    with gsd.hoomd.open(path) as traj:
        for frame in traj:
            box = frame.configuration.box[:2].astype(float)
            gas = frame.particles.position[frame.particles.typeid == 0, :2].astype(float)
            wrapped = np.mod(gas + box / 2, box)
            wrapped[wrapped >= box] = 0.0
            tree = cKDTree(wrapped, boxsize=box)
            assert not tree.query_pairs(2.0 - 1e-4), "gas disks closer than 2R"
            # intruders from the file itself, minimum image about each
            shapes = frame.particles.type_shapes
            for row in np.flatnonzero(frame.particles.typeid != 0):
                centre = frame.particles.position[row, :2].astype(float)
                d = gas - centre
                d -= box * np.round(d / box)
                shape = shapes[frame.particles.typeid[row]]
                if shape["type"] == "Sphere":
                    assert np.min(np.hypot(*d.T)) >= shape["diameter"] / 2 + 1 - 1e-4
                else:
                    w, _, _, z = frame.particles.orientation[row]
                    ellipse = Ellipse(0.0, 0.0, shape["a"], shape["b"], 2 * math.atan2(z, w))
                    near = d[np.hypot(*d.T) < shape["a"] + 1.5]
                    assert near.size and not _disk_points_inside(ellipse, near, 0.999).any()


def test_freud_reads_it_and_finds_the_hard_core(written):
    freud = pytest.importorskip("freud")
    path, _, _ = written
    rdf = freud.density.RDF(bins=60, r_max=12.0)
    with gsd.hoomd.open(path) as traj:
        for frame in traj:
            box = freud.box.Box.from_box(frame.configuration.box)
            assert box.is2D
            gas = frame.particles.position[frame.particles.typeid == 0]
            rdf.compute((box, gas), reset=False)
    r, g = rdf.bin_centers, rdf.rdf
    assert np.all(g[r < 1.9] == 0.0)  # no two disks closer than 2R
    assert g[(r > 2.0) & (r < 2.4)].max() > 1.2  # the contact peak of a gas at phi ~ 0.4
    assert abs(g[(r > 7.0) & (r < 12.0)].mean() - 1.0) < 0.15


def test_read_trajectory_dataset_and_selection(written):
    path, shapes, record = written
    ds = read_trajectory(path)
    assert dict(ds.sizes) == {"frame": FRAMES, "particle": 202, "xyz": 3, "quaternion": 4}
    np.testing.assert_array_equal(ds.attrs["box"], [L, L])
    assert ds.attrs["types"] == ["gas", "disk_intruder", "ellipse_intruder"]
    assert ds.attrs["n_gas"] == 200 and ds.attrs["frames_incomplete"] == 0
    assert ds.attrs["alpha"] == 0.8
    np.testing.assert_allclose(ds["time"].values, record["time"], rtol=1e-15)
    assert ds["collisions"].values.tolist() == record["collisions"]
    assert ds["position"].attrs["units"] == "R" and ds["time"].attrs["units"] == "R sqrt(m/E)"
    assert (ds["type"] == "gas").sum() == 200
    # back in drivengas's frame
    xy = from_gsd_frame(ds["position"].values[2, :200], (L, L))
    d = xy - record["positions"][2]
    d -= L * np.round(d / L)
    assert np.abs(d).max() < 2e-5
    from drivengas.analysis.velocity import peculiar_temperature

    assert ds["temperature"].values[3] == pytest.approx(
        peculiar_temperature(record["velocities"][3]), rel=1e-12
    )
    one = read_trajectory(path, frames=-1)
    assert "frame" not in one.dims and int(one["frame"]) == FRAMES - 1
    np.testing.assert_array_equal(one["position"].values, ds["position"].values[-1])
    assert read_trajectory(path, frames=slice(1, None, 2))["frame"].values.tolist() == [1, 3, 5]
    assert read_trajectory(path.parent, frames=[0, 2])["frame"].values.tolist() == [0, 2]
    xr_io = io.read_trajectory(path, frames=2)
    np.testing.assert_array_equal(xr_io["position"].values, ds["position"].values[2])
    with pytest.raises(IndexError, match="outside"):
        read_trajectory(path, frames=FRAMES)
    # the intruders come back as the geometry they were made from
    back = intruders_of(one)
    assert isinstance(back[0], Disk) and back[0].radius == 3.0
    assert (back[0].x, back[0].y) == pytest.approx((12.0, 20.0), abs=1e-5)
    assert isinstance(back[1], Ellipse) and (back[1].a, back[1].b) == (5.0, 2.5)
    assert back[1].theta == pytest.approx(math.radians(30.0), abs=1e-6)


def test_types_per_shape_and_size():
    names, index, shapes = intruder_types([Disk(0, 0, 10.0), Disk(30, 0, 10.0)])
    assert names == ["disk_intruder"] and index == [0, 0]
    names, index, shapes = intruder_types(
        [Disk(0, 0, 10.0), Ellipse(30, 0, 6.0, 3.0), Disk(60, 0, 5.0), Ellipse(90, 0, 6.0, 3.0)]
    )
    assert names == ["disk_intruder_r10", "ellipse_intruder", "disk_intruder_r5"]
    assert index == [0, 1, 2, 1]
    assert shapes[2] == {"type": "Sphere", "diameter": 10.0}


def test_positions_land_in_the_half_open_centred_box():
    xy = np.array([[0.0, 0.0], [L - 1e-9, L - 1e-12], [L / 2, 3.0], [-1.0, L + 1.0]])
    out = to_gsd_frame(xy, (L, L))
    assert out.dtype == np.float32 and np.all(out[:, 2] == 0)
    assert np.all((out[:, :2] >= -L / 2) & (out[:, :2] < L / 2))
    np.testing.assert_allclose(out[:, :2], [[-20, -20], [-20, -20], [0, -17], [19, -19]], atol=1e-5)


def _arrays(n, seed):
    rng = np.random.default_rng(seed)
    return rng.uniform(0, L, (n, 2)), rng.normal(size=(n, 2))


def _times(path):
    return read_trajectory(path)["time"].values.tolist()


def test_resume_drops_frames_after_the_checkpoint_and_appends(tmp_path):
    path = tmp_path / TRAJECTORY_NAME
    with TrajectoryWriter(path, (L, L), [Disk(10.0, 10.0, 2.0)]) as out:
        for i in range(3):
            out.write_frame(_arrays(50, i), time=float(i), collisions=i)
        saved = out.state()
        for i in range(3, 5):  # written after the checkpoint, then the run is killed
            out.write_frame(_arrays(50, i), time=float(i), collisions=i)
    assert saved == {"frames_written": 3} and _times(path) == [0, 1, 2, 3, 4]
    again = TrajectoryWriter(path, (L, L), [Disk(10.0, 10.0, 2.0)]).from_state(saved)
    assert _times(path) == [0, 1, 2]  # dropped at once, before any work
    with again:
        for i in range(3, 6):
            again.write_frame(_arrays(50, i), time=float(i), collisions=i)
    assert _times(path) == [0, 1, 2, 3, 4, 5]  # each frame exactly once
    # extending a finished run appends
    with TrajectoryWriter(path, (L, L), [Disk(10.0, 10.0, 2.0)]).from_state(
        {"frames_written": 6}
    ) as more:
        more.write_frame(_arrays(50, 6), time=6.0, collisions=6)
    assert _times(path) == [0, 1, 2, 3, 4, 5, 6]
    with gsd.hoomd.open(path) as traj:  # the copy kept the first frame's chunks
        assert traj[6].particles.types == ["gas", "disk_intruder"]
        np.testing.assert_allclose(traj[1].particles.position[:50, :2] + L / 2, _arrays(50, 1)[0],
                                   atol=2e-5)  # fmt: skip


def test_a_new_writer_replaces_the_file(tmp_path):
    path = tmp_path / TRAJECTORY_NAME
    for run in range(2):
        with TrajectoryWriter(path, (L, L)) as out:
            out.write_frame(_arrays(20, run), time=10.0 * run, collisions=0)
    assert _times(path) == [10.0]


def test_resume_refuses_what_it_cannot_continue(tmp_path):
    path = tmp_path / TRAJECTORY_NAME
    with pytest.raises(TrajectoryError, match="does not exist"):
        TrajectoryWriter(path, (L, L)).from_state({"frames_written": 2})
    with TrajectoryWriter(path, (L, L)) as out:
        out.write_frame(_arrays(20, 0), time=0.0, collisions=0)
    with pytest.raises(TrajectoryError, match="holds 1 complete frames.*counts 2"):
        TrajectoryWriter(path, (L, L)).from_state({"frames_written": 2})
    with pytest.raises(TrajectoryError, match="another system"):
        TrajectoryWriter(path, (2 * L, L)).from_state({"frames_written": 1})
    with pytest.raises(TrajectoryError, match="another system"):
        TrajectoryWriter(path, (L, L), [Disk(5.0, 5.0, 1.0)]).from_state({"frames_written": 1})
    with pytest.raises(ValueError, match="gas disks"):
        with TrajectoryWriter(path, (L, L)).from_state({"frames_written": 1}) as out:
            out.write_frame(_arrays(21, 0), time=1.0, collisions=0)
    # nothing counted: a missing or broken file simply starts again
    (tmp_path / "broken.gsd").write_bytes(b"not a gsd file")
    with TrajectoryWriter(tmp_path / "broken.gsd", (L, L)).from_state({"frames_written": 0}) as w:
        w.write_frame(_arrays(20, 0), time=0.0, collisions=0)
    assert _times(tmp_path / "broken.gsd") == [0.0]
    with pytest.raises(TrajectoryError, match="no trajectory"):
        read_trajectory(tmp_path / "absent.gsd")


def _last_used_index_entry(path):
    """Offset of the last index entry in use (GSD 2.x file layer: header, 32-byte entries)."""
    raw = path.read_bytes()
    index_location, allocated = struct.unpack_from("<QQ", raw, 8)
    last = None
    for i in range(allocated):
        offset = index_location + 32 * i
        if struct.unpack_from("<q", raw, offset + 16)[0] == 0:  # location 0: end of the list
            break
        last = offset
    return last


def test_a_frame_with_a_torn_index_counts_as_absent(tmp_path):
    path = tmp_path / TRAJECTORY_NAME
    with TrajectoryWriter(path, (L, L)) as out:
        for i in range(4):
            out.write_frame(_arrays(30, i), time=float(i), collisions=i)
    # a disk that loses the last index entry written: frame 3 lacks a chunk
    offset = _last_used_index_entry(path)
    with open(path, "r+b") as f:
        f.seek(offset)
        f.write(bytes(32))
    with gsd.fl.open(str(path), "r") as f:
        assert f.nframes == 4 and complete_frames(f) == 3
    ds = read_trajectory(path)
    assert ds.sizes["frame"] == 3 and ds.attrs["frames_incomplete"] == 1
    with TrajectoryWriter(path, (L, L)).from_state({"frames_written": 3}) as out:
        out.write_frame(_arrays(30, 9), time=9.0, collisions=9)
    assert _times(path) == [0, 1, 2, 9]
    with gsd.fl.open(str(path), "r") as f:
        assert f.nframes == 4 and complete_frames(f) == 4


def test_bytes_of_an_unfinished_frame_are_ignored_and_appended_past(tmp_path):
    path = tmp_path / TRAJECTORY_NAME
    with TrajectoryWriter(path, (L, L)) as out:
        for i in range(3):
            out.write_frame(_arrays(30, i), time=float(i), collisions=i)
    with open(path, "ab") as f:  # a writer killed while writing a frame's data
        f.write(np.random.default_rng(0).bytes(5000))
    assert _times(path) == [0, 1, 2]
    with TrajectoryWriter(path, (L, L)).from_state({"frames_written": 3}) as out:
        out.write_frame(_arrays(30, 3), time=3.0, collisions=3)
    assert _times(path) == [0, 1, 2, 3]


KILLED_WRITER = textwrap.dedent(
    """
    import sys
    import numpy as np
    from drivengas.trajectory import TrajectoryWriter

    rng = np.random.default_rng(0)
    n = 20000
    with TrajectoryWriter(sys.argv[1], (200.0, 200.0), flush_seconds=0.0) as out:
        i = 0
        while True:
            out.write_frame((rng.uniform(0, 200, (n, 2)), rng.normal(size=(n, 2))),
                            time=float(i), collisions=i)
            print(i, flush=True)
            i += 1
    """
)


def test_killed_writer_leaves_complete_frames_only(tmp_path):
    script = tmp_path / "writer.py"
    script.write_text(KILLED_WRITER)
    path = tmp_path / TRAJECTORY_NAME
    rng = np.random.default_rng(1)
    for attempt in range(3):
        proc = subprocess.Popen(
            [sys.executable, str(script), str(path)], stdout=subprocess.PIPE, text=True
        )
        for _ in range(3 + attempt):
            assert proc.stdout.readline()
        time.sleep(rng.uniform(0.0, 0.02))  # somewhere inside a frame
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        proc.stdout.close()
        with gsd.fl.open(str(path), "r") as f:
            stored = f.nframes
            assert stored >= 3 + attempt
            assert complete_frames(f) == stored  # no partial frame is visible
        ds = read_trajectory(path)
        assert ds["time"].values.tolist() == list(range(stored))
        assert ds.sizes["particle"] == 20000
    # a resume from a checkpoint two frames back writes them again, once each
    with TrajectoryWriter(path, (200.0, 200.0)).from_state({"frames_written": stored - 2}) as out:
        for i in range(stored - 2, stored + 1):
            out.write_frame(_arrays(20000, i), time=float(i), collisions=i)
    assert _times(path) == list(range(stored + 1))


def test_frames_never_accumulate_in_memory(tmp_path):
    n, frames = 20000, 40
    positions, velocities = _arrays(n, 0)
    with TrajectoryWriter(tmp_path / TRAJECTORY_NAME, (L, L), flush_seconds=1e9) as out:
        out.write_frame((positions, velocities), time=0.0, collisions=0)
        tracemalloc.start()
        try:
            for i in range(1, frames):
                out.write_frame((positions, velocities), time=float(i), collisions=i)
            peak = tracemalloc.get_traced_memory()[1]
        finally:
            tracemalloc.stop()
    frame_bytes = n * 2 * 3 * 4
    assert peak < 3 * frame_bytes  # the arrays of one frame, not the 40 of the trajectory
    assert (tmp_path / TRAJECTORY_NAME).stat().st_size > (frames - 1) * frame_bytes
    assert read_trajectory(tmp_path, frames=-1)["time"].item() == frames - 1


def test_observable_shape(tmp_path):
    config = load_config(assignments=[*SMALL, "run.sample_every=2", "run.snapshot_every=5"])
    sim = build_simulation(config)
    writer = TrajectoryWriter.for_config(config, tmp_path)
    assert writer.path == tmp_path / TRAJECTORY_NAME
    assert writer.every == snapshot_steps(config) == 2  # 5 cpp in steps of 2, rounded
    from drivengas.md.runner import phi_gas, t_mf_of

    assert writer.metadata["t_mf"] == t_mf_of(config) and writer.metadata["alpha"] == 0.8
    assert writer.metadata["phi_gas"] == pytest.approx(
        200 * math.pi / (L * L - 9 * math.pi - 12.5 * math.pi)
    )
    assert writer.metadata["phi_gas"] == phi_gas(config)
    writer.metadata = None  # the run's context fills it when nothing else did
    writer.prepare(SimpleNamespace(config=config, phi_gas=0.41, t_mf=1.25))
    assert writer.metadata["t_mf"] == 1.25 and writer.metadata["alpha"] == 0.8
    steps = [SimpleNamespace(index=i, measuring=i > 2) for i in range(1, 7)]
    assert [writer.due(s) for s in steps] == [False, False, False, True, False, True]
    result = sim.run(collisions=100)
    step = SimpleNamespace(
        index=4, measuring=True, result=result, time=sim.time,
        positions=sim.positions(), velocities=sim.velocities(),
    )  # fmt: skip
    writer.sample(sim, step)
    assert writer.state() == {"frames_written": 1}
    writer.close()
    ds = read_trajectory(tmp_path)
    assert ds.attrs["t_mf"] == 1.25 and ds["collisions"].values.tolist() == [result.collisions]
    assert writer.to_dataset().data_vars == {} and writer.summary() == {}
    assert snapshot_steps(load_config()) == 0


def test_snapshot_every_key():
    config = load_config(assignments=["run.snapshot_every=50"])
    assert config.snapshot_every == 50.0
    assert load_config(assignments=["run.snapshot_every=50"]) == config
    assert "snapshot_every" in config.to_toml()
    assert "snapshot_every" not in load_config().to_toml()  # the default writes no key
    for value, rule in (
        ("-1", r"run.snapshot_every = -1 is outside the allowed range \[0, inf\)"),
        ("5000", r"run.snapshot_every = 5000 is longer than run.collisions_per_particle = 3000"),
        ("2", r"run.snapshot_every = 2 is shorter than run.sample_every = 5"),
    ):
        with pytest.raises(ConfigError, match=rule):
            load_config(assignments=[f"run.snapshot_every={value}"])


def test_simulate_refuses_a_bad_snapshot_every_before_any_work(tmp_path):
    out = tmp_path / "run"
    for value in ("-5", "1e6"):
        result = CliRunner().invoke(
            app, ["simulate", "--out", str(out), "--set", f"run.snapshot_every={value}"]
        )
        assert result.exit_code == 2
        lines = result.output.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("Error: run.snapshot_every = ")
        assert "Traceback" not in result.output
    assert not out.exists()


def test_resume_of_a_missing_or_broken_file(tmp_path):
    # nothing counted and nothing there: the file is begun
    path = tmp_path / TRAJECTORY_NAME
    with TrajectoryWriter(path, (L, L)).from_state({"frames_written": 0}) as out:
        out.write_frame(_arrays(20, 0), time=0.0, collisions=0)
    assert _times(path) == [0.0]
    # frames counted in a file that cannot be read: refused, the file kept for inspection
    broken = tmp_path / "broken.gsd"
    broken.write_bytes(b"not a gsd file")
    with pytest.raises(TrajectoryError):
        TrajectoryWriter(broken, (L, L)).from_state({"frames_written": 3})
    assert broken.read_bytes() == b"not a gsd file"
    with pytest.raises(TrajectoryError, match="frames_written = -1 must be >= 0"):
        TrajectoryWriter(path, (L, L)).from_state({"frames_written": -1})
    assert _times(path) == [0.0]


def test_a_gsd_file_of_another_program_is_refused(tmp_path):
    path = tmp_path / TRAJECTORY_NAME
    frame = gsd.hoomd.Frame()
    frame.particles.N = 2
    frame.particles.position = np.zeros((2, 3), dtype=np.float32)
    frame.configuration.box = [L, L, 0, 0, 0, 0]
    with gsd.hoomd.open(path, "w") as trajectory:  # gsd.hoomd's own application name
        trajectory.append(frame)
    with pytest.raises(TrajectoryError, match="was not written by drivengas"):
        read_trajectory(path)
    result = CliRunner().invoke(app, ["render", str(tmp_path)])
    assert result.exit_code == 2, result.output
    (line,) = result.output.strip().splitlines()
    assert line.startswith("Error: ") and "was not written by drivengas" in line
    assert sorted(p.name for p in tmp_path.iterdir()) == [TRAJECTORY_NAME]


def test_a_trajectory_without_frames_is_refused(tmp_path):
    empty = tmp_path / "empty.gsd"  # begun by a run killed before its first frame
    with gsd.fl.open(
        name=str(empty), mode="x", application="drivengas test", schema="hoomd",
        schema_version=[1, 4],
    ):  # fmt: skip
        pass
    with pytest.raises(TrajectoryError, match="holds no complete frame"):
        read_trajectory(empty)
