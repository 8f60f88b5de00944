"""The surface integral of the fluctuation-induced force on spheres, compiled.

Contract: :func:`forces` computes F_a = Integral over the sphere's projected
disk of [p(l_before) - p(l_after)] du dv (the recipe of
:mod:`drivengas.theory.spheres`) for a list of (sphere, axis) requests in one
call.

Spheres are rows ``[x, y, z, r]`` of a float64 array [R].  Axes are 0 (x),
1 (y) and 2 (z); the plane across axis ``a`` has the coordinates
(u, v) = (coordinate (a + 1) mod 3, coordinate (a + 2) mod 3).  The disk is
integrated in polar coordinates about the sphere's centre, rho d rho d theta:
the inner integral runs along a ray, cut where the ray enters or leaves
another sphere's shadow and where a free length crosses the cut-off
2 pi / k_max; the outer integral runs over theta, cut where a ray grazes a
shadow, where a shadow's rim crosses the sphere's own rim and where two
shadows' rims cross.  Both are nested Gauss-Legendre rules (n and 2n nodes)
in phi of t = mid + h sin phi on each piece, halved where the two disagree,
as :mod:`.surface` does on the line of a 2D intruder.
"""

from __future__ import annotations

import math

import numpy as np

from drivengas.theory._kernels._jit import jit
from drivengas.theory._kernels.numeric import (
    BRENT_MAXITER,
    F_CUR,
    X_CUR,
    brent_advance,
    brent_state,
    halve_unconverged,
    shorter_gaps,
    sign,
    sort_unique,
)
from drivengas.theory._kernels.pressure import K_MAX, pressures

X, Y, Z, RADIUS = 0, 1, 2, 3
COLUMNS = 4
IMAGES_PER_SPHERE = 9  # the nearest image of another sphere and its neighbours across u and v

# The inner (ray) integrals are converged this much tighter than the outer one,
# so that their errors do not keep the outer rule from converging.
INNER_TOLERANCE = 0.25

TWO_PI = 2.0 * math.pi


@jit
def _plane_axes(axis: int) -> tuple[int, int]:
    """(u, v): the two coordinates across ``axis``."""
    return (axis + 1) % 3, (axis + 2) % 3


@jit
def _centred(d: float, length: float) -> float:
    """d wrapped into [-length / 2, length / 2)."""
    return (d + 0.5 * length) % length - 0.5 * length


@jit
def facing_images(
    bodies: np.ndarray,
    index: int,
    axis: int,
    lengths: np.ndarray,
    image_of: np.ndarray,
    shift_u: np.ndarray,
    shift_v: np.ndarray,
) -> int:
    """The other spheres' periodic images whose shadows across ``axis`` overlap ``index``'s.

    Fills ``image_of`` (sphere) and ``shift_u``, ``shift_v`` [R] (image j
    sits at its centre plus the shifts in u and v) and returns how many.
    All three arrays hold 9 (n - 1).  Only these images can shorten a free
    length along ``axis``.
    """
    iu, iv = _plane_axes(axis)
    lu, lv = lengths[iu], lengths[iv]
    cu, cv, r = bodies[index, iu], bodies[index, iv], bodies[index, RADIUS]
    count = 0
    for j in range(bodies.shape[0]):
        if j == index:
            continue
        du = _centred(bodies[j, iu] - cu, lu)
        dv = _centred(bodies[j, iv] - cv, lv)
        reach = r + bodies[j, RADIUS]
        for mu in (-1, 0, 1):
            for mv in (-1, 0, 1):
                su, sv = du + mu * lu, dv + mv * lv
                if su * su + sv * sv < reach * reach:
                    image_of[count] = j
                    shift_u[count] = cu + su - bodies[j, iu]
                    shift_v[count] = cv + sv - bodies[j, iv]
                    count += 1
    return count


@jit
def chord(
    bodies: np.ndarray, j: int, u: float, v: float, axis: int, su: float, sv: float
) -> tuple[float, float]:
    """Where the line along ``axis`` at (u, v) enters and leaves sphere ``j`` shifted by (su, sv).

    Coordinates along ``axis`` [R]; NaN, NaN where the line misses.
    """
    iu, iv = _plane_axes(axis)
    du, dv = u - bodies[j, iu] - su, v - bodies[j, iv] - sv
    r = bodies[j, RADIUS]
    disc = r * r - (du * du + dv * dv)
    # A line at the rim (to round-off) touches the sphere.
    if disc < 0.0 and disc > -1e-12 * r * r:
        disc = 0.0
    if not disc >= 0.0:
        return math.nan, math.nan
    half = math.sqrt(disc)
    return bodies[j, axis] - half, bodies[j, axis] + half


