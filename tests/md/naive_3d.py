"""A slow, plain event loop of hard spheres: what the three-dimensional engine must reproduce.

No cells, no queue, no stored predictions, no delayed states: at every step
all particles are at the same time, every pair (and every particle with
every fixed sphere) is tested against all 27 periodic images with the
textbook root of |r + v t| = sigma, the earliest event is applied in the
centre-of-mass frame, and everything moves on.  Each function is a few lines
of NumPy that can be read against the physics.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

IMAGES = np.array([(a, b, c) for a in (-1, 0, 1) for b in (-1, 0, 1) for c in (-1, 0, 1)], float)
"""The 27 image offsets, in box sides."""


def first_contact(dr, dv, sigma):
    """Earliest t >= 0 with |dr + dv t| = sigma while approaching; inf if none (per row)."""
    dr, dv = np.atleast_2d(dr), np.atleast_2d(dv)
    b = np.einsum("ij,ij->i", dr, dv)
    vv = np.einsum("ij,ij->i", dv, dv)
    c = np.einsum("ij,ij->i", dr, dr) - sigma**2
    disc = b * b - vv * c
    hit = (b < 0) & (disc > 0) & (vv > 0)
    t = np.full(len(b), np.inf)
    t[hit] = (-b[hit] - np.sqrt(disc[hit])) / vv[hit]
    return np.maximum(t, 0.0)  # a touching pair from round-off: now


def pair_collision(ri, rj, vi, vj, alpha):
    """Post-collision velocities of two unit masses in the centre-of-mass frame; the virial.

    Returns vi', vj' and m Delta v_i . (r_i - r_j).
    """
    n = (rj - ri) / np.linalg.norm(rj - ri)
    vcm = 0.5 * (vi + vj)
    u = vi - vcm
    un = (u @ n) * n
    vi_new = vcm + u - (1.0 + alpha) * un
    vj_new = 2.0 * vcm - vi_new
    return vi_new, vj_new, (vi_new - vi) @ (ri - rj)


def wall_collision(r, v, centre, alpha_w):
    """A unit mass off a fixed sphere: v' and the impulse given to the sphere."""
    n = (r - centre) / np.linalg.norm(r - centre)
    vn = (v @ n) * n
    v_new = v - (1.0 + alpha_w) * vn
    return v_new, v - v_new


@dataclass
class Event:
    """The next event: its time from now, its kind ("pair" or "wall") and who takes part."""

    dt: float
    kind: str
    i: int
    j: int  # the partner (pair) or the fixed sphere (wall)
    image: np.ndarray = field(default_factory=lambda: np.zeros(3))


def next_event(r, v, sides, spheres=(), sigma=2.0, R=1.0):
    """Earliest pair or wall collision by brute force over all pairs and all 27 images.

    ``r``, ``v``: (N, 3) positions and velocities at one time; ``sides``:
    the box (Lx, Ly, Lz); ``spheres``: fixed spheres as (x, y, z, radius).
    """
    L = np.asarray(sides, float)
    best = Event(np.inf, "none", -1, -1)
    n = len(r)
    i, j = np.triu_indices(n, k=1)
    for offset in IMAGES:
        image = offset * L
        t = first_contact(r[j] + image - r[i], v[j] - v[i], sigma)
        m = int(np.argmin(t))
        if t[m] < best.dt:
            best = Event(float(t[m]), "pair", int(i[m]), int(j[m]), image)
    for k, (x, y, z, radius) in enumerate(spheres):
        centre = np.array([x, y, z])
        for offset in IMAGES:
            image = offset * L
            t = first_contact(r - (centre + image), v, radius + R)
            m = int(np.argmin(t))
            if t[m] < best.dt:
                best = Event(float(t[m]), "wall", m, k, image)
    return best


def apply(event, r, v, sides, spheres=(), alpha=1.0, alpha_w=1.0):
    """Advance everything by the event's time and apply it; returns (r, v, impulse or virial)."""
    r = r + v * event.dt
    v = v.copy()
    if event.kind == "pair":
        ri, rj = r[event.i], r[event.j] + event.image
        v[event.i], v[event.j], virial = pair_collision(ri, rj, v[event.i], v[event.j], alpha)
        out = virial
    else:
        x, y, z, _ = spheres[event.j]
        centre = np.array([x, y, z]) + event.image
        v[event.i], out = wall_collision(r[event.i], v[event.i], centre, alpha_w)
    return np.mod(r, sides), v, out
