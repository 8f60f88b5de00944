"""Trajectories in GSD (HOOMD schema), which OVITO, freud, MDAnalysis and HOOMD read as they are.

Contract: a :class:`TrajectoryWriter` appends one frame per :meth:`~TrajectoryWriter.write_frame`
(or per due :meth:`~TrajectoryWriter.sample` of a run) to ``DIR/trajectory.gsd`` and
flushes it, so that the trajectory is never held in memory and a frame on disk is
complete or absent; :meth:`~TrajectoryWriter.state` / :meth:`~TrajectoryWriter.from_state`
let a resumed run continue the file with each frame exactly once;
:func:`read_trajectory` returns the complete frames as an xarray Dataset.

What a frame holds (HOOMD schema 1.4, single precision, as every reader expects):

``configuration/box``
    ``[Lx, Ly, 0, 0, 0, 0]`` [R] and ``configuration/dimensions`` = 2 for a
    box of disks (HOOMD's 2D box has Lz = 0); ``[Lx, Ly, Lz, 0, 0, 0]`` and
    ``configuration/dimensions`` = 3 for a box of spheres.
``configuration/step``
    Gas-gas collisions since the start of the run (equilibration included).
``particles/N``, ``particles/typeid``, ``particles/types``
    The N gas disks (or spheres) first (type ``gas``, in the engine's
    original particle order), then the K intruders in the order of the
    configuration, each a particle of an intruder type (below), so that a
    viewer shows them.
``particles/position``
    (N + K, 3) [R] in the box frame GSD expects, centred at the origin:
    x_gsd = x - Lx / 2 with drivengas's x in [0, Lx), so x_gsd in
    [-Lx/2, Lx/2) (y alike, and z in a 3D box; z = 0 in a 2D one).  Single
    precision: about 1e-5 R in a box of 200 R.
``particles/velocity``
    (N + K, 3) [R / (R sqrt(m/E))] = [sqrt(E/m)], z = 0 in a 2D box;
    intruders 0.
``particles/diameter``
    2R = 2 for the gas, 2 radius for a disk or sphere intruder, 2a for an
    ellipse (the circle around it, for a viewer that ignores shapes) [R].
``particles/orientation``
    Quaternion (w, x, y, z) = (cos theta/2, 0, 0, sin theta/2) of a rotation
    by theta about z: an ellipse's major axis is at theta from x (written
    only when there are ellipses; 1, 0, 0, 0 elsewhere, and spheres need none).
``particles/type_shapes``
    One shape per type (GSD's shape specification): ``Sphere`` of diameter
    2R for the gas and 2 radius for disk and sphere intruders (a circle in
    a 2D box), ``Ellipsoid`` with a, b the ellipse's semi-axes along its own
    x and y and c = b (the axis out of the plane, which a 2D view does not
    show).
``log/drivengas/time``
    Simulated time [R sqrt(m/E)], E the energy unit of ``system.temperature``.
``log/drivengas/collisions``
    The same count as ``configuration/step``, as a logged quantity.
``log/drivengas/temperature``
    Kinetic temperature of the gas, m <|v - <v>|^2> / d [E] in d = 2 or 3 dimensions.
``log/drivengas/<name>``
    In the first frame only (readers carry it to every frame): the state
    point the writer was given (``metadata``), such as ``phi_gas``,
    ``alpha`` and ``t_mf``.

Intruder types: one per shape, ``disk_intruder``, ``ellipse_intruder`` and
``sphere_intruder``, as long as all intruders of a shape have the same size;
a type has one shape, so when they differ each size is its own type, named
with its size (``disk_intruder_r10``, ``disk_intruder_r5``,
``ellipse_intruder_a10_b5``, ``sphere_intruder_r4``).

Units: lengths in R, times in R sqrt(m/E), velocities in sqrt(E/m),
temperatures in E, with E the energy unit of ``system.temperature``.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

import numpy as np
import xarray as xr

from drivengas.analysis.velocity import peculiar_temperature
from drivengas.geometry import AnyIntruder, Box, Disk, Ellipse, Intruder, Sphere

TRAJECTORY_NAME: Final = "trajectory.gsd"
"""The trajectory's file name in a run directory."""

GAS_TYPE: Final = "gas"
"""The particle type of the gas disks or spheres (type id 0)."""

GAS_DIAMETER: Final = 2.0
"""Diameter of a gas disk or sphere, 2R [R]."""

SCHEMA: Final = "hoomd"
SCHEMA_VERSION: Final = (1, 4)
"""HOOMD schema 1.4: single precision, read by gsd >= 3, OVITO, freud and MDAnalysis."""

LOG_PREFIX: Final = "log/drivengas/"
LOG_TIME: Final = LOG_PREFIX + "time"
LOG_COLLISIONS: Final = LOG_PREFIX + "collisions"
LOG_TEMPERATURE: Final = LOG_PREFIX + "temperature"

FRAME_CHUNKS: Final = (
    "configuration/step",
    "particles/position",
    "particles/velocity",
    LOG_TIME,
    LOG_COLLISIONS,
    LOG_TEMPERATURE,
)
"""Chunks written in every frame: a frame is complete when it holds them all.

A HOOMD reader fills a chunk missing from a frame with frame 0's, so a frame
whose index was cut short would show frame 0's positions without a word;
:func:`complete_frames` counts only frames that hold all of these.
"""

