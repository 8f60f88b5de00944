"""The event loop: cell lists, event prediction, collisions, crossings and bath kicks.

Contract: :func:`run_events` advances a state (plain arrays, laid out in
:mod:`drivengas.md.state`) until a target number of particle-particle
collisions or a target time, inside one compiled call, and returns a status
code (:data:`OK`, :data:`COLLAPSE`, ...); it never raises and never grows an
array.  Everything else here is a helper of that loop.

Scheme (Rapaport's / Lubachevsky's, with a fixed bath-step grid):

- delayed states: row i of ``pf`` starts with (x, y, vx, vy, t_i), the
  particle's position at its own last-update time t_i; it is advanced only
  when it takes part in an event;
- each particle holds one collision candidate (time, partner, the partner's
  collision counter at prediction) and one cell-crossing time; its queue key
  (calendar queue, :mod:`.calendar`, or binary heap, :mod:`.heap`) is the
  earlier of the two.  A candidate is stale when the partner's counter
  has moved on (lazy invalidation): it is then re-predicted on the spot.
  Every pair's next collision is held by whichever of the two was predicted
  last, which is why one candidate per particle suffices;
- cells of side >= 2R: after a crossing only the newly entered row or column
  of three cells is scanned, the rest of the neighbourhood having been
  scanned before;
- intruders are listed in every cell their R-offset shape overlaps (CSR
  arrays ``cstart``, ``clist``); a particle checks only the intruders of its
  own cell (at contact its centre lies in a cell that lists the intruder);
- local time: times run from 0 to ``dt`` within a bath step.  At the end of
  each step all particles are advanced to it, kicked (if driven), the clock
  is reset to 0 and the queue rebuilt in O(N).  Predictions never look past
  the end of the step (the horizon).

Indexing (it costs as much as the arithmetic here): the kernels on the
event loop's path (:func:`run_events`, :func:`rebuild`, the bath step and
the collapse check) first view the rows through
:func:`~drivengas.md._kernels._jit.fixed_rows`, so that the row widths are
compile-time constants, and the popped particle is tested for >= 0 once,
so that numba's negative-index fix-up drops out of its every use
(``benchmarks/README.md``, fifth round).

Compilation: numba compiles a helper once per distinct signature, and a
literal argument (``-1``, ``True``) or an int32 index read from ``pint``
where another call site passes an int64 makes a signature of its own.
Call sites therefore pass particle and cell indices as int64
(``np.int64(pint[i, PARTNER])``) and flags, counts and "no partner" as
typed values (``np.bool_(True)``, ``np.int64(0)``,
:data:`NO_PARTNER`): one copy of each helper, except the list links, one per
kind of list (their columns are literals).  LLVM still specialises every
inlined copy for its constants.
That took ``Simulation.compile()`` from an empty cache from 36.6 to 20.3 s
(medians of three; ``benchmarks/README.md``, twelfth round), and a test
checks the counts.

Cache hints (large N): events popped in time order land at random places
in memory, and each one's reads are chains of cache misses.  A cursor
walks the calendar a few bins ahead of the current one and prefetches, one
link of the chain per event, what each entry's event will read
(:func:`_look_ahead`; sixth round).  It changes no result.  With the
cursor on, a collision links i into its new calendar bucket only after j
has been predicted (tenth round).
"""

from __future__ import annotations

import math

import numpy as np

from drivengas.md._kernels._jit import fixed_rows, jit, prefetch
from drivengas.md._kernels.calendar import (
    QKEY,
    QNEXT,
    QPREV,
    cq_fill,
    cq_prefetch,
    cq_top,
    cq_update,
)
from drivengas.md._kernels.collision import (
    ELLIPSE_MAXITER,
    ellipse_distance,
    ellipse_time,
    may_meet,
    pair_rule,
    pair_time,
    pair_time_before,
    wall_rule,
)
from drivengas.md._kernels.heap import heap_update, heapify
from drivengas.md._kernels.links import link, unlink, unlink_cold
from drivengas.md._kernels.pcg64 import standard_normal

INF = math.inf

# status codes returned by run_events
OK = 0
COLLAPSE = 1
NO_EVENTS = 2
ELLIPSE_FAILURE = 3

# One 64-byte float64 row and one 48-byte int32 row per particle: everything
# the event loop touches for a particle sits in two cache lines.  The row
# widths are compile-time constants (see _jit.fixed_rows).
# columns of pf (float64, N x PF_COLS): position, velocity, own update time,
# then the event: collision-candidate time, crossing time (and column
# calendar.QKEY, the queue key)
X, Y, VX, VY, T, CT, XT = 0, 1, 2, 3, 4, 5, 6
PF_OWN = 5  # the particle's own state; the rest is recomputed by a rebuild
PF_COLS = 8
# columns of pint (int32, N x PINT_COLS): cell, own collision counter,
# cell-list links, cell column and row, then the event: candidate kind,
# partner, partner's counter, crossing direction (0 +x, 1 -x, 2 +y, 3 -y)
# (and columns calendar.QNEXT, QPREV, the queue's links)
CELL, NCOLL, NEXT, PREV, CX, CY = 0, 1, 2, 3, 4, 5
KIND, PARTNER, PCOUNT, XDIR = 6, 7, 8, 9
N_PINT_OWN = 6  # the particle's own state; the rest is recomputed by a rebuild
PINT_COLS = 12
assert XT < QKEY < PF_COLS and XDIR < QNEXT < QPREV < PINT_COLS  # the queue's columns are its own
NONE, PARTICLE, INTRUDER = 0, 1, 2
assert NONE == PARTICLE - 1  # the rebuild's kind is PARTICLE + a mask of all ones or 0
# "no partner to exclude", an int64 and not the literal -1, which would make
# a signature of its own (module docstring, "Compilation")
NO_PARTNER = np.int64(-1)
# geo (float64): Lx, Ly, cell width wx, wy, disk radius R, sigma^2 = (2R)^2
LX, LY, WX, WY, RAD, SIG2 = 0, 1, 2, 3, 4, 5
# gi (int64): cells along x, along y
NCX, NCY = 0, 1
# params (float64)
(
    ALPHA,
    ALPHA_W,
    V_THR,
    DT,
    KICK_SIGMA,
    REMOVE_MEAN,
    COLLAPSE_FACTOR,
    OMEGA_COEF,
    CHECK_EVERY,
) = (
    0,
    1,
    2,
    3,
    4,
    5,
    6,
    7,
    8,
)
QUEUE, Q_INV_W = 9, 10  # 0: binary heap, 1: calendar queue; 1 / calendar bin width
SORT_EVERY = 11  # re-sort particles by cell every this many resynchronisations (0: never)
N_PARAMS = 12
# intr (float64, K x 7): x, y, kind (0 disk, 1 ellipse), a (radius), b, cos, sin
IX, IY, IKIND, IA, IB, ICOS, ISIN = 0, 1, 2, 3, 4, 5, 6
# counters (int64)
C_PP, C_WALL, C_CROSS, C_STEPS, C_INVALID, C_STEP_INDEX, C_NULL, C_ELLIPSE, C_EVENTS = (
    0,
    1,
    2,
    3,
    4,
    5,
    6,
    7,
    8,
)
C_REBUILDS, C_CHECK_COUNT, C_READY, C_SORTS = 9, 10, 11, 12
N_COUNTERS = 13
# accum (float64): virial sum, energy injected, lost pp, lost to intruders, and
# the sum of m v_n^2 / 4 over disk-disk collisions (the loss without 1 - alpha^2)
A_VIRIAL, A_INJECTED, A_LOST_PP, A_LOST_WALL, A_APPROACH = 0, 1, 2, 3, 4
N_ACCUM = 5
# clock (float64): local time, absolute time at the last collapse check
K_TIME, K_CHECK_TIME = 0, 1
N_CLOCK = 2
# la (int64): the look-ahead cursor (calendar entry, or -1 at the end of its
# bin's list), its bin, on (1) or off (0), the entries of one and two steps before
LA_CUR, LA_BIN, LA_ON, LA_PREV, LA_PREV2 = 0, 1, 2, 3, 4
N_LA = 5
# the rebuild's pair search gathers the half-shell lists of this many
# particles at a time, then walks them: one loop exit per block instead of a
# test for no list and a loop exit per particle, both coin flips
# (benchmarks/README.md, seventeenth round); ``heads`` holds the lists'
# heads from 0 and their owners from OWNERS
REBUILD_BLOCK = 64
OWNERS = 5 * REBUILD_BLOCK
N_HEADS = 2 * OWNERS  # entries of the work space ``heads``
LA_START = 2  # bins ahead of the current one at which the cursor (re)starts
LA_STOP = 6  # bins ahead at which it waits for the queue to catch up


