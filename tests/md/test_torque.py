"""The angular impulse the engine gives each intruder: a slow reference, disks, mirror symmetry."""

import math

import numpy as np
import pytest

from drivengas.geometry import Disk, Ellipse
from drivengas.md._kernels.layout import N_SURFACE_BINS
from drivengas.md.simulation import Simulation
from tests.md import naive

BOX = 40.0
CENTRE = np.array([20.0, 20.0])


@pytest.mark.parametrize("theta", [0.4, -1.1, 2.0])
def test_one_collision_matches_a_slow_recomputation(theta):
    """One disk hits a tilted ellipse (a second rests far off): moment and bin of the impulse."""
    a, b, alpha_w = 6.0, 2.5, 0.7
    start = np.array([8.0, 23.0])
    v0 = np.array([1.0, -0.15])
    sim = Simulation(
        BOX, 2, alpha_wall=alpha_w, positions=[start, (3.0, 3.0)], velocities=[v0, (0.0, 0.0)],
        intruders=[Ellipse(*CENTRE, a, b, theta)], seed=1,
    )  # fmt: skip
    t_hit = naive.ellipse_time(start - CENTRE, v0, a, b, theta, 1.0, t_max=12.0)
    assert math.isfinite(t_hit)
    result = sim.run(time=t_hit + 0.5)  # the disk leaves, far from anything else
    assert result.wall_collisions == 1
    v1 = sim.velocities()[0]
    r_hit = start + v0 * t_hit
    contact = CENTRE + naive.ellipse_closest_point(r_hit - CENTRE, a, b, theta)
    expected = naive.angular_impulse(contact, CENTRE, v0, v1)
    assert abs(expected) > 0.1  # an off-centre hit: a torque worth testing
    assert result.angular_impulse[0] == pytest.approx(expected, rel=1e-6)
    # the normal impulse lands, whole, in the bin of the contact point's angle
    rel = contact - CENTRE
    angle = math.atan2(-math.sin(theta) * rel[0] + math.cos(theta) * rel[1],
                       math.cos(theta) * rel[0] + math.sin(theta) * rel[1])  # fmt: skip
    m = int((angle % (2 * math.pi)) / (2 * math.pi) * N_SURFACE_BINS)
    assert np.flatnonzero(result.surface_impulse[0]).tolist() == [m]
    assert result.surface_impulse[0, m] == pytest.approx(np.linalg.norm(v1 - v0), rel=1e-12)


def test_a_disk_feels_no_torque_beyond_round_off():
    sim = Simulation(BOX, phi=0.2, seed=1, intruders=[Disk(*CENTRE, 4.0)])
    result = sim.run(collisions=20_000)
    assert result.wall_collisions > 300
    # each term is (dx, dy) x (c dx, c dy): zero but for the rounding of two products
    scale = result.surface_impulse.sum() * (4.0 + 1.0)
    assert abs(result.angular_impulse[0]) < 1e-14 * scale


def test_a_mirrored_ellipse_feels_the_opposite_torque():
    """y -> Ly - y, vy -> -vy, theta -> -theta: the same run, mirrored, until chaos parts them."""
    a, b, theta = 6.0, 2.0, 0.5
    base = Simulation(BOX, 200, intruders=[Ellipse(*CENTRE, a, b, theta)], seed=3)
    positions, velocities = base.positions(), base.velocities()
    mirrored_positions = positions * [1.0, -1.0] + [0.0, BOX]
    results = []
    for p, v, th in ((positions, velocities, theta),
                     (mirrored_positions, velocities * [1.0, -1.0], -theta)):  # fmt: skip
        sim = Simulation(
            BOX, 200, positions=p, velocities=v, intruders=[Ellipse(*CENTRE, a, b, th)], seed=3
        )
        results.append(sim.run(collisions=1000))  # 5 per particle: well before they part
    first, mirrored = results
    assert first.wall_collisions == mirrored.wall_collisions >= 10
    assert abs(first.angular_impulse[0]) > 1.0
    assert mirrored.angular_impulse[0] == pytest.approx(-first.angular_impulse[0], rel=1e-6)
    assert mirrored.impulse[0] == pytest.approx(first.impulse[0] * [1.0, -1.0], rel=1e-6)
