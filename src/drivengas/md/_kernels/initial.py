"""Kernels for initial states: random sequential addition, intruder clearance.

Contract: :func:`rsa` places disks (spheres, in three dimensions) one by one
at uniform random points, rejecting overlaps, in O(1) per attempt (cell
grid); :func:`clear_of_intruders` says which points keep a particle clear of
every intruder.
"""

from __future__ import annotations

import numpy as np

from ._jit import jit
from .cells import wrap
from .collision import ellipse_distance
from .layout import DIMENSIONS, DISK, IA, IB, ICOS, IKIND, ISIN, IX, IY, IZ


@jit(allocates=True)
def _clear(x, y, intr, Lx, Ly, clearance, z=0.0, Lz=0.0):
    """Check that a point is at least ``clearance`` from every intruder's surface.

    (z, Lz: the point's z and the box's z side, three dimensions only.)
    """
    for k in range(intr.shape[0]):
        dx = wrap(x - intr[k, IX], Lx)
        dy = wrap(y - intr[k, IY], Ly)
        if DIMENSIONS == 3:  # a sphere
            dz = wrap(z - intr[k, IZ], Lz)
            reach = intr[k, IA] + clearance
            if dx * dx + dy * dy + dz * dz < reach * reach:
                return False
        elif intr[k, IKIND] == DISK:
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
def clear_of_intruders(points, intr, Lx, Ly, clearance, Lz=0.0):
    """Mask of the ``points`` (M, 2) [R] at least ``clearance`` from all intruders.

    In three dimensions the points are (M, 3) and ``Lz`` is the box's z side.
    """
    out = points[:, 0] == points[:, 0]
    for m in range(points.shape[0]):
        if DIMENSIONS == 3:
            out[m] = _clear(points[m, 0], points[m, 1], intr, Lx, Ly, clearance, points[m, 2], Lz)
        else:
            out[m] = _clear(points[m, 0], points[m, 1], intr, Lx, Ly, clearance)
    return out


@jit(allocates=True)
def rsa(n, Lx, Ly, R, intr, rng, max_attempts, out, Lz=0.0):
    """Random sequential addition of ``n`` disks (spheres) of radius R in the periodic box.

    Parameters
    ----------
    n : int
        Disks (spheres) wanted.
    Lx, Ly, R : float
        Box sides and particle radius [R].
    intr : numpy.ndarray
        Intruder table (see :mod:`.layout`); particles keep clear of them.
    rng : numpy.random.Generator
        Source of the trial points (x then y, then z, uniform).
    max_attempts : int
        Give up after this many trial points.
    out : numpy.ndarray
        (n, 2) float64 ((n, 3) in three dimensions), filled with the
        accepted centres.
    Lz : float
        The box's z side [R] (three dimensions only).

    Returns
    -------
    int
        Number of particles placed (``n`` on success).

    Notes
    -----
    Contact distance 2R plus 1e-9 R, so the state starts strictly apart.
    Cells of side >= 2R hold a linked list; a trial point checks 3 x 3 cells
    (3 x 3 x 3).
    """
    sigma = 2.0 * R + 1e-9
    ncx = max(int(Lx / sigma), 1)
    ncy = max(int(Ly / sigma), 1)
    ncz = max(int(Lz / sigma), 1) if DIMENSIONS == 3 else 1
    wx = Lx / ncx
    wy = Ly / ncy
    wz = Lz / ncz if DIMENSIONS == 3 else 1.0
    heads = np.full(ncx * ncy * ncz, -1, dtype=np.int64)
    nxt = np.full(n, -1, dtype=np.int64)
    placed = 0
    attempts = 0
    clearance = R + 1e-9
    layers = 3 if DIMENSIONS == 3 else 1
    while placed < n and attempts < max_attempts:
        attempts += 1
        x = rng.random() * Lx
        y = rng.random() * Ly
        z = 0.0
        if DIMENSIONS == 3:
            z = rng.random() * Lz
            if not _clear(x, y, intr, Lx, Ly, clearance, z, Lz):
                continue
        elif not _clear(x, y, intr, Lx, Ly, clearance):
            continue
        cx = min(int(x / wx), ncx - 1)
        cy = min(int(y / wy), ncy - 1)
        cz = min(int(z / wz), ncz - 1)
        ok = True
        for ddz in range(layers):
            zz = (cz + ddz - 1) % ncz if DIMENSIONS == 3 else 0
            for ddy in range(-1, 2):
                yy = (cy + ddy) % ncy
                for ddx in range(-1, 2):
                    xx = (cx + ddx) % ncx
                    j = heads[(zz * ncy + yy) * ncx + xx]
                    while j >= 0:
                        dx = wrap(out[j, 0] - x, Lx)
                        dy = wrap(out[j, 1] - y, Ly)
                        d2 = dx * dx + dy * dy
                        if DIMENSIONS == 3:
                            dz = wrap(out[j, 2] - z, Lz)
                            d2 += dz * dz
                        if d2 < sigma * sigma:
                            ok = False
                            break
                        j = nxt[j]
                    if not ok:
                        break
                if not ok:
                    break
            if not ok:
                break
        if not ok:
            continue
        out[placed, 0] = x
        out[placed, 1] = y
        if DIMENSIONS == 3:
            out[placed, 2] = z
        c = (cz * ncy + cy) * ncx + cx
        nxt[placed] = heads[c]
        heads[c] = placed
        placed += 1
    return placed
