"""Slow, obviously-correct references for the engine's kernels (pure Python / NumPy).

Each function solves the same problem as a kernel by a different route:
polynomial roots instead of the stable quadratic formula, the centre-of-mass
frame instead of the impulse form, fine time stepping of a sampled distance
instead of Newton on the convex gap.
"""

from __future__ import annotations

import numpy as np


def pair_time(r, v, sigma):
    """First t >= 0 with |r + v t| = sigma, approaching, from np.roots; inf if none."""
    r, v = np.asarray(r, float), np.asarray(v, float)
    if r @ v >= 0:
        return np.inf
    roots = np.roots([v @ v, 2 * (r @ v), r @ r - sigma**2])
    real = [z.real for z in roots if abs(z.imag) < 1e-12 * (1 + abs(z.real)) and z.real >= 0]
    return min(real) if real else np.inf


def pair_collision(ri, rj, vi, vj, alpha):
    """Post-collision velocities of two unit masses, in the centre-of-mass frame.

    Returns vi', vj', the energy lost and m Delta v_i . (r_i - r_j).
    """
    ri, rj, vi, vj = (np.asarray(a, float) for a in (ri, rj, vi, vj))
    n = (rj - ri) / np.linalg.norm(rj - ri)
    vcm = (vi + vj) / 2
    ui = vi - vcm
    ui_n = (ui @ n) * n
    ui_new = ui - ui_n - alpha * ui_n  # normal component reversed and scaled
    vi_new = vcm + ui_new
    vj_new = vcm - ui_new
    e_before = 0.5 * (vi @ vi + vj @ vj)
    e_after = 0.5 * (vi_new @ vi_new + vj_new @ vj_new)
    return vi_new, vj_new, e_before - e_after, (vi_new - vi) @ (ri - rj)


def wall_collision(r, v, centre, alpha_w, normal=None):
    """Reflect a unit mass off a fixed body: v', impulse on the body, energy lost."""
    r, v = np.asarray(r, float), np.asarray(v, float)
    n = normal if normal is not None else (r - centre) / np.linalg.norm(r - centre)
    vn = (v @ n) * n
    v_new = v - vn - alpha_w * vn
    return v_new, -(v_new - v), 0.5 * (v @ v - v_new @ v_new)


def ellipse_point_distance(p, a, b, theta, samples=4001):
    """Distance from p to the ellipse (centre 0): dense sampling, then refinement."""
    from scipy.optimize import minimize_scalar

    c, s = np.cos(theta), np.sin(theta)
    u = c * p[0] + s * p[1]
    w = -s * p[0] + c * p[1]
    ts = np.linspace(0, 2 * np.pi, samples)
    d2 = (a * np.cos(ts) - u) ** 2 + (b * np.sin(ts) - w) ** 2
    t0 = ts[np.argmin(d2)]
    h = 2 * np.pi / (samples - 1)
    res = minimize_scalar(
        lambda t: (a * np.cos(t) - u) ** 2 + (b * np.sin(t) - w) ** 2,
        bounds=(t0 - h, t0 + h),
        method="bounded",
        options={"xatol": 1e-13},
    )
    inside = u * u / a**2 + w * w / b**2 < 1
    return -np.sqrt(res.fun) if inside else np.sqrt(res.fun)


def ellipse_gaps(r, v, a, b, theta, R, ts, samples=2001):
    """Gap dist - R at times ``ts``, distances from a dense sampling of the boundary.

    Sampling overestimates the distance by at most ~ a (pi / samples)^2 / 2.
    """
    c, s = np.cos(theta), np.sin(theta)
    p = np.asarray(r, float)[None, :] + np.asarray(v, float)[None, :] * np.asarray(ts)[:, None]
    u = c * p[:, 0] + s * p[:, 1]
    w = -s * p[:, 0] + c * p[:, 1]
    phase = np.linspace(0, 2 * np.pi, samples)
    d2 = (a * np.cos(phase)[None, :] - u[:, None]) ** 2 + (
        b * np.sin(phase)[None, :] - w[:, None]
    ) ** 2
    d = np.sqrt(d2.min(axis=1))
    inside = u * u / a**2 + w * w / b**2 < 1
    return np.where(inside, -d, d) - R