FIRST_FRAME_CHUNKS: Final = (
    "configuration/box",
    "configuration/dimensions",
    "particles/N",
    "particles/types",
    "particles/typeid",
    "particles/diameter",
    "particles/type_shapes",
)
"""Chunks written in a file's first frame only (readers carry them to every frame)."""


FLUSH_SECONDS: Final = 5.0
"""Default wall time [s] between flushes of a :class:`TrajectoryWriter`."""

_clock = time.monotonic  # the flushes' wall clock


class TrajectoryError(ValueError):
    """A trajectory file that cannot be read or continued; the message says why and what to do."""


# -- the particles: gas, then intruders ------------------------------------------------


def _size_text(value: float) -> str:
    return f"{value:g}"


def _intruder_key(body: AnyIntruder) -> tuple[str, tuple[float, ...]]:
    if isinstance(body, Disk | Sphere):
        return body.shape, (float(body.radius),)
    if isinstance(body, Ellipse):
        return "ellipse", (float(body.a), float(body.b))
    raise TypeError(f"intruder is a {type(body).__name__}, not a Disk, Ellipse or Sphere")


def _shape_of(kind: str, size: tuple[float, ...]) -> dict[str, Any]:
    if kind in ("disk", "sphere"):
        return {"type": "Sphere", "diameter": 2.0 * size[0]}
    a, b = size
    return {"type": "Ellipsoid", "a": a, "b": b, "c": b}


def intruder_types(intruders: Sequence[AnyIntruder]) -> tuple[list[str], list[int], list[dict]]:
    """Type names, each intruder's type index and the types' shapes (module docstring).

    Returns
    -------
    names : list of str
        Intruder type names in order of first appearance.
    index : list of int
        For each intruder, the index of its type in ``names``.
    shapes : list of dict
        GSD shape specification of each type.
    """
    keys = [_intruder_key(body) for body in intruders]
    distinct = list(dict.fromkeys(keys))
    sizes_per_kind: dict[str, set[tuple[float, ...]]] = {}
    for kind, size in distinct:
        sizes_per_kind.setdefault(kind, set()).add(size)
    names = []
    for kind, size in distinct:
        name = f"{kind}_intruder"
        if len(sizes_per_kind[kind]) > 1:
            letters = ("a", "b") if kind == "ellipse" else ("r",)
            parts = (f"{c}{_size_text(s)}" for c, s in zip(letters, size, strict=True))
            name += "_" + "_".join(parts)
        names.append(name)
    return names, [distinct.index(key) for key in keys], [_shape_of(*key) for key in distinct]


def to_gsd_frame(xy: np.ndarray, box: Sequence[float]) -> np.ndarray:
    """Positions [R] in [0, L) (drivengas's frame) -> (n, 3) float32 in [-L/2, L/2).

    ``box`` is (Lx, Ly) with (n, 2) positions (then z = 0) or (Lx, Ly, Lz)
    with (n, 3) positions.  The shift is made in double precision; a value
    that single precision rounds up to +L/2 is wrapped to -L/2, so that
    every coordinate lies in the half-open box.
    """
    sides = np.array(box, dtype=float)
    d = len(sides)
    xy = np.asarray(xy, dtype=float).reshape(-1, d)
    if xy.size and (xy.min() < 0.0 or np.any(xy.max(axis=0) >= sides)):
        xy = np.mod(xy, sides)  # only when needed: a run's positions are wrapped already
    out = np.zeros((len(xy), 3), dtype=np.float32)
    out[:, :d] = xy - 0.5 * sides
    for axis, side in enumerate(sides):
        column = out[:, axis]
        column[column >= np.float32(0.5 * side)] -= np.float32(side)
    return out


def from_gsd_frame(position: np.ndarray, box: Sequence[float]) -> np.ndarray:
    """Inverse of :func:`to_gsd_frame`: (n, d) float64 positions in [0, L) [R], d = len(box)."""
    sides = np.array(box, dtype=float)
    xy = np.asarray(position, dtype=float)[:, : len(sides)] + 0.5 * sides
    return np.mod(xy, sides)


