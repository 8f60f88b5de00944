"""`drivengas render`: snapshots and movies of a trajectory, drawn to scale; bad input."""

import math
import sys

import matplotlib as mpl
import numpy as np
import pytest
import xarray as xr
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import EllipseCollection
from matplotlib.figure import Figure
from matplotlib.patches import Ellipse as EllipsePatch
from PIL import Image
from typer.testing import CliRunner

from drivengas import io
from drivengas.cli import app
from drivengas.config import load_config
from drivengas.geometry import Box
from drivengas.md.runner import build_simulation
from drivengas.plot import (
    LOCAL_TEMPERATURE_RADIUS,
    figure_snapshot,
    local_temperature,
    plot_snapshot,
    snapshot_title,
)
from drivengas.render import MOVIE_DPI, MOVIE_SIZE, _MovieFrames, movie_norm, state_point
from drivengas.trajectory import TRAJECTORY_NAME, TrajectoryReader, TrajectoryWriter

L = 40.0
FRAMES = 4
runner = CliRunner()


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    """A tiny trajectory: 200 disks around a disk and an ellipse, 4 frames."""
    config = load_config(
        assignments=[
            "system.n_particles=200",
            f"system.box={L}",
            'intruders=[{shape="disk", x=12.0, y=20.0, radius=3.0},'
            ' {shape="ellipse", x=28.0, y=20.0, a=5.0, b=2.5, theta=30.0}]',
        ]
    )
    sim = build_simulation(config)
    box, shapes = config.geometry()
    out = tmp_path_factory.mktemp("render")
    with TrajectoryWriter(out / TRAJECTORY_NAME, box, shapes, metadata={"alpha": 0.8}) as w:
        for _ in range(FRAMES):
            sim.run(collisions=400)
            w.write_frame(sim)
    return out


def _files(directory):
    return sorted(p.name for p in directory.iterdir())


def _frame(run_dir, k=-1):
    with TrajectoryReader(run_dir) as reader:
        return reader.read(k)