@jit(inline="always")
def _wrap(d, L):
    # nearest image of a separation that is at most one box length off
    if d > 0.5 * L:
        return d - L
    if d < -0.5 * L:
        return d + L
    return d


@jit(inline="always")
def _wrap_index(c, n):
    # a cell column (row) at most one step outside [0, n), wrapped without a division
    return c + n if c < 0 else (c - n if c >= n else c)


@jit(inline="always")
def _step_cell(c, n, x, L):
    """Column (row) ``c`` of ``n`` after a one-cell step, and the coordinate ``x``.

    A step past the box edge wraps to the other side, and the particle's
    coordinate moves by the box side ``L`` with it (positions stay in [0, L)).
    """
    if c == n:
        return 0, x - L
    if c < 0:
        return n - 1, x + L
    return c, x


@jit(inline="always")
def _step_of(d):
    """The one-cell step (sx, sy) of crossing direction d (0: +x, 1: -x, 2: +y, 3: -y).

    As arithmetic, not a four-way branch: the direction of a crossing is
    unpredictable.
    """
    return int(d == 0) - int(d == 1), int(d == 2) - int(d == 3)


@jit(inline="always")
def _q_update(i, key, use_cq, heap, hkey, hpos, qhead, pint, pf, inv_w, cold):
    # the one place where the event loop talks to its queue; ``cold``: i's
    # bucket is likely not in the cache (calendar.cq_update)
    if use_cq:
        cq_update(i, key, qhead, pint, pf, inv_w, cold)
    else:
        heap_update(i, key, heap, hkey, hpos)


@jit(inline="always")
def _neighbourhood(cx, cy, ncx, ncy):
    """Columns W, E and row offsets S, C, N (row x ncx) around cell (cx, cy), periodic."""
    xw = cx - 1 if cx > 0 else ncx - 1
    xe = cx + 1 if cx + 1 < ncx else 0
    rs = (cy - 1 if cy > 0 else ncy - 1) * ncx
    rn = (cy + 1 if cy + 1 < ncy else 0) * ncx
    return xw, xe, rs, cy * ncx, rn


@jit(inline="always")
def _head(cell_head, c):
    """``cell_head[c]`` for a cell index c >= 0, without numba's negative-index fix-up.

    An int64 index that LLVM cannot prove non-negative (a sum of row
    offset and column) is wrapped by numba at every read (shift, and, add);
    an unsigned one is not.
    """
    return cell_head[np.uint64(c)]


@jit(inline="always")
def _gather(h, heads, m):
    """Append the list head ``h`` to ``heads[:m]`` if the cell is not empty; new m.

    Without a branch: most cells are empty (0.3 disks per 2R cell at phi =
    0.24), and a walk per cell ended on a coin flip the branch predictor
    cannot learn.  The heads of all cells to scan are gathered first and
    walked in one loop (measured 1.9x on the rebuild's pair search).
    """
    heads[m] = h
    return m + (h >= 0)


@jit(inline="always")
def _gather_owned(h, i, heads, m):
    """:func:`_gather` for the rebuild: also note the particle i whose list it is."""
    heads[np.uint64(m)] = h
    heads[np.uint64(OWNERS + m)] = i
    return m + (h >= 0)


@jit(inline="always")
def _scan_lists(heads, m, t, xi, yi, vxi, vyi, excl, best, pf, pint, geo):
    """Earliest collision before ``best`` of a particle i with the lists at ``heads[:m]``.

    i is at (xi, yi) with velocity (vxi, vyi) at time t.  Returns (time,
    partner), (``best``, -1) if none.  The lists are walked
    in that order, each from its head, so that ties resolve as a walk cell
    by cell would.

    No test skips i itself (it sits in one of the lists, at a place the
    branch predictor cannot learn; measured 1.01-1.03x): its separation
    and relative velocity are exactly zero, so its pair time is inf.  The
    partner to exclude (``excl``) is masked at the comparison instead.
    """
    partner = -1
    Lx = geo[LX]
    Ly = geo[LY]
    sigma2 = geo[SIG2]
    for q in range(m):
        j = heads[q]
        while j >= 0:
            s = t - pf[j, T]
            dx = _wrap(pf[j, X] + pf[j, VX] * s - xi, Lx)
            dy = _wrap(pf[j, Y] + pf[j, VY] * s - yi, Ly)
            dt = pair_time_before(dx, dy, pf[j, VX] - vxi, pf[j, VY] - vyi, sigma2, best - t)
            tc = t + dt
            if (tc < best) & (j != excl):
                best = tc
                partner = j
            j = pint[j, NEXT]
    return best, partner