@dataclass(frozen=True)
class _Layout:
    """What stays fixed through a trajectory: box, intruders, types, shapes, sizes."""

    box: tuple[float, ...]
    intruders: tuple[AnyIntruder, ...]
    types: tuple[str, ...]
    intruder_typeid: np.ndarray
    type_shapes: tuple[dict, ...]

    @classmethod
    def of(cls, box: Box | Sequence[float], intruders: Iterable[AnyIntruder]) -> _Layout:
        sides = tuple(map(float, box.sides if isinstance(box, Box) else box))
        if len(sides) not in (2, 3) or not all(math.isfinite(s) and s > 0 for s in sides):
            raise ValueError(
                f"box = {box!r} must be a Box, (Lx, Ly) or (Lx, Ly, Lz), sides > 0 [R]"
            )
        bodies = tuple(intruders)
        allowed = Sphere if len(sides) == 3 else Disk | Ellipse
        for i, body in enumerate(bodies):
            if not isinstance(body, allowed):
                raise ValueError(
                    f"intruder {i} is a {type(body).__name__}: a {len(sides)}D box holds "
                    f"{'spheres' if len(sides) == 3 else 'disks and ellipses'}"
                )
        names, index, shapes = intruder_types(bodies)
        return cls(
            box=sides,
            intruders=bodies,
            types=(GAS_TYPE, *names),
            intruder_typeid=np.array(index, dtype=np.uint32) + 1,
            type_shapes=({"type": "Sphere", "diameter": GAS_DIAMETER}, *shapes),
        )

    @property
    def dimensions(self) -> int:
        """2 (disks) or 3 (spheres)."""
        return len(self.box)

    @property
    def has_ellipses(self) -> bool:
        return any(isinstance(b, Ellipse) for b in self.intruders)

    def first_frame_chunks(self, n_gas: int) -> dict[str, np.ndarray]:
        """Chunks of a file's first frame beside :data:`FRAME_CHUNKS`."""
        k = len(self.intruders)
        diameter = np.full(n_gas + k, GAS_DIAMETER, dtype=np.float32)
        for i, body in enumerate(self.intruders):
            diameter[n_gas + i] = 2.0 * (body.a if isinstance(body, Ellipse) else body.radius)
        box = [*self.box, 0.0][:3]  # HOOMD's 2D box has Lz = 0
        chunks: dict[str, np.ndarray] = {
            "configuration/box": np.array([*box, 0, 0, 0], dtype=np.float32),
            "configuration/dimensions": np.array([self.dimensions], dtype=np.uint8),
            "particles/N": np.array([n_gas + k], dtype=np.uint32),
            "particles/types": _strings(self.types),
            "particles/typeid": np.concatenate(
                [np.zeros(n_gas, dtype=np.uint32), self.intruder_typeid]
            ),
            "particles/diameter": diameter,
            "particles/type_shapes": _strings([json.dumps(s) for s in self.type_shapes]),
        }
        if self.has_ellipses:
            q = np.zeros((n_gas + k, 4), dtype=np.float32)
            q[:, 0] = 1.0
            for i, body in enumerate(self.intruders):
                if isinstance(body, Ellipse):
                    q[n_gas + i] = (math.cos(body.theta / 2), 0.0, 0.0, math.sin(body.theta / 2))
            chunks["particles/orientation"] = q
        return chunks

    def intruder_positions(self) -> np.ndarray:
        d = self.dimensions
        return np.array(
            [(b.x, b.y, b.z) if isinstance(b, Sphere) else (b.x, b.y) for b in self.intruders],
            dtype=float,
        ).reshape(-1, d)


def _strings(values: Sequence[str]) -> np.ndarray:
    """Strings as GSD stores them: an (n, width) int8 array, zero-padded (HOOMD schema)."""
    width = max(len(v.encode()) for v in values) + 1
    return (
        np.array([v.encode() for v in values], dtype=(bytes, width))
        .view(np.int8)
        .reshape(len(values), width)
    )


def _decode_strings(chunk: np.ndarray) -> list[str]:
    raw = np.ascontiguousarray(chunk).view(dtype=(bytes, chunk.shape[1])).reshape(chunk.shape[0])
    return [s.decode() for s in raw]


# -- files -----------------------------------------------------------------------------


def _application() -> str:
    from drivengas import __version__

    return f"drivengas {__version__}"


def _open(path: Path, mode: str, hint: str = "; move it away to start a new one") -> Any:
    """The GSD file at ``path`` opened in ``mode``; ``hint`` ends the message if it is not one."""
    import gsd.fl

    try:
        return gsd.fl.open(
            name=str(path),
            mode=mode,
            application=_application(),
            schema=SCHEMA,
            schema_version=list(SCHEMA_VERSION),
        )
    except FileNotFoundError:
        raise
    except (RuntimeError, OSError, ValueError) as err:
        raise TrajectoryError(f"{str(path)!r} is not a readable GSD file ({err}){hint}") from None


def complete_frames(handle: Any) -> int:
    """Frames of an open GSD file that hold every chunk they should (:data:`FRAME_CHUNKS`).

    Counted from the start: frames past the first incomplete one do not count.
    With gsd's order of writing (the data, an fsync, then the frame's index
    entries, then an fsync) a killed writer leaves every flushed frame
    complete and the frame it was writing absent; an index cut short by a
    failing disk or power is what this guards against.
    """
    n = int(handle.nframes)
    if n == 0 or not all(handle.chunk_exists(frame=0, name=c) for c in FIRST_FRAME_CHUNKS):
        return 0
    for i in range(n):
        if not all(handle.chunk_exists(frame=i, name=c) for c in FRAME_CHUNKS):
            return i
    return n


def _copy_frames(source: Any, target: Any, frames: int) -> None:
    names = source.find_matching_chunk_names("")
    for i in range(frames):
        for name in names:
            if source.chunk_exists(frame=i, name=name):
                target.write_chunk(name, source.read_chunk(frame=i, name=name))
        target.end_frame()
        target.flush()  # one frame at a time in memory