def test_snapshot_png_and_pdf(run_dir, tmp_path):
    result = runner.invoke(app, ["render", str(run_dir)])
    assert result.exit_code == 0, result.output
    assert f"frame {FRAMES - 1} of {FRAMES}" in result.output
    png = run_dir / "snapshot.png"
    with Image.open(png) as image:
        assert image.format == "PNG" and image.size[0] > 600
    png.unlink()
    pdf = tmp_path / "deep" / "frame0.pdf"
    result = runner.invoke(
        app, ["render", str(run_dir / TRAJECTORY_NAME), "--frame", "0", "--color", "temperature",
              "--out", str(pdf)],
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    assert pdf.read_bytes()[:5] == b"%PDF-"
    assert _files(pdf.parent) == ["frame0.pdf"]  # no temporary file left


def test_snapshot_is_drawn_to_scale(run_dir):
    frame = _frame(run_dir)
    fig = Figure()
    ax = plot_snapshot(frame, ax=fig.add_subplot(), color="speed")
    disks = next(c for c in ax.collections if c.get_gid() == "gas")
    assert isinstance(disks, EllipseCollection)
    gas = frame["typeid"].values == 0
    xy = frame["position"].values[gas, :2] + L / 2
    offsets = disks.get_offsets()
    # every disk at its place, plus the images of those within R of a side
    near = np.sum((xy < 1.0) | (xy > L - 1.0), axis=1)
    assert len(offsets) == gas.sum() + np.sum(2**near - 1)
    np.testing.assert_allclose(offsets[: gas.sum()], np.mod(xy, L), atol=1e-4)
    speeds = np.hypot(*frame["velocity"].values[gas, :2].T)
    np.testing.assert_allclose(disks.get_array()[: gas.sum()], speeds, rtol=1e-6)
    # radius R in data units: the collection's transform maps 1 data unit as the axes do
    fig.set_size_inches(6, 6)
    FigureCanvasAgg(fig).draw()
    unit_circle = disks.get_paths()[0]
    scale = mpl.transforms.Affine2D(disks.get_transforms()[0]) + disks.get_transform()
    width_px = np.ptp(unit_circle.transformed(scale).vertices[:, 0])
    data_px = ax.transData.transform([[0, 0], [2.0, 0]])
    assert width_px == pytest.approx(np.ptp(data_px[:, 0]), rel=1e-3)
    shapes = [p for p in ax.patches if isinstance(p, EllipsePatch)]
    central = [p for p in shapes if 0 < p.center[0] < L and 0 < p.center[1] < L]
    assert sorted((p.width, p.height) for p in central) == [(6.0, 6.0), (10.0, 5.0)]
    ellipse = next(p for p in central if p.width == 10.0)
    assert ellipse.angle == pytest.approx(30.0, abs=1e-4)
    assert ax.get_xlim() == (0.0, L) and ax.get_ylim() == (0.0, L)
    assert len(fig.axes) == 2  # the colour bar
    assert any("R" in t.get_text() for a in ax.artists for t in a.findobj(mpl.text.Text))


def _naive_local_temperature(xy, v, side, radius):
    c = v - v.mean(axis=0)
    e = 0.5 * np.sum(c * c, axis=1)
    out = np.empty(len(xy))
    for i in range(len(xy)):
        d = xy - xy[i]
        d -= side * np.round(d / side)
        near = np.hypot(d[:, 0], d[:, 1]) <= radius
        out[i] = e[near].mean()
    return out


def test_local_temperature_against_a_plain_loop():
    rng = np.random.default_rng(3)
    xy = rng.uniform(0, 30.0, (150, 2))
    v = rng.normal(size=(150, 2)) + [0.7, -0.2]  # a drift is not heat
    got = local_temperature(xy, v, Box(30.0, 30.0))
    np.testing.assert_allclose(
        got, _naive_local_temperature(xy, v, 30.0, LOCAL_TEMPERATURE_RADIUS), rtol=1e-12
    )
    assert got.std() > 0.05  # local, not the mean temperature


def test_title_has_the_state_point_and_time(run_dir):
    frame = _frame(run_dir, 2)
    title = snapshot_title(frame)
    free = L * L - math.pi * 9.0 - math.pi * 12.5
    assert "$N$ = 200" in title and f"{200 * math.pi / free:.4f}" in title
    assert r"$\alpha$ = 0.8" in title and "frame 2" in title
    assert f"{float(frame['time']):.4g}" in title and "m/E" in title
    # with the run's T_MF the time is in its unit
    scaled = snapshot_title(frame.assign_attrs(t_mf=4.0, phi_gas=0.25))
    assert f"{2 * float(frame['time']):.4g}" in scaled and "0.2500" in scaled
    io.write_dataset(
        xr.Dataset(attrs={"n_particles": 200, "phi_gas": 0.25, "alpha": 0.9, "t_mf": 4.0}),
        run_dir.parent / "withresult" / "result.nc",
    )
    assert state_point(run_dir.parent / "withresult") == {
        "n_particles": 200.0, "phi_gas": 0.25, "alpha": 0.9, "t_mf": 4.0
    }  # fmt: skip
    assert state_point(run_dir) == {}


def test_movie_frame_drawn_in_place_matches_a_full_drawing(run_dir):
    with TrajectoryReader(run_dir) as reader:
        norm = movie_norm(reader, "speed")
        painter = _MovieFrames(reader.read(0), "speed", norm)
        first = painter.draw(reader.read(0))
        last = painter.draw(reader.read(FRAMES - 1))
        fig = figure_snapshot(reader.read(FRAMES - 1), color="speed", norm=norm)
    fig.set_size_inches(*MOVIE_SIZE)
    fig.set_dpi(MOVIE_DPI)
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    full = np.asarray(canvas.buffer_rgba())[..., :3]
    assert last.shape == full.shape == (560, 640, 3)
    assert np.mean(np.any(last != full, axis=2)) < 0.03  # antialiased edges at most
    assert np.mean(np.any(last != first, axis=2)) > 0.05  # the disks did move


def test_gif_movie_with_progress(run_dir, tmp_path):
    out = tmp_path / "gas.gif"
    result = runner.invoke(app, ["render", str(run_dir), "--movie", str(out), "--fps", "10"])
    assert result.exit_code == 0, result.output
    assert f"100% ({FRAMES}/{FRAMES} frames)" in result.output
    with Image.open(out) as gif:
        assert gif.n_frames == FRAMES and gif.size == (640, 560)
        assert gif.info["duration"] == 100
    assert _files(tmp_path) == ["gas.gif"]


def test_mp4_movie(run_dir, tmp_path):
    imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg")
    out = tmp_path / "gas.mp4"
    result = runner.invoke(app, ["render", str(run_dir), "--movie", str(out)])
    assert result.exit_code == 0, result.output
    assert out.read_bytes()[4:8] == b"ftyp"  # an MP4 container
    frames, seconds = imageio_ffmpeg.count_frames_and_secs(str(out))
    assert frames == FRAMES and seconds == pytest.approx(FRAMES / 20)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--frame", "4"], "--frame = 4 is outside the 4 frames"),
        (["--frame", "-5"], "--frame = -5 is outside the 4 frames"),
        (["--color", "rainbow"], "--color = 'rainbow' is not one of speed, temperature, none"),
        (["--out", "{dir}/picture.xyz"], "cannot write a .xyz file; use one of"),
        (["--movie", "{dir}/movie.avi"], "cannot write a .avi movie; use .gif or .mp4"),
        (["--movie", "{dir}/m.gif", "--out", "{dir}/a.png"], "--out and --movie: pass one"),
        (["--movie", "{dir}/m.gif", "--frame", "1"], "--movie shows every frame"),
        (["--movie", "{dir}/m.gif", "--fps", "0"], "--fps = 0 is outside the allowed range"),
    ],
)
def test_bad_input_exits_2_and_writes_nothing(run_dir, args, message):
    before = _files(run_dir)
    args = [a.format(dir=run_dir) for a in args]
    result = runner.invoke(app, ["render", str(run_dir), *args])
    assert result.exit_code == 2
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("Error: ") and message in lines[0], lines
    assert _files(run_dir) == before


