"""Cache hints for large N: a cursor that walks the calendar ahead of the event loop.

Contract: :func:`look_ahead`, called once per event, walks the calendar a
few bins ahead of the current one and prefetches, one link of the chain per
event, what each entry's event will read.  Hints only: it changes no
result (a test runs with it on and off and compares the bits).

Events popped in time order land at random places in memory, and each
one's reads are chains of cache misses.  With the cursor on, a collision
links i into its new calendar bucket only after j has been predicted
(``docs/developer/engine.md``).
"""

from __future__ import annotations

import numpy as np

from ._jit import jit, prefetch
from .cells import layers, neighbourhood, step_of, wrap_index
from .layout import (
    CT,
    CX,
    CY,
    CZ,
    DIMENSIONS,
    KIND,
    LA_BIN,
    LA_CUR,
    LA_PREV,
    LA_PREV2,
    NCX,
    NCY,
    NCZ,
    PARTICLE,
    PARTNER,
    QNEXT,
    XDIR,
    XT,
)

LA_START = 2  # bins ahead of the current one at which the cursor (re)starts
LA_STOP = 6  # bins ahead at which it waits for the queue to catch up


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
def _hint_layer(layer, cx, xw, xe, rs, rc, rn, rows, pf, pint, cell_head):
    # _hint_cell for the 3 x 3 cells of one layer (offset ``layer``)
    _hint_cell(layer + rs + xw, rows, pf, pint, cell_head)
    _hint_cell(layer + rs + cx, rows, pf, pint, cell_head)
    _hint_cell(layer + rs + xe, rows, pf, pint, cell_head)
    _hint_cell(layer + rc + xw, rows, pf, pint, cell_head)
    _hint_cell(layer + rc + cx, rows, pf, pint, cell_head)
    _hint_cell(layer + rc + xe, rows, pf, pint, cell_head)
    _hint_cell(layer + rn + xw, rows, pf, pint, cell_head)
    _hint_cell(layer + rn + cx, rows, pf, pint, cell_head)
    _hint_cell(layer + rn + xe, rows, pf, pint, cell_head)


@jit(inline="always")
def _hint_3x3(cx, cy, cz, rows, pf, pint, cell_head, gi):
    """:func:`_hint_cell` for the 3 x 3 (3 x 3 x 3) cells around (cx, cy, cz); the centre's index.

    (cz: the layer, three dimensions only.)
    """
    ncx = gi[NCX]
    xw, xe, rs, rc, rn = neighbourhood(cx, cy, ncx, gi[NCY])
    layer = np.int64(0)
    if DIMENSIONS == 3:
        below, layer, above = layers(cz, gi[NCZ], ncx * gi[NCY])
        _hint_layer(below, cx, xw, xe, rs, rc, rn, rows, pf, pint, cell_head)
        _hint_layer(above, cx, xw, xe, rs, rc, rn, rows, pf, pint, cell_head)
    _hint_layer(layer, cx, xw, xe, rs, rc, rn, rows, pf, pint, cell_head)
    return layer + rc + cx


@jit(inline="always")
def _hint_scan(q, rows, pf, pint, cell_head, cstart, has_intruders, gi):
    """Hint what the next event of particle q will read (:func:`look_ahead`).

    A crossing: the list it links into and the three (nine) cells it enters.
    Anything else: the 3 x 3 (3 x 3 x 3) cells around q and the partner's rows.
    """
    ncx = gi[NCX]
    ncy = gi[NCY]
    cx = pint[q, CX]
    cy = pint[q, CY]
    cz = np.int64(pint[q, CZ]) if DIMENSIONS == 3 else np.int64(0)
    if pf[q, CT] > pf[q, XT]:
        sx, sy, sz = step_of(pint[q, XDIR])
        ax = sx * sx
        ay = sy * sy
        # the cell entered (c1) and the one beyond it (c2)
        c1x = wrap_index(cx + sx, ncx)
        c1y = wrap_index(cy + sy, ncy)
        c2x = wrap_index(c1x + sx, ncx)
        c2y = wrap_index(c1y + sy, ncy)
        c1 = c1y * ncx + c1x
        if DIMENSIONS == 3:
            ncz = gi[NCZ]
            c1z = wrap_index(cz + sz, ncz)
            c1 += c1z * (ncx * ncy)
        if not rows:
            prefetch(cell_head, c1)
            if has_intruders:
                prefetch(cstart, c1)
        if DIMENSIONS == 2:
            _hint_cell(c2y * ncx + c2x, rows, pf, pint, cell_head)
            lo = wrap_index(c2y - ax, ncy) * ncx + wrap_index(c2x - ay, ncx)
            hi = wrap_index(c2y + ax, ncy) * ncx + wrap_index(c2x + ay, ncx)
            _hint_cell(lo, rows, pf, pint, cell_head)
            _hint_cell(hi, rows, pf, pint, cell_head)
        else:
            # the plane of nine cells two steps ahead, across the step
            # (offsets as in predict.entered_row)
            az = sz * sz
            c2z = wrap_index(c1z + sz, ncz)
            for row in range(-1, 2):
                for r in range(-1, 2):
                    fx = wrap_index(c2x + r * (ay + az), ncx)
                    fy = wrap_index(c2y + r * ax + row * az, ncy)
                    fz = wrap_index(c2z + row * (ax + ay), ncz)
                    _hint_cell((fz * ncy + fy) * ncx + fx, rows, pf, pint, cell_head)
    else:
        centre = _hint_3x3(cx, cy, cz, rows, pf, pint, cell_head, gi)
        if not rows:
            p = pint[q, PARTNER]
            prefetch(pf, p)
            prefetch(pint, p)
            if has_intruders:
                prefetch(cstart, centre)


@jit(inline="always")
def _hint_partner(q, rows, pf, pint, cell_head, gi):
    """Hint the 3 x 3 (3 x 3 x 3) cells of q's partner, if q's next event is a pair collision.

    After a collision both particles are predicted afresh, and the partner's
    3 x 3 cells reach up to five beyond q's own (:func:`_hint_scan`).  All
    nine are hinted: the six-cell variant that skips q's was no faster.
    ``rows`` as in :func:`_hint_cell`; the partner's own row was hinted
    by :func:`_hint_scan` one event before.
    """
    if (pf[q, CT] <= pf[q, XT]) & (pint[q, KIND] == PARTICLE):
        p = pint[q, PARTNER]
        cz = np.int64(pint[p, CZ]) if DIMENSIONS == 3 else np.int64(0)
        _hint_3x3(pint[p, CX], pint[p, CY], cz, rows, pf, pint, cell_head, gi)


@jit(inline="always")
def look_ahead(la, b_now, qhead, pint, pf, cell_head, cstart, has_intruders, gi):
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
    (``docs/developer/engine.md``): 1.8x at N = 10^6, a loss below
    N ~ 2 x 10^4, where the data sits in the caches anyway.  Stages 3-4's
    partner cells: 1.02-1.03x at N = 10^6.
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