@jit(inline="always")
def _scan_intruders(cc, t, xi, yi, vxi, vyi, excl, best, intr, cstart, clist, geo, counters):
    """Earliest collision with the intruders listed in cell cc before ``best``."""
    Lx = geo[LX]
    Ly = geo[LY]
    R = geo[RAD]
    found = -1
    for m in range(cstart[cc], cstart[cc + 1]):
        k = clist[m]
        if k == excl:
            continue
        dx = _wrap(xi - intr[k, IX], Lx)
        dy = _wrap(yi - intr[k, IY], Ly)
        if intr[k, IKIND] == 0.0:
            reach = intr[k, IA] + R
            dt = pair_time(dx, dy, vxi, vyi, reach * reach)
        else:
            dt, _, _, it = ellipse_time(
                dx,
                dy,
                vxi,
                vyi,
                intr[k, IA],
                intr[k, IB],
                intr[k, ICOS],
                intr[k, ISIN],
                R,
                best - t,
            )
            if it > ELLIPSE_MAXITER:
                counters[C_ELLIPSE] += 1
        tc = t + dt
        if tc < best:
            best = tc
            found = k
    return best, found


@jit(inline="always")
def _crossing(i, t, horizon, pf, pint, geo):
    """Time at which i leaves its cell (``inf`` if not before the horizon).

    Written with selects, not branches: the signs of the velocity components
    are unpredictable, and with branches the two divisions stalled on
    mispredictions (measured: 1.18x on the bath step, 1.06x on elastic
    runs).  Cell column and row are stored: an integer division costs ~40
    cycles.  A division by vx = 0 gives inf or nan, replaced by inf.
    """
    tp = pf[i, T]
    vx = pf[i, VX]
    vy = pf[i, VY]
    bx = pint[i, CX] + 1 if vx > 0.0 else pint[i, CX]
    by = pint[i, CY] + 1 if vy > 0.0 else pint[i, CY]
    tx = tp + (bx * geo[WX] - pf[i, X]) / vx
    ty = tp + (by * geo[WY] - pf[i, Y]) / vy
    tx = INF if vx == 0.0 else tx
    ty = INF if vy == 0.0 else ty
    dx = 1 if vx < 0.0 else 0
    dy = 3 if vy < 0.0 else 2
    if ty < tx:
        tx = ty
        dx = dy
    tx = t if tx < t else tx  # round-off: already on the boundary
    pint[i, XDIR] = dx
    return INF if tx >= horizon else tx


@jit(inline="always")
def _predict(
    i,
    t,
    excl_p,
    excl_w,
    horizon,
    pf,
    pint,
    cell_head,
    geo,
    gi,
    intr,
    cstart,
    clist,
    counters,
    heads,
    qhead,
    inv_w,
    hint,
):
    """Predict particle i afresh at time t: 3x3 cells, own cell's intruders, crossing.

    ``excl_p`` / ``excl_w``: the partner / intruder i has just collided with
    (a pair that just collided cannot meet again before another event).
    ``qhead``, ``inv_w``, ``hint``: the calendar, for the prefetch of the
    bucket of the crossing time (``hint`` True).
    Returns the new heap key.
    """
    s = t - pf[i, T]
    vxi = pf[i, VX]
    vyi = pf[i, VY]
    xi = pf[i, X] + vxi * s
    yi = pf[i, Y] + vyi * s
    ncx = gi[NCX]
    ncy = gi[NCY]
    c = np.int64(pint[i, CELL])
    cx = pint[i, CX]  # stored: an integer division costs ~40 cycles
    cy = pint[i, CY]
    # the crossing first: with ``hint`` (large N, calendar) the bucket its
    # time falls in is prefetched while the cells are scanned, for the link
    # into the queue that follows (right for the ~2 in 3 events that are
    # crossings; measured 1.07x at N = 10^6)
    xt = _crossing(i, t, horizon, pf, pint, geo)
    if hint:
        cq_prefetch(xt, qhead, inv_w)
    xw, xe, rs, rc, rn = _neighbourhood(cx, cy, ncx, ncy)
    m = np.int64(0)  # typed, as every later m: one copy of _gather
    m = _gather(_head(cell_head, rs + xw), heads, m)
    m = _gather(_head(cell_head, rs + cx), heads, m)
    m = _gather(_head(cell_head, rs + xe), heads, m)
    m = _gather(_head(cell_head, rc + xw), heads, m)
    m = _gather(_head(cell_head, rc + cx), heads, m)
    m = _gather(_head(cell_head, rc + xe), heads, m)
    m = _gather(_head(cell_head, rn + xw), heads, m)
    m = _gather(_head(cell_head, rn + cx), heads, m)
    m = _gather(_head(cell_head, rn + xe), heads, m)
    best, partner = _scan_lists(heads, m, t, xi, yi, vxi, vyi, excl_p, horizon, pf, pint, geo)
    kind = NONE
    if partner >= 0:
        kind = PARTICLE
    # without intruders cstart is not read at all: at N = 10^6 it is 13 MB,
    # and its lookup was a cache miss on every prediction (9 % of the samples)
    if (intr.shape[0] > 0) and (cstart[c + 1] > cstart[c]):
        best, k = _scan_intruders(
            c, t, xi, yi, vxi, vyi, excl_w, best, intr, cstart, clist, geo, counters
        )
        if k >= 0:
            kind = INTRUDER
            partner = k
    pint[i, KIND] = kind
    if kind == NONE:
        pf[i, CT] = INF
    else:
        pf[i, CT] = best
        pint[i, PARTNER] = partner
        if kind == PARTICLE:
            pint[i, PCOUNT] = pint[partner, NCOLL]
    pf[i, XT] = xt
    return min(pf[i, CT], xt)


