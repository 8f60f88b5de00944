"""A gas particle caught between two intruders one gas diameter apart: the run stops.

Two disk intruders whose surfaces are exactly 2R apart leave the gas a cusp
between their R-offset circles.  An inelastic particle that slides into it
collides with both ever faster and reaches the tip after infinitely many
collisions in a finite time; the collapse check, which counts gas-intruder
collisions too, stops the run with InelasticCollapseError instead of
looping for ever.
"""

from __future__ import annotations

import math
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from drivengas.geometry import Disk, Ellipse, Sphere
from drivengas.md import Simulation
from drivengas.md._kernels import layout
from drivengas.md.simulation import contact_surface
from drivengas.md.state import State

CUSP_RUN = textwrap.dedent(
    """
    from drivengas.geometry import Disk
    from drivengas.md import Simulation
    from drivengas.md.simulation import InelasticCollapseError

    sim = Simulation(16.0, n_particles=15, alpha=0.5, noise=1.0, seed=0,
                     intruders=[Disk(5.5, 8.0, 1.5), Disk(10.5, 8.0, 1.5)])
    try:
        sim.run(collisions=5000)
    except InelasticCollapseError as err:
        print("collapse", sim.time, err)
    else:
        print("ran", sim.time)
    """
)


def test_a_particle_caught_in_the_cusp_between_two_intruders_stops_the_run():
    # in a child process: a run that loops for ever must fail the test, not hang it
    done = subprocess.run(
        [sys.executable, "-c", CUSP_RUN], capture_output=True, text=True, timeout=600
    )
    assert done.returncode == 0, done.stderr
    word, time, *message = done.stdout.split(maxsplit=2)
    assert word == "collapse", done.stdout
    assert 0.0 < float(time) < 100.0
    assert "2R" in message[0]


def test_intruders_a_little_further_apart_run_on():
    sim = Simulation(
        16.0, n_particles=15, alpha=0.5, noise=1.0, seed=0,
        intruders=[Disk(5.5, 8.0, 1.5), Disk(10.6, 8.0, 1.5)],
    )  # fmt: skip
    sim.run(collisions=3000)
    assert sim.state.counters[layout.C_WALL] > 0
    # the check has run and counted the intruder collisions since its last look
    assert sim.state.counters[layout.C_WALL_CHECK] > 0


@pytest.mark.parametrize(
    ("body", "surface"),
    [
        (Disk(0.0, 0.0, 3.0), 2 * math.pi * 4.0),
        (Sphere(0.0, 0.0, 0.0, 3.0), 4 * math.pi * 16.0),
        (Ellipse(0.0, 0.0, 2.0, 2.0, 0.3), 2 * math.pi * 3.0),
    ],
)
def test_contact_surfaces_of_round_bodies(body, surface):
    assert contact_surface(body) == pytest.approx(surface, rel=1e-14)


def test_contact_surface_of_an_ellipse_is_its_offset_curve_perimeter():
    a, b = 10.0, 2.0
    theta = np.linspace(0.0, 2 * math.pi, 200_001)
    # the offset curve at distance R = 1 along the outward normal
    x, y = a * np.cos(theta), b * np.sin(theta)
    nx, ny = b * np.cos(theta), a * np.sin(theta)
    norm = np.hypot(nx, ny)
    ox, oy = x + nx / norm, y + ny / norm
    perimeter = np.sum(np.hypot(np.diff(ox), np.diff(oy)))
    assert contact_surface(Ellipse(0.0, 0.0, a, b, 0.0)) == pytest.approx(perimeter, rel=1e-5)


def test_a_state_without_the_intruder_count_of_the_check_resumes():
    sim = Simulation(
        16.0, n_particles=15, alpha=0.9, noise=1.0, seed=3,
        intruders=[Disk(5.5, 8.0, 1.5)],
    )  # fmt: skip
    sim.run(collisions=500)
    arrays = sim.state.to_arrays()
    arrays["counters"] = arrays["counters"][: layout.C_WALL_CHECK]  # an older layout
    state = State.from_arrays(arrays)
    assert state.counters.size == layout.N_COUNTERS
    assert state.counters[layout.C_WALL_CHECK] == state.counters[layout.C_WALL]
