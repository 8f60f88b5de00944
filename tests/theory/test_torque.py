"""The theory's torque on intruders: against a boundary-integral reference and symmetries.

The reference walks the boundary of each intruder (the ellipse's
parametrisation r(s) = c + Rot(theta) (a cos s, b sin s), trapezoidal rule,
which is spectrally accurate for a smooth periodic integrand and second
order at the kinks where a free length crosses the cutoff), takes at every
point the pressures of the recipe, p_x from the free length along x on the
side the point faces and p_y likewise (listed chord by chord,
``naive.free_lengths_brute``), and sums the moment of the normal stress,
-(p_x n_x^2 + p_y n_y^2) (r - c) x n ds; the same walk with the force
element (-p_x n_x, -p_y n_y) ds reproduces the package's force.  It shares
with the package only the pressure table p(l); the package integrates over
the chords' ends instead (``drivengas.theory._kernels.surface.torques``).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from drivengas.geometry import Box, Disk, Ellipse
from drivengas.theory import force, hydro
from tests.theory import naive

BOX = Box.square(200.0)


@pytest.fixture(scope="module")
def calculator() -> force.ForceCalculator:
    coeffs = hydro.HydroCoefficients.from_state(phi_gas=0.2394, alpha=0.9)
    return force.ForceCalculator(coeffs, BOX, "nonequilibrium")


def _as_tuple(body) -> tuple[float, float, float, float, float]:
    if isinstance(body, Disk):
        return (body.x, body.y, body.radius, body.radius, 0.0)
    return (body.x, body.y, body.a, body.b, body.theta)


def boundary_torque_and_force(calc, bodies, index: int, points: int = 4000):
    """(torque [T], F_x, F_y [T/R]) on ``bodies[index]`` by the boundary walk of the module doc."""
    shapes = [_as_tuple(b) for b in bodies]
    x0, y0, a, b, theta = shapes[index]
    s = 2.0 * math.pi * np.arange(points) / points
    ct, st = math.cos(theta), math.sin(theta)
    px, py = a * np.cos(s), b * np.sin(s)
    rx, ry = ct * px - st * py, st * px + ct * py
    # d r / d s, counter-clockwise; the outward normal is (dy, -dx) / |dr|
    tx, ty = -a * np.sin(s), b * np.cos(s)
    dx, dy = ct * tx - st * ty, st * tx + ct * ty
    ds = np.hypot(dx, dy) * (2.0 * math.pi / points)
    nx, ny = dy / np.hypot(dx, dy), -dx / np.hypot(dx, dy)
    pressure_x, pressure_y = calc.pressure("x"), calc.pressure("y")
    p_x = np.empty(points)
    p_y = np.empty(points)
    for k in range(points):
        before, after = naive.free_lengths_brute(shapes, index, y0 + ry[k], "x", BOX.lx, BOX.ly)
        p_x[k] = float(pressure_x(np.array([before if nx[k] < 0 else after]))[0])
        before, after = naive.free_lengths_brute(shapes, index, x0 + rx[k], "y", BOX.lx, BOX.ly)
        p_y[k] = float(pressure_y(np.array([before if ny[k] < 0 else after]))[0])
    normal_stress = p_x * nx**2 + p_y * ny**2
    torque = float(-np.sum(normal_stress * (rx * ny - ry * nx) * ds))
    return torque, float(-np.sum(p_x * nx * ds)), float(-np.sum(p_y * ny * ds))


LAYOUTS = {
    "mirror 45/135": lambda: force.pair_layout(
        30.0, BOX, "ellipse", theta_a=math.radians(45), theta_b=math.radians(135)
    ),
    "30/60": lambda: force.pair_layout(
        28.0, BOX, "ellipse", theta_a=math.radians(30), theta_b=math.radians(60)
    ),
    "ellipse beside a disk, off axis": lambda: (
        Ellipse(90.0, 100.0, 10.0, 5.0, math.radians(20)),
        Disk(115.0, 104.0, 6.0),
    ),
    "three ellipses": lambda: (
        Ellipse(70.0, 100.0, 10.0, 5.0, math.radians(70)),
        Ellipse(100.0, 103.0, 12.0, 4.0, math.radians(-25)),
        Ellipse(126.0, 95.0, 8.0, 6.0, math.radians(110)),
    ),
}


@pytest.mark.parametrize("name", sorted(LAYOUTS))
def test_torque_matches_the_boundary_integral(calculator, name):
    bodies = LAYOUTS[name]()
    torques = calculator.torques(bodies)
    forces = calculator.forces(bodies)
    for i in range(len(bodies)):
        torque, fx, fy = boundary_torque_and_force(calculator, bodies, i)
        # the walk reproduces the package's force too: the reference is the recipe
        scale_f = max(abs(fx), abs(fy))
        assert forces[i, 0] == pytest.approx(fx, rel=2e-3, abs=2e-3 * scale_f)
        assert forces[i, 1] == pytest.approx(fy, rel=2e-3, abs=2e-3 * scale_f)
        if isinstance(bodies[i], Ellipse):
            assert abs(torque) > 1e-5, "a layout without torque tests nothing here"
        assert torques[i] == pytest.approx(torque, rel=2e-3, abs=1e-9)


def test_disks_feel_no_torque_anywhere(calculator):
    # the normal stress on a circle points through its centre
    scale = abs(calculator.torques(LAYOUTS["mirror 45/135"]())[0])
    for layout in (
        force.pair_layout(30.0, BOX, "disk", radius=10.0),
        (Disk(80.0, 90.0, 8.0), Disk(110.0, 90.0, 8.0), Disk(95.0, 120.0, 8.0)),
        (Disk(90.0, 100.0, 6.0), Ellipse(115.0, 104.0, 10.0, 5.0, math.radians(20))),
    ):
        torques = calculator.torques(layout)
        for body, torque in zip(layout, torques, strict=True):
            if isinstance(body, Disk):
                assert abs(torque) < 1e-12 * scale


def test_symmetric_orientations_feel_no_torque(calculator):
    scale = abs(calculator.torques(LAYOUTS["mirror 45/135"]())[0])
    for layout in (
        force.pair_layout(30.0, BOX, "ellipse"),
        force.pair_layout(30.0, BOX, "ellipse", theta_a=math.pi / 2, theta_b=math.pi / 2),
        force.pair_layout(30.0, BOX, "ellipse", theta_a=0.0, theta_b=math.pi / 2),
        (Ellipse(100.0, 100.0, 10.0, 5.0, math.pi / 4),),  # alone, on the box's diagonal
    ):
        assert np.all(np.abs(calculator.torques(layout)) < 1e-9 * scale)


@pytest.mark.parametrize("degrees", [20.0, 45.0, 70.0])
def test_mirror_images_feel_opposite_torques(calculator, degrees):
    # reflection in the pair's perpendicular bisector swaps A and B and reverses rotation
    theta = math.radians(degrees)
    torques = calculator.torques(
        force.pair_layout(30.0, BOX, "ellipse", theta_a=theta, theta_b=math.pi - theta)
    )
    assert abs(torques[0]) > 0
    assert torques[1] == pytest.approx(-torques[0], rel=1e-9)


def test_reflection_reverses_and_quarter_turn_keeps_the_torque(calculator):
    bodies = LAYOUTS["three ellipses"]()
    torques = calculator.torques(bodies)
    # y -> L - y: every orientation theta -> -theta, every torque changes sign
    mirrored = [Ellipse(b.x, BOX.ly - b.y, b.a, b.b, -b.theta) for b in bodies]
    np.testing.assert_allclose(calculator.torques(mirrored), -torques, rtol=1e-9)
    # a quarter turn of the square box about its centre: (x, y) -> (L - y, x)
    turned = [Ellipse(BOX.lx - b.y, b.x, b.a, b.b, b.theta + math.pi / 2) for b in bodies]
    np.testing.assert_allclose(calculator.torques(turned), torques, rtol=1e-9)


def test_selected_rows_and_the_module_function(calculator):
    bodies = LAYOUTS["30/60"]()
    every = calculator.torques(bodies)
    only_b = calculator.torques(bodies, indices=[1])
    assert math.isnan(only_b[0]) and only_b[1] == every[1]
    direct = force.intruder_torques(bodies, BOX, calculator.coeffs, "nonequilibrium")
    np.testing.assert_array_equal(direct, every)
