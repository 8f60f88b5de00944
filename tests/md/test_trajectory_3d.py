"""Trajectories of hard spheres (system.dimensions = 3): GSD frames, their reading, rendering."""

import gsd.hoomd
import numpy as np
import pytest
from PIL import Image
from typer.testing import CliRunner

from drivengas.cli import app
from drivengas.config import load_config
from drivengas.geometry import Disk, Sphere
from drivengas.md.runner import CHECKPOINT_NAME, Unfinished, build_simulation, run_simulation
from drivengas.render import cut_section, figure_section, render_movie
from drivengas.trajectory import (
    TRAJECTORY_NAME,
    TrajectoryError,
    TrajectoryWriter,
    from_gsd_frame,
    intruders_of,
    read_trajectory,
    spheres_of,
)

L = 16.0
N = 300
SPHERES = (Sphere(4.0, 8.0, 8.0, 2.0), Sphere(11.0, 8.0, 10.0, 2.0))
BASE = [
    "system.dimensions=3",
    f"system.n_particles={N}",
    f"system.box={L}",
    'intruders=[{shape="sphere", x=4.0, y=8.0, z=8.0, radius=2.0},'
    ' {shape="sphere", x=11.0, y=8.0, z=10.0, radius=2.0}]',
    "run.equilibration=20",
    "run.interval=10",
    "run.sample_every=2",
    "run.snapshot_every=10",
]
SHORT = [*BASE, "run.collisions_per_particle=60"]  # 6 frames after equilibration
LONG = [*BASE, "run.collisions_per_particle=100"]  # 10 frames
runner = CliRunner()


def _frames(directory):
    with gsd.hoomd.open(directory / TRAJECTORY_NAME) as trajectory:
        return [
            (
                int(frame.configuration.step),
                frame.particles.position.copy(),
                frame.particles.velocity.copy(),
            )
            for frame in trajectory
        ]


def _assert_same_frames(one, other):
    assert [step for step, _, _ in one] == [step for step, _, _ in other]
    for (_, r1, v1), (_, r2, v2) in zip(one, other, strict=True):
        np.testing.assert_array_equal(r1, r2)
        np.testing.assert_array_equal(v1, v2)


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    directory = tmp_path_factory.mktemp("straight3d")
    run_simulation(load_config(None, LONG), directory)
    return directory


@pytest.fixture(scope="module")
def straight(run_dir):
    return _frames(run_dir)


def _minimum_image_distances(a, b, sides):
    d = a[:, None, :].astype(float) - b[None, :, :].astype(float)
    d -= sides * np.round(d / sides)
    return np.sqrt(np.sum(d * d, axis=-1))


def test_gsd_reads_a_3d_trajectory_as_hoomd_writes_one(run_dir):
    with gsd.hoomd.open(run_dir / TRAJECTORY_NAME) as trajectory:
        assert len(trajectory) == 10
        first = trajectory[0]
        assert first.configuration.dimensions == 3
        np.testing.assert_array_equal(first.configuration.box, [L, L, L, 0, 0, 0])
        assert first.particles.N == N + 2
        assert first.particles.types == ["gas", "sphere_intruder"]
        np.testing.assert_array_equal(first.particles.typeid, [0] * N + [1, 1])
        np.testing.assert_array_equal(first.particles.diameter, [2.0] * N + [4.0, 4.0])
        assert first.particles.type_shapes == [
            {"type": "Sphere", "diameter": 2.0},
            {"type": "Sphere", "diameter": 4.0},
        ]
        # the intruders at their places in HOOMD's centred box
        np.testing.assert_allclose(
            first.particles.position[N:], [(4 - 8, 0, 0), (11 - 8, 0, 10 - 8)]
        )
        times, steps = [], []
        for frame in trajectory:
            r, v = frame.particles.position[:N], frame.particles.velocity[:N].astype(float)
            assert np.all(r >= -L / 2) and np.all(r < L / 2)
            assert np.ptp(r[:, 2]) > L / 2  # the gas fills the box's height
            assert np.std(v[:, 2]) > 0.3 * np.std(v[:, 0])  # vz is written
            np.testing.assert_array_equal(frame.particles.velocity[N:], 0.0)
            c = v - v.mean(axis=0)
            temperature = float(np.mean(np.sum(c * c, axis=1))) / 3.0
            assert frame.log["drivengas/temperature"][0] == pytest.approx(temperature, rel=1e-5)
            assert frame.log["drivengas/collisions"][0] == frame.configuration.step
            times.append(float(frame.log["drivengas/time"][0]))
            steps.append(int(frame.configuration.step))
        assert np.all(np.diff(times) > 0) and np.all(np.diff(steps) > 0)
        assert trajectory[0].log["drivengas/phi_gas"][0] == pytest.approx(
            N * 4 / 3 * np.pi / (L**3 - 2 * 4 / 3 * np.pi * 8)
        )


