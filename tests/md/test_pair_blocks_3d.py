"""The spheres' pair scans in blocks give the scalar scan's partner and time, to the bit.

A sphere's prediction (``predict.scan_lists``) and the rebuild's pair search
(``bath._offer_block``) copy their candidates into rows and time them in a
loop without branches.  Both are checked here against plain Python loops
that apply :func:`~drivengas.md._kernels.collision.pair_time_before`'s
tests one candidate after the other, in the order of the lists.
"""

import math

import numpy as np
import pytest

from drivengas.geometry import Box
from drivengas.md import Simulation
from drivengas.md._kernels_3d import bath, layout, predict

INF = math.inf
SIGMA2 = 4.0  # R = 1


def _wrap(d, box):
    if d > 0.5 * box:
        return d - box
    if d < -0.5 * box:
        return d + box
    return d


def _pair_time_before(dx, dy, dz, dvx, dvy, dvz, window):
    # collision.pair_time_before, one test after the other
    b = dx * dvx + dy * dvy + dz * dvz
    c = dx * dx + dy * dy + dz * dz - SIGMA2
    if not (b < 0.0 and (c <= 0.0 or c < -2.0 * b * window)):
        return INF
    if c <= 0.0:
        return 0.0 if window > 0.0 else INF
    disc = b * b - (dvx * dvx + dvy * dvy + dvz * dvz) * c
    if disc <= 0.0:
        return INF
    root = c / (-b + math.sqrt(disc))
    return root if root < window else INF


def _lists(rng, n_candidates, n_lists, box):
    """Rows of n_candidates spheres linked into n_lists lists, and the lists' heads."""
    pf = np.zeros((n_candidates + 1, layout.PF_COLS))
    pint = np.full((n_candidates + 1, layout.PINT_COLS), -1, dtype=np.int32)
    # the scanning sphere is the last row; candidates within 3 R of it, some overlapping
    centre = np.array([0.3, 0.2, 0.1]) * box
    for j in range(n_candidates):
        r = rng.uniform(0.5, 3.0) * rng.normal(size=3) / np.sqrt(3.0)
        pf[j, [layout.X, layout.Y, layout.Z]] = (centre + r) % box
        pf[j, [layout.VX, layout.VY, layout.VZ]] = rng.normal(size=3)
        pf[j, layout.T] = -rng.uniform(0.0, 0.05)
    pf[-1, [layout.X, layout.Y, layout.Z]] = centre
    pf[-1, [layout.VX, layout.VY, layout.VZ]] = rng.normal(size=3)
    heads = np.full(layout.N_HEADS, -1, dtype=np.int32)
    owner = rng.integers(0, n_lists, n_candidates)
    for q in range(n_lists):
        members = np.flatnonzero(owner == q)
        if members.size:
            heads[q] = members[0]
            pint[members[:-1], layout.NEXT] = members[1:]
    # the scanning sphere sits in one of the lists, as in the engine (its pair time is inf)
    pint[-1, layout.NEXT] = heads[0]
    heads[0] = n_candidates
    nonempty = heads[:n_lists][heads[:n_lists] >= 0]
    heads[: nonempty.size] = nonempty
    return pf, pint, heads, nonempty.size


def _scalar_scan(pf, pint, heads, m, t, i, excl, best, box):
    partner = -1
    xi, yi, zi = (pf[i, c] for c in (layout.X, layout.Y, layout.Z))
    vxi, vyi, vzi = (pf[i, c] for c in (layout.VX, layout.VY, layout.VZ))
    for q in range(m):
        j = int(heads[q])
        while j >= 0:
            s = t - pf[j, layout.T]
            dx = _wrap(pf[j, layout.X] + pf[j, layout.VX] * s - xi, box)
            dy = _wrap(pf[j, layout.Y] + pf[j, layout.VY] * s - yi, box)
            dz = _wrap(pf[j, layout.Z] + pf[j, layout.VZ] * s - zi, box)
            dt = _pair_time_before(
                dx, dy, dz, pf[j, layout.VX] - vxi, pf[j, layout.VY] - vyi,
                pf[j, layout.VZ] - vzi, best - t,
            )  # fmt: skip
            if t + dt < best and j != excl:
                best, partner = t + dt, j
            j = int(pint[j, layout.NEXT])
    return best, partner