@jit(inline="always")
def _cross(
    i, t, horizon, pf, pint, cell_head, geo, gi, intr, cstart, clist, counters, heads, qhead, inv_w,
    hint,
):  # fmt: skip
    """Move i into the next cell, scan only the newly entered cells; return the key."""
    s = t - pf[i, T]
    pf[i, X] += pf[i, VX] * s
    pf[i, Y] += pf[i, VY] * s
    pf[i, T] = t
    ncx = gi[NCX]
    ncy = gi[NCY]
    c = np.int64(pint[i, CELL])
    cx = pint[i, CX]  # stored: an integer division costs ~40 cycles
    cy = pint[i, CY]
    if hint:  # large N: the old cell's head is likely not cached
        unlink_cold(i, cell_head, c, pint, NEXT, PREV)
    else:
        unlink(i, cell_head, c, pint, NEXT, PREV)
    # only the rare wrap at the box edge branches
    sx, sy = _step_of(pint[i, XDIR])
    cx, x = _step_cell(cx + sx, ncx, pf[i, X], geo[LX])
    cy, y = _step_cell(cy + sy, ncy, pf[i, Y], geo[LY])
    pf[i, X] = x
    pf[i, Y] = y
    c = cy * ncx + cx
    pint[i, CELL] = c
    pint[i, CX] = cx
    pint[i, CY] = cy
    link(i, cell_head, c, pint, NEXT, PREV)
    xt = _crossing(i, t, horizon, pf, pint, geo)
    if hint:  # as in _predict
        cq_prefetch(xt, qhead, inv_w)
    # the three newly entered cells: one step further in the direction of motion
    best = min(pf[i, CT], horizon)
    xi = pf[i, X]
    yi = pf[i, Y]
    vxi = pf[i, VX]
    vyi = pf[i, VY]
    ax = sx * sx
    ay = sy * sy
    m = np.int64(0)
    for q in range(-1, 2):
        xx = cx + sx + q * ay
        yy = cy + sy + q * ax
        if xx < 0:
            xx += ncx
        elif xx >= ncx:
            xx -= ncx
        if yy < 0:
            yy += ncy
        elif yy >= ncy:
            yy -= ncy
        m = _gather(_head(cell_head, yy * ncx + xx), heads, m)
    best, partner = _scan_lists(heads, m, t, xi, yi, vxi, vyi, NO_PARTNER, best, pf, pint, geo)
    if partner >= 0:
        pint[i, KIND] = PARTICLE
        pint[i, PARTNER] = partner
        pint[i, PCOUNT] = pint[partner, NCOLL]
        pf[i, CT] = best
    if (intr.shape[0] > 0) and (cstart[c + 1] > cstart[c]):
        best, k = _scan_intruders(
            c, t, xi, yi, vxi, vyi, NO_PARTNER, best, intr, cstart, clist, geo, counters
        )
        if k >= 0:
            pint[i, KIND] = INTRUDER
            pint[i, PARTNER] = k
            pf[i, CT] = best
    pf[i, XT] = xt
    return min(pf[i, CT], xt)


@jit(inline="always")
def _pair_candidates(i, j, window, xi, yi, vxi, vyi, pf, pint, geo):
    """Offer the collisions of i with j and the rest of j's cell list to both.

    All particles are at the same time (a rebuild has just advanced them),
    so positions are read as stored.  ``window``: time left before the
    horizon.  Since |r + v s|^2 >= r^2 + 2 b s (b = r . v), a pair with
    r^2 - sigma^2 > -2 b window cannot touch before the horizon: rejected
    without the square root (most pairs when the window is a short bath
    step).  Times are local: 0 is the rebuild's time.
    """
    sigma2 = geo[SIG2]
    while j >= 0:
        dx = _wrap(pf[j, X] - xi, geo[LX])
        dy = _wrap(pf[j, Y] - yi, geo[LY])
        dvx = pf[j, VX] - vxi
        dvy = pf[j, VY] - vyi
        b = dx * dvx + dy * dvy
        if may_meet(b, dx * dx + dy * dy - sigma2, window):
            tc = pair_time(dx, dy, dvx, dvy, sigma2)
            if tc < pf[i, CT]:
                pf[i, CT] = tc
                pint[i, PARTNER] = j
            if tc < pf[j, CT]:
                pf[j, CT] = tc
                pint[j, PARTNER] = i
        j = pint[j, NEXT]


@jit
def rebuild(
    t_adv,
    t,
    kick,
    horizon,
    pf,
    pint,
    heap,
    hkey,
    hpos,
    qhead,
    qmeta,
    cell_head,
    geo,
    gi,
    params,
    intr,
    cstart,
    clist,
    counters,
    accum,
    rng_words,
    heads,
):
    """Bring all particles to one time, kick them if asked, predict all afresh (O(N)).

    Every particle is first advanced to the local time ``t_adv`` and its
    clock set to ``t`` (``t_adv - t``: the shift of the local time origin at
    a bath step); with ``kick`` it then gets its bath kick, Gaussian with
    variance ``KICK_SIGMA^2`` per component (REFERENCE.md 1.6), drawn x then
    y for particles 0, 1, ..., N-1 from the PCG64 state ``rng_words``
    (:mod:`.pcg64`), the exact kinetic-energy change added to the injected
    energy.  One pass over the particles instead of two (a
    separate bath step): the rows are touched once per step.  Then every
    candidate and crossing up to ``horizon`` is predicted and the queue
    rebuilt.

    Pairs are visited once (half shell: own cell, then the E, NE, N, NW
    neighbour cells), and the collision offered to both particles, which
    halves the work of a full prediction per particle.  The loop runs over
    particles, not cells (most cells are empty, and skipping them was an
    unpredictable branch per cell), with the heads of the five lists
    gathered first (:func:`_gather`): 63 -> 34 us per rebuild at the
    reference state.  They are gathered for :data:`REBUILD_BLOCK`
    particles at a time and walked in one loop (a loop per particle ended
    on a coin flip, 0 to 5 lists: 1.03x on the driven reference).  Each
    pair is offered with the same orientation as a loop over cells would,
    so candidate times are the same bits.  The
    result is the same candidate set as :func:`_predict` for every
    particle.  ``heads``: int32 work space of :data:`N_HEADS` entries.
    """
    n = pf.shape[0]
    pf = fixed_rows(pf, PF_COLS)
    pint = fixed_rows(pint, PINT_COLS)
    ncx = gi[NCX]
    ncy = gi[NCY]
    window = horizon - t
    sig = params[KICK_SIGMA]
    gain = 0.0
    for i in range(n):
        s = t_adv - pf[i, T]
        vx = pf[i, VX]
        vy = pf[i, VY]
        pf[i, X] += vx * s
        pf[i, Y] += vy * s
        pf[i, T] = t
        if kick:
            kx = sig * standard_normal(rng_words)
            ky = sig * standard_normal(rng_words)
            gain += vx * kx + vy * ky + 0.5 * (kx * kx + ky * ky)
            pf[i, VX] = vx + kx
            pf[i, VY] = vy + ky
        pf[i, CT] = window
        pint[i, PARTNER] = -1
    if kick:
        accum[A_INJECTED] += gain
    # candidate times relative to t (0 for the bath step) while pairs are offered
    # in blocks of REBUILD_BLOCK particles: the non-empty half-shell lists of
    # the whole block are gathered first (head and owner), then walked in one
    # loop, in the order a loop per particle would walk them
    for i0 in range(0, n, REBUILD_BLOCK):
        m = np.int64(0)
        for i in range(i0, min(i0 + REBUILD_BLOCK, n)):
            cx = pint[i, CX]
            xw, xe, _, rc, rn = _neighbourhood(cx, pint[i, CY], ncx, ncy)
            # half shell: the rest of the own cell, then E, NE, N, NW
            m = _gather_owned(pint[i, NEXT], i, heads, m)
            m = _gather_owned(_head(cell_head, rc + xe), i, heads, m)
            m = _gather_owned(_head(cell_head, rn + xe), i, heads, m)
            m = _gather_owned(_head(cell_head, rn + cx), i, heads, m)
            m = _gather_owned(_head(cell_head, rn + xw), i, heads, m)
        for q in range(m):
            i = np.int64(heads[OWNERS + q])
            xi = pf[i, X]
            yi = pf[i, Y]
            vxi = pf[i, VX]
            vyi = pf[i, VY]
            _pair_candidates(i, heads[q], window, xi, yi, vxi, vyi, pf, pint, geo)
    for i in range(n):
        # whether a particle found a partner in the step is a coin flip
        # weighted 15:85 at the reference state.  As conditional expressions
        # on partner >= 0 the three choices became one branch (LLVM); as bit
        # masks and a float select on one float compare (a partner was found
        # iff the candidate time went below the window) there is none
        partner = np.int64(pint[i, PARTNER])
        none = partner >> 63  # all ones if no partner, else 0
        pint[i, KIND] = PARTICLE + none  # NONE = PARTICLE - 1
        pint[i, PCOUNT] = pint[np.uint64((i & none) | (partner & ~none)), NCOLL]
        ct = pf[i, CT]
        pf[i, CT] = ct + t if ct < window else INF
        c = np.int64(pint[i, CELL])
        if cstart[c + 1] > cstart[c]:
            best = pf[i, CT] if pf[i, CT] < horizon else horizon
            best, k = _scan_intruders(
                c,
                t,
                pf[i, X],
                pf[i, Y],
                pf[i, VX],
                pf[i, VY],
                NO_PARTNER,
                best,
                intr,
                cstart,
                clist,
                geo,
                counters,
            )
            if k >= 0:
                pint[i, KIND] = INTRUDER
                pint[i, PARTNER] = k
                pf[i, CT] = best
        xt = _crossing(i, t, horizon, pf, pint, geo)
        pf[i, XT] = xt
        hkey[i] = min(pf[i, CT], xt)
    if params[QUEUE] == 1.0:
        # the heap's array, unused with the calendar, is the fill's work space
        cq_fill(t, hkey, qhead, pint, pf, qmeta, params[Q_INV_W], heap)
    else:
        heapify(hkey, heap, hkey, hpos)
    counters[C_REBUILDS] += 1


