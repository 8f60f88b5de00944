"""The layout of the engine's arrays: every index, column, code and array the kernels share.

Contract: the kernels and the Python around them address the engine's arrays
only through the names here.  :data:`FIELDS` declares, once, every array that
crosses into the compiled event loop (name, dtype, shape, whether a checkpoint
keeps it); :class:`EngineArrays`, the one argument that carries them into
:func:`~drivengas.md._kernels.engine.run_events` and the kernels it calls, is
built from that declaration, and so is the state's list of arrays
(:mod:`drivengas.md.state`).

Numba treats module globals as compile-time constants: the indices below are
plain ints (floats for the intruder kinds), folded into every array access.
:data:`INDEX_GROUPS` says which array each index belongs to, so that a test
can check that no two of one array collide and that each is within its size.

Two and three dimensions: :data:`DIMENSIONS` is that of the package this
file is loaded in (2 in :mod:`drivengas.md._kernels`, 3 in
:mod:`drivengas.md._kernels_3d`), and the declarations below follow it.  In
two dimensions the names of the z axis (``Z``, ``VZ``, ``CZ``, ``LZ``,
``WZ``, ``NCZ``, ``IZ``) are None: a kernel uses them only inside ``if
DIMENSIONS == 3:`` blocks, which numba drops from the disks' engine.
"""

from __future__ import annotations

from collections import namedtuple
from typing import NamedTuple

import numpy as np

from . import DIMENSIONS

# -- status codes returned by run_events -----------------------------------
OK = 0
COLLAPSE = 1
NO_EVENTS = 2
ELLIPSE_FAILURE = 3

# -- pf: float64, one row per particle (N x PF_COLS) ------------------------
# position, velocity, own update time (local to the bath step), then the
# event: collision-candidate time, crossing time, the calendar's key.
# Everything the event loop touches for a particle sits in this row and the
# one of pint.  The row widths are compile-time constants (_jit.fixed_rows).
# 2D: 64 bytes, one cache line (md/state.py aligns the rows to lines).  3D:
# 80 bytes; with rows starting on a line, every row spans exactly two lines
# (an 80-byte stride moves the start by 16 bytes a row, 0 to 48, never
# into a third line), as a row padded to 128 bytes would, at 5/8 of its memory.
if DIMENSIONS == 2:
    X, Y, VX, VY, T = 0, 1, 2, 3, 4
    CT, XT, QKEY = 5, 6, 7
    PF_OWN = 5  # columns of the particle's own state; the rest is recomputed by a rebuild
    PF_COLS = 8
    Z = VZ = None
else:
    X, Y, Z, VX, VY, VZ, T = range(7)
    CT, XT, QKEY = 7, 8, 9
    PF_OWN = 7
    PF_COLS = 10

# -- pint: int32, one row per particle (N x PINT_COLS) ----------------------
# cell, own collision counter, cell-list links, cell column and row (and
# layer), then the event: candidate kind, partner, partner's counter at
# prediction, crossing direction (0 +x, 1 -x, 2 +y, 3 -y, 4 +z, 5 -z), the
# calendar bucket's links.  2D: 48 bytes.  3D: 13 columns padded to 16, 64
# bytes: one cache line per row instead of two for most 52-byte rows (the
# last three columns are unused).
if DIMENSIONS == 2:
    CELL, NCOLL, NEXT, PREV, CX, CY = 0, 1, 2, 3, 4, 5
    KIND, PARTNER, PCOUNT, XDIR = 6, 7, 8, 9
    QNEXT, QPREV = 10, 11
    N_PINT_OWN = 6  # columns of the particle's own state; the rest is recomputed by a rebuild
    PINT_COLS = 12
    CZ = None
else:
    CELL, NCOLL, NEXT, PREV, CX, CY, CZ = range(7)
    KIND, PARTNER, PCOUNT, XDIR = 7, 8, 9, 10
    QNEXT, QPREV = 11, 12
    N_PINT_OWN = 7
    PINT_COLS = 16

# values of pint[:, KIND]: no candidate, a particle, an intruder
NONE, PARTICLE, INTRUDER = 0, 1, 2
assert NONE == PARTICLE - 1  # the rebuild's kind is PARTICLE + a mask of all ones or 0

# -- geo (float64): box sides, cell widths, particle radius R, sigma^2 = (2R)^2,
# then (3D) the z side and cell width
LX, LY, WX, WY, RAD, SIG2 = 0, 1, 2, 3, 4, 5
if DIMENSIONS == 2:
    N_GEO = 6
    LZ = WZ = None
else:
    LZ, WZ = 6, 7
    N_GEO = 8

# -- gi (int64): cells along x, along y (and along z) -----------------------
NCX, NCY = 0, 1
if DIMENSIONS == 2:
    N_GI = 2
    NCZ = None
