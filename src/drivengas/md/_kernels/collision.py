"""Scalar collision physics: when two bodies touch, and what the collision does.

Contract: pure functions of a few floats (no arrays), so that each can be
tested against the slow references in ``tests/md/naive.py`` (and
``tests/md/naive_3d.py``).  Lengths in R, velocities in R / time, masses in
m.  A time of ``inf`` means "no collision".

- :func:`pair_time`: first time two disks (or spheres) reach a centre
  distance ``sigma`` (disk-disk with sigma = 2R, disk-fixed-disk with
  sigma = R + R_I); the z components ``dz``, ``dvz`` count in three
  dimensions only;
- :func:`ellipse_distance`: distance from a point to an ellipse and the
  outward unit normal at the closest point;
- :func:`ellipse_time`: first time a moving disk touches a fixed ellipse;
- :func:`pair_impulse`, :func:`wall_impulse`: smooth inelastic collision
  rules along the line of centres (or the surface normal), in any dimension:
  the velocity change is a multiple of that vector; :func:`pair_rule` and
  :func:`wall_rule` are the same rules in two-dimensional vector form.
"""

from __future__ import annotations

import math

from ._jit import both_negative, jit
from .layout import DIMENSIONS, N_SURFACE_BINS

INF = math.inf

ELLIPSE_TOL = 1e-11
"""Contact tolerance [R] of the ellipse solver: a collision is declared when
the gap between disk and ellipse is below this (the disk never overlaps)."""

ELLIPSE_MAXITER = 200
"""Newton iterations allowed in :func:`ellipse_time` (it converges in a handful)."""


@jit(inline="always")
def pair_time(dx, dy, dvx, dvy, sigma2, dz=0.0, dvz=0.0):
    """Time until |r + v t| = sigma for the relative motion r + v t [time].

    Parameters
    ----------
    dx, dy : float
        Relative position r = r_j - r_i now [R].
    dvx, dvy : float
        Relative velocity v = v_j - v_i [R / time].
    sigma2 : float
        Squared contact distance sigma^2 [R^2].
    dz, dvz : float
        The z components of r and v (three dimensions only; ignored in two).

    Returns
    -------
    float
        The smaller root of |r + v t|^2 = sigma^2 if the bodies approach
        (r . v < 0) and the root is real, else ``inf``.  An overlap from
        round-off (|r| < sigma) while approaching gives 0: collide now.
        The root is written c / (-b + sqrt(b^2 - v^2 c)), which does not
        lose digits when the bodies are nearly touching.
    """
    # each sum written whole in both dimensions: the disks' machine code is
    # then that of the two-dimensional expressions
    if DIMENSIONS == 2:
        b = dx * dvx + dy * dvy
    else:
        b = dx * dvx + dy * dvy + dz * dvz
    if b >= 0.0:
        return INF
    if DIMENSIONS == 2:
        c = dx * dx + dy * dy - sigma2
    else:
        c = dx * dx + dy * dy + dz * dz - sigma2
    if c <= 0.0:
        return 0.0
    if DIMENSIONS == 2:
        dv2 = dvx * dvx + dvy * dvy
    else:
        dv2 = dvx * dvx + dvy * dvy + dvz * dvz
    disc = b * b - dv2 * c
    if disc <= 0.0:
        return INF
    return c / (-b + math.sqrt(disc))


@jit(inline="always")
def pair_time_of_lanes(dx, dy, dz, dvx, dvy, dvz, sigma2):
    """:func:`pair_time` of two spheres without a branch: (b, c, time), for a vectorised loop.

    The same time, to the bit, as ``pair_time(dx, dy, dvx, dvy, sigma2, dz,
    dvz)``, each case a select: inf for a receding pair (b >= 0) or one
    that misses (b^2 - v^2 c <= 0), 0 for an overlap (c <= 0), else the
    root.  The square root and the division are computed for every pair,
    which costs nothing in a lane of a vector that other pairs need; b =
    r . v [R^2 / time] and c = r^2 - sigma^2 [R^2] are returned for the
    callers' window tests.
    """
    b = dx * dvx + dy * dvy + dz * dvz
    c = dx * dx + dy * dy + dz * dz - sigma2
    disc = b * b - (dvx * dvx + dvy * dvy + dvz * dvz) * c
    root = c / (-b + math.sqrt(disc if disc > 0.0 else 0.0))
    time = root if disc > 0.0 else INF
    time = 0.0 if c <= 0.0 else time
    return b, c, (time if b < 0.0 else INF)