@jit
def build_cells(pf, pint, cell_head, geo, gi):
    """Assign every particle to its cell and build the linked lists (O(N)).

    Positions must lie in [0, Lx) x [0, Ly).
    """
    ncx = gi[NCX]
    ncy = gi[NCY]
    cell_head[:] = -1
    for i in range(pf.shape[0]):
        cx = int(pf[i, X] / geo[WX])
        cy = int(pf[i, Y] / geo[WY])
        cx = min(max(cx, 0), ncx - 1)
        cy = min(max(cy, 0), ncy - 1)
        c = cy * ncx + cx
        pint[i, CELL] = c
        pint[i, CX] = cx
        pint[i, CY] = cy
        link(i, cell_head, c, pint, NEXT, PREV)


@jit
def sort_by_cell(pf, pint, pid, cell_head, gi, work_f, work_i, work_pid):
    """Renumber particles in cell order, so that neighbours sit close in memory.

    Only between a resynchronisation and a rebuild: candidates, partners and
    queue entries refer to particle numbers and are all recomputed.  Rows of
    ``pf``, ``pint`` and the original identities ``pid`` move together; each
    particle keeps its cell.  O(N), with (N, 5), (N, 6), (N,) work arrays.
    At large N this keeps the event loop's memory accesses local (the rate
    at N = 10^6 is limited by cache misses).
    """
    n = pf.shape[0]
    m = 0
    for c in range(cell_head.shape[0]):
        i = cell_head[c]
        while i >= 0:
            for q in range(PF_OWN):
                work_f[m, q] = pf[i, q]
            for q in range(N_PINT_OWN):
                work_i[m, q] = pint[i, q]
            work_pid[m] = pid[i]
            m += 1
            i = pint[i, NEXT]
    for i in range(n):
        for q in range(PF_OWN):
            pf[i, q] = work_f[i, q]
        for q in range(N_PINT_OWN):
            pint[i, q] = work_i[i, q]
        pid[i] = work_pid[i]
    # relink, smallest number first in each cell
    cell_head[:] = -1
    for i in range(n - 1, -1, -1):
        link(i, cell_head, np.int64(pint[i, CELL]), pint, NEXT, PREV)
    _ = gi


@jit
def _bath_step(t_step, pf, params, accum, scratch, rng_words):
    """Advance all particles to the step end, kick them with the mean kick removed.

    Only for ``REMOVE_MEAN`` (total momentum conserved), since all kicks must
    be drawn before their mean is known; otherwise :func:`rebuild` draws
    them.  Same draws in the same order as there; the exact kinetic-energy
    change is added to the injected energy; every particle's clock is reset
    to 0.
    """
    pf = fixed_rows(pf, PF_COLS)
    n = pf.shape[0]
    sig = params[KICK_SIGMA]
    for i in range(n):
        s = t_step - pf[i, T]
        pf[i, X] += pf[i, VX] * s
        pf[i, Y] += pf[i, VY] * s
        pf[i, T] = 0.0
    mx = 0.0
    my = 0.0
    for i in range(n):
        kx = sig * standard_normal(rng_words)
        ky = sig * standard_normal(rng_words)
        scratch[i, 0] = kx
        scratch[i, 1] = ky
        mx += kx
        my += ky
    mx /= n
    my /= n
    gain = 0.0
    for i in range(n):
        kx = scratch[i, 0] - mx
        ky = scratch[i, 1] - my
        vx = pf[i, VX]
        vy = pf[i, VY]
        gain += vx * kx + vy * ky + 0.5 * (kx * kx + ky * ky)
        pf[i, VX] = vx + kx
        pf[i, VY] = vy + ky
    accum[A_INJECTED] += gain


