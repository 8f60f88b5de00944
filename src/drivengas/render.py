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

A three-dimensional trajectory (spheres) is drawn as a section: the plane
z = z0 (default the box's middle, Lz / 2) cuts each sphere whose centre lies
within its radius of the plane in a disk, of radius sqrt(r^2 - (z - z0)^2),
and those disks, gas and intruders, are drawn to scale (:func:`cut_section`,
:func:`figure_section`).  Cross-sections of hard spheres never overlap, so
the picture is as faithful as a 2D one; it shows about 2R / Lz of the gas.
"""

from __future__ import annotations

import contextlib
import math
import os
import tempfile
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Final, cast

import numpy as np
import xarray as xr

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.collections import EllipseCollection
    from matplotlib.figure import Figure

    from drivengas.geometry import Box, Disk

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
    from drivengas.io import read_attributes

    path = Path(directory) / "result.nc"
    if not path.is_file():
        return {}
    try:
        attrs = read_attributes(path)
        return {k: float(attrs[k]) for k in STATE_POINT_ATTRS if k in attrs}
    except (OSError, ValueError, TypeError):
        return {}  # a result being rewritten, or not a result: the trajectory's own values


def _with_state_point(frame: xr.Dataset, state: Mapping[str, float] | None) -> xr.Dataset:
    return frame.assign_attrs(**state) if state else frame


# -- sections of a three-dimensional frame ---------------------------------------------


def is_3d(frame: xr.Dataset) -> bool:
    """Whether ``frame`` (of :func:`drivengas.trajectory.read_trajectory`) is of spheres in 3D."""
    return int(frame.attrs.get("dimensions", 2)) == 3


def check_section_z(frame: xr.Dataset, z: float | None) -> float | None:
    """The section's height [R] for ``frame``: ``z``, or Lz / 2 in 3D; None in 2D.

    Raises
    ------
    RenderError
        If ``z`` is given for a 2D trajectory, or lies outside [0, Lz].
    """
    if not is_3d(frame):
        if z is not None:
            raise RenderError(
                f"--z = {z:g}: the trajectory is two-dimensional; --z picks the plane that "
                "cuts a three-dimensional one (omit it)"
            )
        return None
    lz = float(frame.attrs["box"][2])
    if z is None:
        return 0.5 * lz
    if not (math.isfinite(z) and 0.0 <= z <= lz):
        raise RenderError(f"--z = {z:g} must be in [0, Lz] = [0, {lz:g}] [R]")
    return float(z)


@dataclass(frozen=True)
class Section:
    """The disks that the plane z = ``z`` cuts out of the spheres of a 3D frame.

    Attributes
    ----------
    z : float
        Height of the plane [R], drivengas's frame (z in [0, Lz]).
    box : Box
        The plane's periodic box, Lx x Ly [R].
    rows : numpy.ndarray
        Indices (among the gas spheres) of the spheres the plane cuts.
    xy : numpy.ndarray
        (n, 2) their centres' x, y in [0, L) [R].
    radius : numpy.ndarray
        (n,) the radius of each cut, sqrt(R^2 - dz^2), dz the centre's
        periodic distance from the plane [R].
    intruders : list of (int, Disk)
        The intruders the plane cuts: each one's index in the trajectory
        (A = 0, B = 1, ...) and its cut as a disk [R].
    """

    z: float
    box: Box
    rows: np.ndarray
    xy: np.ndarray
    radius: np.ndarray
    intruders: list[tuple[int, Disk]]


def _cut(dz: np.ndarray, radius: np.ndarray | float) -> np.ndarray:
    """Radius of a sphere's cut at distance ``dz`` from its centre; NaN where it misses [R]."""
    squared = np.asarray(radius, dtype=float) ** 2 - dz * dz
    return np.sqrt(np.where(squared > 0.0, squared, np.nan))


def _periodic_dz(z: np.ndarray, z0: float, lz: float) -> np.ndarray:
    dz = np.asarray(z, dtype=float) - z0
    return dz - lz * np.round(dz / lz)


def cut_section(frame: xr.Dataset, z: float | None = None) -> Section:
    """The section of a 3D trajectory frame by the plane at height ``z`` [R] (default Lz / 2).

    A sphere of radius r whose centre lies at periodic distance |dz| < r
    from the plane is cut in a disk of radius sqrt(r^2 - dz^2) at its (x, y);
    a sphere that touches the plane (|dz| = r) is not drawn.
    """
    from drivengas.geometry import Box, Disk
    from drivengas.trajectory import GAS_DIAMETER, from_gsd_frame, spheres_of

    z0 = check_section_z(frame, z)
    if z0 is None:
        raise RenderError("a section is of a three-dimensional trajectory; this one is 2D")
    lx, ly, lz = (float(s) for s in frame.attrs["box"])
    gas = frame["typeid"].values == 0
    xyz = from_gsd_frame(frame["position"].values[gas], (lx, ly, lz))
    radius = _cut(_periodic_dz(xyz[:, 2], z0, lz), 0.5 * GAS_DIAMETER)
    rows = np.flatnonzero(np.isfinite(radius))
    cuts = []
    for i, body in enumerate(spheres_of(frame)):
        r = float(_cut(_periodic_dz(np.array([body.z]), z0, lz), body.radius)[0])
        if math.isfinite(r):
            cuts.append((i, Disk(body.x, body.y, r)))
    return Section(z0, Box(lx, ly), rows, xyz[rows, :2], radius[rows], cuts)


def section_values(
    frame: xr.Dataset, section: Section, color: str
) -> tuple[np.ndarray | None, str]:
    """Colour values of the cut spheres (:data:`drivengas.plot.SNAPSHOT_COLORS`) and their label.

    ``"speed"``: |v| of the three components; ``"temperature"``: the local
    temperature of each sphere's neighbourhood in 3D (the spheres within
    :data:`~drivengas.plot.LOCAL_TEMPERATURE_RADIUS` of its centre, cut or
    not; :func:`drivengas.plot.local_temperature`).  In sqrt(T_MF/m) and
    T_MF when the frame knows ``t_mf``, else in sqrt(E/m) and E.
    """
    from drivengas.geometry import Box
    from drivengas.plot import LOCAL_TEMPERATURE_RADIUS, SNAPSHOT_COLORS, local_temperature
    from drivengas.trajectory import from_gsd_frame

    if color not in SNAPSHOT_COLORS:
        raise ValueError(f"color = {color!r} is not one of {', '.join(SNAPSHOT_COLORS)}")
    if color == "none":
        return None, ""
    gas = frame["typeid"].values == 0
    v = frame["velocity"].values[gas].astype(float)
    t_mf = frame.attrs.get("t_mf")
    unit = 1.0 if t_mf is None else float(t_mf)
    energy = "E" if t_mf is None else r"T_{\rm MF}"
    if color == "speed":
        speed = np.sqrt(np.sum(v * v, axis=1))[section.rows] / np.sqrt(unit)
        return speed, rf"speed $|v|$ [$\sqrt{{{energy}/m}}$]"
    sides = tuple(float(s) for s in frame.attrs["box"])
    xyz = from_gsd_frame(frame["position"].values[gas], sides)
    temperature = local_temperature(xyz, v, Box(*sides))[section.rows] / unit
    label = rf"local $T$ (spheres within {LOCAL_TEMPERATURE_RADIUS:g} $R$) [${energy}$]"
    return temperature, label


def section_title(frame: xr.Dataset, section: Section) -> str:
    """N, eta_gas, alpha, the time and the frame, then the plane and how many spheres it cuts."""
    from drivengas.geometry import Box, phi_gas
    from drivengas.plot import frame_gas_count, frame_state_line
    from drivengas.trajectory import spheres_of

    attrs = frame.attrs
    eta = attrs.get("phi_gas")
    if eta is None:
        box = Box(*(float(s) for s in attrs["box"]))
        eta = phi_gas(frame_gas_count(frame), box, spheres_of(frame))
    plane = (
        f"section at $z$ = {section.z:g} $R$ of {float(attrs['box'][2]):g}: "
        f"the {len(section.rows)} spheres it cuts, to scale"
    )
    return frame_state_line(frame, float(eta), r"\eta") + "\n" + plane


def _section_disks(section: Section) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Offsets (periodic images included), diameters and index into the section's rows."""
    from drivengas.plot import _periodic_images
    from drivengas.trajectory import GAS_DIAMETER

    offsets, index = _periodic_images(section.xy.reshape(-1, 2), section.box, 0.5 * GAS_DIAMETER)
    return offsets, 2.0 * section.radius[index], index


def plot_section(
    frame: xr.Dataset,
    ax: Axes | None = None,
    z: float | None = None,
    color: str = "speed",
    norm: Any = None,
    cmap: str = "viridis",
) -> Axes:
    """The section of a 3D trajectory frame by the plane at height ``z`` (:func:`cut_section`).

    The cut disks of the gas spheres, coloured by ``color``
    (:func:`section_values`), and of the intruders, grey and labelled A,
    B, ... by their place in the trajectory, drawn to scale with their
    periodic images in [0, Lx) x [0, Ly) [R], with a colour bar and a scale
    bar, as :func:`drivengas.plot.plot_snapshot` draws a 2D frame.

    Parameters
    ----------
    frame : xarray.Dataset
        One frame of a 3D trajectory (:func:`drivengas.trajectory.read_trajectory`).
    ax : Axes, optional
        Where to draw (default a new figure's).
    z : float, optional
        Height of the plane [R] in [0, Lz] (default Lz / 2).
    color : {"speed", "temperature", "none"}
        What colours the gas.
    norm : matplotlib.colors.Normalize, optional
        Colour scale (default :func:`drivengas.plot.snapshot_norm` of this frame).
    cmap : str
        Colour map.

    Returns
    -------
    Axes
        With the gas collection's gid ``"gas"``, for updating it in place.
    """
    from matplotlib.collections import EllipseCollection
    from matplotlib.figure import Figure
    from matplotlib.patches import Circle

    from drivengas.geometry import label
    from drivengas.plot import colour_disks, finish_frame_axes

    if ax is None:
        ax = Figure(figsize=(5.0, 3.8), layout="constrained").add_subplot()
    section = cut_section(frame, z)
    box = section.box
    values, value_label = section_values(frame, section, color)
    offsets, diameters, index = _section_disks(section)
    disks = EllipseCollection(
        diameters, diameters, np.zeros(len(diameters)), units="xy", offsets=offsets,
        offset_transform=ax.transData, linewidths=0.0, gid="gas",
    )  # fmt: skip
    colour_disks(disks, values, index, norm, cmap)
    ax.add_collection(disks)
    for i, cut in section.intruders:
        for sx in (-box.lx, 0.0, box.lx):
            for sy in (-box.ly, 0.0, box.ly):
                ax.add_patch(
                    Circle(
                        (cut.x + sx, cut.y + sy), cut.radius,
                        facecolor="0.55", edgecolor="k", linewidth=0.8, zorder=3,
                    )
                )  # fmt: skip
        ax.text(cut.x, cut.y, label(i), color="white", ha="center", va="center", zorder=4)
    ax.set_xlim(0, box.lx)
    ax.set_ylim(0, box.ly)
    return finish_frame_axes(ax, box, disks, values, value_label)


def figure_section(
    frame: xr.Dataset,
    z: float | None = None,
    color: str = "speed",
    norm: Any = None,
    title: str | None = None,
) -> Figure:
    """A 3D frame's section (:func:`plot_section`), titled with the state point and the plane."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.4, 5.6), layout="constrained")
    ax = plot_section(frame, ax=fig.add_subplot(), z=z, color=color, norm=norm)
    if title is None:
        title = section_title(frame, cut_section(frame, z))
    ax.set_title(title, fontsize="medium")
    return fig


def figure_frame(
    frame: xr.Dataset, color: str = "speed", norm: Any = None, z: float | None = None
) -> Figure:
    """A 2D frame (:func:`drivengas.plot.figure_snapshot`) or a 3D one's section at ``z``."""
    from drivengas.plot import figure_snapshot

    if is_3d(frame):
        return figure_section(frame, z=z, color=color, norm=norm)
    check_section_z(frame, z)
    return figure_snapshot(frame, color=color, norm=norm)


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
    z: float | None = None,
) -> Path:
    """Draw frame ``frame`` of ``trajectory`` to the image ``out`` (format from its extension).

    A 2D trajectory is drawn whole; a 3D one as its section by the plane at
    height ``z`` (:func:`figure_section`).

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
    z : float, optional
        Of a 3D trajectory: the height of the section's plane [R] in [0, Lz]
        (default Lz / 2); not for a 2D one.

    Raises
    ------
    RenderError
        If ``out`` has a format matplotlib does not write, or ``z`` is out of
        place (:func:`check_section_z`).
    """
    from drivengas.trajectory import read_trajectory

    out = Path(out)
    fmt = check_image_path(out)
    snapshot = _with_state_point(read_trajectory(trajectory, frames=frame), state)
    fig = figure_frame(snapshot, color=color, z=z)
    with atomic_output(out) as tmp:
        fig.savefig(tmp, format=fmt, dpi=snapshot_dpi(snapshot))
    return out


