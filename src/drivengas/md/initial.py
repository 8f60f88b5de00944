"""Initial states: random non-overlapping disks outside the intruders, from a seed.

Contract: :func:`initial_positions` returns N centres [R] in the periodic box,
no two closer than 2R and none within R of an intruder, as a pure function of
its arguments (the Generator's state included); it raises ValueError when the
state cannot be built.

Method, by gas area fraction phi (= N pi R^2 / free area):

- phi <= :data:`RSA_MAX_PHI`: random sequential addition (RSA, jammed near
  0.547 in 2D, so 0.45 is reached quickly);
- above, or if RSA runs out of attempts: a triangular lattice as loose as fits
  the free area, sites overlapping intruders removed, N sites drawn at
  random, then *melted* by an elastic, undriven event-driven run of
  :data:`MELT_COLLISIONS` collisions per particle, which forgets the lattice
  (hard disks are fluid below phi ~ 0.70, Bernard & Krauth 2011).  The
  caller draws fresh velocities afterwards.
"""

from __future__ import annotations

import math

import numpy as np

from drivengas.geometry import MAX_GAS_PHI
from drivengas.md._kernels.initial import clear_of_intruders, rsa

RSA_MAX_PHI = 0.45
"""Up to this area fraction the initial state comes from random sequential addition."""

MELT_COLLISIONS = 20
"""Collisions per particle of the elastic run that melts a lattice start."""

_GAP = 1e-9  # [R] every initial contact distance exceeds 2R by at least this


def lattice_sites(lx: float, ly: float, n_min: int, intr: np.ndarray, R: float = 1.0) -> np.ndarray:
    """Build a periodic triangular lattice, >= ``n_min`` sites clear of intruders.

    The spacing starts at the ideal one for ``n_min`` sites in the whole box
    and shrinks by 1 % until enough sites are clear of the intruders.

    Raises
    ------
    ValueError
        If even the densest lattice (spacing 2R) does not hold ``n_min`` sites.
    """
    d = math.sqrt(2.0 * lx * ly / (math.sqrt(3.0) * n_min))
    while True:
        nx = int(lx / d)
        ny = 2 * int(ly / (math.sqrt(3.0) * d))
        if nx >= 1 and ny >= 2:
            ax, ay = lx / nx, ly / ny
            spacing = min(ax, math.hypot(0.5 * ax, ay))
            if spacing < 2.0 * R + _GAP:
                break
            i, j = np.meshgrid(np.arange(nx), np.arange(ny))
            pts = np.column_stack(
                (((i + 0.25 + 0.5 * (j % 2)) * ax).ravel(), ((j + 0.5) * ay).ravel())
            )
            pts = pts[clear_of_intruders(pts, intr, lx, ly, R + _GAP)]
            if len(pts) >= n_min:
                return pts
        d *= 0.99
        if d < 2.0 * R:
            break
    raise ValueError(
        f"cannot place {n_min} disks of radius {R} in the {lx:g} x {ly:g} box "
        "outside the "
        "intruders, even on a close-packed lattice: lower n_particles (or phi)"
    )


def initial_positions(
    lx: float,
    ly: float,
    n: int,
    intr: np.ndarray,
    rng: np.random.Generator,
    phi: float,
    R: float = 1.0,
) -> tuple[np.ndarray, str]:
    """Random non-overlapping centres, and how they were made.

    Parameters
    ----------
    lx, ly : float
        Box sides [R].
    n : int
        Number of disks.
    intr : numpy.ndarray
        Intruder table (:mod:`drivengas.md._kernels.layout`).
    rng : numpy.random.Generator
        Source of randomness (advanced).
    phi : float
        Gas area fraction in the free area (decides the method).
    R : float
        Disk radius [R].

    Returns
    -------
    positions : numpy.ndarray
        (n, 2) centres in [0, lx) x [0, ly) [R].
    method : {"rsa", "lattice"}
        ``"lattice"`` means the caller must melt the state (see module docstring).

    Raises
    ------
    ValueError
        If phi > :data:`~drivengas.geometry.MAX_GAS_PHI` or the disks do not fit.
    """
    if not 0 < n:
        raise ValueError(f"n_particles = {n} must be >= 1")
    if not phi <= MAX_GAS_PHI + 1e-12:
        raise ValueError(
            f"phi = {phi:.4g} is above the largest area fraction {MAX_GAS_PHI} this "
            "engine can "
            "start from (the hard-disk fluid ends near 0.70): lower phi or n_particles"
        )
    if phi <= RSA_MAX_PHI:
        out = np.empty((n, 2))
        placed = rsa(n, lx, ly, R, intr, rng, 100 * n + 1000, out)
        if placed == n:
            return out, "rsa"
    sites = lattice_sites(lx, ly, n, intr, R)
    chosen = rng.choice(len(sites), size=n, replace=False)
    return sites[np.sort(chosen)], "lattice"
