"""Contact distance of two intruders along a direction, against closed forms and brute force."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drivengas.geometry import (
    SHAPES,
    Box,
    Disk,
    Ellipse,
    contact_distance,
    overlap,
    validate_intruders,
)

# contact_distance comes from a one-dimensional maximisation to xatol = 1e-12 in
# lambda; the maximum's error is second order in that, so round-off dominates.
CLOSED_FORM = 1e-9
# Brute force: N_BOUNDARY points on each boundary.  At a separation RELATIVE_STEP
# off contact the sampled minimum of the other's quadratic form misses 1 by at
# least ~2 RELATIVE_STEP (b / a)^2 ~ 2e-3 for the shapes below (b >= 1, a <= 18),
# while sampling the boundary errs by ~(pi a / N_BOUNDARY)^2 / b^2 ~ 2e-4.
N_BOUNDARY = 4000
RELATIVE_STEP = 0.02
GRID_DEGREES = np.arange(0, 181, 15)
# The paper's pair and a more eccentric one, at D_AB = 30 R in the 200 R box.
GRID_AXES = [(10.0, 5.0), (12.0, 4.0)]
GRID_DISTANCE = 30.0

hyp = settings(max_examples=60, deadline=None)


def _axes(s):
    if isinstance(s, Disk):
        return s.radius, s.radius, 0.0
    return s.a, s.b, s.theta


def _boundary(s, n=N_BOUNDARY):
    a, b, theta = _axes(s)
    t = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
    u, v = a * np.cos(t), b * np.sin(t)
    c, sn = math.cos(theta), math.sin(theta)
    return np.column_stack((s.x + c * u - sn * v, s.y + sn * u + c * v))


def _quadratic(s, pts):
    """(r - c)^T Q (r - c) from the rotated axes, not from the package's c1, c2, c3."""
    a, b, theta = _axes(s)
    c, sn = math.cos(theta), math.sin(theta)
    dx, dy = pts[:, 0] - s.x, pts[:, 1] - s.y
    return ((c * dx + sn * dy) / a) ** 2 + ((-sn * dx + c * dy) / b) ** 2


def _depth(first, second):
    """Smallest quadratic value of either shape at the other's boundary points: < 1 overlap."""
    return min(
        float(_quadratic(second, _boundary(first)).min()),
        float(_quadratic(first, _boundary(second)).min()),
    )


def _placed(first, second, direction, s):
    u = np.asarray(direction, dtype=float)
    u = u / np.hypot(*u)
    return second.moved(first.x + s * u[0], first.y + s * u[1])


def _ellipse(rng, x=0.0, y=0.0):
    b = rng.uniform(1.0, 6.0)
    return Ellipse(x, y, b * rng.uniform(1.0, 3.0), b, rng.uniform(-math.pi, math.pi))


def test_shapes_are_the_shape_classes():
    assert set(SHAPES) == {Disk(0, 0, 1).shape, Ellipse(0, 0, 2, 1).shape}


@pytest.mark.parametrize(
    ("theta_a", "theta_b", "direction", "expected"),
    [
        (0.0, 0.0, (1, 0), 20.0),  # tip to tip: 2a
        (90.0, 90.0, (1, 0), 10.0),  # side to side: 2b
        (0.0, 90.0, (1, 0), 15.0),  # tip to side: a + b, both at their extreme x
        (90.0, 0.0, (-3, 0), 15.0),
        (0.0, 0.0, (0, 2), 10.0),
        (0.0, 90.0, (0, 1), 15.0),
    ],
)
def test_contact_distance_of_axis_aligned_ellipses(theta_a, theta_b, direction, expected):
    first = Ellipse(0, 0, 10, 5, math.radians(theta_a))
    second = Ellipse(0, 0, 10, 5, math.radians(theta_b))
    assert contact_distance(first, second, direction) == pytest.approx(expected, rel=CLOSED_FORM)


@pytest.mark.parametrize(("a", "b"), GRID_AXES)
@pytest.mark.parametrize("theta", GRID_DEGREES)
def test_mirror_images_touch_at_their_extreme_x(a, b, theta):
    # A at theta and B at 180 - theta are mirror images across the line between
    # them: they first touch where both reach furthest in x, D = 2 x_max.  These
    # are the layouts whose contact lies at the end of any bracket [0, x_max,A + x_max,B].
    first = Ellipse(0, 0, a, b, math.radians(theta))
    second = Ellipse(0, 0, a, b, math.radians(180.0 - theta))
    expected = first.half_extent("x") + second.half_extent("x")
    assert contact_distance(first, second, (1, 0)) == pytest.approx(expected, rel=CLOSED_FORM)