@jit(inline="always")
def may_meet(b, c, window):
    """The rebuild's pair filter: True for every pair that can touch within ``window`` [time].

    b = r . v and c = r^2 - sigma^2 of the pair [R^2 / time, R^2].  Since
    |r + v s|^2 >= r^2 + 2 b s, an approaching pair (b < 0) with
    c > -2 b window cannot touch before the window ends.  The test is one
    compare, :func:`~._jit.both_negative` of b and c + 2 b window (IEEE
    subtraction with gradual underflow gives the sign of the exact
    difference, and 0 only for equal operands), then ``c == -2 b window``.
    Written as ``(b < 0) & (c <= -2 b window)``, LLVM split it into two
    branches, the first on the sign of b: a coin flip the predictor cannot
    learn, for every pair of the rebuild's search (:mod:`.bath`; 1.07x on
    the driven reference, ``docs/developer/engine.md``).  It
    also lets by pairs with b = -0.0, and with b >= 0 if c = -2 b window
    exactly; for those :func:`pair_time` is inf.  Exact unless -2 b window
    is a NaN for some b < 0 (-2 b overflowing, |b| >= 2^1023, with a window
    of 0): the rebuild's window is a bath step or infinite, and |b| is of
    the order of R times a speed.
    """
    reach = -2.0 * b * window
    return both_negative(b, c - reach) | (c == reach)


@jit(inline="always")
def pair_time_before(dx, dy, dvx, dvy, sigma2, window):
    """:func:`pair_time` of two disks if it is shorter than ``window`` [time], else ``inf``.

    The cheap tests come first: receding (b = r . v >= 0); then, since the
    root c / (-b + sqrt(b^2 - v^2 c)) >= c / (-2 b), a pair with
    c >= -2 b window cannot meet in the window and is rejected without the
    square root and the division (most pairs once a candidate is known).
    LLVM compiles the ``&`` of the first two tests as two branches, the
    sign of b first, a coin flip the branch predictor cannot learn.  As
    one compare instead (the rebuild's :func:`may_meet`), the
    event loop ran 0.91x on elastic runs (0.95x with the sign of the
    discriminant in the same compare; 0.985x on the driven reference):
    until a first candidate is found the window is infinite, the combined
    test is the same coin flip, and it is resolved later, after c and the
    product are known (``docs/developer/engine.md``).  Spheres are timed
    in blocks instead (:func:`pair_time_of_lanes`,
    :func:`~.predict.earliest_of_block`), with these tests.
    """
    b = dx * dvx + dy * dvy
    c = dx * dx + dy * dy - sigma2
    if not ((b < 0.0) & ((c <= 0.0) | (c < -2.0 * b * window))):
        return INF
    if c <= 0.0:
        return 0.0 if window > 0.0 else INF
    disc = b * b - (dvx * dvx + dvy * dvy) * c
    if disc <= 0.0:
        return INF
    t = c / (-b + math.sqrt(disc))
    return t if t < window else INF