@jit
def _collapse_check(pf, params, counters, clock, t_abs):
    """Check whether the collision rate per particle is far above Enskog's at this T."""
    pf = fixed_rows(pf, PF_COLS)
    n = pf.shape[0]
    ncoll = counters[C_PP] - counters[C_CHECK_COUNT]
    elapsed = t_abs - clock[K_CHECK_TIME]
    ke = 0.0
    for i in range(n):
        ke += pf[i, VX] * pf[i, VX] + pf[i, VY] * pf[i, VY]
    T_kin = 0.5 * ke / n  # 2D, m = 1: kinetic energy per particle = T
    counters[C_CHECK_COUNT] = counters[C_PP]
    clock[K_CHECK_TIME] = t_abs
    if elapsed <= 0.0:
        return True
    rate = 2.0 * ncoll / (n * elapsed)
    return rate > params[COLLAPSE_FACTOR] * params[OMEGA_COEF] * math.sqrt(T_kin)


@jit(inline="always")
def _hint_cell(c, rows, pf, pint, cell_head):
    # rows False: hint the list head of cell c; True: the rows it points to
    if rows:
        # no test for an empty cell (-1): a hint never faults, and the test
        # would be a branch the predictor cannot learn
        h = cell_head[c]
        prefetch(pf, h)
        prefetch(pint, h)
    else:
        prefetch(cell_head, c)


@jit(inline="always")
def _hint_3x3(cx, cy, rows, pf, pint, cell_head, gi):
    """:func:`_hint_cell` for the 3 x 3 cells around (cx, cy); returns the centre row's offset."""
    xw, xe, rs, rc, rn = _neighbourhood(cx, cy, gi[NCX], gi[NCY])
    _hint_cell(rs + xw, rows, pf, pint, cell_head)
    _hint_cell(rs + cx, rows, pf, pint, cell_head)
    _hint_cell(rs + xe, rows, pf, pint, cell_head)
    _hint_cell(rc + xw, rows, pf, pint, cell_head)
    _hint_cell(rc + cx, rows, pf, pint, cell_head)
    _hint_cell(rc + xe, rows, pf, pint, cell_head)
    _hint_cell(rn + xw, rows, pf, pint, cell_head)
    _hint_cell(rn + cx, rows, pf, pint, cell_head)
    _hint_cell(rn + xe, rows, pf, pint, cell_head)
    return rc


@jit(inline="always")
def _hint_scan(q, rows, pf, pint, cell_head, cstart, has_intruders, gi):
    """Hint what the next event of particle q will read (:func:`_look_ahead`).

    A crossing: the list it links into and the three cells it enters.
    Anything else: the 3 x 3 cells around q and the partner's rows.
    """
    ncx = gi[NCX]
    ncy = gi[NCY]
    cx = pint[q, CX]
    cy = pint[q, CY]
    if pf[q, CT] > pf[q, XT]:
        sx, sy = _step_of(pint[q, XDIR])
        ax = sx * sx
        ay = sy * sy
        # the cell entered (c1) and the one beyond it (c2)
        c1x = _wrap_index(cx + sx, ncx)
        c1y = _wrap_index(cy + sy, ncy)
        c2x = _wrap_index(c1x + sx, ncx)
        c2y = _wrap_index(c1y + sy, ncy)
        if not rows:
            prefetch(cell_head, c1y * ncx + c1x)
            if has_intruders:
                prefetch(cstart, c1y * ncx + c1x)
        _hint_cell(c2y * ncx + c2x, rows, pf, pint, cell_head)
        lo = _wrap_index(c2y - ax, ncy) * ncx + _wrap_index(c2x - ay, ncx)
        hi = _wrap_index(c2y + ax, ncy) * ncx + _wrap_index(c2x + ay, ncx)
        _hint_cell(lo, rows, pf, pint, cell_head)
        _hint_cell(hi, rows, pf, pint, cell_head)
    else:
        rc = _hint_3x3(cx, cy, rows, pf, pint, cell_head, gi)
        if not rows:
            p = pint[q, PARTNER]
            prefetch(pf, p)
            prefetch(pint, p)
            if has_intruders:
                prefetch(cstart, rc + cx)


@jit(inline="always")
def _hint_partner(q, rows, pf, pint, cell_head, gi):
    """Hint the 3 x 3 cells of q's partner, if q's next event is a collision with a disk.

    After a collision both disks are predicted afresh, and the partner's
    3 x 3 cells reach up to five beyond q's own (:func:`_hint_scan`).  All
    nine are hinted: the six-cell variant that skips q's was no faster.
    ``rows`` as in :func:`_hint_cell`; the partner's own row was hinted
    by :func:`_hint_scan` one event before.
    """
    if (pf[q, CT] <= pf[q, XT]) & (pint[q, KIND] == PARTICLE):
        p = pint[q, PARTNER]
        _hint_3x3(pint[p, CX], pint[p, CY], rows, pf, pint, cell_head, gi)


@jit(inline="always")
def _look_ahead(la, b_now, qhead, pint, pf, cell_head, cstart, has_intruders, gi):
    """Walk the calendar a few bins ahead, one entry per event, and hint the caches.

    At large N an event in global time order lands at a random place in
    memory, and its reads form chains of cache misses: the bucket's list,
    the particle's row, its cells' list heads, the rows those point to.
    The event loop waits on each link in turn.  This cursor walks the
    entries of the bins :data:`LA_START` to :data:`LA_STOP` ahead of the
    current one, one entry per event, and moves each entry one link down
    that chain per event, so that its data is in the cache by the time it
    is popped:

    1. the rows of the next entry in the bucket's list;
    2. for the entry whose rows were hinted one event ago: the list heads of
       the cells its next event will scan, and its partner's rows
       (:func:`_hint_scan`);
    3. for the entry of the step before that: the rows those heads point
       to, and, if its event is a collision with a disk, the list heads of
       the partner's 3 x 3 cells (:func:`_hint_partner`);
    4. for the entry of the step before that: the rows the partner's heads
       point to.

    Hints only (:func:`~drivengas.md._kernels._jit.prefetch`): every read
    the cursor makes is of a valid index, nothing it does changes a result,
    and an entry that has moved since is merely a wasted hint.  Measured
    (``benchmarks/README.md``, sixth round): 1.8x at N = 10^6, a loss below
    N ~ 2 x 10^4, where the data sits in the caches anyway.  Stages 3-4's
    partner cells: 1.02-1.03x at N = 10^6 (eighth round).
    """
    q = la[LA_PREV2]
    if q >= 0:
        _hint_partner(q, np.bool_(True), pf, pint, cell_head, gi)
    q = la[LA_PREV]
    la[LA_PREV2] = q
    if q >= 0:
        _hint_scan(q, np.bool_(True), pf, pint, cell_head, cstart, has_intruders, gi)
        _hint_partner(q, np.bool_(False), pf, pint, cell_head, gi)
    j = la[LA_CUR]
    la[LA_PREV] = j
    if j >= 0:
        _hint_scan(j, np.bool_(False), pf, pint, cell_head, cstart, has_intruders, gi)
        j = pint[j, QNEXT]
    if j < 0:  # end of the bin's list: the next bin, if not far enough ahead
        b = la[LA_BIN]
        ahead = b - b_now
        if (ahead >= LA_STOP) & (ahead < 4 * LA_STOP):
            la[LA_CUR] = -1
            return
        # behind the queue, or far ahead of it (its clock was reset by a
        # rebuild): restart
        b = b + 1 if (ahead + 1 >= LA_START) & (ahead < LA_STOP) else b_now + LA_START
        la[LA_BIN] = b
        j = qhead[b & (qhead.shape[0] - 1)]
    if j >= 0:
        prefetch(pf, j)
        prefetch(pint, j)
    la[LA_CUR] = j