def test_no_frame_holds_overlapping_spheres(straight):
    sides = np.array([L, L, L])
    radii = np.array([s.radius for s in SPHERES])
    tol = 1e-4  # single precision in a box of 16 R
    for _, r, _ in straight:
        gas, intruders = r[:N], r[N:]
        pairs = _minimum_image_distances(gas, gas, sides)[np.triu_indices(N, 1)]
        assert pairs.min() > 2.0 - tol
        walls = _minimum_image_distances(gas, intruders, sides)
        assert np.all(walls > 1.0 + radii - tol)


def test_read_trajectory_gives_the_3d_frames(run_dir, straight):
    ds = read_trajectory(run_dir)
    assert ds.attrs["dimensions"] == 3 and ds.sizes["frame"] == 10
    np.testing.assert_array_equal(ds.attrs["box"], [L, L, L])
    assert ds["position"].shape == (10, N + 2, 3)
    np.testing.assert_array_equal(ds["position"].values[-1], straight[-1][1])
    np.testing.assert_array_equal(ds["velocity"].values[-1], straight[-1][2])
    assert list(ds["collisions"].values) == [step for step, _, _ in straight]
    assert spheres_of(ds.isel(frame=0)) == list(SPHERES)
    with pytest.raises(TrajectoryError, match="spheres_of"):
        intruders_of(ds.isel(frame=0))


def test_a_frame_is_the_simulations_state_in_the_centred_box(tmp_path):
    config = load_config(None, LONG)
    sim = build_simulation(config)
    sim.run(collisions=2000)
    box, shapes = config.geometry()
    with TrajectoryWriter(tmp_path / TRAJECTORY_NAME, box, shapes, metadata={}) as writer:
        writer.write_frame(sim)
    frame = read_trajectory(tmp_path, frames=0)
    r = frame["position"].values[:N].astype(float)
    expected = np.mod(sim.positions(), L) - L / 2  # HOOMD's box spans [-L/2, L/2)
    np.testing.assert_allclose(r, expected, atol=1e-5)
    np.testing.assert_allclose(from_gsd_frame(r, (L, L, L)), np.mod(sim.positions(), L), atol=1e-5)
    np.testing.assert_allclose(frame["velocity"].values[:N], sim.velocities(), rtol=1e-6)
    assert frame["time"] == sim.time


def test_an_extended_run_appends_its_frames(tmp_path, straight):
    run_simulation(load_config(None, SHORT), tmp_path)
    assert len(_frames(tmp_path)) == 6
    run_simulation(load_config(None, LONG), tmp_path, resume=True)
    _assert_same_frames(_frames(tmp_path), straight)


def test_an_interrupted_run_has_each_frame_once(tmp_path, straight):
    config = load_config(None, LONG)
    assert isinstance(run_simulation(config, tmp_path, until_step=17), Unfinished)
    checkpoint = tmp_path / CHECKPOINT_NAME
    saved = checkpoint.read_bytes()
    # frames past the checkpoint on disk, as a killed run leaves them
    assert isinstance(run_simulation(config, tmp_path, resume=True, until_step=33), Unfinished)
    assert len(_frames(tmp_path)) > 1
    checkpoint.write_bytes(saved)
    run_simulation(config, tmp_path, resume=True)
    _assert_same_frames(_frames(tmp_path), straight)


def test_a_trajectory_of_another_box_is_not_continued(run_dir, tmp_path):
    path = run_dir / TRAJECTORY_NAME
    # a cube's gas without intruders is no square's, though Lx, Ly and the types agree
    cube = tmp_path / TRAJECTORY_NAME
    with TrajectoryWriter(cube, (L, L, L)) as writer:
        writer.write_frame((np.ones((3, 3)), np.zeros((3, 3))), time=0.0, collisions=0)
    with pytest.raises(TrajectoryError, match="another system"):
        TrajectoryWriter(cube, (L, L)).from_state({"frames_written": 1})
    for box in ((L, L), (L, L, 2 * L)):
        with pytest.raises(TrajectoryError, match="another system"):
            TrajectoryWriter(path, box, SPHERES if len(box) == 3 else ()).from_state(
                {"frames_written": 1}
            )
    with pytest.raises(ValueError, match=r"\(N, 3\) in a 3D box"):
        TrajectoryWriter(path.with_name("other.gsd"), (L, L, L)).write_frame(
            (np.zeros((3, 2)), np.zeros((3, 2))), time=0.0, collisions=0
        )
    with pytest.raises(ValueError, match="3D box holds spheres"):
        TrajectoryWriter(path.with_name("other.gsd"), (L, L, L), [Disk(4.0, 4.0, 2.0)])


