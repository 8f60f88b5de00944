"""Single-collision rules and collision-time solvers against tests/md/naive.py."""

import math

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from drivengas.md._kernels.collision import (
    ELLIPSE_MAXITER,
    ellipse_distance,
    ellipse_time,
    pair_rule,
    pair_time,
    wall_rule,
)
from tests.md import naive

coord = st.floats(-6, 6, allow_nan=False)
vel = st.floats(-3, 3, allow_nan=False)
alpha = st.floats(0.05, 1.0)


@given(coord, coord, vel, vel, st.floats(0.5, 3.0))
def test_pair_time_matches_polynomial_roots(x, y, vx, vy, sigma):
    r, v = np.array([x, y]), np.array([vx, vy])
    assume(r @ r > (sigma * 1.001) ** 2)  # start apart
    assume(v @ v > 1e-6)
    t = pair_time(x, y, vx, vy, sigma * sigma)
    ref = naive.pair_time(r, v, sigma)
    b, c = r @ v, r @ r - sigma**2
    disc = b * b - (v @ v) * c
    assume(abs(disc) > 1e-6 * (b * b + 1))  # not grazing
    if np.isinf(ref):
        assert np.isinf(t)
    else:
        assert t == pytest.approx(ref, rel=1e-9, abs=1e-12)
        assert np.linalg.norm(r + v * t) == pytest.approx(sigma, rel=1e-12)


def test_pair_time_edge_cases():
    assert pair_time(3.0, 0.0, 1.0, 0.0, 4.0) == math.inf  # receding
    assert pair_time(3.0, 0.0, -1.0, 0.0, 4.0) == pytest.approx(1.0)
    assert pair_time(1.9, 0.0, -1.0, 0.0, 4.0) == 0.0  # overlap by round-off: now
    assert pair_time(1.9, 0.0, 1.0, 0.0, 4.0) == math.inf
    assert pair_time(3.0, 2.5, -1.0, 0.0, 4.0) == math.inf  # misses


@given(coord, coord, vel, vel, vel, vel, alpha)
def test_pair_rule_matches_centre_of_mass_reference(theta, _, vix, viy, vjx, vjy, a):
    ri = np.zeros(2)
    rj = 2.0 * np.array([math.cos(theta), math.sin(theta)])
    vi, vj = np.array([vix, viy]), np.array([vjx, vjy])
    dvn = (vj - vi) @ (rj - ri) / 2.0
    assume(dvn < -1e-6)
    fx, fy, loss, vir, approach, ok = pair_rule(*(rj - ri), *(vj - vi), a, 0.0)
    assert ok
    vi2, vj2, loss_ref, vir_ref = naive.pair_collision(ri, rj, vi, vj, a)
    np.testing.assert_allclose(vi + [fx, fy], vi2, atol=1e-12)
    np.testing.assert_allclose(vj - [fx, fy], vj2, atol=1e-12)
    # momentum exactly conserved by construction; energy loss (1 - a^2) m v_n^2 / 4
    assert loss == pytest.approx(loss_ref, rel=1e-9, abs=1e-12)
    assert loss == pytest.approx((1 - a * a) * dvn * dvn / 4, rel=1e-12, abs=1e-15)
    assert approach == pytest.approx(dvn * dvn / 4, rel=1e-12, abs=1e-15)
    assert vir == pytest.approx(vir_ref, rel=1e-9, abs=1e-12)
    assert vir > 0
    # normal relative velocity reversed and scaled by alpha
    dv2 = (vj - [fx, fy]) - (vi + [fx, fy])
    assert dv2 @ (rj - ri) / 2 == pytest.approx(-a * dvn, rel=1e-9, abs=1e-12)


def test_elastic_threshold():
    # approach speed 0.5 below the threshold 1: elastic whatever alpha
    fx, fy, loss, _, approach, ok = pair_rule(2.0, 0.0, -0.5, 0.0, 0.3, 1.0)
    assert ok and loss == 0.0 and fx == pytest.approx(-0.5)
    assert approach == pytest.approx(0.25 * 0.25)  # counted also when elastic
    fx, fy, loss, _, approach, ok = pair_rule(2.0, 0.0, -2.0, 0.0, 0.3, 1.0)
    assert loss == pytest.approx((1 - 0.09) * 4 / 4)
    assert approach == pytest.approx(1.0)
    assert not pair_rule(2.0, 0.0, 0.5, 0.0, 0.3, 0.0)[-1]  # separating: nothing


