"""Pictures and movies of a trajectory: one frame to an image, every frame to a GIF or an MP4.

Contract: :func:`render_snapshot` draws one frame of ``trajectory.gsd``
(:func:`drivengas.plot.figure_snapshot`) to any image format matplotlib writes;
:func:`render_movie` draws the figure once and, for each frame, moves and
recolours the disks in place and renders it with the Agg canvas to an array,
which Pillow (GIF) or imageio-ffmpeg (MP4) encodes.  Both write to a
temporary file beside the output and rename it at the end: a file appears
whole or not at all.  The state point of the title comes from the run's
``result.nc`` when the directory holds one (:func:`state_point`), else from
the trajectory itself.
"""

from __future__ import annotations

import contextlib
import math
import os
import tempfile
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path
from typing import Any, Final

import numpy as np
import xarray as xr

MOVIE_FORMATS: Final = {".gif": "GIF (Pillow)", ".mp4": "MP4 (imageio-ffmpeg)"}
"""Movie file extensions and what writes them."""

MOVIE_SIZE: Final = (6.4, 5.6)
"""Figure size of a movie frame [inches]; at :data:`MOVIE_DPI`, 640 x 560 pixels
(multiples of 16, which MP4's macro blocks need)."""

MOVIE_DPI: Final = 100

SNAPSHOT_DPI: Final = 150
"""Resolution of a raster snapshot [dots per inch], more for large boxes (:func:`snapshot_dpi`)."""

NORM_SAMPLE_FRAMES: Final = 5
"""Frames (evenly spread) whose values fix a movie's colour scale."""

STATE_POINT_ATTRS: Final = ("n_particles", "phi_gas", "alpha", "alpha_wall", "t_mf")
"""The attributes of ``result.nc`` that a title may use."""


class RenderError(ValueError):
    """A picture or movie that cannot be made; the message says what to do."""


def image_formats() -> dict[str, str]:
    """Image extensions matplotlib writes (``.png``, ``.pdf``, ``.svg``, ...) and their names."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    types = FigureCanvasAgg(Figure()).get_supported_filetypes()
    return {f".{ext}": name for ext, name in types.items()}


def check_image_path(path: Path) -> str:
    """The format of image ``path`` (its extension); RenderError if matplotlib cannot write it."""
    formats = image_formats()
    suffix = path.suffix.lower()
    if suffix not in formats:
        raise RenderError(
            f"--out = {str(path)!r}: cannot write a {suffix or 'extensionless'} file; "
            f"use one of {', '.join(sorted(formats))}"
        )
    return suffix[1:]


def check_movie_path(path: Path) -> str:
    """``"gif"`` or ``"mp4"`` for a movie at ``path``; RenderError if it cannot be written here.

    MP4 needs the optional ``imageio-ffmpeg`` (``pip install 'drivengas[movie]'``).
    """
    suffix = path.suffix.lower()
    if suffix not in MOVIE_FORMATS:
        raise RenderError(
            f"--movie = {str(path)!r}: cannot write a {suffix or 'extensionless'} movie; "
            f"use {' or '.join(MOVIE_FORMATS)}"
        )
    if suffix == ".mp4":
        try:
            import imageio_ffmpeg  # noqa: F401
        except ImportError:
            raise RenderError(
                f"--movie = {str(path)!r}: MP4 needs imageio-ffmpeg, which is not installed: "
                "pip install 'drivengas[movie]' (or imageio-ffmpeg), or write a .gif"
            ) from None
    return suffix[1:]


def state_point(directory: str | os.PathLike[str]) -> dict[str, float]:
    """The run's state point (:data:`STATE_POINT_ATTRS`) from ``DIR/result.nc``, if it is there."""
    from drivengas.io import ENGINE

    path = Path(directory) / "result.nc"
    if not path.is_file():
        return {}
    try:
        with xr.open_dataset(path, engine=ENGINE) as ds:
            return {k: float(ds.attrs[k]) for k in STATE_POINT_ATTRS if k in ds.attrs}
    except (OSError, ValueError, TypeError):
        return {}  # a result being rewritten, or not a result: the trajectory's own values


def _with_state_point(frame: xr.Dataset, state: Mapping[str, float] | None) -> xr.Dataset:
    return frame.assign_attrs(**state) if state else frame