class _MovieFrames:
    """The movie's figure, drawn once; each frame redraws only the disks and the title.

    Everything else (axes, ticks, colour bar: most of the drawing time) is
    rendered once into a background that each frame starts from; the
    disks are moved and recoloured in place (and, in a 3D section, resized
    to each frame's cuts), then what lies above them (intruders, labels,
    box, scale bar) and the title are drawn again.
    """

    def __init__(self, first: xr.Dataset, color: str, norm: Any, z: float | None = None) -> None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.offsetbox import AnchoredOffsetbox
        from matplotlib.patches import Patch
        from matplotlib.text import Text

        self.color = color
        self.z = check_section_z(first, z)
        self.fig = figure_frame(first, color=color, norm=norm, z=z)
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

        if self.z is None:
            xy, _ = _gas(frame)
            offsets, index = _periodic_images(xy, _frame_box(frame), 0.5 * GAS_DIAMETER)
            values, _ = snapshot_values(frame, self.color)
            title = snapshot_title(frame)
        else:
            section = cut_section(frame, self.z)
            offsets, diameters, index = _section_disks(section)
            disks = cast("EllipseCollection", self.disks)  # plot_section's gas collection
            disks.set_widths(diameters)
            disks.set_heights(diameters)
            disks.set_angles(np.zeros(len(diameters)))
            values, _ = section_values(frame, section, self.color)
            title = section_title(frame, section)
        self.disks.set_offsets(offsets)
        if values is not None:
            self.disks.set_array(values[index])
        self.title.set_text(title)
        self.canvas.restore_region(self.background)
        self.ax.draw_artist(self.disks)
        for artist in self.above:
            self.ax.draw_artist(artist)
        self.ax.draw_artist(self.title)
        return np.asarray(self.canvas.buffer_rgba())[..., :3].copy()