def truncate_frames(path: str | os.PathLike[str], frames: int) -> None:
    """Keep the first ``frames`` frames of the GSD file at ``path``, atomically.

    GSD appends only, so the kept frames are copied chunk by chunk (one frame
    in memory at a time) to a temporary file beside it, which then replaces it.
    """
    path = Path(path)
    fd, name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    tmp = Path(name)
    try:
        with _open(path, "r") as source, _open(tmp, "w") as target:
            _copy_frames(source, target, frames)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def _create_empty(path: Path) -> None:
    """A GSD file with no frames at ``path``, made beside it and renamed (never half a header)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    tmp = Path(name)
    try:
        _open(tmp, "w").close()
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


# -- the writer -------------------------------------------------------------------------


class TrajectoryWriter:
    """Append frames of a simulation to a GSD file (HOOMD schema; module docstring).

    Usable from any Python loop through :meth:`write_frame`, and shaped as a
    run's observable (:mod:`drivengas.md.observables`): :attr:`every`,
    :attr:`phase`, :meth:`prepare`, :meth:`due`, :meth:`sample`, :meth:`state`
    and :meth:`from_state`, so that the run loop drives it like the others.

    Parameters
    ----------
    path : path-like
        The GSD file, or an existing directory (then ``DIR/trajectory.gsd``).
    box : Box, (float, float) or (float, float, float)
        The periodic box, sides (Lx, Ly) of a box of disks or (Lx, Ly, Lz)
        of a box of spheres [R].
    intruders : sequence of Disk or Ellipse, or of Sphere
        The fixed intruders (:mod:`drivengas.geometry`), positions in [0, L) [R].
    every : int
        Sampling period as an observable [steps of the run]; 0: never.
    phase : {"measurement", "all"}
        As an observable: frames after measured steps only, or equilibration too.
    metadata : mapping of str to float, optional
        The state point, written once in the first frame as
        ``log/drivengas/<name>`` (float64): ``phi_gas``, ``alpha``, ``t_mf`` [E]
        ... (:meth:`prepare` fills it from the run when none is given).
    flush_seconds : float
        Flush (make the frames written so far complete on disk) at the first
        frame and then at the first frame at least this much wall time [s]
        after the last flush; 0: after every frame.  :meth:`state` and
        :meth:`close` always flush.

    Notes
    -----
    The file is opened at the first frame.  A writer that did not go
    through :meth:`from_state` starts a new file there, replacing any file at
    ``path``; one that did continues it.

    Frames go to the file as they come: gsd keeps at most its 1 MiB write
    buffer of data in memory (larger chunks go straight to the file) and 32
    bytes of index per chunk until the next flush, never the trajectory.
    A flush writes the frames' data, syncs it, then their index entries and
    syncs again, so after a kill the file holds every frame flushed before
    it, each complete, and nothing of later ones: a frame is complete or
    absent.  The two fsyncs are most of a small frame's cost (1-10 ms here,
    with the disk's load), hence a flush every :data:`FLUSH_SECONDS` rather
    than every frame: a kill loses the frames written since the last flush,
    and a resumed run writes every frame after its checkpoint again anyway.

    Examples
    --------
    >>> from drivengas.md.simulation import Simulation
    >>> sim = Simulation(40.0, 200, alpha=0.8, noise=1.0)
    >>> with TrajectoryWriter("trajectory.gsd", sim.box, sim.intruders) as out:
    ...     for _ in range(10):
    ...         _ = sim.run(collisions=1000)
    ...         out.write_frame(sim)
    """

    name = "trajectory"
    """Name as an observable (namespaces its checkpoint state)."""
    quantities: tuple = ()

    def __init__(
        self,
        path: str | os.PathLike[str],
        box: Box | Sequence[float],
        intruders: Iterable[AnyIntruder] = (),
        *,
        every: int = 1,
        phase: str = "measurement",
        metadata: Mapping[str, float] | None = None,
        flush_seconds: float = FLUSH_SECONDS,
    ) -> None:
        path = Path(path)
        self.path = path / TRAJECTORY_NAME if path.is_dir() else path
        self.layout = _Layout.of(box, intruders)
        if int(every) < 0:
            raise ValueError(f"every = {every} must be >= 0 (steps; 0: never)")
        if phase not in ("measurement", "all"):
            raise ValueError(f"phase = {phase!r} must be 'measurement' or 'all'")
        flush_seconds = float(flush_seconds)
        if not flush_seconds >= 0:
            raise ValueError(f"flush_seconds = {flush_seconds} must be >= 0 [s]")
        self.every = int(every)
        self.phase = phase
        self.metadata = dict(metadata) if metadata is not None else None
        self.flush_seconds = flush_seconds
        self._last_flush = -math.inf
        self._file: Any = None
        self._n_gas: int | None = None
        self._frames = 0
        self._unflushed = 0
        self._resume_frames: int | None = None

    @classmethod
    def for_config(cls, config: Any, directory: str | os.PathLike[str]) -> TrajectoryWriter:
        """The writer of a run of ``config`` (:class:`~drivengas.config.Config`) in ``directory``.

        One frame every ``run.snapshot_every`` collisions per particle, rounded
        to whole steps of ``run.sample_every`` (:func:`snapshot_steps`); the
        state point written with the first frame is the run's (phi_gas,
        alpha, alpha_wall, t_mf [E], seed).
        """
        from drivengas.md.runner import phi_gas, t_mf_of

        box, shapes = config.geometry()
        metadata = {
            "phi_gas": float(phi_gas(config)),
            "alpha": float(config.alpha),
            "alpha_wall": float(config.alpha_wall),
            "t_mf": float(t_mf_of(config)),
            "seed": float(config.seed),
        }
        return cls(
            Path(directory) / TRAJECTORY_NAME,
            box,
            shapes,
            every=snapshot_steps(config),
            metadata=metadata,
        )

    # -- the observable's shape ---------------------------------------------------
    def prepare(self, context: Any) -> None:
        """Take the state point (phi_gas, alpha, alpha_wall, t_mf, seed) from a run's context."""
        self.context = context
        if self.metadata is None:
            config = context.config
            self.metadata = {
                "phi_gas": float(context.phi_gas),
                "alpha": float(config.alpha),
                "alpha_wall": float(config.alpha_wall),
                "t_mf": float(context.t_mf),
                "seed": float(config.seed),
            }

    def due(self, step: Any) -> bool:
        """Whether a frame is due after ``step`` (as :meth:`Observable.due`)."""
        if self.every <= 0 or not (self.phase == "all" or step.measuring):
            return False
        return step.index % self.every == 0

    def sample(self, sim: Any, step: Any) -> None:
        """Write the frame after ``step`` (its shared positions and velocities, if it has them)."""
        positions = getattr(step, "positions", None)
        velocities = getattr(step, "velocities", None)
        if positions is None or velocities is None:
            self.write_frame(sim, time=getattr(step, "time", None))
            return
        self.write_frame(
            (positions, velocities),
            time=float(getattr(step, "time", sim.time)),
            collisions=_collisions_of(sim),
        )

    def state(self) -> dict[str, int]:
        """``{"frames_written": n}``, flushed first: a checkpoint counts flushed frames only."""
        self.flush()
        return {"frames_written": self._frames}

    def from_state(self, state: Mapping[str, Any]) -> TrajectoryWriter:
        """Continue the file at :attr:`path` after its first ``state["frames_written"]`` frames.

        Frames written after the checkpoint (the run went on before it was
        killed) are dropped (:func:`truncate_frames`), so that the resumed
        run writes each frame exactly once.

        Raises
        ------
        TrajectoryError
            If the file holds fewer complete frames than the checkpoint
            counts, or holds a different box, particle number or types.
        """
        frames = int(np.asarray(state["frames_written"]))
        if frames < 0:
            raise TrajectoryError(f"trajectory.frames_written = {frames} must be >= 0")
        self.close()
        self._resume_frames = frames
        self._frames = frames
        self._open_for_resume()
        return self

    def to_dataset(self) -> xr.Dataset:
        """Nothing: the frames are in the GSD file, not in ``result.nc``."""
        return xr.Dataset()

    def summary(self) -> dict[str, Any]:
        """Nothing: the frame count is in :meth:`state`."""
        return {}

    # -- plain API -----------------------------------------------------------------
    @property
    def frames_written(self) -> int:
        """Frames in the file, those not flushed yet included."""
        return self._frames

    def write_frame(
        self,
        source: Any,
        time: float | None = None,
        collisions: int | None = None,
    ) -> None:
        """Append one frame: the gas of ``source`` and the intruders.

        Parameters
        ----------
        source : Simulation or (positions, velocities)
            A :class:`~drivengas.md.simulation.Simulation` (or anything with
            ``positions()`` and ``velocities()``), or two (N, d) arrays, d the
            box's dimensions: positions [R] (any periodic image; wrapped) and
            velocities [sqrt(E/m)].
        time : float, optional
            Simulated time [R sqrt(m/E)]; default ``source.time``.
        collisions : int, optional
            Gas-gas collisions since the start; default the simulation's count.
        """
        if isinstance(source, tuple | list):
            positions, velocities = (np.asarray(a, dtype=float) for a in source)
            if time is None or collisions is None:
                raise ValueError("write_frame with arrays needs time= and collisions=")
        else:
            positions, velocities = source.positions(), source.velocities()
            time = float(source.time) if time is None else time
            collisions = _collisions_of(source) if collisions is None else collisions
        n, d = positions.shape[0], self.layout.dimensions
        if positions.shape != (n, d) or velocities.shape != (n, d):
            raise ValueError(
                f"positions and velocities must both be (N, {d}) in a {d}D box, got "
                f"{positions.shape} and {velocities.shape}"
            )
        handle = self._handle(n)
        chunks: dict[str, np.ndarray] = {}
        if self._frames == 0:
            chunks.update(self.layout.first_frame_chunks(n))
        k = len(self.layout.intruders)
        xy = np.concatenate([positions, self.layout.intruder_positions()]) if k else positions
        v = np.zeros((n + k, 3), dtype=np.float32)
        v[:n, :d] = velocities
        chunks["configuration/step"] = np.array([int(collisions)], dtype=np.uint64)
        chunks["particles/position"] = to_gsd_frame(xy, self.layout.box)
        chunks["particles/velocity"] = v
        chunks[LOG_TIME] = np.array([float(time)], dtype=np.float64)
        chunks[LOG_COLLISIONS] = np.array([int(collisions)], dtype=np.int64)
        chunks[LOG_TEMPERATURE] = np.array([peculiar_temperature(velocities)])
        if self._frames == 0:
            for key, value in (self.metadata or {}).items():
                chunks[LOG_PREFIX + key] = np.array([float(value)], dtype=np.float64)
        for name, data in chunks.items():
            handle.write_chunk(name, data)
        handle.end_frame()
        self._frames += 1
        self._unflushed += 1
        if _clock() - self._last_flush >= self.flush_seconds:
            self.flush()

    def flush(self) -> None:
        """Make every written frame complete on disk (gsd's flush: data, fsync, index, fsync)."""
        if self._file is not None and self._unflushed:
            self._file.flush()
            self._last_flush = _clock()
        self._unflushed = 0

    def close(self) -> None:
        """Flush and close the file (a later frame opens it again and appends)."""
        if self._file is not None:
            self.flush()
            self._file.close()
            self._file = None
            self._resume_frames = self._frames  # reopening continues, never restarts

    def __enter__(self) -> TrajectoryWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- internals -------------------------------------------------------------------
    def _handle(self, n_gas: int) -> Any:
        if self._file is None:
            if self._resume_frames is None:
                _create_empty(self.path)
                self._file = _open(self.path, "r+")
                self._n_gas = n_gas
            else:
                self._open_for_resume()
        if self._n_gas is None:
            self._n_gas = n_gas
        if n_gas != self._n_gas:
            gas = "disks" if self.layout.dimensions == 2 else "spheres"
            raise ValueError(f"the frame has {n_gas} gas {gas}, the trajectory {self._n_gas}")
        return self._file

    def _open_for_resume(self) -> None:
        frames = self._resume_frames
        assert frames is not None
        if not self.path.exists():
            if frames:
                raise TrajectoryError(
                    f"{str(self.path)!r} does not exist, and the checkpoint counts {frames} "
                    "frames written to it: put the file back, or start the run afresh"
                )
            _create_empty(self.path)
        try:
            handle = _open(self.path, "r")
        except TrajectoryError:
            if frames:
                raise
            _create_empty(self.path)  # nothing of it was counted: begin it again
            handle = _open(self.path, "r")
        self._n_gas = None
        with handle:
            complete, stored = complete_frames(handle), int(handle.nframes)
            if complete:
                self._check_layout(handle)
        if complete < frames:
            raise TrajectoryError(
                f"{str(self.path)!r} holds {complete} complete frames, and the checkpoint "
                f"counts {frames} written to it: the file was replaced or damaged; put the "
                "run's own file back, or start the run afresh"
            )
        if stored > frames:
            truncate_frames(self.path, frames)
        self._file = _open(self.path, "r+")

    def _check_layout(self, handle: Any) -> None:
        n_total = int(handle.read_chunk(frame=0, name="particles/N")[0])
        box = handle.read_chunk(frame=0, name="configuration/box")
        d = int(handle.read_chunk(frame=0, name="configuration/dimensions")[0])
        types = tuple(_decode_strings(handle.read_chunk(frame=0, name="particles/types")))
        self._n_gas = n_total - len(self.layout.intruders)
        same_box = d == self.layout.dimensions and np.allclose(box[:d], self.layout.box, rtol=1e-6)
        if not same_box or types != self.layout.types or self._n_gas < 0:
            raise TrajectoryError(
                f"{str(self.path)!r} is the trajectory of another system (box "
                f"{' x '.join(f'{s:g}' for s in box[:d])}, types {', '.join(types)}; "
                f"this run: {' x '.join(f'{s:g}' for s in self.layout.box)}, "
                f"{', '.join(self.layout.types)}): move it away"
            )