@jit
def free_lengths(
    bodies: np.ndarray,
    index: int,
    u: float,
    v: float,
    axis: int,
    length: float,
    image_of: np.ndarray,
    shift_u: np.ndarray,
    shift_v: np.ndarray,
    n_images: int,
) -> tuple[float, float]:
    """(before, after): free lengths on both sides of sphere ``index`` on the line at (u, v) [R].

    The distance back from the entry point to the previous surface on the
    line and on from the exit point to the next, periodic images included;
    L - chord on both sides if the line meets no other sphere.
    """
    lo, hi = chord(bodies, index, u, v, axis, 0.0, 0.0)
    before = length - (hi - lo)
    after = before
    for m in range(n_images):
        o_lo, o_hi = chord(bodies, image_of[m], u, v, axis, shift_u[m], shift_v[m])
        before, after = shorter_gaps(before, after, lo, hi, o_lo, o_hi, length)
    return before, after


@jit
def _excess(
    bodies: np.ndarray,
    index: int,
    axis: int,
    length: float,
    image_of: np.ndarray,
    shift_u: np.ndarray,
    shift_v: np.ndarray,
    n_images: int,
    cu: float,
    cv: float,
    cos_t: float,
    sin_t: float,
    rho: float,
    side: int,
    cutoff: float,
) -> float:
    before, after = free_lengths(
        bodies, index, cu + rho * cos_t, cv + rho * sin_t, axis, length,
        image_of, shift_u, shift_v, n_images,
    )  # fmt: skip
    return (before if side == 0 else after) - cutoff


@jit
def _cutoff_crossing(
    bodies: np.ndarray,
    index: int,
    axis: int,
    length: float,
    image_of: np.ndarray,
    shift_u: np.ndarray,
    shift_v: np.ndarray,
    n_images: int,
    cu: float,
    cv: float,
    cos_t: float,
    sin_t: float,
    side: int,
    cutoff: float,
    xa: float,
    xb: float,
) -> float:
    """Where the free length on ``side`` equals ``cutoff`` on the ray, rho in [xa, xb].

    Brent's method, step for step SciPy's ``brentq``, with xtol = 1e-13 (1 + |xb|),
    as :func:`drivengas.theory._kernels.surface._cutoff_crossing` on a line.
    """
    fa = _excess(
        bodies, index, axis, length, image_of, shift_u, shift_v, n_images,
        cu, cv, cos_t, sin_t, xa, side, cutoff,
    )  # fmt: skip
    fb = _excess(
        bodies, index, axis, length, image_of, shift_u, shift_v, n_images,
        cu, cv, cos_t, sin_t, xb, side, cutoff,
    )  # fmt: skip
    if fa == 0.0:
        return xa
    if fb == 0.0:
        return xb
    state = brent_state(xa, xb, fa, fb)
    for _ in range(BRENT_MAXITER):
        done, x = brent_advance(state)
        if done:
            return x
        state[F_CUR] = _excess(
            bodies, index, axis, length, image_of, shift_u, shift_v, n_images,
            cu, cv, cos_t, sin_t, x, side, cutoff,
        )  # fmt: skip
    return state[X_CUR]


@jit
def _ray_lengths(
    bodies: np.ndarray,
    index: int,
    axis: int,
    length: float,
    image_of: np.ndarray,
    shift_u: np.ndarray,
    shift_v: np.ndarray,
    n_images: int,
    cu: float,
    cv: float,
    cos_t: float,
    sin_t: float,
    pieces: np.ndarray,
    n_pieces: int,
    sin_phi: np.ndarray,
) -> np.ndarray:
    """Free lengths at the nodes of each piece of a ray: row p is [before..., after...]."""
    nodes = sin_phi.size
    out = np.empty((n_pieces, 2 * nodes))
    for p in range(n_pieces):
        h = 0.5 * (pieces[p, 1] - pieces[p, 0])
        mid = 0.5 * (pieces[p, 0] + pieces[p, 1])
        for k in range(nodes):
            rho = mid + h * sin_phi[k]
            out[p, k], out[p, nodes + k] = free_lengths(
                bodies, index, cu + rho * cos_t, cv + rho * sin_t, axis, length,
                image_of, shift_u, shift_v, n_images,
            )  # fmt: skip
    return out


