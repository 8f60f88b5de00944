"""Velocity statistics: the Sonine coefficient a2 and the velocity distribution.

a2 = <v^4> / (2 <v^2>^2) - 1 in 2D, zero for a Maxwellian (in d dimensions
a2 = d <v^4> / ((d + 2) <v^2>^2) - 1, 3 <v^4> / (5 <v^2>^2) - 1 for
spheres); velocities are taken relative to the mean velocity of the sample
(a drifting gas is not hotter).  The dimension is the number of columns of
the velocities.  Compare with :func:`drivengas.theory.enskog.sonine_a2`.

The a2 of a whole box mixes regions of different temperature and flow, and
a mixture of Maxwellians has a2 = var(T) / <T>^2 > 0; the driven gas's
long-wavelength temperature fluctuations make it positive at the reference
state.  :func:`local_sonine_moments` measures a2 about each cell's own mean
velocity and temperature instead.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike


def peculiar(velocities: ArrayLike) -> np.ndarray:
    """Velocities minus their mean, shape (N, D)."""
    v = np.asarray(velocities, dtype=float)
    return v - v.mean(axis=0)


def peculiar_temperature(velocities: ArrayLike, m: float = 1.0) -> float:
    """T = m <|v - <v>|^2> / D [energy] in D = 2 or 3 dimensions (k_B = 1), about the mean velocity.

    The temperature every result of a run reports: the kicks make the gas's
    mean velocity random-walk, and a drifting gas is not hotter.  The
    engine's own :meth:`~drivengas.md.simulation.Simulation.temperature_with_drift`
    includes the drift.
    """
    c = peculiar(velocities)
    d = c.shape[1]
    mean = float(np.mean(np.sum(c * c, axis=1)))
    return 0.5 * m * mean if d == 2 else m * mean / d


def sonine_a2_estimate(velocities: ArrayLike) -> float:
    """a2 = D <c^4> / ((D + 2) <c^2>^2) - 1 of one sample of velocities ((N, D))."""
    c = peculiar(velocities)
    c2 = np.sum(c**2, axis=1)
    return float(np.mean(c2 * c2) / ((1.0 + 2.0 / c.shape[1]) * np.mean(c2) ** 2) - 1.0)


def velocity_histogram(
    velocities: ArrayLike, bins: int = 81, extent: float = 5.0, m: float = 1.0
) -> tuple[np.ndarray, np.ndarray]:
    """Distribution of one Cartesian component in units of the thermal speed sqrt(T/m).

    Both components are pooled.  Returns bin centres and the probability
    density (integrates to 1 over the histogram range); the Maxwellian is
    exp(-c^2/2) / sqrt(2 pi).
    """
    c = peculiar(velocities)
    scale = np.sqrt(peculiar_temperature(velocities, m) / m)
    values = (c / scale).ravel()
    density, edges = np.histogram(values, bins=bins, range=(-extent, extent), density=True)
    return 0.5 * (edges[:-1] + edges[1:]), density


def cells_per_side(box: tuple[float, ...], cell_size: float) -> tuple[int, ...]:
    """Cells along each side of the local a2: round(L / cell_size) per side, at least 1."""
    return tuple(max(1, round(side / cell_size)) for side in box)


def local_sonine_moments(
    positions: ArrayLike, velocities: ArrayLike, box: tuple[float, ...], cell_size: float
) -> tuple[float, float, int]:
    """Unbiased cell estimates of <|c|^4> and <|c|^2>^2 about each cell's own mean velocity.

    The box (D = 2 or 3 sides) is cut into equal cells of side about
    ``cell_size`` (:func:`cells_per_side`).  In a cell with n particles,
    velocities relative to the cell's mean give S2 = sum |w|^2 and
    S4 = sum |w|^4, whose expectations for n independent draws from one
    isotropic distribution in D dimensions (moments mu2 = <|c|^2>,
    mu4 = <|c|^4>, any shape) are, exactly::

        E S4   = (n-1)/n^2 [(n^2 - 3n + 3) mu4 + (1 + 2/D) (2n - 3) mu2^2]
        E S2^2 = (n-1)/n   [(n - 1) mu4 + ((n - 1)^2 + 2/D) mu2^2]

    (derived in the tests' reference; D = 1 gives the h-statistics, and
    the cross terms carry <(c_i . c_j)^2> = mu2^2 / D).  Solving this 2 x 2
    system per cell gives unbiased estimates of mu4 and mu2^2 for n >= 3
    (at n = 2 it is singular; such cells are skipped).  The sums over
    cells, each weighted by n, are returned: the local Sonine coefficient
    is ``D m4 / ((D + 2) m2sq) - 1`` (``m4 / (2 m2sq) - 1`` for disks), free
    of the cell's flow and of temperature differences between cells, where
    the global a2 of a gas whose temperature varies in space is raised by
    var(T) / <T>^2.

    Parameters
    ----------
    positions : array (N, D) [R]
    velocities : array (N, D) [sqrt(E/m)]
    box : (Lx, Ly) or (Lx, Ly, Lz) [R]
    cell_size : float
        Wanted side of a cell [R].

    Returns
    -------
    m4 : float
        sum over cells of n * mu4_hat [E^2/m^2].
    m2sq : float
        sum over cells of n * (mu2^2)_hat [E^2/m^2].
    used : int
        Particles in the cells used (n >= 3).
    """
    x = np.asarray(positions, dtype=float)
    v = np.asarray(velocities, dtype=float)
    d = len(box)
    counts = cells_per_side(box, cell_size)
    cell = np.zeros(len(x), dtype=np.int64)  # x-major: (ix * cy + iy) * cz + iz
    for axis, (side, count) in enumerate(zip(box, counts, strict=True)):
        index = np.minimum((np.mod(x[:, axis], side) * (count / side)).astype(np.int64), count - 1)
        cell = cell * count + index
    size = math.prod(counts)
    n = np.bincount(cell, minlength=size).astype(float)
    ok = n >= 3
    safe_n = np.where(n > 0, n, 1.0)
    mean = np.stack([np.bincount(cell, v[:, axis], size) / safe_n for axis in range(d)], axis=1)
    w = v - mean[cell]
    w2 = np.sum(w * w, axis=1)
    s2 = np.bincount(cell, w2, size)[ok]
    s4 = np.bincount(cell, w2 * w2, size)[ok]
    n = n[ok]
    p4 = (n - 1) * (n * n - 3 * n + 3) / n**2
    q4 = (1.0 + 2.0 / d) * (n - 1) * (2 * n - 3) / n**2
    p2 = (n - 1) ** 2 / n
    q2 = (n - 1) * ((n - 1) ** 2 + 2.0 / d) / n
    det = p4 * q2 - q4 * p2
    mu4 = (q2 * s4 - q4 * s2 * s2) / det
    mu2sq = (p4 * s2 * s2 - p2 * s4) / det
    return float(np.sum(n * mu4)), float(np.sum(n * mu2sq)), int(n.sum())
