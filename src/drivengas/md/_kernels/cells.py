"""Cell lists and crossings: the grid of 2R cells, its neighbourhoods, when a particle leaves one.

Contract: every particle is in the linked list of its cell (``cell_head``,
the links ``pint[:, NEXT]``, ``pint[:, PREV]``; :mod:`.links`), with its cell
index, column and row stored in its row (an integer division costs ~40
cycles).  :func:`build_cells` makes the lists from the positions,
:func:`sort_by_cell` renumbers the particles in cell order,
:func:`crossing_time` says when a disk leaves its cell, and the small
helpers wrap separations, cell columns and rows around the periodic box and
gather the list heads a scan walks.

Cells have a side >= 2R: after a crossing only the newly entered row or
column of three cells (in 3D: the plane of nine) is scanned
(:func:`~drivengas.md._kernels.predict.cross`), the rest of the
neighbourhood having been scanned before.  In three dimensions cell
(cx, cy, cz) is number (cz ncy + cy) ncx + cx, and a neighbourhood is the
3 x 3 x 3 block: three layers of the 3 x 3 cells around (cx, cy).
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import jit
from .layout import (
    CELL,
    CX,
    CY,
    CZ,
    DIMENSIONS,
    N_PINT_OWN,
    NCX,
    NCY,
    NCZ,
    NEXT,
    OWNERS,
    PF_OWN,
    PREV,
    VX,
    VY,
    VZ,
    WX,
    WY,
    WZ,
    XDIR,
    T,
    X,
    Y,
    Z,
)
from .links import link

INF = math.inf


@jit(inline="always")
def wrap(d, L):
    # nearest image of a separation that is at most one box length off
    if d > 0.5 * L:
        return d - L
    if d < -0.5 * L:
        return d + L
    return d


@jit(inline="always")
def wrap_index(c, n):
    # a cell column (row) at most one step outside [0, n), wrapped without a division
    return c + n if c < 0 else (c - n if c >= n else c)


@jit(inline="always")
def step_cell(c, n, x, L):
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
def step_of(d):
    """The one-cell step (sx, sy, sz) of crossing direction d (0: +x, 1: -x, ..., 5: -z).

    As arithmetic, not a four-way (six-way) branch: the direction of a
    crossing is unpredictable.  sz is 0 in two dimensions.
    """
    sz = 0
    if DIMENSIONS == 3:
        sz = int(d == 4) - int(d == 5)
    return int(d == 0) - int(d == 1), int(d == 2) - int(d == 3), sz


@jit(inline="always")
def neighbourhood(cx, cy, ncx, ncy):
    """Columns W, E and row offsets S, C, N (row x ncx) around cell (cx, cy), periodic."""
    xw = cx - 1 if cx > 0 else ncx - 1
    xe = cx + 1 if cx + 1 < ncx else 0
    rs = (cy - 1 if cy > 0 else ncy - 1) * ncx
    rn = (cy + 1 if cy + 1 < ncy else 0) * ncx
    return xw, xe, rs, cy * ncx, rn


@jit(inline="always")
def layers(cz, ncz, ncxy):
    """Layer offsets below, at and above layer cz (layer x ncxy, ncxy = ncx ncy), periodic (3D)."""
    below = (cz - 1 if cz > 0 else ncz - 1) * ncxy
    above = (cz + 1 if cz + 1 < ncz else 0) * ncxy
    return below, cz * ncxy, above


@jit(inline="always")
def list_head(cell_head, c):
    """``cell_head[c]`` for a cell index c >= 0, without numba's negative-index fix-up.

    An int64 index that LLVM cannot prove non-negative (a sum of row
    offset and column) is wrapped by numba at every read (shift, and, add);
    an unsigned one is not.
    """
    return cell_head[np.uint64(c)]


@jit(inline="always")
def gather(h, heads, m):
    """Append the list head ``h`` to ``heads[:m]`` if the cell is not empty; new m.

    Without a branch: most cells are empty (0.3 disks per 2R cell at phi =
    0.24), and a walk per cell ended on a coin flip the branch predictor
    cannot learn.  The heads of all cells to scan are gathered first and
    walked in one loop (measured 1.9x on the rebuild's pair search).
    """
    heads[m] = h
    return m + (h >= 0)


@jit(inline="always")
def gather_owned(h, i, heads, m):
    """:func:`gather` for the rebuild: also note the particle i whose list it is."""
    heads[np.uint64(m)] = h
    heads[np.uint64(OWNERS + m)] = i
    return m + (h >= 0)


@jit(inline="always")
def crossing_time(i, t, horizon, pf, pint, geo):
    """Time at which i leaves its cell (``inf`` if not before the horizon).

    Written with selects, not branches: the signs of the velocity components
    are unpredictable, and with branches the two divisions stalled on
    mispredictions (measured: 1.18x on the bath step, 1.06x on elastic
    runs).  Cell column and row are stored: an integer division costs ~40
    cycles.  A division by vx = 0 gives inf or nan, replaced by inf.  In
    three dimensions the z wall is the third candidate, tested last.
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
    if DIMENSIONS == 3:
        vz = pf[i, VZ]
        bz = pint[i, CZ] + 1 if vz > 0.0 else pint[i, CZ]
        tz = tp + (bz * geo[WZ] - pf[i, Z]) / vz
        tz = INF if vz == 0.0 else tz
        dz = 5 if vz < 0.0 else 4
        if tz < tx:
            tx = tz
            dx = dz
    tx = t if tx < t else tx  # round-off: already on the boundary
    pint[i, XDIR] = dx
    return INF if tx >= horizon else tx


@jit
def build_cells(arrays):
    """Assign every particle to its cell and build the linked lists (O(N)).

    Positions must lie in [0, Lx) x [0, Ly) (x [0, Lz)).  ``arrays``: the
    engine's arrays (:class:`~drivengas.md._kernels.layout.EngineArrays`);
    writes ``cell_head`` and the cell columns of ``pint``.
    """
    pf, pint, cell_head, geo, gi = arrays.pf, arrays.pint, arrays.cell_head, arrays.geo, arrays.gi
    ncx = gi[NCX]
    ncy = gi[NCY]
    cell_head[:] = -1
    for i in range(pf.shape[0]):
        cx = int(pf[i, X] / geo[WX])
        cy = int(pf[i, Y] / geo[WY])
        cx = min(max(cx, 0), ncx - 1)
        cy = min(max(cy, 0), ncy - 1)
        c = cy * ncx + cx
        if DIMENSIONS == 3:
            ncz = gi[NCZ]
            cz = min(max(int(pf[i, Z] / geo[WZ]), 0), ncz - 1)
            c += cz * ncx * ncy
            pint[i, CZ] = cz
        pint[i, CELL] = c
        pint[i, CX] = cx
        pint[i, CY] = cy
        link(i, cell_head, c, pint, NEXT, PREV)


@jit
def sort_by_cell(arrays):
    """Renumber particles in cell order, so that neighbours sit close in memory.

    Only between a resynchronisation and a rebuild: candidates, partners and
    queue entries refer to particle numbers and are all recomputed.  Rows of
    ``pf``, ``pint`` and the original identities ``pid`` move together; each
    particle keeps its cell.  O(N), with the work arrays ``work_f``,
    ``work_i``, ``work_pid`` of ``arrays`` (the engine's,
    :class:`~drivengas.md._kernels.layout.EngineArrays`).  At large N this
    keeps the event loop's memory accesses local (the rate at N = 10^6 is
    limited by cache misses).
    """
    pf, pint, pid, cell_head = arrays.pf, arrays.pint, arrays.pid, arrays.cell_head
    work_f, work_i, work_pid = arrays.work_f, arrays.work_i, arrays.work_pid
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