def ellipse_time(r, v, a, b, theta, R, t_max, steps=4000):
    """First contact time of a disk (radius R) moving from r with v and a fixed ellipse.

    Fine time stepping of the gap dist(r + v t, ellipse) - R over [0, t_max]
    (sampled distances), then bisection with accurate distances around the
    first step where it changes sign.  inf if none.
    """
    r, v = np.asarray(r, float), np.asarray(v, float)

    def gap(t):
        return ellipse_point_distance(r + v * t, a, b, theta) - R

    ts = np.linspace(0, t_max, steps + 1)
    g = ellipse_gaps(r, v, a, b, theta, R, ts)
    hits = np.nonzero(g <= 1e-5 * a)[0]
    if len(hits) == 0:
        return np.inf
    idx = hits[0]
    if idx == 0:
        return 0.0 if gap(0.0) <= 0 else np.inf
    # sampled gaps overestimate: walk on to the first step whose accurate gap is <= 0
    while idx < steps and gap(ts[idx]) > 0:
        idx += 1
    if gap(ts[idx]) > 0:
        return np.inf  # grazing within the sampling error: undecided, callers avoid it
    lo, hi = ts[idx - 1], ts[idx]
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if gap(mid) > 0:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def next_pair_collision(positions, velocities, box, sigma):
    """Earliest collision among all N (N - 1) / 2 pairs: (time, i, j), by brute force.

    No cells, no queue, no stored predictions: every pair's nearest image
    now, the smaller root of |r + v t| = sigma from the plain quadratic
    formula.  Valid when the earliest collision is between particles less
    than half a box apart, as in any gas that is not nearly empty.
    """
    r = np.asarray(positions, float)
    v = np.asarray(velocities, float)
    L = np.asarray(box, float)
    i, j = np.triu_indices(len(r), k=1)
    dr = r[j] - r[i]
    dr -= L * np.round(dr / L)
    dv = v[j] - v[i]
    b = np.einsum("ij,ij->i", dr, dv)
    vv = np.einsum("ij,ij->i", dv, dv)
    c = np.einsum("ij,ij->i", dr, dr) - sigma**2
    disc = b * b - vv * c
    hit = (b < 0) & (disc > 0)
    t = np.full(len(b), np.inf)
    t[hit] = (-b[hit] - np.sqrt(disc[hit])) / vv[hit]
    m = int(np.argmin(t))
    return float(t[m]), int(i[m]), int(j[m])


def ellipse_closest_point(p, a, b, theta, samples=4001):
    """The ellipse's point closest to p (centre 0, major axis at theta): sampling, refinement."""
    from scipy.optimize import minimize_scalar

    c, s = np.cos(theta), np.sin(theta)
    u = c * p[0] + s * p[1]
    w = -s * p[0] + c * p[1]
    ts = np.linspace(0, 2 * np.pi, samples)
    t0 = ts[np.argmin((a * np.cos(ts) - u) ** 2 + (b * np.sin(ts) - w) ** 2)]
    h = 2 * np.pi / (samples - 1)
    t = minimize_scalar(
        lambda t: (a * np.cos(t) - u) ** 2 + (b * np.sin(t) - w) ** 2,
        bounds=(t0 - h, t0 + h),
        method="bounded",
        options={"xatol": 1e-13},
    ).x
    x, y = a * np.cos(t), b * np.sin(t)
    return np.array([c * x - s * y, s * x + c * y])


def angular_impulse(contact, centre, v_before, v_after):
    """z component of (contact - centre) x J, J = -(v_after - v_before) the impulse on the body."""
    r = np.asarray(contact, float) - np.asarray(centre, float)
    j = -(np.asarray(v_after, float) - np.asarray(v_before, float))
    return float(r[0] * j[1] - r[1] * j[0])