@jit
def run_events(
    pf,
    pint,
    heap,
    hkey,
    hpos,
    qhead,
    qmeta,
    cell_head,
    geo,
    gi,
    params,
    intr,
    cstart,
    clist,
    impulse,
    counters,
    accum,
    clock,
    scratch,
    heads,
    la,
    pid,
    work_f,
    work_i,
    work_pid,
    rng_words,
    target_pp,
    t_end,
):
    """Run the event loop until ``target_pp`` particle collisions or time ``t_end``.

    Parameters
    ----------
    pf, pint, cell_head : numpy.ndarray
        Particle rows ((N, PF_COLS) float64, (N, PINT_COLS) int32,
        C-contiguous: each particle's state and pending event, see the
        column constants) and cell-list heads, modified.
    heap, hkey, hpos, qhead, qmeta : numpy.ndarray
        The event queue: binary heap (:mod:`.heap`) or calendar queue
        (:mod:`.calendar`, which keeps its keys and links in the particle
        rows), as ``params[QUEUE]`` says; ``hkey`` is also the work space of
        the rebuild.
    geo, gi, params, intr, cstart, clist : numpy.ndarray
        Box and cells, physical parameters, intruders and their cell lists.
    impulse : numpy.ndarray
        (K, 2) impulse given to each intruder [m R / time], accumulated.
    counters, accum, clock : numpy.ndarray
        Event counters, energy / virial sums, and the clock, accumulated.
    scratch : numpy.ndarray
        (N, 2) float64 work space for the kicks.
    heads : numpy.ndarray
        int32 work space (:data:`N_HEADS` entries): the list heads of the cells
        an event scans, and of the rebuild's pair search.
    la : numpy.ndarray
        int64 (:data:`N_LA`): the look-ahead cursor (:func:`_look_ahead`),
        used when ``la[LA_ON]`` is 1 (calendar queue only); its hints change
        no result.
    pid, work_f, work_i, work_pid : numpy.ndarray
        Original particle numbers (permuted with the rows) and the work
        space of :func:`sort_by_cell` (may be empty if sorting is off).
    rng_words : numpy.ndarray
        uint64 (4): the state of the kicks' PCG64 generator
        (:mod:`.pcg64`), advanced in place.
    target_pp : int
        Stop right after the collision that brings ``counters[C_PP]`` to it.
    t_end : float
        Absolute time at which to stop (``inf``: none) [time].

    Returns
    -------
    int
        :data:`OK`, :data:`COLLAPSE` (collision rate per particle above
        ``COLLAPSE_FACTOR`` x Enskog's), :data:`NO_EVENTS` (nothing will ever
        happen) or :data:`ELLIPSE_FAILURE` (the ellipse solver did not
        converge; the collision was handled at its last iterate).
    """
    pf = fixed_rows(pf, PF_COLS)
    pint = fixed_rows(pint, PINT_COLS)
    dt = params[DT]
    bath = dt < INF
    horizon = dt if bath else INF
    alpha = params[ALPHA]
    alpha_w = params[ALPHA_W]
    v_thr = params[V_THR]
    check_every = int(params[CHECK_EVERY])
    Lx = geo[LX]
    Ly = geo[LY]
    use_cq = params[QUEUE] == 1.0
    inv_w = params[Q_INV_W]
    has_intruders = intr.shape[0] > 0
    look_ahead = use_cq and la[LA_ON] != 0  # the cursor and the bucket hints
    warm = np.bool_(False)  # the popped particle's bucket, the current one, is cached
    # last calendar bin that can hold an event (keys are < horizon or inf)
    b_last = int(horizon * inv_w) if horizon * inv_w < 2.0**62 else 2**62
    t_off = counters[C_STEP_INDEX] * dt if bath else 0.0
    t_end_local = t_end - t_off
    if counters[C_READY] == 0:
        t0 = clock[K_TIME]
        rebuild(
            t0,
            t0,
            np.bool_(False),
            horizon,
            pf,
            pint,
            heap,
            hkey,
            hpos,
            qhead,
            qmeta,
            cell_head,
            geo,
            gi,
            params,
            intr,
            cstart,
            clist,
            counters,
            accum,
            rng_words,
            heads,
        )
        counters[C_READY] = 1
    status = OK
    ell0 = counters[C_ELLIPSE]
    while counters[C_PP] < target_pp:
        if use_cq:
            i, tev = cq_top(qhead, pint, pf, qmeta, inv_w, b_last)
        else:
            i = heap[0]
            tev = hkey[0]
        if bath and tev >= dt:
            if dt > t_end_local:
                clock[K_TIME] = t_end_local
                break
            kick = params[KICK_SIGMA] > 0.0
            # with the mean kick removed, all kicks are drawn before the rebuild
            kick_in_rebuild = kick and params[REMOVE_MEAN] == 0.0
            t_adv = dt
            if kick and not kick_in_rebuild:
                _bath_step(dt, pf, params, accum, scratch, rng_words)
                t_adv = 0.0
            if kick:
                counters[C_STEPS] += 1
            counters[C_STEP_INDEX] += 1
            sort_every = int(params[SORT_EVERY])
            if sort_every > 0 and counters[C_STEP_INDEX] % sort_every == 0:
                sort_by_cell(pf, pint, pid, cell_head, gi, work_f, work_i, work_pid)
                counters[C_SORTS] += 1
            t_off = counters[C_STEP_INDEX] * dt
            t_end_local = t_end - t_off
            clock[K_TIME] = 0.0
            rebuild(
                t_adv,
                0.0,
                kick_in_rebuild,
                horizon,
                pf,
                pint,
                heap,
                hkey,
                hpos,
                qhead,
                qmeta,
                cell_head,
                geo,
                gi,
                params,
                intr,
                cstart,
                clist,
                counters,
                accum,
                rng_words,
                heads,
            )
            continue
        if tev > t_end_local:
            clock[K_TIME] = t_end_local
            break
        if (tev == INF) | (i < 0):
            # (i >= 0 from here on also spares numba's negative-index fix-up
            # at every use of i: measured 1.04x on elastic runs)
            status = NO_EVENTS
            break
        t = tev
        clock[K_TIME] = t
        counters[C_EVENTS] += 1
        if look_ahead:
            _look_ahead(la, qmeta[0], qhead, pint, pf, cell_head, cstart, has_intruders, gi)
        if pf[i, CT] <= pf[i, XT]:
            kind = pint[i, KIND]
            if kind == PARTICLE:
                j = np.int64(pint[i, PARTNER])
                if pint[j, NCOLL] != pint[i, PCOUNT]:
                    counters[C_INVALID] += 1
                    key = _predict(
                        i,
                        t,
                        NO_PARTNER,
                        NO_PARTNER,
                        horizon,
                        pf,
                        pint,
                        cell_head,
                        geo,
                        gi,
                        intr,
                        cstart,
                        clist,
                        counters,
                        heads,
                        qhead,
                        inv_w,
                        look_ahead,
                    )
                    _q_update(i, key, use_cq, heap, hkey, hpos, qhead, pint, pf, inv_w, warm)
                    continue
                s = t - pf[i, T]
                pf[i, X] += pf[i, VX] * s
                pf[i, Y] += pf[i, VY] * s
                pf[i, T] = t
                s = t - pf[j, T]
                pf[j, X] += pf[j, VX] * s
                pf[j, Y] += pf[j, VY] * s
                pf[j, T] = t
                dx = _wrap(pf[j, X] - pf[i, X], Lx)
                dy = _wrap(pf[j, Y] - pf[i, Y], Ly)
                fx, fy, loss, vir, approach, ok = pair_rule(
                    dx, dy, pf[j, VX] - pf[i, VX], pf[j, VY] - pf[i, VY], alpha, v_thr
                )
                if ok:
                    pf[i, VX] += fx
                    pf[i, VY] += fy
                    pf[j, VX] -= fx
                    pf[j, VY] -= fy
                    accum[A_VIRIAL] += vir
                    accum[A_LOST_PP] += loss
                    accum[A_APPROACH] += approach
                    counters[C_PP] += 1
                else:
                    counters[C_NULL] += 1
                pint[i, NCOLL] += 1
                pint[j, NCOLL] += 1
                key = _predict(
                    i,
                    t,
                    j,
                    NO_PARTNER,
                    horizon,
                    pf,
                    pint,
                    cell_head,
                    geo,
                    gi,
                    intr,
                    cstart,
                    clist,
                    counters,
                    heads,
                    qhead,
                    inv_w,
                    look_ahead,
                )
                # at large N (cursor on) i's calendar link waits until j is
                # predicted, its bucket hinted now: 1.08x at N = 10^6, while
                # queue work moved earlier lost (benchmarks/README.md, tenth
                # round).  The queue sees the same operations in the same order.
                key_i = key
                if look_ahead:
                    cq_prefetch(key, qhead, inv_w)
                else:
                    _q_update(i, key, use_cq, heap, hkey, hpos, qhead, pint, pf, inv_w, warm)
                key = _predict(
                    j,
                    t,
                    i,
                    NO_PARTNER,
                    horizon,
                    pf,
                    pint,
                    cell_head,
                    geo,
                    gi,
                    intr,
                    cstart,
                    clist,
                    counters,
                    heads,
                    qhead,
                    inv_w,
                    look_ahead,
                )
                if look_ahead:
                    _q_update(i, key_i, use_cq, heap, hkey, hpos, qhead, pint, pf, inv_w, warm)
                # j's bucket is a random one: at large N (the cursor on), not cached
                _q_update(j, key, use_cq, heap, hkey, hpos, qhead, pint, pf, inv_w, look_ahead)
                if counters[C_PP] - counters[C_CHECK_COUNT] >= check_every:
                    if _collapse_check(pf, params, counters, clock, t + t_off):
                        status = COLLAPSE
                        break
            elif kind == INTRUDER:
                k = np.int64(pint[i, PARTNER])
                s = t - pf[i, T]
                pf[i, X] += pf[i, VX] * s
                pf[i, Y] += pf[i, VY] * s
                pf[i, T] = t
                dx = _wrap(pf[i, X] - intr[k, IX], Lx)
                dy = _wrap(pf[i, Y] - intr[k, IY], Ly)
                if intr[k, IKIND] == 0.0:
                    nx = dx  # unnormalised: wall_rule divides by n . n
                    ny = dy
                else:
                    ct = intr[k, ICOS]
                    st = intr[k, ISIN]
                    _, nu, nw = ellipse_distance(
                        ct * dx + st * dy, -st * dx + ct * dy, intr[k, IA], intr[k, IB]
                    )
                    nx = ct * nu - st * nw
                    ny = st * nu + ct * nw
                dvx, dvy, loss, ok = wall_rule(pf[i, VX], pf[i, VY], nx, ny, alpha_w, v_thr)
                if ok:
                    pf[i, VX] += dvx
                    pf[i, VY] += dvy
                    impulse[k, 0] -= dvx
                    impulse[k, 1] -= dvy
                    accum[A_LOST_WALL] += loss
                    counters[C_WALL] += 1
                else:
                    counters[C_NULL] += 1
                pint[i, NCOLL] += 1
                key = _predict(
                    i,
                    t,
                    NO_PARTNER,
                    k,
                    horizon,
                    pf,
                    pint,
                    cell_head,
                    geo,
                    gi,
                    intr,
                    cstart,
                    clist,
                    counters,
                    heads,
                    qhead,
                    inv_w,
                    look_ahead,
                )
                _q_update(i, key, use_cq, heap, hkey, hpos, qhead, pint, pf, inv_w, warm)
            else:  # no candidate and no crossing before the horizon: cannot pop
                status = NO_EVENTS
                break
        else:
            counters[C_CROSS] += 1
            key = _cross(
                i,
                t,
                horizon,
                pf,
                pint,
                cell_head,
                geo,
                gi,
                intr,
                cstart,
                clist,
                counters,
                heads,
                qhead,
                inv_w,
                look_ahead,
            )
            _q_update(i, key, use_cq, heap, hkey, hpos, qhead, pint, pf, inv_w, warm)
    if status == OK and counters[C_ELLIPSE] > ell0:
        status = ELLIPSE_FAILURE
    return status