@jit(inline="always")
def pair_impulse(b, r2, alpha, v_threshold):
    """Smooth-sphere collision of two equal masses m = 1 with normal restitution, along r.

    The rule in any dimension: the velocity change of particle i is
    ``c r``, with r = r_j - r_i at contact and c returned here; particle j
    gets minus that.

    Parameters
    ----------
    b : float
        (v_j - v_i) . r before the collision, v_n |r| [R^2 / time].
    r2 : float
        r . r [R^2].
    alpha : float
        Normal coefficient of restitution, 0 < alpha <= 1.
    v_threshold : float
        Elastic threshold [R / time]: a collision with normal approach speed
        |v_n| < v_threshold is elastic (guard against inelastic collapse).

    Returns
    -------
    c : float
        (1 + alpha) b / (2 r . r) [1 / time]: with the unit normal n = r / |r|
        and v_n = (v_j - v_i) . n < 0, Delta v_i = c r = (1 + alpha) v_n n / 2
        (reduced mass m / 2).
    loss : float
        Kinetic energy lost, (1 - alpha^2) m v_n^2 / 4 [m R^2 / time^2].
    virial : float
        m Delta v_i . (r_i - r_j) = -(1 + alpha) m v_n |r| / 2 >= 0, the
        collision's contribution to the virial pressure [m R^2 / time].
    approach : float
        m v_n^2 / 4 [m R^2 / time^2], whatever the restitution applied: the
        loss is (1 - alpha^2) times it.  Its mean over collisions is T in a
        gas whose colliding pairs are Maxwellian at T (molecular chaos), in
        any dimension.
    approaching : bool
        False if v_n >= 0 (round-off at a grazing contact): nothing happens.

    Notes
    -----
    Written with r itself, Delta v_i = (1 + alpha) (dv . r) r / (2 r . r),
    never with a normalised n: (r / |r|)^2 exceeds 1 by ~0.2 ulp on average
    after rounding, which made elastic runs gain energy linearly, ~1e-18
    relative per collision (measured); this form conserves the energy of an
    elastic collision up to unbiased rounding.
    """
    if b >= 0.0:
        return 0.0, 0.0, 0.0, 0.0, False
    eps = alpha if b * b >= v_threshold * v_threshold * r2 else 1.0
    c = 0.5 * (1.0 + eps) * b / r2
    approach = 0.25 * b * b / r2
    loss = (1.0 - eps * eps) * approach
    return c, loss, -0.5 * (1.0 + eps) * b, approach, True


@jit(inline="always")
def wall_impulse(b, n2, alpha_w, v_threshold):
    """Collision of a particle (m = 1) with a fixed body of infinite mass, along its normal n.

    The rule in any dimension: the particle's velocity change is ``c n``.

    Parameters
    ----------
    b : float
        v . n, the particle's velocity on the body's surface normal at the
        contact (n pointing to the particle, any length) [R^2 / time].
    n2 : float
        n . n [R^2].
    alpha_w : float
        Restitution with the body; v_n -> -alpha_w v_n.
    v_threshold : float
        Elastic threshold [R / time], as in :func:`pair_impulse`.

    Returns
    -------
    c : float
        -(1 + alpha_w) b / n . n [1 / time]: Delta v = c n, the impulse on
        the body minus that (times m = 1).
    loss : float
        Energy lost, (1 - alpha_w^2) m v_n^2 / 2 (reduced mass m).
    approaching : bool
        False if v_n >= 0 (nothing happens).
    """
    if b >= 0.0:
        return 0.0, 0.0, False
    eps = alpha_w if b * b >= v_threshold * v_threshold * n2 else 1.0
    return -(1.0 + eps) * b / n2, 0.5 * (1.0 - eps * eps) * b * b / n2, True


@jit
def pair_rule(dx, dy, dvx, dvy, alpha, v_threshold):
    """:func:`pair_impulse` in vector form, two dimensions.

    Parameters
    ----------
    dx, dy : float
        r_j - r_i at contact [R].
    dvx, dvy : float
        v_j - v_i before the collision [R / time].
    alpha : float
        Normal coefficient of restitution, 0 < alpha <= 1.
    v_threshold : float
        Elastic threshold [R / time].

    Returns
    -------
    fx, fy : float
        Velocity change of particle i (particle j gets minus this),
        Delta v_i = (1 + alpha) v_n n / 2.
    loss, virial, approach, approaching
        As :func:`pair_impulse` returns them.
    """
    b = dvx * dx + dvy * dy  # v_n |r|
    if b >= 0.0:
        return 0.0, 0.0, 0.0, 0.0, 0.0, False
    c, loss, virial, approach, ok = pair_impulse(b, dx * dx + dy * dy, alpha, v_threshold)
    return c * dx, c * dy, loss, virial, approach, ok


