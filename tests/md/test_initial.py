import numpy as np
import pytest

from drivengas.geometry import Disk, Ellipse
from drivengas.md import Simulation


@pytest.mark.parametrize("phi", [0.05, 0.4, 0.55, 0.70])
def test_initial_states_do_not_overlap_up_to_070(phi):
    intruders = [Disk(8.0, 8.0, 3.0), Ellipse(22.0, 20.0, 6.0, 2.0, 1.0)]
    sim = Simulation(30.0, phi=phi, intruders=intruders, seed=4, temperature=2.0)
    sim.check_no_overlap()
    assert sim.phi_gas == pytest.approx(phi, abs=np.pi / 800)  # one particle
    assert sim.temperature_with_drift() == pytest.approx(2.0)
    np.testing.assert_allclose(sim.state.momentum(), 0, atol=1e-10)
    again = Simulation(30.0, phi=phi, intruders=intruders, seed=4, temperature=2.0)
    np.testing.assert_array_equal(sim.positions(), again.positions())
    np.testing.assert_array_equal(sim.velocities(), again.velocities())


def test_impossible_state_is_a_clear_error():
    with pytest.raises(ValueError, match="0.7"):
        Simulation(30.0, phi=0.71)
    with pytest.raises(ValueError, match="intruder"):
        Simulation(30.0, phi=0.3, intruders=[Disk(15.0, 15.0, 14.0)])


def test_temperature_names_say_their_reference_frame():
    from drivengas.md.simulation import Simulation

    sim = Simulation(40.0, 200, alpha=0.8, noise=1.0, seed=3)
    v = sim.velocities()
    drift = 0.5 * float(np.mean(np.sum(v * v, axis=1)))
    c = v - v.mean(axis=0)
    assert sim.temperature_with_drift() == pytest.approx(drift, rel=1e-12)
    assert sim.peculiar_temperature() == pytest.approx(
        0.5 * float(np.mean(np.sum(c * c, axis=1))), rel=1e-12
    )
    with pytest.warns(DeprecationWarning, match="temperature_with_drift"):
        assert sim.temperature() == sim.temperature_with_drift()


def test_phi_gas_and_its_alias_phi_build_the_same_simulation():
    from drivengas.md.simulation import Simulation

    named = Simulation(40.0, phi_gas=0.3, seed=2, intruders=[Disk(20.0, 20.0, 4.0)])
    alias = Simulation(40.0, phi=0.3, seed=2, intruders=[Disk(20.0, 20.0, 4.0)])
    assert named.n_particles == alias.n_particles
    assert named.phi_gas == alias.phi == pytest.approx(0.3, abs=np.pi / 1000)
    np.testing.assert_array_equal(named.positions(), alias.positions())
    with pytest.raises(ValueError, match="not both"):
        Simulation(40.0, phi=0.3, phi_gas=0.3)
