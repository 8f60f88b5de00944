"""Prediction: a particle's next collision candidate and cell crossing, after an event.

Contract: :func:`predict` finds afresh the earliest collision of particle i
with the particles of its 3 x 3 cells (3 x 3 x 3 in three dimensions) and
the intruders listed in its own cell, and its next crossing, before the
horizon (the end of the bath step); :func:`cross` moves i into the cell it
crosses into and scans only the three (nine) newly entered cells, keeping
the candidate it had.  Both store the candidate (kind, partner, partner's
counter, time) and the crossing in i's rows and return its queue key, the
earlier of the two.

Intruders are listed in every cell their R-offset shape overlaps (CSR
arrays ``cstart``, ``clist``); a particle checks only the intruders of its
own cell (at contact its centre lies in a cell that lists the intruder).
"""

from __future__ import annotations

import numpy as np

from ._jit import jit, prefetch
from .calendar import cq_prefetch
from .cells import (
    crossing_time,
    gather,
    layers,
    list_head,
    neighbourhood,
    step_cell,
    step_of,
    wrap,
)
from .collision import (
    ELLIPSE_MAXITER,
    ellipse_time,
    pair_time,
    pair_time_before,
    pair_time_of_lanes,
)
from .layout import (
    C_ELLIPSE,
    CELL,
    CT,
    CX,
    CY,
    CZ,
    DIMENSIONS,
    DISK,
    IA,
    IB,
    ICOS,
    IKIND,
    INTRUDER,
    ISIN,
    IX,
    IY,
    IZ,
    KIND,
    LX,
    LY,
    LZ,
    NCOLL,
    NCX,
    NCY,
    NCZ,
    NEXT,
    NONE,
    PAIR_BLOCK,
    PARTICLE,
    PARTNER,
    PCOUNT,
    PREV,
    R_C,
    R_DVX,
    R_DVY,
    R_DVZ,
    R_DX,
    R_DY,
    R_DZ,
    R_PARTNER,
    R_REACH,
    R_TIME,
    RAD,
    SIG2,
    VX,
    VY,
    VZ,
    XDIR,
    XT,
    T,
    X,
    Y,
    Z,
)
from .links import link, unlink, unlink_cold

INF = np.inf
# "no partner to exclude", an int64 and not the literal -1, which would make
# a signature of its own (engine.py, "Compilation")
NO_PARTNER = np.int64(-1)


@jit(inline="always")
def scan_lists(heads, m, t, xi, yi, vxi, vyi, excl, best, pf, pint, geo, zi, vzi, rows):
    """Earliest collision before ``best`` of a particle i with the lists at ``heads[:m]``.

    i is at (xi, yi, zi) with velocity (vxi, vyi, vzi) at time t (zi, vzi:
    three dimensions only).  Returns (time, partner), (``best``, -1) if
    none.  The lists are walked in that order, each from its head, so that
    ties resolve as a walk cell by cell would.

    No test skips i itself (it sits in one of the lists, at a place the
    branch predictor cannot learn; measured 1.01-1.03x): its separation
    and relative velocity are exactly zero, so its pair time is inf.  The
    partner to exclude (``excl``) is masked at the comparison instead.

    Spheres (``rows``: the work space ``pair_rows``, unused for disks): a
    scan meets about 15 candidates in 27 cells at eta = 0.3, against 3-4
    for disks, most of them rejected by the tests whose outcome is a coin
    flip to the branch predictor.  Their separations are therefore copied
    into ``rows`` and timed in blocks (:func:`earliest_of_block`), which
    gives the same partner and time (the same tests, in the same order).
    """
    partner = -1
    Lx = geo[LX]
    Ly = geo[LY]
    if DIMENSIONS == 3:
        Lz = geo[LZ]
    sigma2 = geo[SIG2]
    if DIMENSIONS == 3:
        # the rows of every list's first sphere asked for at once, before the
        # walk (1.11x at N = 10^6, 1.03x at N = 4000)
        for q in range(m):
            prefetch(pf, heads[q])
            prefetch(pint, heads[q])
        k = np.int64(0)
        for q in range(m):
            j = heads[q]
            while j >= 0:
                if k == PAIR_BLOCK:  # (never at eta <= 0.49 and cells of 2R)
                    best, partner = earliest_of_block(
                        rows, k, t, excl, best, partner, Lx, Ly, Lz, sigma2
                    )
                    k = np.int64(0)
                s = t - pf[j, T]
                put_row(
                    rows, k,
                    pf[j, X] + pf[j, VX] * s - xi,
                    pf[j, Y] + pf[j, VY] * s - yi,
                    pf[j, Z] + pf[j, VZ] * s - zi,
                    pf[j, VX] - vxi, pf[j, VY] - vyi, pf[j, VZ] - vzi,
                    j,
                )  # fmt: skip
                k += 1
                j = pint[j, NEXT]
        return earliest_of_block(rows, k, t, excl, best, partner, Lx, Ly, Lz, sigma2)
    for q in range(m):
        j = heads[q]
        while j >= 0:
            s = t - pf[j, T]
            dx = wrap(pf[j, X] + pf[j, VX] * s - xi, Lx)
            dy = wrap(pf[j, Y] + pf[j, VY] * s - yi, Ly)
            # (disks only: the spheres' scan is the block above)
            dt = pair_time_before(dx, dy, pf[j, VX] - vxi, pf[j, VY] - vyi, sigma2, best - t)
            tc = t + dt
            if (tc < best) & (j != excl):
                best = tc
                partner = j
            j = pint[j, NEXT]
    return best, partner


