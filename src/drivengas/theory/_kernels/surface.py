"""The surface integral of the fluctuation-induced force, compiled.

Contract: :func:`forces` computes F_axis = Integral dy [p(l_before(y)) -
p(l_after(y))] (:func:`drivengas.theory.force.axis_force`, whose docstring
is the recipe) for a list of (intruder, axis) requests in one call.

Intruders are rows ``[x, y, c1, c2, c3]`` of a float64 array: the centre
[R] and the quadratic form of :mod:`drivengas.geometry`, so every shape
that is a centred conic (disks, ellipses) goes through the same code; a
shape of another kind adds a branch to :func:`chord` and
:func:`half_extent` keyed by a shape column.  Axes are 0 (x) and 1 (y).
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

X, Y, C1, C2, C3 = 0, 1, 2, 3, 4
COLUMNS = 5


@jit
def half_extent(bodies: np.ndarray, j: int, axis: int) -> float:
    """Half the width of intruder ``j``'s projection on ``axis`` [R] (as geometry's)."""
    c1, c2, c3 = bodies[j, C1], bodies[j, C2], bodies[j, C3]
    det = c1 * c2 - c3 * c3
    return math.sqrt((c2 if axis == 0 else c1) / det)


@jit
def chord(bodies: np.ndarray, j: int, coordinate: float, axis: int) -> tuple[float, float]:
    """Where the line along ``axis`` at ``coordinate`` enters and leaves intruder ``j`` [R].

    geometry's ``chord`` for one line: NaN, NaN where the line misses.
    """
    c1, c2, c3 = bodies[j, C1], bodies[j, C2], bodies[j, C3]
    if axis == 1:  # the same formula with x and y exchanged
        c1, c2 = c2, c1
        offset = coordinate - bodies[j, X]
        centre = bodies[j, Y]
    else:
        offset = coordinate - bodies[j, Y]
        centre = bodies[j, X]
    disc = c1 + (c3 * c3 - c1 * c2) * (offset * offset)
    # A line at the very end of the range (to round-off) touches the shape.
    if disc < 0.0 and disc > -1e-12 * c1:
        disc = 0.0
    if not disc >= 0.0:
        return math.nan, math.nan
    root = math.sqrt(disc) / c1
    mid = centre - (c3 / c1) * offset
    return mid - root, mid + root


@jit
def facing_images(
    bodies: np.ndarray,
    index: int,
    axis: int,
    length_across: float,
    image_of: np.ndarray,
    shift: np.ndarray,
) -> int:
    """The other intruders' periodic images sharing lines along ``axis`` with ``index``.

    Fills ``image_of`` (intruder) and ``shift`` [R] (image j sits at its
    centre plus the shift across ``axis``) and returns how many; as
    ``force.facing_images``.  Both arrays hold 3 (n - 1).
    """
    perp = 1 - axis
    centre, half = bodies[index, perp], half_extent(bodies, index, perp)
    count = 0
    for j in range(bodies.shape[0]):
        if j == index:
            continue
        d = (bodies[j, perp] - centre + 0.5 * length_across) % length_across - 0.5 * length_across
        reach = half + half_extent(bodies, j, perp)
        for m in (-1, 0, 1):
            if abs(d + m * length_across) < reach:
                image_of[count] = j
                shift[count] = centre + d + m * length_across - bodies[j, perp]
                count += 1
    return count


@jit
def free_lengths(
    bodies: np.ndarray,
    index: int,
    coordinate: float,
    axis: int,
    length: float,
    image_of: np.ndarray,
    shift: np.ndarray,
    n_images: int,
) -> tuple[float, float]:
    """(before, after): free lengths on both sides of ``index`` on one line [R].

    ``force.free_lengths`` for one line: the distance back from the
    entry point to the previous surface and on from the exit point to the
    next, periodic images included; L - chord on both sides if the line
    meets no other intruder.
    """
    lo, hi = chord(bodies, index, coordinate, axis)
    before = length - (hi - lo)
    after = before
    for m in range(n_images):
        o_lo, o_hi = chord(bodies, image_of[m], coordinate - shift[m], axis)
        before, after = shorter_gaps(before, after, lo, hi, o_lo, o_hi, length)
    return before, after


@jit
def _normal_levers(bodies: np.ndarray, j: int, coordinate: float, axis: int) -> tuple[float, float]:
    """|n_axis| (r x n) where the line along ``axis`` at ``coordinate`` enters and leaves ``j``.

    r from the centre [R], n the outward unit normal Q r / |Q r| of the
    quadratic form; (0, 0) where the line misses.  The weight of the
    normal stress's torque per unit ``coordinate`` [R] (:func:`axis_force`).
    """
    lo, hi = chord(bodies, j, coordinate, axis)
    if math.isnan(lo):
        return 0.0, 0.0
    if axis == 0:
        dy = coordinate - bodies[j, Y]
        return (
            _normal_lever(bodies, j, lo - bodies[j, X], dy, axis),
            _normal_lever(bodies, j, hi - bodies[j, X], dy, axis),
        )
    dx = coordinate - bodies[j, X]
    return (
        _normal_lever(bodies, j, dx, lo - bodies[j, Y], axis),
        _normal_lever(bodies, j, dx, hi - bodies[j, Y], axis),
    )


@jit
def _normal_lever(bodies: np.ndarray, j: int, rx: float, ry: float, axis: int) -> float:
    """|n_axis| (r x n) at the surface point r = (rx, ry) from the centre of ``j``."""
    c1, c2, c3 = bodies[j, C1], bodies[j, C2], bodies[j, C3]
    gx, gy = c1 * rx + c3 * ry, c3 * rx + c2 * ry
    norm = math.hypot(gx, gy)
    nx, ny = gx / norm, gy / norm
    return abs(nx if axis == 0 else ny) * (rx * ny - ry * nx)


@jit
def _excess(
    bodies: np.ndarray,
    index: int,
    t: float,
    axis: int,
    length: float,
    image_of: np.ndarray,
    shift: np.ndarray,
    n_images: int,
    side: int,
    cutoff: float,
) -> float:
    before, after = free_lengths(bodies, index, t, axis, length, image_of, shift, n_images)
    return (before if side == 0 else after) - cutoff


@jit
def _cutoff_crossing(
    bodies: np.ndarray,
    index: int,
    axis: int,
    length: float,
    image_of: np.ndarray,
    shift: np.ndarray,
    n_images: int,
    side: int,
    cutoff: float,
    xa: float,
    xb: float,
) -> float:
    """Where the free length on ``side`` equals ``cutoff`` in [xa, xb] (a sign change).

    Brent's method, step for step SciPy's ``brentq``
    (:func:`~drivengas.theory._kernels.numeric.brent_advance`) with xtol =
    1e-13 (1 + |xb|) and its default rtol and iterations.
    """
    fa = _excess(bodies, index, xa, axis, length, image_of, shift, n_images, side, cutoff)
    fb = _excess(bodies, index, xb, axis, length, image_of, shift, n_images, side, cutoff)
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
            bodies, index, x, axis, length, image_of, shift, n_images, side, cutoff
        )
    return state[X_CUR]


@jit
def _pieces(edges: np.ndarray, n_edges: int) -> np.ndarray:
    """Rows [edges[p], edges[p + 1]] of consecutive edges."""
    pieces = np.empty((n_edges - 1, 2))
    for p in range(n_edges - 1):
        pieces[p, 0], pieces[p, 1] = edges[p], edges[p + 1]
    return pieces


@jit
def _evaluate(
    bodies: np.ndarray,
    index: int,
    axis: int,
    length: float,
    image_of: np.ndarray,
    shift: np.ndarray,
    n_images: int,
    pieces: np.ndarray,
    sin_t: np.ndarray,
) -> np.ndarray:
    """Free lengths at the nodes of each piece: row p is [before at its nodes, after at them]."""
    nodes = sin_t.size
    lengths = np.empty((pieces.shape[0], 2 * nodes))
    for p in range(pieces.shape[0]):
        h = 0.5 * (pieces[p, 1] - pieces[p, 0])
        mid = 0.5 * (pieces[p, 0] + pieces[p, 1])
        for k in range(nodes):
            lengths[p, k], lengths[p, nodes + k] = free_lengths(
                bodies, index, mid + h * sin_t[k], axis, length, image_of, shift, n_images
            )
    return lengths


@jit
def axis_force(
    bodies: np.ndarray,
    index: int,
    axis: int,
    lengths: np.ndarray,
    table: np.ndarray,
    sin_t: np.ndarray,
    w1: np.ndarray,
    w2: np.ndarray,
    order: np.ndarray,
    rtol: float,
    max_depth: int,
    moment: bool,
) -> float:
    """Force along ``axis`` on intruder ``index`` [energy / R] (``force.axis_force``).

    ``sin_t``, ``w1``, ``w2``, ``order``: the nested surface rule of
    ``force._surface_rule`` (n and 2n nodes); ``table``: the pressure table
    for forces along ``axis``; ``lengths``: the box sides (x, y) [R].
    With ``moment``, the torque [energy] that the pressures along
    ``axis`` exert through the normal stress instead (:func:`torques`):
    Integral dt of -[p(l_before) w(entry) + p(l_after) w(exit)], t the
    coordinate across ``axis``, w = |n_axis| (r x n) at the point where
    the line enters or leaves the shape (r from the centre, n the outward
    unit normal, |n_axis| dt = n_axis^2 ds).
    """
    n = w1.size
    nodes = sin_t.size
    length, across = lengths[axis], lengths[1 - axis]
    n_bodies = bodies.shape[0]
    image_of = np.empty(3 * max(n_bodies - 1, 1), dtype=np.int64)
    shift = np.empty(3 * max(n_bodies - 1, 1))
    n_images = facing_images(bodies, index, axis, across, image_of, shift)
    if n_images == 0 and not moment:
        return 0.0  # free lengths equal on both sides at every line
    perp = 1 - axis
    centre, half = bodies[index, perp], half_extent(bodies, index, perp)

    # pieces: cut at the ends of the other intruders' ranges
    ends = np.empty(2 + 2 * n_images)
    ends[0], ends[1] = centre - half, centre + half
    n_ends = 2
    for m in range(n_images):
        c_j = bodies[image_of[m], perp] + shift[m]
        h_j = half_extent(bodies, image_of[m], perp)
        for e in (c_j - h_j, c_j + h_j):
            if centre - half < e < centre + half:
                ends[n_ends] = e
                n_ends += 1
    n_unique = sort_unique(ends, n_ends, 0.0)
    # Ends that coincide to round-off (mirror-image shapes) make no piece.
    edges = np.empty(n_unique)
    edges[0] = ends[0]
    n_edges = 1
    for m in range(1, n_unique):
        if ends[m] - ends[m - 1] > 1e-12 * (2.0 * half):
            edges[n_edges] = ends[m]
            n_edges += 1
    edges[n_edges - 1] = centre + half
    pieces = _pieces(edges, n_edges)

    # kinks: where a free length crosses 2 pi / k_max (below it p = 0), between
    # neighbouring nodes of a piece
    cutoff = 2.0 * math.pi / table[K_MAX]
    free = _evaluate(bodies, index, axis, length, image_of, shift, n_images, pieces, sin_t)
    kinks = np.empty(2 * pieces.shape[0] * (nodes - 1))
    n_kinks = 0
    for p in range(pieces.shape[0]):
        h = 0.5 * (pieces[p, 1] - pieces[p, 0])
        mid = 0.5 * (pieces[p, 0] + pieces[p, 1])
        for side in range(2):
            for k in range(nodes - 1):
                i, j = order[k], order[k + 1]
                a, b = free[p, side * nodes + i] - cutoff, free[p, side * nodes + j] - cutoff
                if sign(a) * sign(b) < 0.0:
                    kinks[n_kinks] = _cutoff_crossing(
                        bodies, index, axis, length, image_of, shift, n_images,
                        side, cutoff, mid + h * sin_t[i], mid + h * sin_t[j],
                    )  # fmt: skip
                    n_kinks += 1
    if n_kinks > 0:
        points = np.empty(n_edges + n_kinks)
        points[:n_edges] = edges[:n_edges]
        points[n_edges:] = kinks[:n_kinks]
        pieces = _pieces(points, sort_unique(points, points.size, 0.0))
        free = _evaluate(bodies, index, axis, length, image_of, shift, n_images, pieces, sin_t)

    # Gauss-Legendre with n and 2n nodes on every piece; the unconverged
    # pieces are halved, level by level
    total = 0.0
    for depth in range(max_depth + 1):
        p_all = np.empty(free.size)
        pressures(table, free.ravel(), p_all)
        p_all = p_all.reshape(free.shape)
        done = np.empty(pieces.shape[0], dtype=np.bool_)
        n_left = 0
        for p in range(pieces.shape[0]):
            h = 0.5 * (pieces[p, 1] - pieces[p, 0])
            coarse = 0.0
            fine = 0.0
            size = 0.0
            if moment:
                mid = 0.5 * (pieces[p, 0] + pieces[p, 1])
                for k in range(nodes):
                    t = mid + h * sin_t[k]
                    w_in, w_out = _normal_levers(bodies, index, t, axis)
                    m0, m1 = p_all[p, k] * w_in, p_all[p, nodes + k] * w_out
                    if k < n:
                        coarse -= (m0 + m1) * h * w1[k]
                    else:
                        fine -= (m0 + m1) * h * w2[k - n]
                        size += (abs(m0) + abs(m1)) * h * w2[k - n]
            else:
                for k in range(n):
                    coarse += (p_all[p, k] - p_all[p, nodes + k]) * h * w1[k]
                for k in range(n, nodes):
                    p0, p1 = p_all[p, k], p_all[p, nodes + k]
                    fine += (p0 - p1) * h * w2[k - n]
                    size += (abs(p0) + abs(p1)) * h * w2[k - n]
            done[p] = abs(fine - coarse) <= rtol * size or depth == max_depth
            if done[p]:
                total += fine
            else:
                n_left += 1
        if n_left == 0:
            break
        pieces = halve_unconverged(pieces, done, pieces.shape[0], n_left)
        free = _evaluate(bodies, index, axis, length, image_of, shift, n_images, pieces, sin_t)
    return total


@jit
def forces(
    bodies: np.ndarray,
    lengths: np.ndarray,
    requests: np.ndarray,
    table_x: np.ndarray,
    table_y: np.ndarray,
    sin_t: np.ndarray,
    w1: np.ndarray,
    w2: np.ndarray,
    order: np.ndarray,
    rtol: float,
    max_depth: int,
    out: np.ndarray,
) -> None:
    """out[i, axis] = force on intruder i along axis [energy / R], rows (i, axis) of ``requests``.

    ``table_x``, ``table_y``: the pressure tables for forces along x and y
    (either may be a placeholder if no request needs it); the elements of
    ``out`` (n_bodies, 2) that no request names are NaN.
    """
    out[:] = math.nan
    for r in range(requests.shape[0]):
        i, axis = requests[r, 0], requests[r, 1]
        out[i, axis] = axis_force(
            bodies, i, axis, lengths, table_x if axis == 0 else table_y,
            sin_t, w1, w2, order, rtol, max_depth, False,
        )  # fmt: skip


@jit
def torques(
    bodies: np.ndarray,
    lengths: np.ndarray,
    indices: np.ndarray,
    table_x: np.ndarray,
    table_y: np.ndarray,
    sin_t: np.ndarray,
    w1: np.ndarray,
    w2: np.ndarray,
    order: np.ndarray,
    rtol: float,
    max_depth: int,
    out: np.ndarray,
) -> None:
    """out[i] = torque on intruder i about its centre [energy], for i in ``indices``; else NaN.

    The torque of the normal stress n.P.n = p_x n_x^2 + p_y n_y^2 (p_x,
    p_y the pressures of the force's recipe at the surface point):

        tau_z = -oint (p_x n_x^2 + p_y n_y^2) (r x n) ds,

    positive counter-clockwise; the p_x part is :func:`axis_force` along x
    with ``moment``, the p_y part along y, on the pieces and to the
    tolerance of the force.
    """
    out[:] = math.nan
    for r in range(indices.size):
        i = indices[r]
        along_y = axis_force(
            bodies, i, 1, lengths, table_y, sin_t, w1, w2, order, rtol, max_depth, True
        )
        along_x = axis_force(
            bodies, i, 0, lengths, table_x, sin_t, w1, w2, order, rtol, max_depth, True
        )
        out[i] = along_x + along_y


@jit
def free_lengths_at(
    bodies: np.ndarray,
    index: int,
    coordinate: np.ndarray,
    axis: int,
    length: float,
    image_of: np.ndarray,
    shift: np.ndarray,
    n_images: int,
    before: np.ndarray,
    after: np.ndarray,
) -> None:
    """:func:`free_lengths` on each line of the 1D array ``coordinate`` [R]."""
    for k in range(coordinate.size):
        before[k], after[k] = free_lengths(
            bodies, index, coordinate[k], axis, length, image_of, shift, n_images
        )
