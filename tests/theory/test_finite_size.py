"""The paper's outlook, by the theory: F(L) grows as ln L in 2D and tends to a limit in 3D.

Two intruders D_AB = 30 R apart, R_I = 10 R, at packing fraction 0.2356
(area fraction of disks, volume fraction of spheres), alpha = 0.8, in a
square or a cube of side L = 2 ... 16 D_AB (:func:`figures.finite_size`).

2D: with G ~ A / k^2 as k -> 0, the far free length D_out ~ L gives
p(D_out) ~ (A / pi^2) (pi / 2) ln L, so F_B = Int dy [p(D_in) - p(D_out)]
grows as -(A R_I / pi) ln L: the increments F(2L) - F(L) tend to
-A R_I ln 2 / pi, the same for every reading whose G has that 1/k^2 part.
3D: Int d^3k / k^2 converges at k -> 0, F(L) - F(inf) ~ ln L / L, and the
increments shrink by about a half per doubling.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from drivengas.geometry import Box
from drivengas.theory import figures, hydro, spheres

RATIOS = (2.0, 4.0, 8.0, 16.0)
PHI, ALPHA, DISTANCE, RADIUS = 0.2356, 0.8, 30.0, 10.0


@pytest.fixture(scope="module")
def data():
    return figures.finite_size(RATIOS, PHI, ALPHA, DISTANCE, RADIUS)


def _increments(data, dimensions, structure):
    force = data["force"].sel(dimensions=dimensions, structure=structure).values
    lower, increments = figures.doubling_increments(data["ratio"].values, force)
    np.testing.assert_array_equal(lower, RATIOS[:-1])
    return force, increments


def test_midway_between_images_there_is_no_force(data):
    """At L = 2 D_AB both free lengths of B are D_AB - chord: F = 0 in both dimensions."""
    scale = np.abs(data["force"].values).max()
    np.testing.assert_allclose(data["force"].sel(ratio=2.0).values, 0.0, atol=1e-12 * scale)


def test_log_slope_is_minus_A_R_I_over_pi(data):
    A = hydro.leading_amplitude(hydro.HydroCoefficients.from_state(PHI, ALPHA))
    assert float(data["log_slope_2d"]) == pytest.approx(-A * RADIUS / math.pi, rel=1e-12)


@pytest.mark.parametrize("structure", ["leading", "nonequilibrium"])
def test_2d_force_grows_log_linearly(data, structure):
    """The increments per doubling approach the asymptotic -A R_I ln 2 / pi > 0.

    (The ``full`` reading adds the G_inf term, attractive and decaying as
    1 / D_out, which hides the logarithm until L >> 16 D_AB; it is left out.)
    """
    _, increments = _increments(data, 2, structure)
    expected = float(data["log_slope_2d"]) * math.log(2.0)
    assert expected > 0
    deviation = np.abs(increments - expected)
    assert deviation[-1] < deviation[-2]  # approaching
    assert deviation[-1] < 0.2 * expected  # and near it at L = 16 D_AB
    # no limit in sight: the increments do not shrink geometrically
    assert increments[-1] / increments[-2] > 0.85


def _far_forces(structure, ratios):
    c = hydro.HydroCoefficients.from_state(PHI, ALPHA, dimensions=3)
    out = []
    for ratio in ratios:
        box = Box.cube(ratio * DISTANCE)
        pair = spheres.sphere_pair(DISTANCE, box, RADIUS)
        out.append(spheres.sphere_forces(pair, box, c, structure, indices=[1], axes=["x"])[1, 0])
    return np.array(out)


@pytest.mark.parametrize("structure", spheres.STRUCTURES)
def test_3d_force_tends_to_a_limit(data, structure):
    """The increments shrink by about a half per doubling; the limit is that of far larger boxes.

    F_inf + (a ln L + b) / L through L = 16, 32, 64 D_AB and through 64, 128,
    256 D_AB give the same F_inf, F(256 D_AB) is next to it, and the figure's
    extrapolation from L <= 16 D_AB is within a few per cent of it.
    """
    force, increments = _increments(data, 3, structure)
    ratios = increments[1:] / increments[:-1]
    assert np.all((ratios > 0.1) & (ratios < 0.7))
    far_ratios = np.array([16.0, 32.0, 64.0, 128.0, 256.0])
    far = _far_forces(structure, far_ratios)
    assert far[0] == pytest.approx(force[-1], rel=1e-12)
    sides = far_ratios * DISTANCE
    limit = float(figures.extrapolated_limit(sides[2:], far[2:]))
    assert float(figures.extrapolated_limit(sides[:3], far[:3])) == pytest.approx(limit, rel=5e-3)
    # from 16 to 256 D_AB, ln L / L falls by 0.09
    assert abs(limit - far[-1]) < 0.15 * abs(limit - far[0])
    assert float(data["limit_3d"].sel(structure=structure)) == pytest.approx(limit, rel=0.05)


@pytest.mark.parametrize("ratios", [[3.0, 6.0], [3.0, 6.0, -1.0], [3.0, 6.0, float("inf")]])
def test_too_few_or_bad_box_ratios_are_refused_naming_the_rule(ratios):
    with pytest.raises(ValueError, match=r"must be three or more positive, finite L / D_AB"):
        figures.finite_size(ratios, PHI, ALPHA, DISTANCE, RADIUS)