@jit(inline="always")
def padded_block(rows, k):
    """Pad the ``k`` candidates in ``rows`` with resting pairs to whole vectors of four.

    Returns the padded length, so that a vectorised loop over the block
    has no scalar remainder, whose square roots and divisions would not
    overlap.  A resting pair (no relative velocity) never meets.
    """
    padded = (k + 3) & ~3
    for q in range(k, padded):
        rows[R_DVX * PAIR_BLOCK + q] = 0.0
        rows[R_DVY * PAIR_BLOCK + q] = 0.0
        rows[R_DVZ * PAIR_BLOCK + q] = 0.0
    return padded


@jit(inline="always")
def put_row(rows, k, dx, dy, dz, dvx, dvy, dvz, j):
    """Write candidate j's separation and relative velocity (unwrapped) as row k of ``rows``."""
    rows[R_DX * PAIR_BLOCK + k] = dx
    rows[R_DY * PAIR_BLOCK + k] = dy
    rows[R_DZ * PAIR_BLOCK + k] = dz
    rows[R_DVX * PAIR_BLOCK + k] = dvx
    rows[R_DVY * PAIR_BLOCK + k] = dvy
    rows[R_DVZ * PAIR_BLOCK + k] = dvz
    rows[R_PARTNER * PAIR_BLOCK + k] = j


@jit(inline="always")
def row_motion(rows, q, Lx, Ly, Lz):
    """Row q's separation (the nearest image) and relative velocity: dx, dy, dz, dvx, dvy, dvz."""
    return (
        wrap(rows[R_DX * PAIR_BLOCK + q], Lx),
        wrap(rows[R_DY * PAIR_BLOCK + q], Ly),
        wrap(rows[R_DZ * PAIR_BLOCK + q], Lz),
        rows[R_DVX * PAIR_BLOCK + q],
        rows[R_DVY * PAIR_BLOCK + q],
        rows[R_DVZ * PAIR_BLOCK + q],
    )