@hyp
@given(
    r1=st.floats(0.1, 20),
    r2=st.floats(0.1, 20),
    angle=st.floats(-math.pi, math.pi),
)
def test_contact_distance_of_disks_is_the_sum_of_radii(r1, r2, angle):
    d = contact_distance(Disk(3, 4, r1), Disk(-1, 7, r2), (math.cos(angle), math.sin(angle)))
    assert d == pytest.approx(r1 + r2, rel=CLOSED_FORM)
    # a circular ellipse is a disk, through the general formula
    e = contact_distance(
        Ellipse(0, 0, r1, r1, 0.3), Disk(0, 0, r2), (math.cos(angle), math.sin(angle))
    )
    assert e == pytest.approx(r1 + r2, rel=CLOSED_FORM)


@hyp
@given(
    b=st.floats(0.5, 6),
    ratio=st.floats(1, 4),
    theta=st.floats(-math.pi, math.pi),
    angle=st.floats(-math.pi, math.pi),
    scale=st.floats(1e-3, 1e3),
)
def test_contact_distance_of_parallel_copies(b, ratio, theta, angle, scale):
    # A shape and its translate touch when the translation reaches the boundary of
    # the shape scaled by 2: D = 2 rho(u), rho the shape's radius along u.
    e = Ellipse(0, 0, b * ratio, b, theta)
    u = scale * np.array([math.cos(angle), math.sin(angle)])
    along = (angle - theta) % (2 * math.pi)
    rho = 1.0 / math.hypot(math.cos(along) / (b * ratio), math.sin(along) / b)
    assert contact_distance(e, e, u) == pytest.approx(2.0 * rho, rel=CLOSED_FORM)


def test_contact_distance_symmetries():
    rng = np.random.default_rng(20271)
    for _ in range(30):
        first, second = _ellipse(rng), _ellipse(rng)
        u = rng.normal(size=2)
        d = contact_distance(first, second, u)
        for other in (
            contact_distance(first, second, -u),
            contact_distance(second, first, u),
            contact_distance(first.moved(50, -7), second.moved(1, 2), 3.5 * u),
        ):
            assert other == pytest.approx(d, rel=CLOSED_FORM)


@pytest.mark.parametrize("direction", [(0, 0), (math.nan, 1.0), (math.inf, 0.0)])
def test_contact_distance_needs_a_direction(direction):
    with pytest.raises(ValueError, match="direction"):
        contact_distance(Ellipse(0, 0, 2, 1), Ellipse(0, 0, 2, 1), direction)


def test_random_layouts_against_brute_force():
    """Just inside the contact distance the shapes overlap, just outside they are apart."""
    rng = np.random.default_rng(27)
    for _ in range(150):
        first = _ellipse(rng, *rng.uniform(-20, 20, size=2))
        second = _ellipse(rng)
        angle = rng.uniform(-math.pi, math.pi)
        direction = (math.cos(angle), math.sin(angle))
        d = contact_distance(first, second, direction)
        inside = _placed(first, second, direction, d * (1 - RELATIVE_STEP))
        outside = _placed(first, second, direction, d * (1 + RELATIVE_STEP))
        assert _depth(first, inside) < 1.0, (first, inside)
        assert _depth(first, outside) > 1.0, (first, outside)
        assert overlap(first, inside) and not overlap(first, outside)


@pytest.mark.parametrize(("a", "b"), GRID_AXES)
def test_orientation_grid_pairs_are_apart_and_admissible(a, b):
    """Every (theta_A, theta_B) of the 15-degree grid at D_AB = 30 R is a valid layout."""
    box = Box.square(200.0)
    for ta in GRID_DEGREES:
        for tb in GRID_DEGREES:
            first = Ellipse(85.0, 100.0, a, b, math.radians(ta))
            second = Ellipse(85.0 + GRID_DISTANCE, 100.0, a, b, math.radians(tb))
            d = contact_distance(first, second, (1, 0))
            assert d < GRID_DISTANCE
            assert d <= first.half_extent("x") + second.half_extent("x") * (1 + CLOSED_FORM)
            assert _depth(first, second) > 1.0
            # at the contact distance, to the brute force's resolution, they touch
            assert _depth(first, _placed(first, second, (1, 0), d * (1 - RELATIVE_STEP))) < 1
            assert _depth(first, _placed(first, second, (1, 0), d * (1 + RELATIVE_STEP))) > 1
            validate_intruders([first, second], box)