@jit
def ray_integral(
    bodies: np.ndarray,
    index: int,
    axis: int,
    length: float,
    image_of: np.ndarray,
    shift_u: np.ndarray,
    shift_v: np.ndarray,
    n_images: int,
    theta: float,
    table: np.ndarray,
    sin_phi: np.ndarray,
    w1: np.ndarray,
    w2: np.ndarray,
    order: np.ndarray,
    rtol: float,
    max_depth: int,
) -> tuple[float, float]:
    """(Integral_0^r rho [p(before) - p(after)] d rho, Integral_0^r rho [|p| + |p|] d rho).

    Along the ray at angle ``theta`` from the u axis, from the centre of
    sphere ``index`` to its rim [energy / R^2 x R^2]; the second value is the
    scale of the first's tolerance.
    """
    iu, iv = _plane_axes(axis)
    cu, cv, r = bodies[index, iu], bodies[index, iv], bodies[index, RADIUS]
    cos_t, sin_t = math.cos(theta), math.sin(theta)
    n = w1.size
    nodes = sin_phi.size

    # pieces: cut where the ray crosses a shadow's rim
    ends = np.empty(2 + 2 * n_images)
    ends[0], ends[1] = 0.0, r
    n_ends = 2
    for m in range(n_images):
        j = image_of[m]
        su = bodies[j, iu] + shift_u[m] - cu
        sv = bodies[j, iv] + shift_v[m] - cv
        along = su * cos_t + sv * sin_t
        disc = along * along - (su * su + sv * sv) + bodies[j, RADIUS] ** 2
        if disc > 0.0:
            root = math.sqrt(disc)
            for e in (along - root, along + root):
                if 0.0 < e < r:
                    ends[n_ends] = e
                    n_ends += 1
    n_edges = sort_unique(ends, n_ends, 1e-12 * r)
    ends[n_edges - 1] = r
    pieces = np.empty((n_edges - 1, 2))
    for p in range(n_edges - 1):
        pieces[p, 0], pieces[p, 1] = ends[p], ends[p + 1]
    n_pieces = n_edges - 1

    # kinks: where a free length crosses 2 pi / k_max (p = 0 below it)
    cutoff = TWO_PI / table[K_MAX]
    free = _ray_lengths(
        bodies, index, axis, length, image_of, shift_u, shift_v, n_images,
        cu, cv, cos_t, sin_t, pieces, n_pieces, sin_phi,
    )  # fmt: skip
    kinks = np.empty(2 * n_pieces * (nodes - 1))
    n_kinks = 0
    for p in range(n_pieces):
        h = 0.5 * (pieces[p, 1] - pieces[p, 0])
        mid = 0.5 * (pieces[p, 0] + pieces[p, 1])
        for side in range(2):
            for k in range(nodes - 1):
                i, j = order[k], order[k + 1]
                a, b = free[p, side * nodes + i] - cutoff, free[p, side * nodes + j] - cutoff
                if sign(a) * sign(b) < 0.0:
                    kinks[n_kinks] = _cutoff_crossing(
                        bodies, index, axis, length, image_of, shift_u, shift_v, n_images,
                        cu, cv, cos_t, sin_t, side, cutoff,
                        mid + h * sin_phi[i], mid + h * sin_phi[j],
                    )  # fmt: skip
                    n_kinks += 1
    if n_kinks > 0:
        points = np.empty(n_edges + n_kinks)
        points[:n_edges] = ends[:n_edges]
        points[n_edges:] = kinks[:n_kinks]
        n_points = sort_unique(points, points.size, 1e-12 * r)
        pieces = np.empty((n_points - 1, 2))
        for p in range(n_points - 1):
            pieces[p, 0], pieces[p, 1] = points[p], points[p + 1]
        n_pieces = n_points - 1
        free = _ray_lengths(
            bodies, index, axis, length, image_of, shift_u, shift_v, n_images,
            cu, cv, cos_t, sin_t, pieces, n_pieces, sin_phi,
        )  # fmt: skip

    total, scale = 0.0, 0.0
    for depth in range(max_depth + 1):
        p_all = np.empty(free.size)
        pressures(table, free.ravel(), p_all)
        p_all = p_all.reshape(free.shape)
        done = np.empty(n_pieces, dtype=np.bool_)
        n_left = 0
        for p in range(n_pieces):
            h = 0.5 * (pieces[p, 1] - pieces[p, 0])
            mid = 0.5 * (pieces[p, 0] + pieces[p, 1])
            coarse = 0.0
            for k in range(n):
                rho = mid + h * sin_phi[k]
                coarse += (p_all[p, k] - p_all[p, nodes + k]) * rho * h * w1[k]
            fine, size = 0.0, 0.0
            for k in range(n, nodes):
                rho = mid + h * sin_phi[k]
                p0, p1 = p_all[p, k], p_all[p, nodes + k]
                fine += (p0 - p1) * rho * h * w2[k - n]
                size += (abs(p0) + abs(p1)) * rho * h * w2[k - n]
            done[p] = abs(fine - coarse) <= rtol * size or depth == max_depth
            if done[p]:
                total += fine
                scale += size
            else:
                n_left += 1
        if n_left == 0:
            break
        pieces = halve_unconverged(pieces, done, n_pieces, n_left)
        n_pieces = 2 * n_left
        free = _ray_lengths(
            bodies, index, axis, length, image_of, shift_u, shift_v, n_images,
            cu, cv, cos_t, sin_t, pieces, n_pieces, sin_phi,
        )  # fmt: skip
    return total, scale