@jit(inline="always")
def earliest_of_block(rows, k, t, excl, best, partner, Lx, Ly, Lz, sigma2):
    """The earliest collision before ``best`` among the ``k`` candidates in ``rows`` (3D).

    ``rows`` holds, per candidate, its separation from the sphere i and
    their relative velocity at time t, unwrapped, and its index
    (``R_DX`` ... ``R_PARTNER``).  Returns (time, partner): ``best`` and
    ``partner`` if none is earlier.

    Two loops.  The first computes every pair time without a branch, so
    that the compiler vectorises it: the nearest image, b = r . v,
    c = r^2 - sigma^2 and the root c / (-b + sqrt(b^2 - v^2 c)) of
    :func:`~.collision.pair_time_before`; inf for a receding pair or one
    that misses, 0 for an overlap.  The second takes the earliest in the
    order of the scan, with :func:`~.collision.pair_time_before`'s tests
    against the window ``best - t`` as it narrows, and the excluded
    partner masked: the partner and the time are the scalar scan's, to the
    bit.
    """
    window = best - t
    for q in range(padded_block(rows, k)):
        dx, dy, dz, dvx, dvy, dvz = row_motion(rows, q, Lx, Ly, Lz)
        b, c, time = pair_time_of_lanes(dx, dy, dz, dvx, dvy, dvz, sigma2)
        reach = -2.0 * b
        # the window tests at the block's window, which only narrows later
        meets = (time < window) & ((c <= 0.0) | (c < reach * window))
        rows[R_TIME * PAIR_BLOCK + q] = time if meets else INF
        rows[R_C * PAIR_BLOCK + q] = c
        rows[R_REACH * PAIR_BLOCK + q] = reach
    for q in range(k):
        dt = rows[R_TIME * PAIR_BLOCK + q]
        tc = t + dt
        if tc < best:  # rare once a candidate is known: the exact tests only then
            c = rows[R_C * PAIR_BLOCK + q]
            window = best - t
            if (
                (dt < window)
                & ((c <= 0.0) | (c < rows[R_REACH * PAIR_BLOCK + q] * window))
                & (rows[R_PARTNER * PAIR_BLOCK + q] != excl)
            ):
                best = tc
                partner = np.int64(rows[R_PARTNER * PAIR_BLOCK + q])
    return best, partner


@jit(inline="always")
def scan_intruders(
    cc, t, xi, yi, vxi, vyi, excl, best, intr, cstart, clist, geo, counters, zi, vzi
):  # fmt: skip
    """Earliest collision with the intruders listed in cell cc before ``best``.

    (zi, vzi: the particle's z and vz, three dimensions only, where every
    intruder is a sphere.)
    """
    Lx = geo[LX]
    Ly = geo[LY]
    Lz = geo[LZ] if DIMENSIONS == 3 else 0.0
    R = geo[RAD]
    found = -1
    for m in range(cstart[cc], cstart[cc + 1]):
        k = clist[m]
        if k == excl:
            continue
        dx = wrap(xi - intr[k, IX], Lx)
        dy = wrap(yi - intr[k, IY], Ly)
        dz = 0.0
        if DIMENSIONS == 3:
            dz = wrap(zi - intr[k, IZ], Lz)
        if DIMENSIONS == 3 or intr[k, IKIND] == DISK:
            reach = intr[k, IA] + R
            dt = pair_time(dx, dy, vxi, vyi, reach * reach, dz, vzi)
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
def gather_layer(cell_head, layer, xw, cx, xe, rs, rc, rn, heads, m):
    """:func:`~.cells.gather` the 3 x 3 cells around column cx of the rows rs, rc, rn.

    ``layer``: the offset of their layer (0 in two dimensions); the cells
    in the order S (W, centre, E), then the centre row, then N.
    """
    m = gather(list_head(cell_head, layer + rs + xw), heads, m)
    m = gather(list_head(cell_head, layer + rs + cx), heads, m)
    m = gather(list_head(cell_head, layer + rs + xe), heads, m)
    m = gather(list_head(cell_head, layer + rc + xw), heads, m)
    m = gather(list_head(cell_head, layer + rc + cx), heads, m)
    m = gather(list_head(cell_head, layer + rc + xe), heads, m)
    m = gather(list_head(cell_head, layer + rn + xw), heads, m)
    m = gather(list_head(cell_head, layer + rn + cx), heads, m)
    m = gather(list_head(cell_head, layer + rn + xe), heads, m)
    return m