def snapshot_dpi(frame: xr.Dataset, width: float = MOVIE_SIZE[0]) -> float:
    """Raster resolution that gives a disk at least about 2 pixels across, 150-600 dpi."""
    side = float(max(frame.attrs["box"][:2]))
    return float(min(max(SNAPSHOT_DPI, 2.0 * side / (0.75 * width)), 600.0))


@contextlib.contextmanager
def atomic_output(path: Path) -> Iterator[Path]:
    """A temporary path beside ``path``, with its extension, renamed to ``path`` on success."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=path.suffix)
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        mask = os.umask(0)
        os.umask(mask)
        os.chmod(tmp, 0o666 & ~mask)  # mkstemp makes 0600; pictures are for sharing
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def render_snapshot(
    trajectory: str | os.PathLike[str],
    out: str | os.PathLike[str],
    frame: int = -1,
    color: str = "speed",
    state: Mapping[str, float] | None = None,
) -> Path:
    """Draw frame ``frame`` of ``trajectory`` to the image ``out`` (format from its extension).

    Parameters
    ----------
    trajectory : path-like
        ``trajectory.gsd`` or the run directory.
    out : path-like
        The image (``.png``, ``.pdf``, ``.svg``, ... :func:`image_formats`).
    frame : int
        Frame index (negative counts from the end; default the last).
    color : {"speed", "temperature", "none"}
        What colours the disks (:func:`drivengas.plot.snapshot_values`).
    state : mapping, optional
        State point for the title (:func:`state_point`).
    """
    from drivengas.plot import figure_snapshot
    from drivengas.trajectory import read_trajectory

    out = Path(out)
    fmt = check_image_path(out)
    snapshot = _with_state_point(read_trajectory(trajectory, frames=frame), state)
    fig = figure_snapshot(snapshot, color=color)
    with atomic_output(out) as tmp:
        fig.savefig(tmp, format=fmt, dpi=snapshot_dpi(snapshot))
    return out


class _MovieFrames:
    """The movie's figure, drawn once; each frame redraws only the disks and the title.

    Everything else (axes, ticks, colour bar: most of the drawing time) is
    rendered once into a background that each frame starts from; the
    disks are moved and recoloured in place, then what lies above them
    (intruders, labels, box, scale bar) and the title are drawn again.
    """

    def __init__(self, first: xr.Dataset, color: str, norm: Any) -> None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.offsetbox import AnchoredOffsetbox
        from matplotlib.patches import Patch
        from matplotlib.text import Text

        from drivengas.plot import figure_snapshot

        self.color = color
        self.fig = figure_snapshot(first, color=color, norm=norm)
        self.fig.set_size_inches(*MOVIE_SIZE)
        self.fig.set_dpi(MOVIE_DPI)
        self.canvas = FigureCanvasAgg(self.fig)
        self.canvas.draw()  # lays the figure out once ...
        self.fig.set_layout_engine("none")  # ... and keeps that layout for every frame
        self.ax = self.fig.axes[0]
        self.disks = next(c for c in self.ax.collections if c.get_gid() == "gas")
        self.title = self.ax.title
        placed = self.title.get_position()  # an axes draw moves a hidden title: keep it here
        self.disks.set_visible(False)
        self.title.set_visible(False)
        self.canvas.draw()
        self.background = self.canvas.copy_from_bbox(self.fig.bbox)
        self.disks.set_visible(True)
        self.title.set_visible(True)
        self.title.set_position(placed)
        above = [
            a
            for a in self.ax.get_children()
            if isinstance(a, Patch | Text | AnchoredOffsetbox)
            and a is not self.ax.patch
            and a is not self.title
            and not (isinstance(a, Text) and not a.get_text())  # the empty side titles
            and a.get_visible()
            and a.get_zorder() >= self.disks.get_zorder()
        ]
        self.above = sorted(above, key=lambda a: a.get_zorder())

    def draw(self, frame: xr.Dataset) -> np.ndarray:
        """(height, width, 3) uint8 RGB of ``frame``."""
        from drivengas.plot import (
            _frame_box,
            _gas,
            _periodic_images,
            snapshot_title,
            snapshot_values,
        )
        from drivengas.trajectory import GAS_DIAMETER

        xy, _ = _gas(frame)
        offsets, index = _periodic_images(xy, _frame_box(frame), 0.5 * GAS_DIAMETER)
        self.disks.set_offsets(offsets)
        values, _ = snapshot_values(frame, self.color)
        if values is not None:
            self.disks.set_array(values[index])
        self.title.set_text(snapshot_title(frame))
        self.canvas.restore_region(self.background)
        self.ax.draw_artist(self.disks)
        for artist in self.above:
            self.ax.draw_artist(artist)
        self.ax.draw_artist(self.title)
        return np.asarray(self.canvas.buffer_rgba())[..., :3].copy()


def movie_norm(reader: Any, color: str, state: Mapping[str, float] | None = None) -> Any:
    """One colour scale for every frame, from :data:`NORM_SAMPLE_FRAMES` frames spread evenly."""
    from drivengas.plot import snapshot_norm, snapshot_values

    if color == "none":
        return None
    n = len(reader)
    spread = max(NORM_SAMPLE_FRAMES - 1, 1)
    picks = sorted({round(i * (n - 1) / spread) for i in range(NORM_SAMPLE_FRAMES)})
    samples = [snapshot_values(_with_state_point(reader.read(i), state), color)[0] for i in picks]
    return snapshot_norm([s for s in samples if s is not None])


def render_movie(
    trajectory: str | os.PathLike[str],
    out: str | os.PathLike[str],
    fps: float = 20.0,
    color: str = "speed",
    state: Mapping[str, float] | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> Path:
    """A movie of every frame of ``trajectory``: ``.gif`` (Pillow) or ``.mp4`` (imageio-ffmpeg).

    Parameters
    ----------
    trajectory : path-like
        ``trajectory.gsd`` or the run directory.
    out : path-like
        ``.gif`` or ``.mp4`` (:func:`check_movie_path`).
    fps : float
        Frames per second of the movie (GIF stores delays in 10 ms steps).
    color : {"speed", "temperature", "none"}
        What colours the disks; one colour scale for the whole movie
        (:func:`movie_norm`).
    state : mapping, optional
        State point for the titles (:func:`state_point`).
    progress : callable, optional
        Called as ``progress(done, total)`` after each frame.

    Notes
    -----
    Frames are read one at a time.  An MP4 is encoded as it is drawn; a
    GIF's frames are kept as 8-bit palette images (one palette, made from the
    first frame, so that colours do not flicker), about 0.36 MB each, until
    Pillow writes the file.
    """
    from drivengas.trajectory import TrajectoryReader

    out = Path(out)
    fmt = check_movie_path(out)
    if not (math.isfinite(fps) and fps > 0):
        raise RenderError(f"--fps = {fps:g} must be > 0 (frames per second)")
    with TrajectoryReader(trajectory) as reader, atomic_output(out) as tmp:
        total = len(reader)
        norm = movie_norm(reader, color, state)
        painter = _MovieFrames(_with_state_point(reader.read(0), state), color, norm)
        frames = (painter.draw(_with_state_point(reader.read(i), state)) for i in range(total))

        def counted() -> Iterator[np.ndarray]:
            for done, image in enumerate(frames, start=1):
                yield image
                if progress is not None:
                    progress(done, total)

        if fmt == "gif":
            _write_gif(tmp, counted(), fps)
        else:
            _write_mp4(tmp, counted(), fps)
    return out


def _write_gif(path: Path, images: Iterator[np.ndarray], fps: float) -> None:
    from PIL import Image

    palette = None
    frames = []
    for rgb in images:
        image = Image.fromarray(rgb)
        if palette is None:
            palette = image.quantize(colors=255, method=Image.Quantize.MEDIANCUT)
        frames.append(image.quantize(palette=palette, dither=Image.Dither.NONE))
    duration = max(10, round(1000.0 / fps / 10.0) * 10)  # GIF delays are in 10 ms
    frames[0].save(
        path,
        format="GIF",
        save_all=True,
        append_images=frames[1:],
        duration=duration,
        loop=0,
    )


def _write_mp4(path: Path, images: Iterator[np.ndarray], fps: float) -> None:
    import imageio_ffmpeg

    writer = None
    try:
        for rgb in images:
            if writer is None:
                height, width = rgb.shape[:2]
                writer = imageio_ffmpeg.write_frames(
                    str(path),
                    (width, height),
                    fps=fps,
                    codec="libx264",
                    pix_fmt_in="rgb24",
                    pix_fmt_out="yuv420p",
                    macro_block_size=16,
                    ffmpeg_log_level="error",
                    # a third of the default preset's encoding time, the same size here
                    output_params=["-preset", "veryfast"],
                )
                writer.send(None)  # start the encoder
            writer.send(np.ascontiguousarray(rgb))
    finally:
        if writer is not None:
            writer.close()