@jit
def _angle(du: float, dv: float) -> float:
    """atan2 in [0, 2 pi)."""
    a = math.atan2(dv, du)
    return a + TWO_PI if a < 0.0 else a


@jit
def event_angles(
    bodies: np.ndarray,
    index: int,
    axis: int,
    image_of: np.ndarray,
    shift_u: np.ndarray,
    shift_v: np.ndarray,
    n_images: int,
    out: np.ndarray,
) -> int:
    """Angles in [0, 2 pi), sorted and distinct, where a ray's pieces change; returns how many.

    Where a ray grazes a shadow, where a shadow's rim crosses the sphere's
    own rim, and where two shadows' rims cross inside it: between two such
    angles the ends of a ray's pieces move smoothly.  ``out`` holds
    4 n_images + n_images (n_images - 1).
    """
    iu, iv = _plane_axes(axis)
    cu, cv, r = bodies[index, iu], bodies[index, iv], bodies[index, RADIUS]
    count = 0
    for m in range(n_images):
        j = image_of[m]
        su = bodies[j, iu] + shift_u[m] - cu
        sv = bodies[j, iv] + shift_v[m] - cv
        rj = bodies[j, RADIUS]
        d = math.sqrt(su * su + sv * sv)
        if d <= 1e-12 * r:
            continue  # a concentric shadow: every ray alike
        base = _angle(su, sv)
        if d > rj:
            half = math.asin(rj / d)
            for a in (base - half, base + half):
                out[count] = a % TWO_PI
                count += 1
        c = (d * d + r * r - rj * rj) / (2.0 * r * d)
        if -1.0 < c < 1.0:
            half = math.acos(c)
            for a in (base - half, base + half):
                out[count] = a % TWO_PI
                count += 1
    for m in range(n_images):
        j = image_of[m]
        au = bodies[j, iu] + shift_u[m] - cu
        av = bodies[j, iv] + shift_v[m] - cv
        ra = bodies[j, RADIUS]
        for mm in range(m + 1, n_images):
            jj = image_of[mm]
            bu = bodies[jj, iu] + shift_u[mm] - cu
            bv = bodies[jj, iv] + shift_v[mm] - cv
            rb = bodies[jj, RADIUS]
            du, dv = bu - au, bv - av
            d = math.sqrt(du * du + dv * dv)
            if d <= 1e-12 * r or d >= ra + rb or d <= abs(ra - rb):
                continue
            along = (d * d + ra * ra - rb * rb) / (2.0 * d)
            across = math.sqrt(max(ra * ra - along * along, 0.0))
            for s in (-1.0, 1.0):
                pu = au + (along * du - s * across * dv) / d
                pv = av + (along * dv + s * across * du) / d
                if pu * pu + pv * pv < r * r and pu * pu + pv * pv > (1e-12 * r) ** 2:
                    out[count] = _angle(pu, pv)
                    count += 1
    return sort_unique(out, count, 1e-13)