@jit
def wall_rule(vx, vy, nx, ny, alpha_w, v_threshold):
    """:func:`wall_impulse` in vector form, two dimensions.

    Parameters
    ----------
    vx, vy : float
        Disk velocity before [R / time].
    nx, ny : float
        Normal of the body's surface at the contact, pointing to the disk
        (any length: the rule divides by n . n, see :func:`pair_impulse`).
    alpha_w : float
        Restitution with the body; v_n -> -alpha_w v_n.
    v_threshold : float
        Elastic threshold [R / time].

    Returns
    -------
    dvx, dvy : float
        Velocity change of the disk, -(1 + alpha_w) v_n n / |n|.  The impulse on
        the body is minus this (times m = 1).
    loss : float
        Energy lost, (1 - alpha_w^2) m v_n^2 / 2 (reduced mass m).
    approaching : bool
        False if v_n >= 0 (nothing happens).
    """
    b = vx * nx + vy * ny  # v_n |n|
    if b >= 0.0:
        return 0.0, 0.0, 0.0, False
    c, loss, ok = wall_impulse(b, nx * nx + ny * ny, alpha_w, v_threshold)
    return c * nx, c * ny, loss, ok


@jit
def surface_bin(cu, cw):
    """The bin of ``surface_impulse`` of a contact point, by its polar angle.

    Parameters
    ----------
    cu, cw : float
        The contact point relative to the intruder's centre, along its major
        and minor axes (a disk's: the box's x and y) [R].

    Returns
    -------
    int
        m in 0 .. N_SURFACE_BINS - 1: the angle atan2(cw, cu), taken in
        [0, 2 pi), lies in [m, m + 1) x 2 pi / N_SURFACE_BINS.
    """
    angle = math.atan2(cw, cu)
    if angle < 0.0:
        angle += 2.0 * math.pi
    m = int(angle * (N_SURFACE_BINS / (2.0 * math.pi)))
    # atan2 of a tiny negative cw rounds to 2 pi after the shift
    return m if m < N_SURFACE_BINS else N_SURFACE_BINS - 1


@jit
def polar_bin(cx, cy, cz):
    """The bin of ``surface_impulse`` of a contact point on a sphere, by its polar angle.

    Parameters
    ----------
    cx, cy, cz : float
        The contact point's direction from the sphere's centre, any length [R].

    Returns
    -------
    int
        m in 0 .. N_SURFACE_BINS - 1: the angle from the box's x-axis,
        atan2(sqrt(cy^2 + cz^2), cx) in [0, pi], lies in [m, m + 1) x pi /
        N_SURFACE_BINS.
    """
    angle = math.atan2(math.sqrt(cy * cy + cz * cz), cx)
    m = int(angle * (N_SURFACE_BINS / math.pi))
    return m if m < N_SURFACE_BINS else N_SURFACE_BINS - 1


@jit
def ellipse_distance(u, w, a, b):
    """Distance from a point to an ellipse, in the ellipse's own frame.

    Parameters
    ----------
    u, w : float
        The point, in coordinates along the major and minor axes [R].
    a, b : float
        Semi-axes, a >= b > 0 [R].

    Returns
    -------
    d : float
        Euclidean distance to the ellipse (0 for a point inside) [R].
    nu, nw : float
        Outward unit normal of the ellipse at the closest point (for a point
        inside: the normal of the level set through it).

    Notes
    -----
    The closest point is (a^2 u / (a^2 + s), b^2 w / (b^2 + s)) with s >= 0 the
    root of G(s) = (a u / (a^2 + s))^2 + (b w / (b^2 + s))^2 - 1.  G is convex
    and decreasing for s >= 0, so Newton's method started left of the root
    climbs to it monotonically and never overshoots.  The start
    max(0, b |p| - a^2) is a lower bound of the root (G >= b^2 |p|^2 /
    (a^2 + s)^2 - 1), which keeps far points from taking many steps.
    """
    au = abs(u)
    aw = abs(w)
    su = 1.0 if u >= 0.0 else -1.0
    sw = 1.0 if w >= 0.0 else -1.0
    a2 = a * a
    b2 = b * b
    q = au * au / a2 + aw * aw / b2
    if q <= 1.0:
        gu = au / a2
        gw = aw / b2
        g = math.sqrt(gu * gu + gw * gw)
        if g == 0.0:
            return 0.0, 0.0, 1.0
        return 0.0, su * gu / g, sw * gw / g
    rho = math.sqrt(au * au + aw * aw)
    s = b * rho - a2
    if s < 0.0:
        s = 0.0
    A = a * au
    B = b * aw
    for _ in range(100):
        pa = A / (a2 + s)
        pb = B / (b2 + s)
        G = pa * pa + pb * pb - 1.0
        if G <= 0.0:
            break
        dG = -2.0 * (pa * pa / (a2 + s) + pb * pb / (b2 + s))
        ds = -G / dG
        s += ds
        if ds <= 1e-16 * (s + b2):
            break
    # p - closest = s (u / (a^2 + s), w / (b^2 + s)): normalise the bracket so
    # the normal stays accurate as s -> 0 (point on the ellipse).
    eu = au / (a2 + s)
    ew = aw / (b2 + s)
    e = math.sqrt(eu * eu + ew * ew)
    return s * e, su * eu / e, sw * ew / e