@jit(inline="always")
def predict(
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
    rows,
    qhead,
    inv_w,
    hint,
):
    """Predict particle i afresh at time t: 3x3 (3x3x3) cells, own cell's intruders, crossing.

    ``excl_p`` / ``excl_w``: the partner / intruder i has just collided with
    (a pair that just collided cannot meet again before another event).
    ``rows``: the spheres' candidate rows (:func:`scan_lists`).
    ``qhead``, ``inv_w``, ``hint``: the calendar, for the prefetch of the
    bucket of the crossing time (``hint`` True).
    Returns the new heap key.
    """
    s = t - pf[i, T]
    vxi = pf[i, VX]
    vyi = pf[i, VY]
    xi = pf[i, X] + vxi * s
    yi = pf[i, Y] + vyi * s
    zi = vzi = 0.0
    if DIMENSIONS == 3:
        vzi = pf[i, VZ]
        zi = pf[i, Z] + vzi * s
    ncx = gi[NCX]
    ncy = gi[NCY]
    c = np.int64(pint[i, CELL])
    cx = pint[i, CX]  # stored: an integer division costs ~40 cycles
    cy = pint[i, CY]
    # the crossing first: with ``hint`` (large N, calendar) the bucket its
    # time falls in is prefetched while the cells are scanned, for the link
    # into the queue that follows (right for the ~2 in 3 events that are
    # crossings; measured 1.07x at N = 10^6)
    xt = crossing_time(i, t, horizon, pf, pint, geo)
    if hint:
        cq_prefetch(xt, qhead, inv_w)
    xw, xe, rs, rc, rn = neighbourhood(cx, cy, ncx, ncy)
    m = np.int64(0)  # typed, as every later m: one copy of gather
    layer = above = np.int64(0)
    if DIMENSIONS == 3:
        below, layer, above = layers(np.int64(pint[i, CZ]), gi[NCZ], ncx * ncy)
        m = gather_layer(cell_head, below, xw, cx, xe, rs, rc, rn, heads, m)
    m = gather_layer(cell_head, layer, xw, cx, xe, rs, rc, rn, heads, m)
    if DIMENSIONS == 3:
        m = gather_layer(cell_head, above, xw, cx, xe, rs, rc, rn, heads, m)
    best, partner = scan_lists(
        heads, m, t, xi, yi, vxi, vyi, excl_p, horizon, pf, pint, geo, zi, vzi, rows
    )
    kind = NONE
    if partner >= 0:
        kind = PARTICLE
    # without intruders cstart is not read at all: at N = 10^6 it is 13 MB,
    # and its lookup was a cache miss on every prediction (9 % of the samples)
    if (intr.shape[0] > 0) and (cstart[c + 1] > cstart[c]):
        best, k = scan_intruders(
            c, t, xi, yi, vxi, vyi, excl_w, best, intr, cstart, clist, geo, counters, zi, vzi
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
def entered_row(p, bx, by, bz, ax, ay, az, ncx, ncy, ncz, cell_head, heads, m):
    """:func:`~.cells.gather` row p (-1, 0, 1) of the cells a crossing enters.

    (bx, by, bz): the entered cell one step beyond the old one, unwrapped;
    (ax, ay, az): the squares of the step, 1 along the axis crossed.  The
    row runs along the first axis across the step (y for an x step, else
    x), row p lies p cells along the second (z, or y for a z step; 3D
    only).  In two dimensions row 0 is the whole line of three cells.
    """
    if DIMENSIONS == 3:
        zz = bz + p * (ax + ay)
        zz = zz + ncz if zz < 0 else (zz - ncz if zz >= ncz else zz)
    for q in range(-1, 2):
        xx = bx + q * ay
        yy = by + q * ax
        if DIMENSIONS == 3:
            xx += q * az
            yy += p * az
        if xx < 0:
            xx += ncx
        elif xx >= ncx:
            xx -= ncx
        if yy < 0:
            yy += ncy
        elif yy >= ncy:
            yy -= ncy
        c = yy * ncx + xx
        if DIMENSIONS == 3:
            c += zz * (ncx * ncy)
        m = gather(list_head(cell_head, c), heads, m)
    return m


@jit(inline="always")
def cross(
    i, t, horizon, pf, pint, cell_head, geo, gi, intr, cstart, clist, counters, heads, rows, qhead,
    inv_w, hint,
):  # fmt: skip
    """Move i into the next cell, scan only the newly entered cells; return the key."""
    s = t - pf[i, T]
    pf[i, X] += pf[i, VX] * s
    pf[i, Y] += pf[i, VY] * s
    if DIMENSIONS == 3:
        pf[i, Z] += pf[i, VZ] * s
    pf[i, T] = t
    ncx = gi[NCX]
    ncy = gi[NCY]
    ncz = gi[NCZ] if DIMENSIONS == 3 else np.int64(1)
    c = np.int64(pint[i, CELL])
    cx = pint[i, CX]  # stored: an integer division costs ~40 cycles
    cy = pint[i, CY]
    if hint:  # large N: the old cell's head is likely not cached
        unlink_cold(i, cell_head, c, pint, NEXT, PREV)
    else:
        unlink(i, cell_head, c, pint, NEXT, PREV)
    # only the rare wrap at the box edge branches
    sx, sy, sz = step_of(pint[i, XDIR])
    cx, x = step_cell(cx + sx, ncx, pf[i, X], geo[LX])
    cy, y = step_cell(cy + sy, ncy, pf[i, Y], geo[LY])
    pf[i, X] = x
    pf[i, Y] = y
    c = cy * ncx + cx
    cz = 0
    if DIMENSIONS == 3:
        cz, z = step_cell(pint[i, CZ] + sz, ncz, pf[i, Z], geo[LZ])
        pf[i, Z] = z
        c += cz * (ncx * ncy)
        pint[i, CZ] = cz
    pint[i, CELL] = c
    pint[i, CX] = cx
    pint[i, CY] = cy
    link(i, cell_head, c, pint, NEXT, PREV)
    xt = crossing_time(i, t, horizon, pf, pint, geo)
    if hint:  # as in predict
        cq_prefetch(xt, qhead, inv_w)
    # the newly entered cells: one step further in the direction of motion
    best = min(pf[i, CT], horizon)
    xi = pf[i, X]
    yi = pf[i, Y]
    vxi = pf[i, VX]
    vyi = pf[i, VY]
    zi = vzi = 0.0
    if DIMENSIONS == 3:
        zi = pf[i, Z]
        vzi = pf[i, VZ]
    ax = sx * sx
    ay = sy * sy
    az = sz * sz
    bx = cx + sx
    by = cy + sy
    bz = cz + sz
    m = np.int64(0)
    m = entered_row(np.int64(0), bx, by, bz, ax, ay, az, ncx, ncy, ncz, cell_head, heads, m)
    if DIMENSIONS == 3:
        m = entered_row(np.int64(-1), bx, by, bz, ax, ay, az, ncx, ncy, ncz, cell_head, heads, m)
        m = entered_row(np.int64(1), bx, by, bz, ax, ay, az, ncx, ncy, ncz, cell_head, heads, m)
    best, partner = scan_lists(
        heads, m, t, xi, yi, vxi, vyi, NO_PARTNER, best, pf, pint, geo, zi, vzi, rows
    )
    if partner >= 0:
        pint[i, KIND] = PARTICLE
        pint[i, PARTNER] = partner
        pint[i, PCOUNT] = pint[partner, NCOLL]
        pf[i, CT] = best
    if (intr.shape[0] > 0) and (cstart[c + 1] > cstart[c]):
        best, k = scan_intruders(
            c, t, xi, yi, vxi, vyi, NO_PARTNER, best, intr, cstart, clist, geo, counters, zi, vzi
        )
        if k >= 0:
            pint[i, KIND] = INTRUDER
            pint[i, PARTNER] = k
            pf[i, CT] = best
    pf[i, XT] = xt
    return min(pf[i, CT], xt)