@jit
def axis_force(
    bodies: np.ndarray,
    index: int,
    axis: int,
    lengths: np.ndarray,
    table: np.ndarray,
    sin_phi: np.ndarray,
    w1: np.ndarray,
    w2: np.ndarray,
    order: np.ndarray,
    rtol: float,
    max_depth: int,
) -> float:
    """Force along ``axis`` on sphere ``index`` [energy / R^2 x R^2 = energy / R x R].

    ``sin_phi``, ``w1``, ``w2``, ``order``: the nested rule of
    ``force._surface_rule`` (n and 2n nodes); ``table``: the pressure table
    for forces along ``axis``; ``lengths``: the box sides (x, y, z) [R].
    """
    n = w1.size
    nodes = sin_phi.size
    length = lengths[axis]
    capacity = IMAGES_PER_SPHERE * max(bodies.shape[0] - 1, 1)
    image_of = np.empty(capacity, dtype=np.int64)
    shift_u = np.empty(capacity)
    shift_v = np.empty(capacity)
    n_images = facing_images(bodies, index, axis, lengths, image_of, shift_u, shift_v)
    if n_images == 0:
        return 0.0  # free lengths equal on both sides of every line
    events = np.empty(4 * n_images + n_images * (n_images - 1) + 1)
    n_events = event_angles(bodies, index, axis, image_of, shift_u, shift_v, n_images, events)
    if n_events > 1 and events[n_events - 1] - events[0] > TWO_PI - 1e-13:
        n_events -= 1  # 0 and 2 pi are one angle
    if n_events == 0:
        pieces = np.empty((1, 2))
        pieces[0, 0], pieces[0, 1] = 0.0, TWO_PI
    else:
        pieces = np.empty((n_events, 2))
        for p in range(n_events - 1):
            pieces[p, 0], pieces[p, 1] = events[p], events[p + 1]
        pieces[n_events - 1, 0] = events[n_events - 1]
        pieces[n_events - 1, 1] = events[0] + TWO_PI
    inner = INNER_TOLERANCE * rtol

    total = 0.0
    for depth in range(max_depth + 1):
        n_pieces = pieces.shape[0]
        done = np.empty(n_pieces, dtype=np.bool_)
        n_left = 0
        for p in range(n_pieces):
            h = 0.5 * (pieces[p, 1] - pieces[p, 0])
            mid = 0.5 * (pieces[p, 0] + pieces[p, 1])
            coarse, fine, size = 0.0, 0.0, 0.0
            for k in range(nodes):
                value, scale = ray_integral(
                    bodies, index, axis, length, image_of, shift_u, shift_v, n_images,
                    mid + h * sin_phi[k], table, sin_phi, w1, w2, order, inner, max_depth,
                )  # fmt: skip
                if k < n:
                    coarse += value * h * w1[k]
                else:
                    fine += value * h * w2[k - n]
                    size += scale * h * w2[k - n]
            done[p] = abs(fine - coarse) <= rtol * size or depth == max_depth
            if done[p]:
                total += fine
            else:
                n_left += 1
        if n_left == 0:
            break
        pieces = halve_unconverged(pieces, done, n_pieces, n_left)
    return total


@jit
def forces(
    bodies: np.ndarray,
    lengths: np.ndarray,
    requests: np.ndarray,
    table_x: np.ndarray,
    table_y: np.ndarray,
    table_z: np.ndarray,
    sin_phi: np.ndarray,
    w1: np.ndarray,
    w2: np.ndarray,
    order: np.ndarray,
    rtol: float,
    max_depth: int,
    out: np.ndarray,
) -> None:
    """out[i, axis] = force on sphere i along axis [energy / R], rows (i, axis) of ``requests``.

    ``table_x``, ``table_y``, ``table_z``: the pressure tables for forces
    along each axis (a placeholder where no request needs one); the elements
    of ``out`` (n_bodies, 3) that no request names are NaN.
    """
    out[:] = math.nan
    for q in range(requests.shape[0]):
        i, axis = requests[q, 0], requests[q, 1]
        table = table_x if axis == 0 else (table_y if axis == 1 else table_z)
        out[i, axis] = axis_force(
            bodies, i, axis, lengths, table, sin_phi, w1, w2, order, rtol, max_depth
        )


@jit
def free_lengths_at(
    bodies: np.ndarray,
    index: int,
    u: np.ndarray,
    v: np.ndarray,
    axis: int,
    lengths: np.ndarray,
    before: np.ndarray,
    after: np.ndarray,
) -> None:
    """:func:`free_lengths` on the lines at (u[k], v[k]) across ``axis`` [R]."""
    capacity = IMAGES_PER_SPHERE * max(bodies.shape[0] - 1, 1)
    image_of = np.empty(capacity, dtype=np.int64)
    shift_u = np.empty(capacity)
    shift_v = np.empty(capacity)
    n_images = facing_images(bodies, index, axis, lengths, image_of, shift_u, shift_v)
    for k in range(u.size):
        before[k], after[k] = free_lengths(
            bodies, index, u[k], v[k], axis, lengths[axis], image_of, shift_u, shift_v, n_images
        )