@jit
def ellipse_time(dx, dy, vx, vy, a, b, cos_t, sin_t, R, t_max):
    """First time a moving disk touches a fixed ellipse [time].

    Parameters
    ----------
    dx, dy : float
        Disk centre minus ellipse centre now (nearest periodic image) [R].
    vx, vy : float
        Disk velocity [R / time].
    a, b : float
        Semi-axes of the ellipse, a >= b [R].
    cos_t, sin_t : float
        cos and sin of the angle of the major axis from the x axis.
    R : float
        Disk radius [R].
    t_max : float
        Prediction window: collisions later than this are not reported [time].

    Returns
    -------
    t : float
        Time of contact (gap below :data:`ELLIPSE_TOL`, the disk still just
        outside), or ``inf`` for no contact before ``t_max``.
    nx, ny : float
        Outward unit normal of the ellipse at the contact (lab frame).
    iterations : int
        Newton steps taken; ELLIPSE_MAXITER + 1 flags non-convergence.

    Notes
    -----
    The gap g(t) = dist(p + v t, ellipse) - R is a convex function of t: the
    distance to a convex set is convex, and p + v t is affine.  Two facts
    follow.  (1) If g'(t) = v . n >= 0 with g(t) > 0 the disk never touches.
    (2) Newton's step t - g / g' from a point left of the first root lands
    left of it again (a convex function lies above its tangents), so the
    iteration climbs monotonically to the first root and cannot jump over
    it: no collision is ever missed.  The iteration starts where the disk
    enters the bounding circle of radius a + R (conservative lower bound).
    """
    # the ellipse's frame: u along the major axis
    u = cos_t * dx + sin_t * dy
    w = -sin_t * dx + cos_t * dy
    vu = cos_t * vx + sin_t * vy
    vw = -sin_t * vx + cos_t * vy
    reach = a + R
    if u * u + w * w > reach * reach:
        # (the z components passed as everywhere in the engine: one compiled copy)
        t = pair_time(u, w, vu, vw, reach * reach, 0.0, 0.0)
        if t >= t_max:
            return INF, 0.0, 0.0, 0
    else:
        t = 0.0
    for it in range(ELLIPSE_MAXITER):
        d, nu, nw = ellipse_distance(u + vu * t, w + vw * t, a, b)
        g = d - R
        gp = vu * nu + vw * nw
        if g <= ELLIPSE_TOL:
            if gp < 0.0:
                return t, cos_t * nu - sin_t * nw, sin_t * nu + cos_t * nw, it
            return INF, 0.0, 0.0, it
        if gp >= 0.0:
            return INF, 0.0, 0.0, it
        t = t - g / gp
        if t >= t_max:
            return INF, 0.0, 0.0, it
    d, nu, nw = ellipse_distance(u + vu * t, w + vw * t, a, b)
    return t, cos_t * nu - sin_t * nw, sin_t * nu + cos_t * nw, ELLIPSE_MAXITER + 1