else:
    NCZ = 2
    N_GI = 3

# -- params (float64): the physical parameters ------------------------------
# restitution (disk-disk, disk-intruder), elastic threshold [R / time], bath
# step [time] (inf: none), kick sigma [R / time], collapse factor, the
# collisions per particle expected at T = 1 (Enskog's frequency, plus the
# ideal-gas rate on the intruders' surfaces) [1 / time], 1 / calendar bin
# width [1 / time]
ALPHA, ALPHA_W, V_THR, DT, KICK_SIGMA, COLLAPSE_FACTOR, OMEGA_COEF, Q_INV_W = range(8)
N_PARAMS = 8

# -- iparams (int64): the integer parameters and flags ----------------------
# the event queue (QUEUE_HEAP or QUEUE_CALENDAR), the mean kick removed (1) or
# not (0), collisions between collapse checks, re-sort particles by cell every
# this many resynchronisations (0: never)
QUEUE, REMOVE_MEAN, CHECK_EVERY, SORT_EVERY = range(4)
N_IPARAMS = 4
QUEUE_HEAP, QUEUE_CALENDAR = 0, 1

# -- intr (float64, K x N_INTR): the intruders ------------------------------
# centre x, y, kind (DISK or ELLIPSE; a sphere is a DISK, 3D), a (a disk's or
# a sphere's radius), b, cos and sin of the orientation, then (3D) the centre's z
IX, IY, IKIND, IA, IB, ICOS, ISIN = range(7)
if DIMENSIONS == 2:
    N_INTR = 7
    IZ = None
else:
    IZ = 7
    N_INTR = 8
DISK, ELLIPSE = 0.0, 1.0

# -- counters (int64) -------------------------------------------------------
C_PP, C_WALL, C_CROSS, C_STEPS, C_INVALID, C_STEP_INDEX, C_NULL, C_ELLIPSE, C_EVENTS = range(9)
# C_CHECK_COUNT, C_WALL_CHECK: C_PP and C_WALL at the last collapse check
C_REBUILDS, C_CHECK_COUNT, C_READY, C_SORTS, C_WALL_CHECK = 9, 10, 11, 12, 13
N_COUNTERS = 14

# -- accum (float64) --------------------------------------------------------
# virial sum, energy injected, lost disk-disk, lost to intruders, and the sum
# of m v_n^2 / 4 over disk-disk collisions (the loss without 1 - alpha^2)
A_VIRIAL, A_INJECTED, A_LOST_PP, A_LOST_WALL, A_APPROACH = range(5)
N_ACCUM = 5

# -- clock (float64): local time, absolute time at the last collapse check --
K_TIME, K_CHECK_TIME = 0, 1
N_CLOCK = 2

# -- qmeta (int64): the calendar's current bin -------------------------------
Q_BIN = 0
N_QMETA = 1

# -- la (int64): the look-ahead cursor --------------------------------------
# calendar entry (or -1 at the end of its bin's list), its bin, on (1) or off
# (0), the entries of one and two events before
LA_CUR, LA_BIN, LA_ON, LA_PREV, LA_PREV2 = range(5)
N_LA = 5

# -- heads (int32): the list heads one scan walks ---------------------------
# the rebuild's pair search gathers the half-shell lists of REBUILD_BLOCK
# particles at a time: their heads from 0, their owners from OWNERS.  A
# half shell is the rest of the own cell and 4 of the 8 neighbours (2D), or
# 13 of the 26 (3D)
REBUILD_BLOCK = 64
OWNERS = (5 if DIMENSIONS == 2 else 14) * REBUILD_BLOCK
N_HEADS = 2 * OWNERS

# -- pair_rows (float64): the candidates of one scan, three dimensions only ---
# a sphere's scan (predict.scan_lists) copies its candidates' separations and
# relative velocities here, PAIR_BLOCK at a time, one block of PAIR_BLOCK
# entries per column, and computes their pair times in one loop without
# branches, which the compiler vectorises; empty in two dimensions
# (the rebuild's search: R_OWNER the sphere whose pair a row is, R_TIME its filter)
R_DX, R_DY, R_DZ, R_DVX, R_DVY, R_DVZ, R_PARTNER, R_TIME, R_C, R_REACH, R_OWNER = range(11)
N_PAIR_COLS = 11
PAIR_BLOCK = 64 if DIMENSIONS == 3 else 0

# -- surface_impulse (float64, K x N_SURFACE_BINS) ---------------------------
# the normal impulse each intruder receives, binned by the polar angle of the
# contact point about its centre: for an ellipse from its major axis, for a disk
# from the box's x-axis; counter-clockwise, bin m covers [m, m + 1) x 2 pi /
# N_SURFACE_BINS (5 degrees).  In 3D by the polar angle from the box's x-axis
# of the contact point on a sphere, bin m covering [m, m + 1) x pi /
# N_SURFACE_BINS (5 degrees)
N_SURFACE_BINS = 72 if DIMENSIONS == 2 else 36