def _collisions_of(sim: Any) -> int:
    """Gas-gas collisions of ``sim`` since its start (the engine's counter)."""
    from drivengas.md._kernels import layout as k

    return int(sim.state.counters[k.C_PP])


def snapshot_steps(config: Any) -> int:
    """Steps of ``run.sample_every`` between frames: ``run.snapshot_every`` rounded (0: none)."""
    every = float(getattr(config, "snapshot_every", 0.0))
    if every <= 0:
        return 0
    return max(1, round(every / config.sample_every))


# -- reading --------------------------------------------------------------------------


def _frame_list(selection: Any, n: int) -> tuple[list[int], bool]:
    """File frame indices of ``selection`` (None, int, slice or sequence), and whether it is one."""
    if selection is None:
        return list(range(n)), False
    if isinstance(selection, slice):
        return list(range(n))[selection], False
    if isinstance(selection, int | np.integer):
        index = int(selection)
        if not -n <= index < n:
            raise IndexError(f"frame {index} is outside the trajectory's {n} frames")
        return [index % n], True
    indices = [int(i) for i in selection]
    for index in indices:
        if not -n <= index < n:
            raise IndexError(f"frame {index} is outside the trajectory's {n} frames")
    return [i % n for i in indices], False


def count_frames(path: str | os.PathLike[str]) -> int:
    """Complete frames in the trajectory at ``path`` (:func:`complete_frames`)."""
    with TrajectoryReader(path) as reader:
        return len(reader)