def test_a_directory_without_trajectory(tmp_path):
    result = runner.invoke(app, ["render", str(tmp_path)])
    assert result.exit_code == 2
    assert result.output.count("\n") == 1 and "holds no trajectory.gsd" in result.output
    assert "run.snapshot_every" in result.output
    result = runner.invoke(app, ["render", str(tmp_path / "nowhere")])
    assert result.exit_code == 2 and "does not exist" in result.output
    (tmp_path / TRAJECTORY_NAME).write_bytes(b"\0" * 100)
    result = runner.invoke(app, ["render", str(tmp_path)])
    assert result.exit_code == 2 and "not a readable GSD file" in result.output
    assert _files(tmp_path) == [TRAJECTORY_NAME]


def test_mp4_without_imageio_ffmpeg_says_what_to_install(run_dir, monkeypatch):
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)  # import fails
    result = runner.invoke(app, ["render", str(run_dir), "--movie", str(run_dir / "m.mp4")])
    assert result.exit_code == 2
    assert "MP4 needs imageio-ffmpeg" in result.output
    assert "pip install 'drivengas[movie]'" in result.output
    assert not (run_dir / "m.mp4").exists()


def test_color_none_draws_one_colour_without_a_colour_bar(run_dir, tmp_path):
    frame = _frame(run_dir)
    fig = Figure()
    ax = plot_snapshot(frame, ax=fig.add_subplot(), color="none")
    disks = next(c for c in ax.collections if c.get_gid() == "gas")
    assert disks.get_array() is None
    colours = np.unique(disks.get_facecolor(), axis=0)
    np.testing.assert_allclose(colours, [mpl.colors.to_rgba("tab:blue")])
    assert len(fig.axes) == 1  # nothing to explain: no colour bar
    out = tmp_path / "plain.png"
    result = runner.invoke(app, ["render", str(run_dir), "--color", "none", "--out", str(out)])
    assert result.exit_code == 0, result.output
    with Image.open(out) as image:
        assert image.format == "PNG"
    movie = tmp_path / "plain.gif"
    result = runner.invoke(app, ["render", str(run_dir), "--color", "none", "--movie", str(movie)])
    assert result.exit_code == 0, result.output
    with Image.open(movie) as image:
        assert image.n_frames == FRAMES