# -- rng_words (uint64): a PCG64 state (pcg64.py) ----------------------------
N_RNG_WORDS = 4

_Z = ("Z",) if DIMENSIONS == 3 else ()  # the names that exist in three dimensions only
INDEX_GROUPS: dict[str, tuple[tuple[str, ...], str]] = {
    # array: (its index names, the name of its size)
    "pf": (("X", "Y", *_Z, "VX", "VY", *("V" + z for z in _Z), "T", "CT", "XT", "QKEY"), "PF_COLS"),
    "pint": (
        ("CELL", "NCOLL", "NEXT", "PREV", "CX", "CY", *("C" + z for z in _Z), "KIND", "PARTNER")
        + ("PCOUNT", "XDIR", "QNEXT", "QPREV"),
        "PINT_COLS",
    ),
    "geo": (("LX", "LY", "WX", "WY", "RAD", "SIG2", *(a + z for a in "LW" for z in _Z)), "N_GEO"),
    "gi": (("NCX", "NCY", *("NC" + z for z in _Z)), "N_GI"),
    "params": (
        ("ALPHA", "ALPHA_W", "V_THR", "DT", "KICK_SIGMA", "COLLAPSE_FACTOR", "OMEGA_COEF")
        + ("Q_INV_W",),
        "N_PARAMS",
    ),
    "iparams": (("QUEUE", "REMOVE_MEAN", "CHECK_EVERY", "SORT_EVERY"), "N_IPARAMS"),
    "intr": (("IX", "IY", "IKIND", "IA", "IB", "ICOS", "ISIN", *("I" + z for z in _Z)), "N_INTR"),
    "counters": (
        ("C_PP", "C_WALL", "C_CROSS", "C_STEPS", "C_INVALID", "C_STEP_INDEX", "C_NULL")
        + ("C_ELLIPSE", "C_EVENTS", "C_REBUILDS", "C_CHECK_COUNT", "C_READY", "C_SORTS")
        + ("C_WALL_CHECK",),
        "N_COUNTERS",
    ),
    "accum": (("A_VIRIAL", "A_INJECTED", "A_LOST_PP", "A_LOST_WALL", "A_APPROACH"), "N_ACCUM"),
    "clock": (("K_TIME", "K_CHECK_TIME"), "N_CLOCK"),
    "qmeta": (("Q_BIN",), "N_QMETA"),
    "la": (("LA_CUR", "LA_BIN", "LA_ON", "LA_PREV", "LA_PREV2"), "N_LA"),
    "pair_rows": (
        ("R_DX", "R_DY", "R_DZ", "R_DVX", "R_DVY", "R_DVZ", "R_PARTNER", "R_TIME", "R_C")
        + ("R_REACH", "R_OWNER"),
        "N_PAIR_COLS",
    ),
}
"""Which indices address which array, and the constant that is its size."""

VALUE_GROUPS: dict[str, tuple[str, ...]] = {
    "status": ("OK", "COLLAPSE", "NO_EVENTS", "ELLIPSE_FAILURE"),
    "pint[:, KIND]": ("NONE", "PARTICLE", "INTRUDER"),
    "iparams[QUEUE]": ("QUEUE_HEAP", "QUEUE_CALENDAR"),
    "intr[:, IKIND]": ("DISK", "ELLIPSE"),
    "the kernels' dimension": ("DIMENSIONS",),
}
"""Named values that one array entry (or the kernel's result) takes: distinct within a group."""


class Field(NamedTuple):
    """One array of the engine: its name, dtype and shape, and whether a checkpoint keeps it.

    A shape entry is a number, or the name of a size the arrays share:
    ``n`` (particles), ``buckets`` (calendar buckets, a power of two),
    ``cells``, ``cells + 1``, ``k`` (intruders), ``listed`` (entries of
    the intruders' cell lists), ``sorted`` (``n`` if the spatial sort is
    on, else 0).
    """

    name: str
    dtype: type
    shape: tuple[int | str, ...]
    saved: bool


