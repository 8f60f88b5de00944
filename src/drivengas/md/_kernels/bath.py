"""Bath steps and rebuilds: all particles brought to one time, kicked, and predicted afresh in O(N).

Contract: :func:`rebuild` advances every particle to a common time, kicks
it if asked (the bath), predicts every candidate and crossing up to the
horizon with a half-shell pair search, and rebuilds the event queue;
:func:`bath_step` draws the kicks first when their mean is to be removed.
The kicks are Gaussian, drawn x then y (then z, in three dimensions) for
particles 0, 1, ..., N-1 from the PCG64 state ``rng_words`` (:mod:`.pcg64`),
and the exact kinetic-energy change is added to the injected energy.

Local time: times run from 0 to ``dt`` within a bath step.  At the end of
each step all particles are advanced to it, kicked (if driven), the clock is
reset to 0 and the queue rebuilt.  Predictions never look past the end of
the step (the horizon).
"""

from __future__ import annotations

import numpy as np

from ._jit import fixed_rows, jit
from .calendar import cq_fill
from .cells import crossing_time, gather_owned, layers, list_head, neighbourhood, wrap
from .collision import may_meet, pair_time
from .heap import heapify
from .layout import (
    A_INJECTED,
    C_REBUILDS,
    CELL,
    CT,
    CX,
    CY,
    CZ,
    DIMENSIONS,
    INTRUDER,
    KICK_SIGMA,
    KIND,
    LX,
    LY,
    LZ,
    NCOLL,
    NCX,
    NCY,
    NCZ,
    NEXT,
    OWNERS,
    PAIR_BLOCK,
    PARTICLE,
    PARTNER,
    PCOUNT,
    PF_COLS,
    PINT_COLS,
    Q_INV_W,
    QUEUE,
    QUEUE_CALENDAR,
    R_DVX,
    R_DVY,
    R_DVZ,
    R_DX,
    R_DY,
    R_DZ,
    R_OWNER,
    R_PARTNER,
    R_TIME,
    REBUILD_BLOCK,
    SIG2,
    VX,
    VY,
    VZ,
    XT,
    T,
    X,
    Y,
    Z,
)
from .pcg64 import standard_normal
from .predict import NO_PARTNER, padded_block, put_row, row_motion, scan_intruders

INF = np.inf


@jit(inline="always")
def _offer(i, j, tc, pf, pint):
    """Offer the pair time ``tc`` of i and j to both: each keeps the earlier candidate."""
    if tc < pf[i, CT]:
        pf[i, CT] = tc
        pint[i, PARTNER] = j
    if tc < pf[j, CT]:
        pf[j, CT] = tc
        pint[j, PARTNER] = i


@jit(inline="always")
def _pair_candidates(i, j, window, xi, yi, vxi, vyi, pf, pint, geo):
    """Offer the collisions of disk i with j and the rest of j's cell list to both.

    All particles are at the same time (a rebuild has just advanced them),
    so positions are read as stored.  ``window``: time left before the
    horizon.  Since |r + v s|^2 >= r^2 + 2 b s (b = r . v), a pair with
    r^2 - sigma^2 > -2 b window cannot touch before the horizon: rejected
    without the square root (most pairs when the window is a short bath
    step).  Times are local: 0 is the rebuild's time.  (Spheres:
    :func:`_offer_block`.)
    """
    sigma2 = geo[SIG2]
    while j >= 0:
        dx = wrap(pf[j, X] - xi, geo[LX])
        dy = wrap(pf[j, Y] - yi, geo[LY])
        dvx = pf[j, VX] - vxi
        dvy = pf[j, VY] - vyi
        b = dx * dvx + dy * dvy
        c = dx * dx + dy * dy - sigma2
        if may_meet(b, c, window):
            # (the z arguments given: one signature, that of scan_intruders' call)
            tc = pair_time(dx, dy, dvx, dvy, sigma2, 0.0, 0.0)
            _offer(i, j, tc, pf, pint)
        j = pint[j, NEXT]