@given(st.floats(0, 2 * math.pi), vel, vel, alpha)
def test_wall_rule_matches_reference(theta, vx, vy, aw):
    n = np.array([math.cos(theta), math.sin(theta)])
    v = np.array([vx, vy])
    assume(v @ n < -1e-6)
    dvx, dvy, loss, ok = wall_rule(vx, vy, n[0], n[1], aw, 0.0)
    assert ok
    v2, impulse, loss_ref = naive.wall_collision(n * 11.0, v, np.zeros(2), aw, normal=n)
    np.testing.assert_allclose(v + [dvx, dvy], v2, atol=1e-12)
    np.testing.assert_allclose(-np.array([dvx, dvy]), impulse, atol=1e-12)
    assert loss == pytest.approx(loss_ref, rel=1e-9, abs=1e-12)
    assert loss == pytest.approx((1 - aw * aw) * (v @ n) ** 2 / 2, rel=1e-12, abs=1e-15)


@given(
    st.floats(-15, 15),
    st.floats(-15, 15),
    st.floats(1.0, 8.0),
    st.floats(0.1, 1.0),
    st.floats(0, math.pi),
)
def test_ellipse_distance_matches_sampling(x, y, a, ratio, theta):
    b = a * ratio
    c, s = math.cos(theta), math.sin(theta)
    u, w = c * x + s * y, -s * x + c * y
    assume(u * u / a**2 + w * w / b**2 > 1.0001)
    d, nu, nw = ellipse_distance(u, w, a, b)
    ref = naive.ellipse_point_distance(np.array([x, y]), a, b, theta)
    assert d == pytest.approx(ref, rel=1e-7, abs=1e-9)
    assert nu * nu + nw * nw == pytest.approx(1.0)
    # the closest point p - d n lies on the ellipse
    qu, qw = u - d * nu, w - d * nw
    assert qu * qu / a**2 + qw * qw / b**2 == pytest.approx(1.0, abs=1e-9)


ELLIPSES = [(6.0, 2.0, 0.3), (10.0, 10.0, 0.0), (8.0, 1.0, 1.2), (4.0, 3.0, 2.5)]


@pytest.mark.parametrize("a,b,theta", ELLIPSES)
def test_ellipse_time_against_time_stepping(a, b, theta):
    rng = np.random.default_rng(7)
    R, t_max = 1.0, 10.0
    hits = 0
    for _ in range(25):
        ang = rng.uniform(0, 2 * np.pi)
        r = (a + 2 * R + rng.uniform(0, 5)) * np.array([np.cos(ang), np.sin(ang)])
        aim = rng.uniform(-a, a, size=2) * 0.8  # mostly towards the ellipse
        v = (aim - r) / np.linalg.norm(aim - r) * rng.uniform(0.5, 3) + rng.normal(0, 0.3, 2)
        t, nx, ny, it = ellipse_time(
            r[0], r[1], v[0], v[1], a, b, math.cos(theta), math.sin(theta), R, t_max
        )
        assert it <= ELLIPSE_MAXITER
        ts = np.linspace(0, t_max, 4001)
        gaps = naive.ellipse_gaps(r, v, a, b, theta, R, ts)
        if abs(gaps.min()) < 1e-3:
            continue  # grazing: the sampled reference cannot decide
        ref = naive.ellipse_time(r, v, a, b, theta, R, t_max)
        if np.isinf(ref):
            assert np.isinf(t)
        else:
            hits += 1
            assert t == pytest.approx(ref, abs=1e-7 * t_max)
            # at contact: gap ~ 0, approaching, normal outward
            p = r + v * t
            assert naive.ellipse_point_distance(p, a, b, theta) - R == pytest.approx(0, abs=1e-8)
            assert v @ [nx, ny] < 0
    assert hits >= 5


