"""Initial states: random non-overlapping disks (or spheres) outside the intruders, from a seed.

Contract: :func:`initial_positions` returns N centres [R] in the periodic box,
no two closer than 2R and none within R of an intruder, as a pure function of
its arguments (the Generator's state included); it raises ValueError when the
state cannot be built.

Method, by the gas's packing fraction phi (= N v_1 / free area or volume):

- phi <= :data:`RSA_MAX_PHI` (2D) or :data:`RSA_MAX_ETA` (3D): random
  sequential addition (RSA, jammed near 0.547 in 2D and 0.384 in 3D, so
  0.45 and 0.30 are reached quickly);
- above, or if RSA runs out of attempts, in 2D: a triangular lattice as
  loose as fits the free area, sites overlapping intruders removed, N sites
  drawn at random; in 3D: RSA of smaller spheres, then compressed to radius
  R (:func:`compressed_positions`; a lattice of spheres does not melt near
  freezing).  Either is then *melted* by an elastic, undriven event-driven
  run of :data:`MELT_COLLISIONS` collisions per particle, which forgets the
  start (hard disks are fluid below phi ~ 0.70, Bernard & Krauth 2011; hard
  spheres below 0.494, Hoover & Ree 1968).  The caller draws fresh
  velocities afterwards.
"""

from __future__ import annotations

import math

import numpy as np

from drivengas.geometry import max_gas_fraction
from drivengas.md._kernels import for_dimensions

RSA_MAX_PHI = 0.45
"""Up to this area fraction the initial state of disks comes from random sequential addition."""

RSA_MAX_ETA = 0.30
"""Up to this volume fraction the initial state of spheres comes from random sequential addition."""

MELT_COLLISIONS = {2: 20, 3: 50}
"""Collisions per particle of the elastic run that melts a dense start, by dimension."""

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
    clear_of_intruders = for_dimensions(2).initial.clear_of_intruders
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


COMPRESSION_STEP = 1.05
"""Factor by which the spheres' radius grows per step of a compressed start."""

PUSH = 0.9
"""Fraction of its overlap by which each sphere of an overlapping pair is pushed per sweep.

Past one half (which only just separates the pair), an over-relaxation:
at eta = 0.49 and N = 4000 a compression took 1600 sweeps with 0.5 and
growth steps of 1.01, 60 with 0.9 and steps of 1.05 (16 s against 0.8 s).
"""

_PUSH_GAP = 1e-6  # [R] the gap the compression's overlap removal leaves between spheres


def _push_apart(r, sides, radius, spheres, max_sweeps=10_000):
    """Move spheres of ``radius`` apart until none overlaps another or a fixed sphere.

    Every overlapping pair is pushed apart along its line of centres by
    :data:`PUSH` of its overlap each (plus :data:`_PUSH_GAP`), and every
    sphere that overlaps a fixed one (``spheres``: rows x, y, z, radius) out
    along the radius, all at once, sweep after sweep: over-relaxed gradient
    descent on the harmonic overlap energy, which converges quickly far
    below jamming (0.64).
    Returns the positions (modified in place), wrapped into the box.
    """
    from scipy.spatial import cKDTree

    L = np.asarray(sides, dtype=float)
    reach = 2.0 * radius + _PUSH_GAP
    for _ in range(max_sweeps):
        r[:] = np.mod(r, L)
        r[r >= L] = 0.0  # mod can round up to the side itself
        moved = False
        pairs = cKDTree(r, boxsize=L).query_pairs(reach, output_type="ndarray")
        if len(pairs):
            d = r[pairs[:, 1]] - r[pairs[:, 0]]
            d -= L * np.round(d / L)
            dist = np.linalg.norm(d, axis=1)
            push = (PUSH * (reach + _PUSH_GAP - dist) / np.maximum(dist, 1e-300))[:, None] * d
            shift = np.zeros_like(r)
            np.add.at(shift, pairs[:, 0], -push)
            np.add.at(shift, pairs[:, 1], push)
            r += shift
            moved = True
        for x, y, z, size in spheres:
            d = r - (x, y, z)
            d -= L * np.round(d / L)
            dist = np.linalg.norm(d, axis=1)
            inside = dist < size + radius + _PUSH_GAP
            if np.any(inside):
                out = (size + radius + 2 * _PUSH_GAP) / np.maximum(dist[inside], 1e-300)
                r[inside] += d[inside] * (out - 1.0)[:, None]
                moved = True
        if not moved:
            return r
    raise ValueError(
        f"cannot separate {len(r)} spheres of radius {radius:.4g} in the box "
        f"{' x '.join(f'{s:g}' for s in sides)}: lower n_particles (or phi)"
    )