@jit(inline="always")
def _offer_block(rows, k, window, pf, pint, geo):
    """Offer the ``k`` pairs in ``rows`` to both of their spheres (3D: :func:`_pair_candidates`).

    ``rows``: per pair, the separation and relative velocity of the
    partner from the owner, unwrapped, and both indices (``R_DX`` ...
    ``R_OWNER``).  A first loop without a branch, which the compiler
    vectorises, takes the nearest images and :func:`may_meet`'s filter;
    then the pairs it lets by are timed (:func:`pair_time`) and offered in
    their order: the same offers, in the same order, as
    :func:`_pair_candidates` makes.  (Computing every pair's time in the
    first loop instead, as :func:`~.predict.earliest_of_block` does, ran
    the driven 3D reference at 0.98 of the rate: at a bath step's window
    few pairs pass the filter.)
    """
    sigma2 = geo[SIG2]
    Lx = geo[LX]
    Ly = geo[LY]
    Lz = geo[LZ]
    for q in range(padded_block(rows, k)):
        dx, dy, dz, dvx, dvy, dvz = row_motion(rows, q, Lx, Ly, Lz)
        b = dx * dvx + dy * dvy + dz * dvz
        c = dx * dx + dy * dy + dz * dz - sigma2
        rows[R_DX * PAIR_BLOCK + q] = dx
        rows[R_DY * PAIR_BLOCK + q] = dy
        rows[R_DZ * PAIR_BLOCK + q] = dz
        rows[R_TIME * PAIR_BLOCK + q] = 1.0 if may_meet(b, c, window) else 0.0
    for q in range(k):
        if rows[R_TIME * PAIR_BLOCK + q] != 0.0:
            tc = pair_time(
                rows[R_DX * PAIR_BLOCK + q], rows[R_DY * PAIR_BLOCK + q],
                rows[R_DVX * PAIR_BLOCK + q], rows[R_DVY * PAIR_BLOCK + q], sigma2,
                rows[R_DZ * PAIR_BLOCK + q], rows[R_DVZ * PAIR_BLOCK + q],
            )  # fmt: skip
            i = np.int64(rows[R_OWNER * PAIR_BLOCK + q])
            j = np.int64(rows[R_PARTNER * PAIR_BLOCK + q])
            _offer(i, j, tc, pf, pint)


@jit
def rebuild(t_adv, t, kick, horizon, arrays, rng_words):
    """Bring all particles to one time, kick them if asked, predict all afresh (O(N)).

    Every particle is first advanced to the local time ``t_adv`` and its
    clock set to ``t`` (``t_adv - t``: the shift of the local time origin at
    a bath step); with ``kick`` it then gets its bath kick, Gaussian with
    variance ``KICK_SIGMA^2`` per component (``docs/physics/model.md``, the heat bath), drawn x then
    y (then z) for particles 0, 1, ..., N-1 from the PCG64 state ``rng_words``
    (:mod:`.pcg64`), the exact kinetic-energy change added to the injected
    energy.  One pass over the particles instead of two (a
    separate bath step): the rows are touched once per step.  Then every
    candidate and crossing up to ``horizon`` is predicted and the queue
    rebuilt.

    Pairs are visited once (half shell: own cell, then the E, NE, N, NW
    neighbour cells, and in three dimensions the nine cells of the layer
    above), and the collision offered to both particles, which
    halves the work of a full prediction per particle.  The loop runs over
    particles, not cells (most cells are empty, and skipping them was an
    unpredictable branch per cell), with the heads of the five lists
    gathered first (:func:`gather`): 63 -> 34 us per rebuild at the
    reference state.  They are gathered for :data:`REBUILD_BLOCK`
    particles at a time and walked in one loop (a loop per particle ended
    on a coin flip, 0 to 5 lists: 1.03x on the driven reference).  Each
    pair is offered with the same orientation as a loop over cells would,
    so candidate times are the same bits.  The
    result is the same candidate set as :func:`predict` for every
    particle.  Spheres meet about 6 pairs per half shell at eta = 0.2,
    against 1-2 for disks: their pairs are filtered in blocks, without a
    branch (:func:`_offer_block`).
    ``arrays.heads``: the work space of the pair search
    (:data:`~drivengas.md._kernels.layout.N_HEADS` entries),
    ``arrays.pair_rows`` that of the spheres' blocks, ``arrays.hkey`` that
    of the queue's keys.

    Parameters
    ----------
    t_adv, t : float
        Local time to advance to, and the particles' clock after it [time].
    kick : bool
        Give every particle its bath kick.
    horizon : float
        End of the bath step (``inf``: none) [time, local].
    arrays : EngineArrays
        The engine's arrays (:mod:`.layout`), modified.
    rng_words : numpy.ndarray
        uint64 (4): the kicks' PCG64 state, advanced in place.
    """
    pf = fixed_rows(arrays.pf, PF_COLS)
    pint = fixed_rows(arrays.pint, PINT_COLS)
    n = pf.shape[0]
    heap, hkey, hpos = arrays.heap, arrays.hkey, arrays.hpos
    qhead, qmeta, cell_head = arrays.qhead, arrays.qmeta, arrays.cell_head
    geo, gi, params, intr = arrays.geo, arrays.gi, arrays.params, arrays.intr
    cstart, clist, counters = arrays.cstart, arrays.clist, arrays.counters
    accum, heads, rows = arrays.accum, arrays.heads, arrays.pair_rows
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
        if DIMENSIONS == 3:
            vz = pf[i, VZ]
            pf[i, Z] += vz * s
        pf[i, T] = t
        if kick:
            kx = sig * standard_normal(rng_words)
            ky = sig * standard_normal(rng_words)
            dot = vx * kx + vy * ky
            k2 = kx * kx + ky * ky
            if DIMENSIONS == 3:
                kz = sig * standard_normal(rng_words)
                dot += vz * kz
                k2 += kz * kz
                pf[i, VZ] = vz + kz
            gain += dot + 0.5 * k2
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
            xw, xe, rs, rc, rn = neighbourhood(cx, pint[i, CY], ncx, ncy)
            layer = up = np.int64(0)
            if DIMENSIONS == 3:
                _, layer, up = layers(np.int64(pint[i, CZ]), gi[NCZ], ncx * ncy)
            # half shell: the rest of the own cell, then E, NE, N, NW
            m = gather_owned(pint[i, NEXT], i, heads, m)
            m = gather_owned(list_head(cell_head, layer + rc + xe), i, heads, m)
            m = gather_owned(list_head(cell_head, layer + rn + xe), i, heads, m)
            m = gather_owned(list_head(cell_head, layer + rn + cx), i, heads, m)
            m = gather_owned(list_head(cell_head, layer + rn + xw), i, heads, m)
            if DIMENSIONS == 3:  # and the 3 x 3 cells of the layer above
                for row in (rs, rc, rn):
                    m = gather_owned(list_head(cell_head, up + row + xw), i, heads, m)
                    m = gather_owned(list_head(cell_head, up + row + cx), i, heads, m)
                    m = gather_owned(list_head(cell_head, up + row + xe), i, heads, m)
        if DIMENSIONS == 3:
            # spheres: the pairs copied into rows and timed in blocks (_offer_block)
            k = np.int64(0)
            for q in range(m):
                i = np.int64(heads[OWNERS + q])
                j = heads[q]
                while j >= 0:
                    if k == PAIR_BLOCK:
                        _offer_block(rows, k, window, pf, pint, geo)
                        k = np.int64(0)
                    put_row(
                        rows, k,
                        pf[j, X] - pf[i, X], pf[j, Y] - pf[i, Y], pf[j, Z] - pf[i, Z],
                        pf[j, VX] - pf[i, VX], pf[j, VY] - pf[i, VY], pf[j, VZ] - pf[i, VZ],
                        j,
                    )  # fmt: skip
                    rows[R_OWNER * PAIR_BLOCK + k] = i
                    k += 1
                    j = pint[j, NEXT]
            _offer_block(rows, k, window, pf, pint, geo)
            continue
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
            zi = vzi = 0.0
            if DIMENSIONS == 3:
                zi = pf[i, Z]
                vzi = pf[i, VZ]
            best, k = scan_intruders(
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
                zi,
                vzi,
            )
            if k >= 0:
                pint[i, KIND] = INTRUDER
                pint[i, PARTNER] = k
                pf[i, CT] = best
        xt = crossing_time(i, t, horizon, pf, pint, geo)
        pf[i, XT] = xt
        hkey[i] = min(pf[i, CT], xt)
    if arrays.iparams[QUEUE] == QUEUE_CALENDAR:
        # the heap's array, unused with the calendar, is the fill's work space
        cq_fill(t, hkey, qhead, pint, pf, qmeta, params[Q_INV_W], heap)
    else:
        heapify(hkey, heap, hkey, hpos)
    counters[C_REBUILDS] += 1