_ENERGY = "E, the energy unit of system.temperature"


class TrajectoryReader:
    """The complete frames of a drivengas trajectory, read one selection at a time.

    The file stays open between reads (a movie reads its frames one by one);
    use it as a context manager.  :func:`read_trajectory` is the one-call form.

    Parameters
    ----------
    path : path-like
        A ``trajectory.gsd``, or the run directory holding it.

    Raises
    ------
    TrajectoryError
        If the file is missing, unreadable, not written by drivengas, or holds
        no complete frame.
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        path = Path(path)
        self.path = path / TRAJECTORY_NAME if path.is_dir() else path
        if not self.path.exists():
            raise TrajectoryError(f"there is no trajectory at {str(self.path)!r}")
        self._handle = _open(self.path, "r", hint="")
        try:
            self._read_first_frame()
        except BaseException:
            self._handle.close()
            raise

    def _read_first_frame(self) -> None:
        handle = self._handle
        if handle.schema != SCHEMA or not str(handle.application).startswith("drivengas"):
            raise TrajectoryError(
                f"{str(self.path)!r} was not written by drivengas (application "
                f"{handle.application!r}); open it with gsd.hoomd.open"
            )
        self._n = complete_frames(handle)
        if self._n == 0:
            raise TrajectoryError(f"{str(self.path)!r} holds no complete frame")
        first = {name: handle.read_chunk(frame=0, name=name) for name in FIRST_FRAME_CHUNKS}
        self._types = _decode_strings(first["particles/types"])
        self._typeid = first["particles/typeid"].astype(np.int64)
        self._diameter = first["particles/diameter"].astype(np.float32)
        self._shapes = [json.loads(s) for s in _decode_strings(first["particles/type_shapes"])]
        self._dimensions = int(first["configuration/dimensions"][0])
        if self._dimensions not in (2, 3):
            raise TrajectoryError(
                f"{str(self.path)!r} has configuration/dimensions = {self._dimensions}, not 2 or 3"
            )
        self._box = [float(s) for s in first["configuration/box"][: self._dimensions]]
        self._orientation = (
            handle.read_chunk(frame=0, name="particles/orientation")
            if handle.chunk_exists(frame=0, name="particles/orientation")
            else None
        )
        self._state_point = {
            name[len(LOG_PREFIX) :]: float(handle.read_chunk(frame=0, name=name)[0])
            for name in handle.find_matching_chunk_names(LOG_PREFIX)
            if name not in (LOG_TIME, LOG_COLLISIONS, LOG_TEMPERATURE)
        }
        self._stored = int(handle.nframes)

    def __len__(self) -> int:
        return self._n

    def __enter__(self) -> TrajectoryReader:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Close the file."""
        self._handle.close()

    def read(self, frames: int | slice | Sequence[int] | None = None) -> xr.Dataset:
        """The selected frames (as :func:`read_trajectory`)."""
        indices, single = _frame_list(frames, self._n)
        handle = self._handle
        n_total = len(self._typeid)
        position = np.empty((len(indices), n_total, 3), dtype=np.float32)
        velocity = np.empty((len(indices), n_total, 3), dtype=np.float32)
        time_ = np.empty(len(indices))
        collisions = np.empty(len(indices), dtype=np.int64)
        temperature = np.empty(len(indices))
        for j, i in enumerate(indices):
            position[j] = handle.read_chunk(frame=i, name="particles/position")
            velocity[j] = handle.read_chunk(frame=i, name="particles/velocity")
            time_[j] = handle.read_chunk(frame=i, name=LOG_TIME)[0]
            collisions[j] = handle.read_chunk(frame=i, name=LOG_COLLISIONS)[0]
            temperature[j] = handle.read_chunk(frame=i, name=LOG_TEMPERATURE)[0]
        data_vars: dict[str, Any] = {
            "position": (
                ("frame", "particle", "xyz"),
                position,
                {"units": "R", "long_name": "position, box centred at the origin"},
            ),
            "velocity": (
                ("frame", "particle", "xyz"),
                velocity,
                {"units": "sqrt(E/m)", "long_name": f"velocity; {_ENERGY}"},
            ),
            "typeid": (
                ("particle",),
                self._typeid,
                {"units": "1", "long_name": "index into attrs types"},
            ),
            "diameter": (
                ("particle",),
                self._diameter,
                {"units": "R", "long_name": "diameter (ellipses: 2a)"},
            ),
            "temperature": (
                ("frame",),
                temperature,
                {"units": "E", "long_name": f"kinetic temperature of the gas; {_ENERGY}"},
            ),
        }
        if self._orientation is not None:
            data_vars["orientation"] = (
                ("particle", "quaternion"),
                self._orientation,
                {"units": "1", "long_name": "orientation quaternion (w, x, y, z) about z"},
            )
        coords = {
            "frame": ("frame", np.array(indices, dtype=np.int64), {"long_name": "frame in file"}),
            "particle": np.arange(n_total),
            "xyz": ["x", "y", "z"],
            "time": (
                ("frame",),
                time_,
                {"units": "R sqrt(m/E)", "long_name": f"simulated time; {_ENERGY}"},
            ),
            "collisions": (
                ("frame",),
                collisions,
                {"units": "1", "long_name": "gas-gas collisions since the start"},
            ),
            "type": (("particle",), np.array([self._types[t] for t in self._typeid])),
        }
        attrs = {
            "box": np.array(self._box),
            "dimensions": self._dimensions,
            "types": list(self._types),
            "type_shapes": json.dumps(self._shapes),
            "n_gas": int(np.sum(self._typeid == 0)),
            "frames_incomplete": self._stored - self._n,
            **self._state_point,
        }
        ds = xr.Dataset(data_vars, coords=coords, attrs=attrs)
        return ds.isel(frame=0) if single else ds


