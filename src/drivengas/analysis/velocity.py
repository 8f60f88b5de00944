"""Velocity statistics: the Sonine coefficient a2 and the velocity distribution.

a2 = <v^4> / (2 <v^2>^2) - 1 in 2D, zero for a Maxwellian; velocities are
taken relative to the mean velocity of the sample (a drifting gas is not
hotter).  Compare with :func:`drivengas.theory.enskog.sonine_a2`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike


def peculiar(velocities: ArrayLike) -> np.ndarray:
    """Velocities minus their mean, shape (N, 2)."""
    v = np.asarray(velocities, dtype=float)
    return v - v.mean(axis=0)


def kinetic_temperature(velocities: ArrayLike, m: float = 1.0) -> float:
    """T = m <|v - <v>|^2> / 2 [energy] in 2D (k_B = 1)."""
    c = peculiar(velocities)
    return 0.5 * m * float(np.mean(np.sum(c * c, axis=1)))


def sonine_a2_estimate(velocities: ArrayLike) -> float:
    """a2 = <c^4> / (2 <c^2>^2) - 1 of one sample of velocities (2D)."""
    c2 = np.sum(peculiar(velocities) ** 2, axis=1)
    return float(np.mean(c2 * c2) / (2.0 * np.mean(c2) ** 2) - 1.0)


def velocity_histogram(
    velocities: ArrayLike, bins: int = 81, extent: float = 5.0, m: float = 1.0
) -> tuple[np.ndarray, np.ndarray]:
    """Distribution of one Cartesian component in units of the thermal speed sqrt(T/m).

    Both components are pooled.  Returns bin centres and the probability
    density (integrates to 1 over the histogram range); the Maxwellian is
    exp(-c^2/2) / sqrt(2 pi).
    """
    c = peculiar(velocities)
    scale = np.sqrt(kinetic_temperature(velocities, m) / m)
    values = (c / scale).ravel()
    density, edges = np.histogram(values, bins=bins, range=(-extent, extent), density=True)
    return 0.5 * (edges[:-1] + edges[1:]), density
