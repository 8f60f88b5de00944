"""The event loop: one compiled call that pops events, applies them and predicts again.

Contract: :func:`run_events` advances a state (the arrays declared in
:mod:`.layout`, carried in one :class:`~drivengas.md._kernels.layout.EngineArrays`)
until a target number of particle-particle collisions or a target time,
inside one compiled call, and returns a status code (:data:`OK`,
:data:`COLLAPSE`, ...); it never raises and never grows an array.

The loop's helpers live by job: :mod:`.cells` (cell lists, crossings),
:mod:`.predict` (a particle's next candidate and crossing), :mod:`.bath`
(kicks and the O(N) rebuild), :mod:`.hints` (cache hints at large N), and
the queues (:mod:`.calendar`, :mod:`.heap`), the collision physics
(:mod:`.collision`) and the bath's random numbers (:mod:`.pcg64`).  They
are compiled once each and inlined by LLVM into this loop
(:func:`~drivengas.md._kernels._jit.jit`); the numba cache of every kernel
is keyed on the sources of the whole package, so that a change to any
helper recompiles the loop.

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
  of three cells is scanned (:mod:`.cells`, :mod:`.predict`);
- local time: times run from 0 to ``dt`` within a bath step, and at its end
  all particles are advanced, kicked and predicted afresh (:mod:`.bath`).

Indexing (it costs as much as the arithmetic here): the kernels on the
event loop's path (:func:`run_events`, the rebuild, the bath step and
the collapse check) first view the rows through
:func:`~drivengas.md._kernels._jit.fixed_rows`, so that the row widths are
compile-time constants, and the popped particle is tested for >= 0 once,
so that numba's negative-index fix-up drops out of its every use
(``docs/developer/engine.md``).  The arrays arrive as one tuple,
read by name once at the top; the helpers called per event take the
arrays they use, as before (no tuple is passed per event).

Compilation: numba compiles a helper once per distinct signature, and a
literal argument (``-1``, ``True``) or an int32 index read from ``pint``
where another call site passes an int64 makes a signature of its own.
Call sites therefore pass particle and cell indices as int64
(``np.int64(pint[i, PARTNER])``) and flags, counts and "no partner" as
typed values (``np.bool_(True)``, ``np.int64(0)``,
:data:`~drivengas.md._kernels.predict.NO_PARTNER`): one copy of each
helper, except the list links, one per kind of list (their columns are
literals).  LLVM still specialises every inlined copy for its constants.
That took ``Simulation.compile()`` from an empty cache from 36.6 to 20.3 s
(medians of three; ``docs/developer/engine.md``), and a test
checks the counts.
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import fixed_rows, jit
from .bath import bath_step, rebuild
from .calendar import cq_prefetch, cq_top, cq_update
from .cells import sort_by_cell, wrap
from .collision import (
    ellipse_distance,
    pair_impulse,
    pair_rule,
    polar_bin,
    surface_bin,
    wall_impulse,
    wall_rule,
)
from .heap import heap_update
from .hints import look_ahead
from .layout import (
    A_APPROACH,
    A_LOST_PP,
    A_LOST_WALL,
    A_VIRIAL,
    ALPHA,
    ALPHA_W,
    C_CHECK_COUNT,
    C_CROSS,
    C_ELLIPSE,
    C_EVENTS,
    C_INVALID,
    C_NULL,
    C_PP,
    C_READY,
    C_SORTS,
    C_STEP_INDEX,
    C_STEPS,
    C_WALL,
    C_WALL_CHECK,
    CHECK_EVERY,
    COLLAPSE,
    COLLAPSE_FACTOR,
    CT,
    DIMENSIONS,
    DISK,
    DT,
    ELLIPSE_FAILURE,
    IA,
    IB,
    ICOS,
    IKIND,
    INTRUDER,
    ISIN,
    IX,
    IY,
    IZ,
    K_CHECK_TIME,
    K_TIME,
    KICK_SIGMA,
    KIND,
    LA_ON,
    LX,
    LY,
    LZ,
    NCOLL,
    NO_EVENTS,
    OK,
    OMEGA_COEF,
    PARTICLE,
    PARTNER,
    PCOUNT,
    PF_COLS,
    PINT_COLS,
    Q_INV_W,
    QUEUE,
    QUEUE_CALENDAR,
    REMOVE_MEAN,
    SORT_EVERY,
    V_THR,
    VX,
    VY,
    VZ,
    XT,
    T,
    X,
    Y,
    Z,
)
from .predict import NO_PARTNER, cross, predict

INF = math.inf


@jit(inline="always")
def _q_update(i, key, use_cq, heap, hkey, hpos, qhead, pint, pf, inv_w, cold):
    # the one place where the event loop talks to its queue; ``cold``: i's
    # bucket is likely not in the cache (calendar.cq_update)
    if use_cq:
        cq_update(i, key, qhead, pint, pf, inv_w, cold)
    else:
        heap_update(i, key, heap, hkey, hpos)


@jit
def _check_due(counters, check_every):
    """Whether ``check_every`` collisions, gas-gas and gas-intruder, followed the last check."""
    done = counters[C_PP] - counters[C_CHECK_COUNT] + counters[C_WALL] - counters[C_WALL_CHECK]
    return done >= check_every


@jit
def _collapse_check(arrays, t_abs):
    """Check whether the collision rate per particle is far above the expected one at this T.

    The rate counts a gas-gas collision for both particles and a
    gas-intruder one for its particle, against ``params[OMEGA_COEF]``
    sqrt(T), which counts them the same way: a particle caught in a cusp
    between two intruders (their surfaces one gas diameter apart) collides
    without end in a finite time, as a collapsing cluster does.
    ``t_abs``: the absolute time [time]; the check's counts and time are
    updated in ``arrays.counters``, ``arrays.clock``.
    """
    pf = fixed_rows(arrays.pf, PF_COLS)
    params, counters, clock = arrays.params, arrays.counters, arrays.clock
    n = pf.shape[0]
    ncoll = 2 * (counters[C_PP] - counters[C_CHECK_COUNT]) + (
        counters[C_WALL] - counters[C_WALL_CHECK]
    )
    elapsed = t_abs - clock[K_CHECK_TIME]
    ke = 0.0
    for i in range(n):
        v2 = pf[i, VX] * pf[i, VX] + pf[i, VY] * pf[i, VY]
        if DIMENSIONS == 3:
            v2 += pf[i, VZ] * pf[i, VZ]
        ke += v2
    # m = 1: the kinetic energy per particle is T (2D), 3 T / 2 (3D)
    T_kin = 0.5 * ke / n if DIMENSIONS == 2 else ke / (3.0 * n)
    counters[C_CHECK_COUNT] = counters[C_PP]
    counters[C_WALL_CHECK] = counters[C_WALL]
    clock[K_CHECK_TIME] = t_abs
    if elapsed <= 0.0:
        return True
    rate = ncoll / (n * elapsed)
    return rate > params[COLLAPSE_FACTOR] * params[OMEGA_COEF] * math.sqrt(T_kin)


@jit
def run_events(arrays, rng_words, target_pp, t_end):
    """Run the event loop until ``target_pp`` particle collisions or time ``t_end``.

    Parameters
    ----------
    arrays : EngineArrays
        The engine's arrays (:data:`~drivengas.md._kernels.layout.FIELDS`),
        modified in place: the particle rows ``pf``, ``pint`` (each
        particle's state and pending event), the cell lists, the event
        queue (binary heap, :mod:`.heap`, or calendar queue,
        :mod:`.calendar`, as ``iparams[QUEUE]`` says), the impulse given to
        each intruder [m R / time], its moment about the intruder's centre
        [m R^2 / time] and its normal part by contact angle [m R / time]
        (``surface_impulse``, :func:`.collision.surface_bin`, on a sphere
        :func:`.collision.polar_bin`), the counters, sums and clock, the
        look-ahead cursor ``la`` (:mod:`.hints`; on when ``la[LA_ON]`` is 1,
        calendar queue only; its hints change no result), and the work
        space.  Read only: the box and cells, the parameters, the intruders
        and their cell lists.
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
    pf = fixed_rows(arrays.pf, PF_COLS)
    pint = fixed_rows(arrays.pint, PINT_COLS)
    heap, hkey, hpos = arrays.heap, arrays.hkey, arrays.hpos
    qhead, qmeta, cell_head = arrays.qhead, arrays.qmeta, arrays.cell_head
    geo, gi, params, iparams = arrays.geo, arrays.gi, arrays.params, arrays.iparams
    intr, cstart, clist, impulse = arrays.intr, arrays.cstart, arrays.clist, arrays.impulse
    angular_impulse, surface_impulse = arrays.angular_impulse, arrays.surface_impulse
    counters, accum, clock = arrays.counters, arrays.accum, arrays.clock
    heads, la = arrays.heads, arrays.la
    if DIMENSIONS == 3:
        rows = arrays.pair_rows
    else:
        rows = hkey  # (the disks' scans take no rows: any float64 vector will do)
    dt = params[DT]
    bath = dt < INF
    horizon = dt if bath else INF
    alpha = params[ALPHA]
    alpha_w = params[ALPHA_W]
    v_thr = params[V_THR]
    check_every = iparams[CHECK_EVERY]
    Lx = geo[LX]
    Ly = geo[LY]
    Lz = geo[LZ] if DIMENSIONS == 3 else 0.0
    use_cq = iparams[QUEUE] == QUEUE_CALENDAR
    inv_w = params[Q_INV_W]
    has_intruders = intr.shape[0] > 0
    hinting = use_cq and la[LA_ON] != 0  # the cursor and the bucket hints
    warm = np.bool_(False)  # the popped particle's bucket, the current one, is cached
    # last calendar bin that can hold an event (keys are < horizon or inf)
    b_last = int(horizon * inv_w) if horizon * inv_w < 2.0**62 else 2**62
    t_off = counters[C_STEP_INDEX] * dt if bath else 0.0
    t_end_local = t_end - t_off
    if counters[C_READY] == 0:
        t0 = clock[K_TIME]
        rebuild(t0, t0, np.bool_(False), horizon, arrays, rng_words)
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
            kick_in_rebuild = kick and iparams[REMOVE_MEAN] == 0
            t_adv = dt
            if kick and not kick_in_rebuild:
                bath_step(dt, arrays, rng_words)
                t_adv = 0.0
            if kick:
                counters[C_STEPS] += 1
            counters[C_STEP_INDEX] += 1
            sort_every = iparams[SORT_EVERY]
            if sort_every > 0 and counters[C_STEP_INDEX] % sort_every == 0:
                sort_by_cell(arrays)
                counters[C_SORTS] += 1
            t_off = counters[C_STEP_INDEX] * dt
            t_end_local = t_end - t_off
            clock[K_TIME] = 0.0
            rebuild(t_adv, 0.0, kick_in_rebuild, horizon, arrays, rng_words)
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
        if hinting:
            look_ahead(la, qmeta[0], qhead, pint, pf, cell_head, cstart, has_intruders, gi)
        if pf[i, CT] <= pf[i, XT]:
            kind = pint[i, KIND]
            if kind == PARTICLE:
                j = np.int64(pint[i, PARTNER])
                if pint[j, NCOLL] != pint[i, PCOUNT]:
                    counters[C_INVALID] += 1
                    key = predict(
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
                        rows,
                        qhead,
                        inv_w,
                        hinting,
                    )
                    _q_update(i, key, use_cq, heap, hkey, hpos, qhead, pint, pf, inv_w, warm)
                    continue
                s = t - pf[i, T]
                pf[i, X] += pf[i, VX] * s
                pf[i, Y] += pf[i, VY] * s
                if DIMENSIONS == 3:
                    pf[i, Z] += pf[i, VZ] * s
                pf[i, T] = t
                s = t - pf[j, T]
                pf[j, X] += pf[j, VX] * s
                pf[j, Y] += pf[j, VY] * s
                if DIMENSIONS == 3:
                    pf[j, Z] += pf[j, VZ] * s
                pf[j, T] = t
                dx = wrap(pf[j, X] - pf[i, X], Lx)
                dy = wrap(pf[j, Y] - pf[i, Y], Ly)
                if DIMENSIONS == 2:
                    fx, fy, loss, vir, approach, ok = pair_rule(
                        dx, dy, pf[j, VX] - pf[i, VX], pf[j, VY] - pf[i, VY], alpha, v_thr
                    )
                else:  # the same rule along r = r_j - r_i: b = (v_j - v_i) . r, r . r
                    dz = wrap(pf[j, Z] - pf[i, Z], Lz)
                    b = (pf[j, VX] - pf[i, VX]) * dx + (pf[j, VY] - pf[i, VY]) * dy
                    b += (pf[j, VZ] - pf[i, VZ]) * dz
                    c, loss, vir, approach, ok = pair_impulse(
                        b, dx * dx + dy * dy + dz * dz, alpha, v_thr
                    )
                    fx = c * dx
                    fy = c * dy
                if ok:
                    pf[i, VX] += fx
                    pf[i, VY] += fy
                    pf[j, VX] -= fx
                    pf[j, VY] -= fy
                    if DIMENSIONS == 3:
                        fz = c * dz
                        pf[i, VZ] += fz
                        pf[j, VZ] -= fz
                    accum[A_VIRIAL] += vir
                    accum[A_LOST_PP] += loss
                    accum[A_APPROACH] += approach
                    counters[C_PP] += 1
                else:
                    counters[C_NULL] += 1
                pint[i, NCOLL] += 1
                pint[j, NCOLL] += 1
                key = predict(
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
                    rows,
                    qhead,
                    inv_w,
                    hinting,
                )
                # at large N (cursor on) i's calendar link waits until j is
                # predicted, its bucket hinted now: 1.08x at N = 10^6, where
                # moving queue work earlier is slower (docs/developer/engine.md).  The
                # queue sees the same operations in the same order.
                key_i = key
                if hinting:
                    cq_prefetch(key, qhead, inv_w)
                else:
                    _q_update(i, key, use_cq, heap, hkey, hpos, qhead, pint, pf, inv_w, warm)
                key = predict(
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
                    rows,
                    qhead,
                    inv_w,
                    hinting,
                )
                if hinting:
                    _q_update(i, key_i, use_cq, heap, hkey, hpos, qhead, pint, pf, inv_w, warm)
                # j's bucket is a random one: at large N (the cursor on), not cached
                _q_update(j, key, use_cq, heap, hkey, hpos, qhead, pint, pf, inv_w, hinting)
                if _check_due(counters, check_every):
                    if _collapse_check(arrays, t + t_off):
                        status = COLLAPSE
                        break
            elif kind == INTRUDER:
                k = np.int64(pint[i, PARTNER])
                s = t - pf[i, T]
                pf[i, X] += pf[i, VX] * s
                pf[i, Y] += pf[i, VY] * s
                if DIMENSIONS == 3:
                    pf[i, Z] += pf[i, VZ] * s
                pf[i, T] = t
                dx = wrap(pf[i, X] - intr[k, IX], Lx)
                dy = wrap(pf[i, Y] - intr[k, IY], Ly)
                dz = 0.0
                if DIMENSIONS == 3:
                    dz = wrap(pf[i, Z] - intr[k, IZ], Lz)
                if DIMENSIONS == 3 or intr[k, IKIND] == DISK:  # a disk, or a sphere
                    nx = dx  # unnormalised: wall_rule divides by n . n
                    ny = dy
                    cu = dx  # the contact point's direction from the centre
                    cw = dy
                else:
                    ct = intr[k, ICOS]
                    st = intr[k, ISIN]
                    u = ct * dx + st * dy
                    w = -st * dx + ct * dy
                    d, nu, nw = ellipse_distance(u, w, intr[k, IA], intr[k, IB])
                    nx = ct * nu - st * nw
                    ny = st * nu + ct * nw
                    cu = u - d * nu  # the contact point, in the ellipse's frame
                    cw = w - d * nw
                if DIMENSIONS == 2:
                    dvx, dvy, loss, ok = wall_rule(pf[i, VX], pf[i, VY], nx, ny, alpha_w, v_thr)
                else:  # the same rule along a sphere's normal (dx, dy, dz)
                    b = pf[i, VX] * nx + pf[i, VY] * ny + pf[i, VZ] * dz
                    c, loss, ok = wall_impulse(b, nx * nx + ny * ny + dz * dz, alpha_w, v_thr)
                    dvx = c * nx
                    dvy = c * ny
                if ok:
                    pf[i, VX] += dvx
                    pf[i, VY] += dvy
                    impulse[k, 0] -= dvx
                    impulse[k, 1] -= dvy
                    # the impulse acts along the normal through the particle's
                    # centre: about the intruder's centre its moment is
                    # (dx, dy, dz) x (-dv), in 2D its z component alone
                    if DIMENSIONS == 2:
                        angular_impulse[k] += dy * dvx - dx * dvy
                        surface_impulse[k, surface_bin(cu, cw)] += math.sqrt(dvx * dvx + dvy * dvy)
                    else:
                        dvz = c * dz
                        pf[i, VZ] += dvz
                        impulse[k, 2] -= dvz
                        angular_impulse[k, 0] += dz * dvy - dy * dvz
                        angular_impulse[k, 1] += dx * dvz - dz * dvx
                        angular_impulse[k, 2] += dy * dvx - dx * dvy
                        surface_impulse[k, polar_bin(dx, dy, dz)] += math.sqrt(
                            dvx * dvx + dvy * dvy + dvz * dvz
                        )
                    accum[A_LOST_WALL] += loss
                    counters[C_WALL] += 1
                else:
                    counters[C_NULL] += 1
                pint[i, NCOLL] += 1
                key = predict(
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
                    rows,
                    qhead,
                    inv_w,
                    hinting,
                )
                _q_update(i, key, use_cq, heap, hkey, hpos, qhead, pint, pf, inv_w, warm)
                if _check_due(counters, check_every):
                    if _collapse_check(arrays, t + t_off):
                        status = COLLAPSE
                        break
            else:  # no candidate and no crossing before the horizon: cannot pop
                status = NO_EVENTS
                break
        else:
            counters[C_CROSS] += 1
            key = cross(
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
                rows,
                qhead,
                inv_w,
                hinting,
            )
            _q_update(i, key, use_cq, heap, hkey, hpos, qhead, pint, pf, inv_w, warm)
    if status == OK and counters[C_ELLIPSE] > ell0:
        status = ELLIPSE_FAILURE
    return status
