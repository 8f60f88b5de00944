"""The complete state of a run: plain numpy arrays plus one random-number generator.

Contract: a :class:`State` holds everything the event loop reads or writes,
so that ``State.from_arrays(state.to_arrays())`` continues the run bit for bit
(a checkpoint is that dictionary written to disk).  Positions and velocities
are read through :meth:`State.positions` / :meth:`State.velocities`, which
bring the delayed per-particle states to the current time without touching
the state.

Reduced units: lengths in R, masses in m, so the particle radius and mass
are 1 and the diameter sigma = 2; times in R sqrt(m / T_unit) for whatever
energy unit the temperatures use.

Two and three dimensions: the arrays are those of the kernel package of the
state's dimension (:mod:`drivengas.md._kernels` or
:mod:`drivengas.md._kernels_3d`, whose :mod:`.layout` declares them with the
same names), and the width of the particle rows ``pf`` tells which
(:attr:`State.dimensions`).  Positions and velocities have D columns.
"""

from __future__ import annotations

import operator
from dataclasses import dataclass, field

import numpy as np

from drivengas.md._kernels import for_dimensions, layout
from drivengas.md._kernels._jit import CACHE_LINE

ARRAY_FIELDS = layout.SAVED
"""The state's arrays by name (:data:`drivengas.md._kernels.layout.FIELDS`), as
:meth:`State.to_arrays` returns them (with ``rng_state``)."""

LEGACY_PARAMS = (
    "ALPHA",
    "ALPHA_W",
    "V_THR",
    "DT",
    "KICK_SIGMA",
    "REMOVE_MEAN",
    "COLLAPSE_FACTOR",
    "OMEGA_COEF",
    "CHECK_EVERY",
    "QUEUE",
    "Q_INV_W",
    "SORT_EVERY",
)
"""What the entries of ``params`` were when it also carried the flags and counts
as floats (12 entries, no ``iparams``): :meth:`State.from_arrays` converts."""

LATER_FIELDS = ("angular_impulse", "surface_impulse")
"""Saved arrays that older states lack: :meth:`State.from_arrays` starts them at zero."""

_ENGINE_FIELDS = operator.attrgetter(*(f.name for f in layout.FIELDS))  # one C call per run


def layout_of(dimensions: int):
    """The :mod:`.layout` module of the kernels of ``dimensions`` (2 or 3)."""
    return for_dimensions(dimensions).layout if dimensions == 3 else layout


def dimensions_of(arrays) -> int:
    """3 if the particle rows ``pf`` of ``arrays`` (a mapping or a State) are 3D rows, else 2."""
    pf = arrays.get("pf") if isinstance(arrays, dict) else getattr(arrays, "pf", None)
    shape = np.shape(pf) if pf is not None else ()
    return 3 if len(shape) == 2 and shape[1] == layout_of(3).PF_COLS else 2


LOOK_AHEAD_MIN_PARTICLES = 20_000
"""From this N on, the event loop's look-ahead cursor hints the caches.

Measured (``benchmarks/engine.py``; ``docs/developer/engine.md``):
1.8x at N = 10^6, 1.06-1.12x at 3 x 10^4, and a loss of 6-13 % at N <=
10^4, where the data sits in the caches anyway.
"""


def _cache_aligned(a: np.ndarray, align: int = CACHE_LINE) -> np.ndarray:
    """``a`` itself if its data start on an ``align``-byte boundary, else such a copy.

    numpy aligns to 16 bytes, so every 64-byte row of ``pf`` spanned two
    cache lines; aligned, each is one line (``pint``'s 48-byte rows span
    1.5 on average either way).  1.03-1.09x at N = 10^6 (three processes of
    ``tools/perf/ab.py``), no change at N = 3000, where the rows stay in L2
    (``docs/developer/engine.md``).
    """
    if a.ctypes.data % align == 0:
        return a
    buf = np.empty(a.nbytes + align, dtype=np.uint8)
    off = (-buf.ctypes.data) % align
    out = buf[off : off + a.nbytes].view(a.dtype).reshape(a.shape)
    out[...] = a
    return out


