"""Intruder shapes, chords, contact and overlap in the periodic box."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from drivengas import geometry as G
from drivengas.geometry import Box, Disk, Ellipse, contact_function, overlap, validate_intruders
from tests.theory import naive

# Closed-form geometry: round-off only.
EXACT = 1e-12
# Overlap brute force: 2000 boundary points of an ellipse with a <= 12 R leave
# the sampled minimum of the other's quadratic form within ~(pi a / 2000)^2 /
# b^2 ~ 1e-4 of the true one; configurations closer to contact than this
# margin are skipped.
OVERLAP_MARGIN = 0.02

hyp = settings(max_examples=40, deadline=None)
angles = st.floats(-math.pi, math.pi)


CENTRES = st.floats(0, 50)


def ellipses(x=CENTRES, y=CENTRES):
    return st.builds(
        lambda x, y, b, r, t: Ellipse(x, y, b * r, b, t),
        x,
        y,
        st.floats(1.0, 6.0),
        st.floats(1.0, 2.0),
        angles,
    )


@hyp
@given(
    x=st.floats(-10, 10),
    y=st.floats(-10, 10),
    r=st.floats(0.5, 5),
    theta=angles,
    t=st.floats(-1, 1),
)
def test_circular_ellipse_is_a_disk(x, y, r, theta, t):
    d, e = Disk(x, y, r), Ellipse(x, y, r, r, theta)
    np.testing.assert_allclose(e.quadratic_form, d.quadratic_form, rtol=EXACT, atol=EXACT / r**2)
    for axis in ("x", "y"):
        assert e.half_extent(axis) == pytest.approx(d.half_extent(axis), rel=EXACT)
        assert d.half_extent(axis) == pytest.approx(r, rel=EXACT)
        coord = (y if axis == "x" else x) + 0.999 * r * t
        np.testing.assert_allclose(
            e.chord(coord, axis), d.chord(coord, axis), rtol=EXACT, atol=EXACT * r
        )
    assert d.area == pytest.approx(math.pi * r * r, rel=EXACT)


@hyp
@given(e=ellipses(), t=st.floats(-0.999, 0.999), axis=st.sampled_from(["x", "y"]))
def test_chord_endpoints_are_on_the_boundary(e, t, axis):
    centre_perp = e.y if axis == "x" else e.x
    coord = centre_perp + t * e.half_extent("y" if axis == "x" else "x")
    lo, hi = e.chord(coord, axis)
    assert lo < hi
    for end in (lo, hi):
        pt = np.array([end, coord]) if axis == "x" else np.array([coord, end])
        # the paper's quadratic form with c1..c3, and the rotated-axes form
        c1, c2, c3 = e.quadratic_form
        dx, dy = pt[0] - e.x, pt[1] - e.y
        assert c1 * dx * dx + 2 * c3 * dx * dy + c2 * dy * dy == pytest.approx(1.0, rel=1e-9)
        assert naive.quadratic_value(pt, e.x, e.y, e.a, e.b, e.theta) == pytest.approx(
            1.0, rel=1e-9
        )
    # a line beyond the extent misses
    far = centre_perp + 1.001 * e.half_extent("y" if axis == "x" else "x")
    assert np.all(np.isnan(e.chord(far, axis)))


@hyp
@given(e=ellipses())
def test_quadratic_form_and_half_extents_are_the_papers(e):
    c = naive.ellipse_constants(e.a, e.b, e.theta)
    np.testing.assert_allclose(e.quadratic_form, c, rtol=1e-12, atol=1e-14)
    c1, c2, c3 = c
    y_max = c1 / math.sqrt(c1**2 * c2 - c3**2 * c1)  # paper, section VI
    assert e.half_extent("y") == pytest.approx(y_max, rel=1e-10)
    # against the sampled boundary
    pts = naive.ellipse_boundary(e.x, e.y, e.a, e.b, e.theta, 20000)
    assert e.half_extent("y") == pytest.approx(np.max(pts[:, 1]) - e.y, rel=1e-6)
    assert e.half_extent("x") == pytest.approx(np.max(pts[:, 0]) - e.x, rel=1e-6)
    assert e.area == pytest.approx(math.pi * e.a * e.b, rel=1e-10)
    assert e.eccentricity == pytest.approx(math.sqrt(1 - (e.b / e.a) ** 2), rel=EXACT)


def test_special_orientations():
    e = Ellipse(0, 0, 10, 5, 0.0)
    assert e.half_extent("x") == pytest.approx(10) and e.half_extent("y") == pytest.approx(5)
    e = Ellipse(0, 0, 10, 5, math.pi / 2)
    assert e.half_extent("x") == pytest.approx(5) and e.half_extent("y") == pytest.approx(10)


@hyp
@given(r1=st.floats(0.5, 10), r2=st.floats(0.5, 10), dx=st.floats(-30, 30), dy=st.floats(-30, 30))
def test_contact_function_of_disks(r1, r2, dx, dy):
    assume(dx * dx + dy * dy > 1e-6)
    F = contact_function(Disk(0, 0, r1), Disk(dx, dy, r2), np.array([dx, dy]))
    assert F == pytest.approx((dx * dx + dy * dy) / (r1 + r2) ** 2, rel=1e-8)


def _brute_force_overlap(first, second, box):
    """Sample the boundary of each shape and test ``contains`` of the other's nine images."""
    worst = np.inf
    for a, b in ((first, second), (second, first)):
        pts = naive.ellipse_boundary(a.x, a.y, *_axes(a), 2000)
        for i in (-1, 0, 1):
            for j in (-1, 0, 1):
                shifted = pts + np.array([i * box.lx, j * box.ly])
                q = naive.quadratic_value(shifted, b.x, b.y, *_axes(b))
                worst = min(worst, float(q.min()))
                clear = np.abs(q - 1) > 1e-9  # away from round-off ties on the boundary
                np.testing.assert_array_equal(b.contains(shifted)[clear], (q < 1)[clear])
                # one inside the other: the centre is inside
                if b.contains(np.array([a.x + i * box.lx, a.y + j * box.ly])):
                    worst = min(worst, 0.0)
    return worst