def compressed_positions(
    sides: tuple[float, ...],
    n: int,
    intr: np.ndarray,
    rng: np.random.Generator,
    phi: float,
    R: float = 1.0,
) -> np.ndarray:
    """Spheres of radius R at volume fraction ``phi``, compressed from a random start.

    Random sequential addition of spheres of a smaller radius, at volume
    fraction :data:`RSA_MAX_ETA`, then their radius grown by
    :data:`COMPRESSION_STEP` per step up to R, the overlaps removed after
    each step (:func:`_push_apart`).  A hard-sphere lattice does not melt at
    eta = 0.49: the crystal is metastable there, and a face-centred cubic
    start kept its Bragg peaks (S(q) ~ 200 at N = 500) after 400 collisions
    per particle; this disordered start, melted by the caller's elastic
    run, reaches the fluid.

    Raises
    ------
    ValueError
        If the spheres cannot be separated (phi too close to jamming).
    """
    initial = for_dimensions(3).initial
    layout = for_dimensions(3).layout
    radius = R * (RSA_MAX_ETA / phi) ** (1.0 / 3.0)
    out = np.empty((n, 3))
    placed = initial.rsa(n, sides[0], sides[1], radius, intr, rng, 100 * n + 1000, out, sides[2])
    if placed < n:
        raise ValueError(
            f"cannot place {n} spheres in the {' x '.join(f'{s:g}' for s in sides)} box "
            "outside the intruders: lower n_particles (or phi)"
        )
    spheres = [(row[layout.IX], row[layout.IY], row[layout.IZ], row[layout.IA]) for row in intr]
    while radius < R:
        radius = min(R, radius * COMPRESSION_STEP)
        _push_apart(out, sides, radius, spheres)
    return out


def initial_positions(
    sides: tuple[float, ...],
    n: int,
    intr: np.ndarray,
    rng: np.random.Generator,
    phi: float,
    R: float = 1.0,
) -> tuple[np.ndarray, str]:
    """Random non-overlapping centres, and how they were made.

    Parameters
    ----------
    sides : tuple of float
        Box sides (lx, ly), or (lx, ly, lz) for spheres [R].
    n : int
        Number of disks (spheres).
    intr : numpy.ndarray
        Intruder table (:mod:`drivengas.md._kernels.layout` of the dimension).
    rng : numpy.random.Generator
        Source of randomness (advanced).
    phi : float
        Gas area (volume) fraction in the free area (volume); decides the method.
    R : float
        Particle radius [R].

    Returns
    -------
    positions : numpy.ndarray
        (n, D) centres in the box [R].
    method : {"rsa", "lattice", "compressed"}
        ``"lattice"`` and ``"compressed"`` mean the caller must melt the state
        (see module docstring).

    Raises
    ------
    ValueError
        If phi is above :func:`~drivengas.geometry.max_gas_fraction` or the
        particles do not fit.
    """
    d = len(sides)
    if not 0 < n:
        raise ValueError(f"n_particles = {n} must be >= 1")
    limit = max_gas_fraction(d)
    if not phi <= limit + 1e-12:
        if d == 2:
            raise ValueError(
                f"phi = {phi:.4g} is above the largest area fraction {limit} this "
                "engine can "
                "start from (the hard-disk fluid ends near 0.70): lower phi or n_particles"
            )
        raise ValueError(
            f"phi = {phi:.4g} is above the largest volume fraction {limit} this engine can "
            "start from (hard spheres freeze at 0.494, Hoover & Ree 1968): lower phi or "
            "n_particles"
        )
    rsa = for_dimensions(d).initial.rsa
    if phi <= (RSA_MAX_PHI if d == 2 else RSA_MAX_ETA):
        out = np.empty((n, d))
        if d == 2:
            placed = rsa(n, sides[0], sides[1], R, intr, rng, 100 * n + 1000, out)
        else:
            placed = rsa(n, sides[0], sides[1], R, intr, rng, 100 * n + 1000, out, sides[2])
        if placed == n:
            return out, "rsa"
    if d == 3:
        return compressed_positions(tuple(sides), n, intr, rng, phi, R), "compressed"
    sites = lattice_sites(sides[0], sides[1], n, intr, R)
    chosen = rng.choice(len(sites), size=n, replace=False)
    return sites[np.sort(chosen)], "lattice"