@dataclass
class State:
    """Arrays of the event-driven engine (declared in :mod:`drivengas.md._kernels.layout`).

    Attributes
    ----------
    pf : numpy.ndarray
        (N, 8) float64, one 64-byte row per particle: x, y [R], vx, vy
        [R / time], the particle's own update time (local to the bath step)
        [time], then its event: candidate collision time, crossing time and
        the queue key (columns ``layout.X`` ... ``layout.QKEY``).  In three
        dimensions (N, 10): x, y, z, vx, vy, vz, then the same.
    pint : numpy.ndarray
        (N, 12) int32: cell index, own collision counter, cell-list links,
        cell column and row, then its event: candidate kind, partner,
        partner's counter, crossing direction, and the calendar's links.
        Everything the event loop touches for one particle sits in these
        two rows, two cache lines (with separate arrays it was seven, which
        dominated at N = 10^6).  In three dimensions (N, 16), the cell's
        layer after its row (three lines per particle).
    heap, hkey, hpos : numpy.ndarray
        Binary-heap event queue (indexed by particle); ``hkey`` is also the
        rebuild's work space.
    qhead, qmeta : numpy.ndarray
        Calendar event queue (see :mod:`drivengas.md._kernels.calendar`).
    cell_head : numpy.ndarray
        First particle of each cell (-1: empty).
    geo, gi : numpy.ndarray
        Box sides, cell widths, R, sigma^2; cells along x and y.
    params : numpy.ndarray
        float64: alpha, alpha_w, elastic threshold [R / time], bath step dt
        [time], kick sigma [R / time], collapse factor, Enskog's omega /
        sqrt(T) [1 / time], 1 / calendar bin width [1 / time].
    iparams : numpy.ndarray
        int64: the event queue, the mean kick removed (1) or not (0), the
        collisions between collapse checks, the resynchronisations between
        spatial sorts (0: none).
    intr, cstart, clist : numpy.ndarray
        Intruder table (x, y, kind, a, b, cos theta, sin theta) and the
        intruders listed in each cell (CSR).
    impulse : numpy.ndarray
        (K, D) impulse received by each intruder since the start [m R / time].
    angular_impulse : numpy.ndarray
        (K,) its moment about each intruder's centre, positive counter-clockwise
        [m R^2 / time]; in three dimensions (K, 3), the moment's vector.
    surface_impulse : numpy.ndarray
        (K, ``layout.N_SURFACE_BINS``) its normal part, binned by the polar
        angle of the contact point (from an ellipse's major axis, a disk's
        from x) [m R / time]; in three dimensions (K, 36), by the polar angle
        from the box's x-axis.
    counters, accum, clock : numpy.ndarray
        Event counts, energy and virial sums, local time.
    heads : numpy.ndarray
        int32 work space of the event loop (not part of the state): the
        cell-list heads one scan walks.
    la : numpy.ndarray
        int64 (``layout.N_LA``): the event loop's look-ahead cursor, which hints
        the caches (not part of the state: it changes no result).  On for
        the calendar queue from :data:`LOOK_AHEAD_MIN_PARTICLES` particles
        on; ``la[layout.LA_ON]`` switches it.
    pid : numpy.ndarray
        Original number of the particle in each row (rows are re-sorted by
        cell at large N); readers return particles in original order.
    rng : numpy.random.Generator
        Source of the bath kicks, a PCG64 generator: the kernels draw its
        stream from its state (:mod:`drivengas.md._kernels.pcg64`).
    """

    pf: np.ndarray
    pint: np.ndarray
    heap: np.ndarray
    hkey: np.ndarray
    hpos: np.ndarray
    qhead: np.ndarray
    qmeta: np.ndarray
    cell_head: np.ndarray
    geo: np.ndarray
    gi: np.ndarray
    params: np.ndarray
    iparams: np.ndarray
    intr: np.ndarray
    cstart: np.ndarray
    clist: np.ndarray
    impulse: np.ndarray
    angular_impulse: np.ndarray
    surface_impulse: np.ndarray
    counters: np.ndarray
    accum: np.ndarray
    clock: np.ndarray
    pid: np.ndarray
    rng: np.random.Generator
    scratch: np.ndarray = field(init=False, repr=False)
    heads: np.ndarray = field(init=False, repr=False)
    la: np.ndarray = field(init=False, repr=False)
    work_f: np.ndarray = field(init=False, repr=False)
    work_i: np.ndarray = field(init=False, repr=False)
    work_pid: np.ndarray = field(init=False, repr=False)
    pair_rows: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        # the kernels address the arrays without bounds checks, the rows with
        # compile-time widths (_jit.fixed_rows): a wrong shape or dtype would
        # corrupt memory
        self.dimensions = dimensions_of(self)
        """2 or 3: the kernels' package and layout (:func:`layout_of`) that run this state."""
        lay = self.layout = layout_of(self.dimensions)
        errors = lay.shape_errors({name: getattr(self, name) for name in ARRAY_FIELDS})
        if errors:
            raise ValueError("State: " + "; ".join(errors))
        n = self.pf.shape[0]
        self.pf = _cache_aligned(self.pf)  # one cache line per row
        self.pint = _cache_aligned(self.pint)
        if not isinstance(self.rng.bit_generator, np.random.PCG64):
            # the kernels draw numpy's PCG64 stream from its state (_kernels/pcg64.py)
            name = type(self.rng.bit_generator).__name__
            raise ValueError(f"the bath's generator must be PCG64, not {name}")
        # the work space; the spatial sort's only when it is on
        sorted_rows = n if self.iparams[layout.SORT_EVERY] > 0 else 0
        for name, array in lay.zeros(lay.WORK, {"n": n, "sorted": sorted_rows}).items():
            setattr(self, name, array)
        self.la[layout.LA_CUR] = self.la[layout.LA_PREV] = self.la[layout.LA_PREV2] = -1
        calendar = self.iparams[layout.QUEUE] == layout.QUEUE_CALENDAR
        self.la[layout.LA_ON] = int(calendar and n >= LOOK_AHEAD_MIN_PARTICLES)

    def engine_arrays(self) -> layout.EngineArrays:
        """The arrays the kernels take (views, not copies), in their declared order.

        (The EngineArrays of the state's dimension: the 3D kernels' type is
        their package's own.)
        """
        return self.layout.EngineArrays._make(_ENGINE_FIELDS(self))

    @property
    def kernels(self):
        """The kernel package that runs this state (``for_dimensions(dimensions)``)."""
        return for_dimensions(self.dimensions)

    @property
    def n_particles(self) -> int:
        """Number of gas particles N."""
        return int(self.pf.shape[0])

    @property
    def box(self) -> tuple[float, ...]:
        """Box sides (Lx, Ly), or (Lx, Ly, Lz) in three dimensions [R]."""
        lx, ly = float(self.geo[layout.LX]), float(self.geo[layout.LY])
        return (lx, ly) if self.dimensions == 2 else (lx, ly, float(self.geo[self.layout.LZ]))

    @property
    def local_time(self) -> float:
        """Time since the start of the current bath step [time]."""
        return float(self.clock[layout.K_TIME])

    @property
    def time(self) -> float:
        """Simulated time since the start [time]."""
        dt = float(self.params[layout.DT])
        offset = int(self.counters[layout.C_STEP_INDEX]) * dt if np.isfinite(dt) else 0.0
        return offset + self.local_time

    def _positions_columns(self) -> np.ndarray:
        return self.pf[:, self.layout.X : self.layout.X + self.dimensions]

    def _velocity_columns(self) -> np.ndarray:
        return self.pf[:, self.layout.VX : self.layout.VX + self.dimensions]

    def row_positions(self, wrap: bool = True) -> np.ndarray:
        """Positions at the current time in row (storage) order, (N, D) [R]."""
        s = self.local_time - self.pf[:, self.layout.T]
        r = self._positions_columns() + self._velocity_columns() * s[:, None]
        if wrap:
            r = np.mod(r, self.box)
        return r

    def positions(self, wrap: bool = True) -> np.ndarray:
        """Positions at the current time, shape (N, D) [R], wrapped into the box.

        Particles in their original order (row ``pid[m]`` of the result is
        storage row m).
        """
        r = self.row_positions(wrap)
        out = np.empty_like(r)
        out[self.pid] = r
        return out

    def velocities(self) -> np.ndarray:
        """Velocities (constant between events), (N, D) [R / time], original order."""
        out = np.empty((self.n_particles, self.dimensions))
        out[self.pid] = self._velocity_columns()
        return out

    def kinetic_energy(self) -> float:
        """Total kinetic energy sum m v^2 / 2 [m R^2 / time^2]."""
        v = self._velocity_columns()
        return 0.5 * float(np.sum(v * v))

    def temperature_with_drift(self) -> float:
        """Kinetic energy per particle over D / 2 [energy], the mean velocity's included.

        (2D: the kinetic energy per particle itself.)
        """
        if self.dimensions == 2:
            return self.kinetic_energy() / self.n_particles
        return self.kinetic_energy() / (0.5 * self.dimensions * self.n_particles)

    def momentum(self) -> np.ndarray:
        """Total momentum [m R / time], D components."""
        return self._velocity_columns().sum(axis=0)

    def to_arrays(self) -> dict:
        """Everything needed to continue bit for bit: array copies, RNG state."""
        out = {name: getattr(self, name).copy() for name in ARRAY_FIELDS}
        out["rng_state"] = self.rng.bit_generator.state
        return out

    @classmethod
    def from_arrays(cls, arrays: dict) -> State:
        """Inverse of :meth:`to_arrays` (the bit generator rebuilt from its state).

        Also reads the arrays of an older drivengas: a ``params`` of
        :data:`LEGACY_PARAMS` without ``iparams`` is split into the two;
        ``accum`` without the later sums gets them as zeros, and so do the
        arrays of :data:`LATER_FIELDS` that it lacks (their sums then cover
        the resumed part only); ``counters`` without the count of
        gas-intruder collisions at the last collapse check gets the current
        count.  Raises ValueError if an array is missing or of the wrong
        shape or dtype.
        """
        rng_state = arrays["rng_state"]
        bitgen = getattr(np.random, rng_state["bit_generator"])()
        bitgen.state = rng_state
        if "iparams" not in arrays and np.size(arrays.get("params", ())) == len(LEGACY_PARAMS):
            arrays = {**arrays, **_split_legacy_params(np.asarray(arrays["params"]))}
        lay = layout_of(dimensions_of(arrays))
        intr = np.asarray(arrays.get("intr", np.zeros((0, lay.N_INTR))))
        k = intr.shape[0] if intr.ndim == 2 else 0
        later = [name for name in LATER_FIELDS if name not in arrays]
        arrays = {**arrays, **lay.zeros(later, {"k": k})}
        missing = [name for name in ARRAY_FIELDS if name not in arrays]
        if missing:
            raise ValueError(f"State: no {', '.join(missing)} among the arrays")
        fields = {n: np.array(arrays[n]) for n in ARRAY_FIELDS}
        # the kernels index accum without bounds checks: the newer sums start at zero
        short = layout.N_ACCUM - fields["accum"].size
        if short > 0:
            fields["accum"] = np.concatenate([fields["accum"], np.zeros(short)])
        # and the collapse check counts the intruder collisions from the resumption on
        if fields["counters"].size == layout.C_WALL_CHECK:
            counters = fields["counters"]
            fields["counters"] = np.append(counters, counters[layout.C_WALL])
        return cls(**fields, rng=np.random.Generator(bitgen))


def _split_legacy_params(old: np.ndarray) -> dict[str, np.ndarray]:
    # LEGACY_PARAMS's entries to the float params and the integer iparams, by name
    out = layout.zeros(("params", "iparams"), {})
    for position, name in enumerate(LEGACY_PARAMS):
        target = "params" if name in layout.INDEX_GROUPS["params"][0] else "iparams"
        out[target][getattr(layout, name)] = old[position]
    return out
