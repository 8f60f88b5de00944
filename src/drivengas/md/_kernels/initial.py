"""Kernels for initial states: random sequential addition, intruder clearance.

Contract: :func:`rsa` places disks one by one at uniform random points,
rejecting overlaps, in O(1) per attempt (cell grid); :func:`clear_of_intruders`
says which points keep a disk clear of every intruder.
"""

from __future__ import annotations

import numpy as np

from drivengas.md._kernels._jit import jit
from drivengas.md._kernels.cells import wrap
from drivengas.md._kernels.collision import ellipse_distance
from drivengas.md._kernels.layout import DISK, IA, IB, ICOS, IKIND, ISIN, IX, IY


@jit(allocates=True)
def _clear(x, y, intr, Lx, Ly, clearance):
    """Check that a point is at least ``clearance`` from every intruder's surface."""
    for k in range(intr.shape[0]):
        dx = wrap(x - intr[k, IX], Lx)
        dy = wrap(y - intr[k, IY], Ly)
        if intr[k, IKIND] == DISK:
            reach = intr[k, IA] + clearance
            if dx * dx + dy * dy < reach * reach:
                return False
        else:
            ct = intr[k, ICOS]
            st = intr[k, ISIN]
            u = ct * dx + st * dy
            w = -st * dx + ct * dy
            if u * u / intr[k, IA] ** 2 + w * w / intr[k, IB] ** 2 <= 1.0:
                return False
            d, _, _ = ellipse_distance(u, w, intr[k, IA], intr[k, IB])
            if d < clearance:
                return False
    return True


@jit(allocates=True)
def clear_of_intruders(points, intr, Lx, Ly, clearance):
    """Mask of the ``points`` (M, 2) [R] at least ``clearance`` from all intruders."""
    out = points[:, 0] == points[:, 0]
    for m in range(points.shape[0]):
        out[m] = _clear(points[m, 0], points[m, 1], intr, Lx, Ly, clearance)
    return out


@jit(allocates=True)
def rsa(n, Lx, Ly, R, intr, rng, max_attempts, out):
    """Random sequential addition of ``n`` disks of radius R in the periodic box.

    Parameters
    ----------
    n : int
        Disks wanted.
    Lx, Ly, R : float
        Box sides and disk radius [R].
    intr : numpy.ndarray
        Intruder table (see :mod:`.layout`); disks keep clear of them.
    rng : numpy.random.Generator
        Source of the trial points (x then y, uniform).
    max_attempts : int
        Give up after this many trial points.
    out : numpy.ndarray
        (n, 2) float64, filled with the accepted centres.

    Returns
    -------
    int
        Number of disks placed (``n`` on success).

    Notes
    -----
    Contact distance 2R plus 1e-9 R, so the state starts strictly apart.
    Cells of side >= 2R hold a linked list; a trial point checks 3 x 3 cells.
    """
    sigma = 2.0 * R + 1e-9
    ncx = max(int(Lx / sigma), 1)
    ncy = max(int(Ly / sigma), 1)
    wx = Lx / ncx
    wy = Ly / ncy
    heads = np.full(ncx * ncy, -1, dtype=np.int64)
    nxt = np.full(n, -1, dtype=np.int64)
    placed = 0
    attempts = 0
    clearance = R + 1e-9
    while placed < n and attempts < max_attempts:
        attempts += 1
        x = rng.random() * Lx
        y = rng.random() * Ly
        if not _clear(x, y, intr, Lx, Ly, clearance):
            continue
        cx = min(int(x / wx), ncx - 1)
        cy = min(int(y / wy), ncy - 1)
        ok = True
        for ddy in range(-1, 2):
            yy = (cy + ddy) % ncy
            for ddx in range(-1, 2):
                xx = (cx + ddx) % ncx
                j = heads[yy * ncx + xx]
                while j >= 0:
                    dx = wrap(out[j, 0] - x, Lx)
                    dy = wrap(out[j, 1] - y, Ly)
                    if dx * dx + dy * dy < sigma * sigma:
                        ok = False
                        break
                    j = nxt[j]
                if not ok:
                    break
            if not ok:
                break
        if not ok:
            continue
        out[placed, 0] = x
        out[placed, 1] = y
        c = cy * ncx + cx
        nxt[placed] = heads[c]
        heads[c] = placed
        placed += 1
    return placed