def read_trajectory(
    path: str | os.PathLike[str], frames: int | slice | Sequence[int] | None = None
) -> xr.Dataset:
    """The complete frames of a trajectory as an xarray Dataset (module docstring for the file).

    Parameters
    ----------
    path : path-like
        A ``trajectory.gsd``, or the run directory holding it.
    frames : int, slice or sequence of int, optional
        Which frames to read (default all; negative counts from the end).
        An int reads one frame and drops the ``frame`` dimension, as
        ``Dataset.isel`` does.  Only the selected frames are read: for a
        large trajectory, select (or read frame by frame with
        :class:`TrajectoryReader`).

    Returns
    -------
    xarray.Dataset
        Dimensions ``frame``, ``particle`` (gas disks or spheres first, then
        intruders) and ``xyz``; variables ``position`` [R] (centred box
        frame, x in [-Lx/2, Lx/2); z = 0 in a 2D box), ``velocity``
        [sqrt(E/m)], ``typeid``, ``diameter`` [R], ``orientation``
        (quaternion, when there are ellipses) and the per-frame
        ``temperature`` [E]; coordinates ``time`` [R sqrt(m/E)],
        ``collisions``, ``type`` (each particle's type name); attributes
        ``box`` = [Lx, Ly] or, in 3D, [Lx, Ly, Lz] [R], ``dimensions`` (2
        or 3, the file's ``configuration/dimensions``), ``types``, ``type_shapes``
        (JSON), ``n_gas``, ``frames_incomplete`` (frames in the file past
        the complete ones, which are not read) and the state point's
        ``log/drivengas/`` values (``phi_gas``, ``alpha``, ``t_mf`` [E], ...).

    Raises
    ------
    TrajectoryError
        If the file is missing, unreadable, not written by drivengas, or
        holds no complete frame.
    IndexError
        If a selected frame is out of range.
    """
    with TrajectoryReader(path) as reader:
        return reader.read(frames)