def _frame_values(frame: xr.Dataset, color: str, z: float | None) -> np.ndarray | None:
    """The colour values of a 2D frame's disks or of a 3D frame's cut spheres."""
    from drivengas.plot import snapshot_values

    if is_3d(frame):
        return section_values(frame, cut_section(frame, z), color)[0]
    return snapshot_values(frame, color)[0]


def movie_norm(
    reader: Any, color: str, state: Mapping[str, float] | None = None, z: float | None = None
) -> Any:
    """One colour scale for every frame, from :data:`NORM_SAMPLE_FRAMES` frames spread evenly.

    Of a 3D trajectory, from the spheres that the plane at height ``z`` cuts.
    """
    from drivengas.plot import snapshot_norm

    if color == "none":
        return None
    n = len(reader)
    spread = max(NORM_SAMPLE_FRAMES - 1, 1)
    picks = sorted({round(i * (n - 1) / spread) for i in range(NORM_SAMPLE_FRAMES)})
    samples = [_frame_values(_with_state_point(reader.read(i), state), color, z) for i in picks]
    return snapshot_norm([s for s in samples if s is not None])


def render_movie(
    trajectory: str | os.PathLike[str],
    out: str | os.PathLike[str],
    fps: float = 20.0,
    color: str = "speed",
    state: Mapping[str, float] | None = None,
    progress: Callable[[int, int], None] | None = None,
    z: float | None = None,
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
    z : float, optional
        Of a 3D trajectory: the height of the section's plane [R] in [0, Lz]
        (default Lz / 2), the same in every frame; not for a 2D one.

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
    with TrajectoryReader(trajectory) as reader:
        check_section_z(reader.read(0), z)  # before a temporary file exists
    with TrajectoryReader(trajectory) as reader, atomic_output(out) as tmp:
        total = len(reader)
        norm = movie_norm(reader, color, state, z)
        painter = _MovieFrames(_with_state_point(reader.read(0), state), color, norm, z)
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