def _axes(s):
    if isinstance(s, Disk):
        return s.radius, s.radius, 0.0
    return s.a, s.b, s.theta


@hyp
@given(first=ellipses(), second=ellipses())
def test_overlap_matches_brute_force_with_periodic_images(first, second):
    box = Box(50.0, 45.0)
    worst = _brute_force_overlap(first, second, box)
    assume(abs(worst - 1.0) > OVERLAP_MARGIN)
    assert overlap(first, second, box) == (worst < 1.0)
    assert overlap(second, first, box) == (worst < 1.0)


def test_overlap_across_the_box_edge():
    box = Box.square(100.0)
    a, b = Disk(1.0, 50.0, 5.0), Disk(97.0, 50.0, 5.0)  # 4 R apart through the edge
    assert not overlap(a, b)  # without the box they are far apart
    assert overlap(a, b, box)
    c = Ellipse(98.0, 99.0, 6.0, 2.0, 0.0)  # reaches x = 104 = 4 (mod 100)
    assert overlap(c, Disk(5.5, 99.0, 1.6), box)
    assert not overlap(c, Disk(5.5, 99.0, 1.4), box)
    # and across the corner
    assert overlap(Disk(1.0, 1.0, 3.0), Disk(99.0, 99.0, 3.0), box)


def test_touching_diagonally_counts_as_overlap():
    d = 5.0 / math.sqrt(2.0)
    assert overlap(Disk(0, 0, 2), Disk(d, d, 3))
    assert not overlap(Disk(0, 0, 2), Disk(d + 0.01, d, 3))


def test_touching_along_an_axis_counts_as_overlap():
    assert overlap(Disk(0, 0, 2), Disk(5, 0, 3))


def test_nearly_touching_along_an_axis():
    assert not overlap(Disk(0, 0, 2), Disk(5.001, 0, 3))


def test_validate_intruders_names_the_intruder():
    box = Box.square(200.0)
    validate_intruders([Disk(50, 100, 10), Disk(150, 100, 10)], box)
    with pytest.raises(ValueError, match=r"intruders A .* and B .* overlap"):
        validate_intruders([Disk(90, 100, 10), Disk(105, 100, 10)], box)
    with pytest.raises(ValueError, match=r"intruders B .* and C .* overlap"):
        validate_intruders([Disk(20, 20, 5), Disk(2, 100, 10), Disk(195, 100, 10)], box)
    with pytest.raises(ValueError, match=r"intruder B is 220 R wide along x"):
        validate_intruders([Disk(20, 20, 5), Ellipse(100, 100, 110, 5, 0.0)], box)
    with pytest.raises(ValueError, match=r"intruder A is 220 R wide along y"):
        validate_intruders([Ellipse(100, 100, 110, 5, math.pi / 2)], box)


def test_bad_shapes_raise():
    with pytest.raises(ValueError, match="6"):
        Ellipse(0, 0, 5, 6, 0)  # b > a
    with pytest.raises(ValueError, match="-1"):
        Disk(0, 0, -1)
    with pytest.raises(ValueError, match="0"):
        Ellipse(0, 0, 5, 0, 0)
    with pytest.raises(ValueError, match="lx"):
        Box(-1.0, 10.0)
    with pytest.raises(ValueError, match="ly"):
        Box(10.0, math.inf)


@pytest.mark.parametrize("free_area", [40000.0, 29929.0, 40000.0 - 2 * math.pi * 100.0, 12.6])
@pytest.mark.parametrize("radius", [1.0, 0.5])
def test_max_gas_disks_is_the_largest_count_within_the_limit(free_area, radius):
    n = G.max_gas_disks(free_area, radius)
    disk = math.pi * radius * radius
    assert n * disk / free_area <= G.MAX_GAS_PHI
    assert (n + 1) * disk / free_area > G.MAX_GAS_PHI


def test_disk_overlap_agrees_with_the_contact_function_of_round_ellipses():
    # two disks take a short path (nearest image, |r| <= r1 + r2); an ellipse with
    # a = b is the same shape through the Perram-Wertheim contact function
    from drivengas.geometry import Box, Disk, Ellipse, overlap

    rng = np.random.default_rng(7)
    box = Box(60.0, 45.0)
    decided = 0
    for _ in range(400):
        r1, r2 = rng.uniform(1.0, 12.0, 2)
        x1, x2 = rng.uniform(0.0, box.lx, 2)
        y1, y2 = rng.uniform(0.0, box.ly, 2)
        disks = overlap(Disk(x1, y1, r1), Disk(x2, y2, r2), box)
        round_ellipses = overlap(Ellipse(x1, y1, r1, r1), Ellipse(x2, y2, r2, r2), box)
        assert disks == round_ellipses
        assert overlap(Disk(x1, y1, r1), Disk(x2, y2, r2)) == overlap(
            Ellipse(x1, y1, r1, r1), Ellipse(x2, y2, r2, r2)
        )
        decided += disks
    assert 40 < decided < 360  # both answers occur