def _intruder_rows(frame: xr.Dataset) -> tuple[np.ndarray, np.ndarray, list[dict]]:
    """The intruders' rows, their centres in [0, L) [R] and the types' shapes."""
    box = [float(s) for s in frame.attrs["box"]]
    rows = np.flatnonzero(frame["typeid"].values != 0)
    centres = from_gsd_frame(frame["position"].values[rows], box)
    return rows, centres, json.loads(frame.attrs["type_shapes"])


def spheres_of(frame: xr.Dataset) -> list[Sphere]:
    """The intruders of a 3D trajectory frame as :class:`~drivengas.geometry.Sphere`, in [0, L).

    Raises
    ------
    TrajectoryError
        If the frame is two-dimensional (:func:`intruders_of`).
    """
    if int(frame.attrs["dimensions"]) != 3:
        raise TrajectoryError("a 2D frame's intruders are disks and ellipses: intruders_of(frame)")
    rows, centres, shapes = _intruder_rows(frame)
    typeid = frame["typeid"].values
    return [
        Sphere(float(x), float(y), float(z), 0.5 * float(shapes[int(typeid[row])]["diameter"]))
        for row, (x, y, z) in zip(rows, centres, strict=True)
    ]


def intruders_of(frame: xr.Dataset) -> list[Intruder]:
    """The intruders of a 2D trajectory frame as :mod:`drivengas.geometry` shapes, in [0, L).

    Raises
    ------
    TrajectoryError
        If the frame is three-dimensional (:func:`spheres_of`).
    """
    if int(frame.attrs.get("dimensions", 2)) != 2:
        raise TrajectoryError("a 3D frame's intruders are spheres: spheres_of(frame)")
    rows, centres, shapes = _intruder_rows(frame)
    typeid = frame["typeid"].values
    out: list[Intruder] = []
    for row, (x, y) in zip(rows, centres, strict=True):
        shape = shapes[int(typeid[row])]
        if shape.get("type") == "Ellipsoid":
            w, _, _, z = (float(c) for c in frame["orientation"].values[row])
            theta = 2.0 * math.atan2(z, w)
            out.append(Ellipse(float(x), float(y), float(shape["a"]), float(shape["b"]), theta))
        else:
            out.append(Disk(float(x), float(y), 0.5 * float(shape["diameter"])))
    return out


def _register_as_observable() -> None:
    # The writer has the observables' protocol without their base class (it is
    # usable on its own, from any loop); the run loop accepts it as one.
    from drivengas.md.observables.base import Observable

    Observable.register(TrajectoryWriter)


_register_as_observable()