FIELDS: tuple[Field, ...] = (
    Field("pf", np.float64, ("n", PF_COLS), True),
    Field("pint", np.int32, ("n", PINT_COLS), True),
    Field("heap", np.int32, ("n",), True),
    Field("hkey", np.float64, ("n",), True),
    Field("hpos", np.int32, ("n",), True),
    Field("qhead", np.int32, ("buckets",), True),
    Field("qmeta", np.int64, (N_QMETA,), True),
    Field("cell_head", np.int32, ("cells",), True),
    Field("geo", np.float64, (N_GEO,), True),
    Field("gi", np.int64, (N_GI,), True),
    Field("params", np.float64, (N_PARAMS,), True),
    Field("iparams", np.int64, (N_IPARAMS,), True),
    Field("intr", np.float64, ("k", N_INTR), True),
    Field("cstart", np.int32, ("cells + 1",), True),
    Field("clist", np.int32, ("listed",), True),
    Field("impulse", np.float64, ("k", DIMENSIONS), True),
    # about the intruder's centre: its z component (2D), its vector (3D)
    Field("angular_impulse", np.float64, ("k",) if DIMENSIONS == 2 else ("k", 3), True),
    Field("surface_impulse", np.float64, ("k", N_SURFACE_BINS), True),
    Field("counters", np.int64, (N_COUNTERS,), True),
    Field("accum", np.float64, (N_ACCUM,), True),
    Field("clock", np.float64, (N_CLOCK,), True),
    Field("pid", np.int64, ("n",), True),
    # work space, rebuilt with the state: never saved
    Field("scratch", np.float64, ("n", DIMENSIONS), False),
    Field("heads", np.int32, (N_HEADS,), False),
    Field("la", np.int64, (N_LA,), False),
    Field("work_f", np.float64, ("sorted", PF_OWN), False),
    Field("work_i", np.int32, ("sorted", N_PINT_OWN), False),
    Field("work_pid", np.int64, ("sorted",), False),
    Field("pair_rows", np.float64, (N_PAIR_COLS * PAIR_BLOCK,), False),
)
"""Every array of the engine, in the order of :class:`EngineArrays`."""

SAVED = tuple(f.name for f in FIELDS if f.saved)
"""The arrays a checkpoint keeps (with the generator's state): the state proper."""

WORK = tuple(f.name for f in FIELDS if not f.saved)
"""The work space: allocated from the state, never saved."""

EngineArrays = namedtuple("EngineArrays", [f.name for f in FIELDS])  # type: ignore[misc]
EngineArrays.__doc__ = """The engine's arrays (:data:`FIELDS`): the kernels' one argument for them.

numba types it as a tuple of arrays and passes it by value: building it
costs a few microseconds per call from Python and nothing per event; the
kernels read its members by name (``arrays.pf``).
"""


def shape_errors(given) -> list[str]:
    """What is wrong with a set of engine arrays: one message per array, empty if none.

    Parameters
    ----------
    given : mapping or object
        The arrays by name (a dict, or anything with the arrays as
        attributes, such as a State); only the :data:`FIELDS` present are
        checked, in their order, and the sizes they share are taken from the
        first array that has them.
    """
    get = given.get if isinstance(given, dict) else lambda name: getattr(given, name, None)
    sizes: dict[str, int] = {}
    errors = []
    for f in FIELDS:
        a = get(f.name)
        if a is None:
            continue
        a = np.asarray(a)
        expected, ok = [], a.ndim == len(f.shape)
        for axis, dim in enumerate(f.shape):
            if isinstance(dim, str):
                base, _, plus = dim.partition(" + ")
                offset = int(plus or 0)
                if ok and base not in sizes:
                    sizes[base] = a.shape[axis] - offset
                dim = sizes[base] + offset if base in sizes else dim
            expected.append(dim)
            ok = ok and a.shape[axis] == dim
        if not (ok and a.dtype == f.dtype and a.flags.c_contiguous):
            want = f"({', '.join(str(d) for d in expected)}{',' if len(expected) == 1 else ''})"
            errors.append(
                f"{f.name} must be a C-contiguous {np.dtype(f.dtype).name} array of shape "
                f"{want}, got {a.dtype.name} {a.shape}"
                + ("" if a.flags.c_contiguous else " (not C-contiguous)")
            )
    buckets = sizes.get("buckets")
    if buckets is not None and (buckets <= 0 or buckets & (buckets - 1)):
        # the calendar finds a bucket by masking the bin with buckets - 1
        errors.append(f"qhead must hold a power-of-two number of buckets, got {buckets}")
    sorted_size = sizes.get("sorted")
    if sorted_size is not None and sorted_size not in (0, sizes.get("n", sorted_size)):
        errors.append(f"the spatial sort's work space has {sorted_size} rows: must be 0 or N")
    return errors


def zeros(names, sizes: dict[str, int]) -> dict[str, np.ndarray]:
    """Zeroed arrays of the :data:`FIELDS` ``names``, of their declared dtypes and shapes.

    ``sizes``: the shared sizes their shapes name (``n``, ``cells``, ...).
    """
    out: dict[str, np.ndarray] = {}
    for f in FIELDS:
        if f.name in names:
            shape = []
            for dim in f.shape:
                if isinstance(dim, str):
                    base, _, plus = dim.partition(" + ")
                    dim = sizes[base] + int(plus or 0)
                shape.append(dim)
            out[f.name] = np.zeros(shape, dtype=f.dtype)
    return out