@pytest.mark.parametrize("n_candidates", [0, 3, 17, layout.PAIR_BLOCK, 150])
@pytest.mark.parametrize("window", [INF, 0.3])
def test_a_spheres_scan_in_blocks_is_the_scalar_scan(n_candidates, window):
    # 150 candidates fill the block twice before the last, partial one
    rng = np.random.default_rng(n_candidates)
    box = 7.0  # the candidates reach across the periodic boundary
    geo = np.zeros(layout.N_GEO)
    geo[layout.LX] = geo[layout.LY] = geo[layout.LZ] = box
    geo[layout.SIG2] = SIGMA2
    rows = np.zeros(layout.N_PAIR_COLS * layout.PAIR_BLOCK)
    for trial in range(20):
        pf, pint, heads, m = _lists(rng, n_candidates, 27, box)
        i, t = n_candidates, 0.0
        args = (pf[i, layout.X], pf[i, layout.Y], pf[i, layout.VX], pf[i, layout.VY])
        z = (pf[i, layout.Z], pf[i, layout.VZ])
        excl = np.int64(-1)
        for _ in range(2):  # then without the partner found first
            best = t + window
            got = predict.scan_lists(
                heads, np.int64(m), t, *args, excl, best, pf, pint, geo, *z, rows
            )
            want = _scalar_scan(pf, pint, heads, m, t, i, int(excl), best, box)
            assert got == want, (trial, excl)
            excl = np.int64(want[1])


def test_overlapping_approaching_spheres_tie_at_zero_and_the_first_listed_wins():
    rng = np.random.default_rng(5)
    box = 20.0
    geo = np.zeros(layout.N_GEO)
    geo[layout.LX] = geo[layout.LY] = geo[layout.LZ] = box
    geo[layout.SIG2] = SIGMA2
    pf, pint, heads, m = _lists(rng, 90, 27, box)
    i = 90
    # three candidates overlap the sphere and approach it: all meet it at once
    walk = []
    for q in range(m):
        j = int(heads[q])
        while j >= 0:
            walk.append(j)
            j = int(pint[j, layout.NEXT])
    xyz = [layout.X, layout.Y, layout.Z]
    for j in walk[1:]:  # the others well apart (walk[0] is i itself)
        r = pf[j, xyz] - pf[i, xyz]
        pf[j, xyz] = pf[i, xyz] + r * (2.5 + np.linalg.norm(r)) / np.linalg.norm(r)
    for j in (walk[70], walk[10], walk[40]):
        pf[j, [layout.X, layout.Y, layout.Z]] = pf[i, [layout.X, layout.Y, layout.Z]] + [1.5, 0, 0]
        pf[j, [layout.VX, layout.VY, layout.VZ]] = pf[i, [layout.VX, layout.VY, layout.VZ]] - [
            1,
            0,
            0,
        ]
        pf[j, layout.T] = 0.0
    rows = np.zeros(layout.N_PAIR_COLS * layout.PAIR_BLOCK)
    got = predict.scan_lists(
        heads, np.int64(m), 0.0, pf[i, layout.X], pf[i, layout.Y], pf[i, layout.VX],
        pf[i, layout.VY], np.int64(-1), INF, pf, pint, geo, pf[i, layout.Z], pf[i, layout.VZ],
        rows,
    )  # fmt: skip
    assert got == (0.0, walk[10])


@pytest.mark.parametrize("driven", [False, True])
def test_the_rebuilds_blocks_give_every_sphere_its_earliest_neighbour(driven):
    # after a rebuild each sphere holds the earliest pair time within the
    # window among the spheres of its 27 cells: checked against all pairs
    side = 12.0
    n = int(0.35 * side**3 / (4.0 * math.pi / 3.0))
    kw = dict(alpha=0.8, noise=1.0, dt=1.0) if driven else {}
    sim = Simulation(Box.cube(side), n, seed=3, **kw)
    sim.run(collisions=5 * n)
    s = sim.state
    t0 = float(s.clock[layout.K_TIME])
    horizon = float(s.params[layout.DT]) if driven else INF
    bath.rebuild(t0, t0, False, horizon, s.engine_arrays(), np.zeros(4, np.uint64))
    pf, pint, gi = s.pf, s.pint, s.gi
    cells = pint[:, [layout.CX, layout.CY, layout.CZ]].astype(int)
    ncell = np.array([gi[layout.NCX], gi[layout.NCY], gi[layout.NCZ]])
    window = horizon - t0
    found = 0
    for i in range(n):
        step = (cells - cells[i]) % ncell
        near = np.flatnonzero(np.all((step <= 1) | (step == ncell - 1), axis=1))
        best, partner = window, -1
        for j in near[near != i]:
            r = [_wrap(pf[j, c] - pf[i, c], side) for c in (layout.X, layout.Y, layout.Z)]
            v = [pf[j, c] - pf[i, c] for c in (layout.VX, layout.VY, layout.VZ)]
            dt = _pair_time_before(*r, *v, INF)
            if dt < best:
                best, partner = dt, j
        if partner < 0:
            assert pf[i, layout.CT] == INF and pint[i, layout.KIND] == layout.NONE, i
        else:
            found += 1
            assert pf[i, layout.CT] == best + t0 and pint[i, layout.PARTNER] == partner, i
    assert found > n // 10  # many spheres have a candidate: the test compared something
