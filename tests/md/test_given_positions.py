"""Positions given to a Simulation: round-off at contact is accepted, a real overlap is not."""

from __future__ import annotations

import numpy as np
import pytest

from drivengas.geometry import Box
from drivengas.md.simulation import GIVEN_POSITIONS_TOLERANCE, SIGMA, Simulation

BOX = Box.square(40.0)


def _pair_at(distance: float) -> np.ndarray:
    return np.array([[10.0, 20.0], [10.0 + distance, 20.0], [30.0, 30.0]])


def test_a_pair_at_contact_less_round_off_is_accepted():
    # 2R less a few ulp: where the engine leaves a pair that has just collided
    sim = Simulation(BOX, 3, positions=_pair_at(np.nextafter(SIGMA, 0.0) - 1e-14), seed=1)
    assert sim.overlaps(tol=GIVEN_POSITIONS_TOLERANCE) == 0
    sim.run(collisions=50)
    sim.check_no_overlap()


def test_an_overlap_beyond_the_tolerance_is_refused():
    with pytest.raises(ValueError, match=r"the given positions overlap \(1 pairs closer than 2R"):
        Simulation(BOX, 3, positions=_pair_at(SIGMA - 10 * GIVEN_POSITIONS_TOLERANCE), seed=1)


def test_positions_of_a_running_simulation_are_accepted_back():
    sim = Simulation(Box.square(30.0), 200, seed=3)
    sim.run(collisions=4000)
    again = Simulation(Box.square(30.0), 200, positions=sim.positions(), seed=3)
    np.testing.assert_array_equal(again.positions(), sim.positions() % 30.0)