@jit
def bath_step(t_step, arrays, rng_words):
    """Advance all particles to the step end, kick them with the mean kick removed.

    Only for ``REMOVE_MEAN`` (total momentum conserved), since all kicks must
    be drawn before their mean is known; otherwise :func:`rebuild` draws
    them.  Same draws in the same order as there; the exact kinetic-energy
    change is added to the injected energy; every particle's clock is reset
    to 0.  ``arrays.scratch`` holds the kicks.
    """
    pf = fixed_rows(arrays.pf, PF_COLS)
    scratch, accum = arrays.scratch, arrays.accum
    n = pf.shape[0]
    sig = arrays.params[KICK_SIGMA]
    for i in range(n):
        s = t_step - pf[i, T]
        pf[i, X] += pf[i, VX] * s
        pf[i, Y] += pf[i, VY] * s
        if DIMENSIONS == 3:
            pf[i, Z] += pf[i, VZ] * s
        pf[i, T] = 0.0
    mx = 0.0
    my = 0.0
    mz = 0.0
    for i in range(n):
        kx = sig * standard_normal(rng_words)
        ky = sig * standard_normal(rng_words)
        scratch[i, 0] = kx
        scratch[i, 1] = ky
        mx += kx
        my += ky
        if DIMENSIONS == 3:
            kz = sig * standard_normal(rng_words)
            scratch[i, 2] = kz
            mz += kz
    mx /= n
    my /= n
    mz /= n
    gain = 0.0
    for i in range(n):
        kx = scratch[i, 0] - mx
        ky = scratch[i, 1] - my
        vx = pf[i, VX]
        vy = pf[i, VY]
        dot = vx * kx + vy * ky
        k2 = kx * kx + ky * ky
        if DIMENSIONS == 3:
            kz = scratch[i, 2] - mz
            vz = pf[i, VZ]
            dot += vz * kz
            k2 += kz * kz
            pf[i, VZ] = vz + kz
        gain += dot + 0.5 * k2
        pf[i, VX] = vx + kx
        pf[i, VY] = vy + ky
    accum[A_INJECTED] += gain