def test_ellipse_time_never_misses_grazing_and_window():
    # ellipse a=5, b=1 along x; a disk passing at height y: contact iff |y| < 2
    for y, expect in ((1.999, True), (2.001, False), (0.0, True)):
        t, *_ = ellipse_time(-20.0, y, 1.0, 0.0, 5.0, 1.0, 1.0, 0.0, 1.0, 100.0)
        assert np.isfinite(t) == expect
    t, *_ = ellipse_time(-20.0, 0.0, 1.0, 0.0, 5.0, 1.0, 1.0, 0.0, 1.0, 100.0)
    assert t == pytest.approx(14.0, abs=1e-9)
    t, *_ = ellipse_time(-20.0, 0.0, 1.0, 0.0, 5.0, 1.0, 1.0, 0.0, 1.0, 13.9)
    assert np.isinf(t)  # outside the prediction window
    t, *_ = ellipse_time(-20.0, 0.0, -1.0, 0.0, 5.0, 1.0, 1.0, 0.0, 1.0, 100.0)
    assert np.isinf(t)  # moving away


@given(coord, coord, vel, vel, st.floats(0.5, 3.0), st.floats(0.0, 5.0))
def test_pair_time_before_is_pair_time_within_the_window(x, y, vx, vy, sigma, window):
    from drivengas.md._kernels.collision import pair_time_before

    t = pair_time(x, y, vx, vy, sigma * sigma)
    tw = pair_time_before(x, y, vx, vy, sigma * sigma, window)
    if t < window:
        assert tw == t
    else:
        assert tw == math.inf


any_float = st.floats(allow_nan=False, width=64)  # infinities and subnormals included


def _assert_filter_is_exact(b, c, window):
    # the plain test the rebuild's filter stands for, in the same IEEE
    # operations: every pair it passes gets by, and what else gets by has
    # b >= 0 (b = -0.0 included), for which pair_time is inf
    from drivengas.md._kernels.collision import may_meet

    plain = (b < 0.0) and (c <= -2.0 * b * window)
    filtered = may_meet(b, c, window)
    assert filtered or not plain, (b, c, window)
    assert plain or not filtered or b >= 0.0, (b, c, window)


@given(st.floats(-1e300, 1e300), any_float, st.floats(0.0, math.inf, width=64))
def test_the_rebuilds_pair_filter_lets_by_every_pair_that_can_meet(b, c, window):
    # (|b| >= 2^1023 with window = 0 makes -2 b window a NaN: not covered)
    _assert_filter_is_exact(b, c, window)


@given(coord, coord, vel, vel, st.floats(0.5, 3.0), st.floats(0.0, 5.0))
def test_the_rebuilds_pair_filter_keeps_every_pair_time(x, y, vx, vy, sigma, window):
    from drivengas.md._kernels.collision import may_meet

    b = x * vx + y * vy
    c = x * x + y * y - sigma * sigma
    t = pair_time(x, y, vx, vy, sigma * sigma)
    plain = t if (b < 0.0) and (c <= -2.0 * b * window) else math.inf
    assert (t if may_meet(b, c, window) else math.inf) == plain


def test_the_rebuilds_pair_filter_at_its_edges():
    tiny = 5e-324  # the smallest subnormal: 2 b window underflows to 0
    b_zero = 0.0 * -1.0 + 2.5 * -0.0  # r = (0, 2.5), v = (-1, -0): r . v is -0.0
    assert math.copysign(1.0, b_zero) < 0.0
    cases = [
        (b_zero, 0.5, 1.0),  # gets by; pair_time is inf for it
        (-1.0, 0.0, 0.0),  # touching, empty window: c == -2 b window == 0
        (-1.0, -0.0, 0.0),
        (-1.0, 1e300, math.inf),  # an infinite window reaches every approaching pair
        (-tiny, 0.0, tiny),  # -2 b window underflows to +0.0
        (-tiny, tiny, 1.0),  # c equal to a subnormal -2 b window
        (-tiny, 2 * tiny, 1.0),
        (1.0, -2.0, 1.0),  # receding and overlapping by round-off: c == -2 b window
        (1.0, 0.5, 1.0),
    ]
    for b, c, window in cases:
        _assert_filter_is_exact(b, c, window)