def test_freud_computes_the_radial_distribution_of_the_frames(run_dir):
    freud = pytest.importorskip("freud")
    bins, r_max = 40, 6.0
    rdf = freud.density.RDF(bins=bins, r_max=r_max)
    counts = np.zeros(bins)
    with gsd.hoomd.open(run_dir / TRAJECTORY_NAME) as trajectory:
        for frame in trajectory:
            box = freud.box.Box.from_box(
                frame.configuration.box, dimensions=frame.configuration.dimensions
            )
            assert box.dimensions == 3
            gas = frame.particles.position[frame.particles.typeid == 0]
            rdf.compute(system=(box, gas), reset=False)
            r = _minimum_image_distances(gas, gas, np.array([L, L, L]))
            counts += np.histogram(r[~np.eye(N, dtype=bool)], bins=bins, range=(0, r_max))[0]
        frames = len(trajectory)
    # freud's exact normalisation: ordered pairs over N^2 / V and the shell's volume
    edges = rdf.bin_edges
    shell = 4.0 / 3.0 * np.pi * (edges[1:] ** 3 - edges[:-1] ** 3)
    g = counts / (frames * N * N / L**3 * shell)
    np.testing.assert_allclose(rdf.rdf, g, rtol=1e-5, atol=1e-12)
    np.testing.assert_allclose(rdf.n_r, np.cumsum(counts) / (frames * N), rtol=1e-5)
    centres = rdf.bin_centers
    assert np.all(rdf.rdf[centres < 2.0 - r_max / bins] == 0.0)  # no overlaps
    assert rdf.rdf[np.argmax(centres > 2.0)] > 1.3  # the contact peak of a dense gas


def test_render_draws_the_section_through_the_middle(run_dir):
    result = runner.invoke(app, ["render", str(run_dir)])
    assert result.exit_code == 0, result.output
    with Image.open(run_dir / "snapshot.png") as image:
        assert image.format == "PNG" and image.size[0] > 600
    (run_dir / "snapshot.png").unlink()
    frame = read_trajectory(run_dir, frames=-1)
    gas = frame["position"].values[:N].astype(float)  # centred: the middle is z = 0
    cut = np.abs(gas[:, 2]) < 1.0
    section = cut_section(frame)
    assert section.z == L / 2
    np.testing.assert_array_equal(section.rows, np.flatnonzero(cut))
    np.testing.assert_allclose(section.radius, np.sqrt(1.0 - gas[cut, 2] ** 2))
    # A (z = 8) is cut through its centre, B (z = 10) 2 R off it: a point, not drawn
    assert [(i, disk.radius) for i, disk in section.intruders] == [(0, 2.0)]
    title = figure_section(frame).axes[0].get_title()
    assert f"section at $z$ = {L / 2:g} $R$" in title
    assert f"the {int(cut.sum())} spheres it cuts" in title
    high = cut_section(frame, z=9.0)
    assert [(i, round(d.radius**2, 9)) for i, d in high.intruders] == [(0, 3.0), (1, 3.0)]


def test_render_refuses_a_plane_outside_the_box(run_dir, tmp_path):
    out = tmp_path / "s.png"
    result = runner.invoke(app, ["render", str(run_dir), "--z", "17", "--out", str(out)])
    assert result.exit_code == 2
    assert result.output.strip().splitlines() == [
        f"Error: --z = 17 must be in [0, Lz] = [0, {L:g}] [R]"
    ]
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_a_movie_of_a_3d_trajectory(run_dir, tmp_path):
    out = render_movie(run_dir, tmp_path / "m.gif", z=3.0, color="temperature")
    with Image.open(out) as image:
        assert image.n_frames == 10


def test_render_refuses_a_plane_through_a_2d_trajectory(tmp_path):
    with TrajectoryWriter(tmp_path / TRAJECTORY_NAME, (L, L)) as writer:
        positions = np.array([[1.0, 1.0], [5.0, 5.0], [9.0, 9.0]])
        writer.write_frame((positions, np.zeros((3, 2))), time=0.0, collisions=0)
    result = runner.invoke(app, ["render", str(tmp_path), "--z", "1"])
    assert result.exit_code == 2
    (line,) = result.output.strip().splitlines()
    assert line.startswith("Error: --z = 1: the trajectory is two-dimensional")
    assert sorted(p.name for p in tmp_path.iterdir()) == [TRAJECTORY_NAME]


def test_render_colour_none_draws_the_section_in_one_colour(run_dir, tmp_path):
    from matplotlib.figure import Figure

    from drivengas.render import plot_section

    frame = read_trajectory(run_dir, frames=-1)
    fig = Figure()
    ax = plot_section(frame, ax=fig.add_subplot(), color="none")
    disks = next(c for c in ax.collections if c.get_gid() == "gas")
    assert disks.get_array() is None and len(fig.axes) == 1  # no colour bar
    assert len(disks.get_offsets()) >= len(cut_section(frame).rows)
    out = tmp_path / "s.png"
    result = runner.invoke(app, ["render", str(run_dir), "--color", "none", "--out", str(out)])
    assert result.exit_code == 0, result.output
    with Image.open(out) as image:
        assert image.format == "PNG"
