"""Slow, plain references for the force on spheres (``test_spheres.py``).

Written from the recipe of ``docs/physics/three-dimensions-force.md``, not
from ``src/``: free lengths by brute force over every periodic image, p(l)
by SciPy's ``tplquad`` of G over the k-space box, and the surface integral
by nested ``quad`` in Cartesian coordinates over the sphere's projected
disk (the package integrates in polar coordinates, cut differently).  Where
a function takes ``p``, a test passes the package's table of p(l), itself
compared with :func:`pressure_tplquad`; the docstring of each test says so.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
from scipy import integrate

AXES = "xyz"


def pressure_tplquad(length, G, k_perp, k_max, epsrel=1e-9):
    """p(l) = (1/pi^3) Int_{2pi/l}^{K} dk_x Int_{k_y0}^{K} dk_y Int_{k_z0}^{K} dk_z G(|k|).

    The d^3k / (2 pi)^3 measure over both signs of each component; zero when
    2 pi / l >= K (no mode).  ``G`` takes a scalar |k|, ``k_perp`` is
    (k_y0, k_z0).
    """
    q = 2.0 * math.pi / length
    if q >= k_max:
        return 0.0
    val, _ = integrate.tplquad(
        lambda kz, ky, kx: float(G(math.sqrt(kx * kx + ky * ky + kz * kz))),
        q,
        k_max,
        k_perp[0],
        k_max,
        k_perp[1],
        k_max,
        epsabs=0.0,
        epsrel=epsrel,
    )
    return val / math.pi**3


def images_on_lines(spheres, index, axis, sides):
    """Every image (5 along each axis) of every sphere whose shadow across ``axis`` meets index's.

    The own sphere's images along ``axis`` are included: they bound a line
    that meets no other sphere.  Returns [(centre (x, y, z), radius)].
    """
    a = AXES.index(axis)
    iu, iv = (a + 1) % 3, (a + 2) % 3
    me = spheres[index]
    c = (me.x, me.y, me.z)
    out = []
    for j, s in enumerate(spheres):
        sc = (s.x, s.y, s.z)
        for m in itertools.product(range(-2, 3), repeat=3):
            if j == index and m == (0, 0, 0):
                continue
            cc = [sc[k] + m[k] * sides[k] for k in range(3)]
            if math.hypot(cc[iu] - c[iu], cc[iv] - c[iv]) < me.radius + s.radius:
                out.append((cc, s.radius))
    return out


def free_lengths(spheres, index, u, v, axis, sides, images=None):
    """(before, after) on the line along ``axis`` at (u, v): nearest surfaces behind and ahead."""
    if images is None:
        images = images_on_lines(spheres, index, axis, sides)
    a = AXES.index(axis)
    iu, iv = (a + 1) % 3, (a + 2) % 3
    me = spheres[index]
    c = (me.x, me.y, me.z)
    h = math.sqrt(max(me.radius**2 - (u - c[iu]) ** 2 - (v - c[iv]) ** 2, 0.0))
    lo, hi = c[a] - h, c[a] + h
    before = after = math.inf
    for cc, rs in images:
        d2 = (u - cc[iu]) ** 2 + (v - cc[iv]) ** 2
        if d2 >= rs * rs:
            continue
        hh = math.sqrt(rs * rs - d2)
        if cc[a] - hh >= hi:
            after = min(after, cc[a] - hh - hi)
        if cc[a] + hh <= lo:
            before = min(before, lo - cc[a] - hh)
    return before, after


def _circle_crossings(a, b):
    """Intersection points of two circles (cu, cv, r) in the plane."""
    (au, av, ra), (bu, bv, rb) = a, b
    du, dv = bu - au, bv - av
    d = math.hypot(du, dv)
    if d == 0 or d >= ra + rb or d <= abs(ra - rb):
        return []
    along = (d * d + ra * ra - rb * rb) / (2 * d)
    across = math.sqrt(max(ra * ra - along * along, 0.0))
    return [
        (au + (along * du - s * across * dv) / d, av + (along * dv + s * across * du) / d)
        for s in (-1.0, 1.0)
    ]


def axis_force(spheres, index, axis, sides, p, epsrel=1e-9, epsabs=0.0):
    """Force along ``axis`` on sphere ``index``: Int du Int dv [p(before) - p(after)] over its disk.

    Nested ``quad``: u across the disk, then v along the chord at u, each
    written as centre + half-width sin(t) (which removes the square roots at
    the rim); the breakpoints are where the lines cross other shadows' rims
    (inner) and the u of the shadows' extremes and of the crossings of the
    rims (outer).  Kinks where a free length crosses 2 pi / k_max are left
    to quad's adaptivity.  ``p`` maps an array of free lengths to p(l).
    """
    a = AXES.index(axis)
    iu, iv = (a + 1) % 3, (a + 2) % 3
    me = spheres[index]
    c = (me.x, me.y, me.z)
    r = me.radius
    cu, cv = c[iu], c[iv]
    images = images_on_lines(spheres, index, axis, sides)
    shadows = [
        (cc[iu], cc[iv], rs)
        for cc, rs in images
        if not (math.hypot(cc[iu] - cu, cc[iv] - cv) < 1e-12 and rs == r)
    ]
    if not shadows:
        return 0.0

    def dp(u, v):
        before, after = free_lengths(spheres, index, u, v, axis, sides, images)
        return float(p(np.array([before]))[0] - p(np.array([after]))[0])

    def inner(u):
        w = math.sqrt(max(r * r - (u - cu) ** 2, 0.0))
        if w == 0.0:
            return 0.0
        points = []
        for su, sv, rs in shadows:
            if abs(u - su) < rs:
                e = math.sqrt(rs * rs - (u - su) ** 2)
                for vv in (sv - e, sv + e):
                    if abs(vv - cv) < w:
                        points.append(math.asin((vv - cv) / w))

        def f(t):
            return dp(u, cv + w * math.sin(t)) * w * math.cos(t)

        return integrate.quad(
            f, -math.pi / 2, math.pi / 2, points=sorted(points) or None,
            epsabs=epsabs / (2 * r), epsrel=epsrel, limit=400,
        )[0]  # fmt: skip

    rim = (cu, cv, r)
    us = [su + s * rs for su, sv, rs in shadows for s in (-1, 1)]
    for k, first in enumerate(shadows):
        us += [pt[0] for pt in _circle_crossings(rim, first)]
        for second in shadows[k + 1 :]:
            us += [pt[0] for pt in _circle_crossings(first, second)]
    points = sorted(math.asin((u - cu) / r) for u in us if abs(u - cu) < r)

    def outer(t):
        return inner(cu + r * math.sin(t)) * r * math.cos(t)

    return integrate.quad(
        outer, -math.pi / 2, math.pi / 2, points=points or None,
        epsabs=epsabs, epsrel=epsrel, limit=400,
    )[0]  # fmt: skip


def pair_force_axisymmetric(p, distance, radius, L, cutoff, epsrel=1e-12):
    """x force on B of two equal spheres on the x axis: 2 pi Int_0^r rho [p(D_in) - p(D_out)] d rho.

    D_in = D_AB - 2 sqrt(r^2 - rho^2), D_out = L - D_AB - 2 sqrt(r^2 - rho^2);
    the kinks where either equals ``cutoff`` = 2 pi / k_max go to quad.
    """

    def f(rho):
        h = math.sqrt(max(radius * radius - rho * rho, 0.0))
        lengths = np.array([distance - 2 * h, L - distance - 2 * h])
        before, after = p(lengths)
        return 2.0 * math.pi * rho * (before - after)

    points = []
    for gap in (distance, L - distance):
        half = 0.5 * (gap - cutoff)
        if 0.0 < half < radius:
            points.append(math.sqrt(radius * radius - half * half))
    return integrate.quad(
        f, 0.0, radius, points=points or None, epsabs=0.0, epsrel=epsrel, limit=400
    )[0]
