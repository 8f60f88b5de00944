"""Driven gas without intruders against the theory (opt in: ``pytest -m validation``).

Reference numbers from ``python validation/homogeneous.py`` (N = 3000, L = 200 R,
alpha = 0.8, dt = 0.1 mean free times, 2 x 10^4 collisions per particle):
T_s / T_MF = 1.0878 +- 0.0011, Z = 1.6015 +- 0.0002 (Enskog 1.651),
a2 = +0.0039 +- 0.0004 (van Noije & Ernst: -0.0135; the local a2 about each
20 R cell's own mean velocity and temperature: -0.0083 +- 0.0007), S_perp within 16 % of
n Gamma / (rho^2 nu k^2) + T / rho at every shell, S_nn 20-25 % above the
linear theory at k = 0.03-0.11 / R.  This test runs a smaller box (fast).
"""

import math

import numpy as np
import pytest

from drivengas.config import load_config
from drivengas.md.runner import run_simulation
from drivengas.theory import enskog, hydro

# The linear theory is not exact for the simulated gas (see the module docstring):
# bounds are physical, not statistical.
S_PERP_RELATIVE = 0.25
Z_RELATIVE = 0.05


@pytest.mark.validation
@pytest.mark.ci
def test_driven_homogeneous_gas_against_theory(tmp_path):
    config = load_config(
        assignments=[
            "system.box=80.0",
            f"system.n_particles={round(3000 * 80.0**2 / 200.0**2)}",
            "intruders=[]",
            "run.collisions_per_particle=20000",
            "run.equilibration=500",
            "run.structure_every=4",
            "run.seed=4",
        ]
    )
    out = run_simulation(config, tmp_path)
    s, ds = out.summary, out.dataset
    # T_s exceeds T_MF by the fluctuations (~ ln L), but not by much at L = 80 R.
    assert 1.0 < s["temperature"] < 1.12
    # Energy: kicks in, collisions out, kinetic energy change: balanced to round-off.
    injected = s["t_mf"] * s["n_particles"]  # scale of the energy in the box
    assert abs(s["energy_balance"]) < 1e-9 * injected * s["measured_collisions_per_particle"]
    assert s["z"] == pytest.approx(s["z_enskog"], rel=Z_RELATIVE)
    # Steady state: the kicks' 2 Gamma per particle per time leave through the
    # collisions, (omega / 2) (1 - alpha^2) T_coll, with the measured collision
    # frequency and mean m v_n^2 / 4 (both converted from T_MF units).
    t_mf = s["t_mf"]
    omega = s["collision_frequency"] * math.sqrt(t_mf)
    loss_rate = 0.5 * omega * (1 - 0.8**2) * s["collision_temperature"] * t_mf
    assert loss_rate == pytest.approx(2 * s["noise"], rel=0.01)
    # ... and the colliding pairs approach more slowly than uncorrelated ones at
    # T_s would (0.90 T_s at L = 200 R: README, "Why T_s is above T_MF")
    assert s["collision_temperature"] < 0.97 * s["temperature"]
    assert abs(s["a2"]) < 0.03
    phi = s["phi_gas"]
    noise = float(enskog.noise_for_temperature(phi, 0.8, 1.0))
    coeffs = hydro.HydroCoefficients.from_state(phi, 0.8, temperature=s["temperature"], noise=noise)
    k = ds["k"].values[1:6]
    predicted = hydro.transverse_velocity_structure_factor(k, coeffs)
    measured = ds["S_tt"].values[1:6]
    np.testing.assert_allclose(measured, predicted, rtol=S_PERP_RELATIVE)


@pytest.mark.validation
@pytest.mark.ci
def test_dilute_driven_gas_a2_against_van_noije_ernst(tmp_path):
    """At phi = 0.02 the Sonine a2 is van Noije & Ernst's (first Sonine approximation).

    ``python validation/homogeneous.py --phi 0.02 --box 400 --cpp 10000`` gave
    a2 = -0.0139 +- 0.0007 against -0.0135.  At the reference density the
    global a2 is raised by long-wavelength temperature fluctuations (+0.0039 at
    L = 200 R); the dilute gas is nearly homogeneous on the scale of its box.
    """
    config = load_config(
        assignments=[
            "system.box=400.0",
            "system.phi=0.02",
            "intruders=[]",
            "run.collisions_per_particle=10000",
            "run.equilibration=500",
            "run.seed=5",
        ]
    )
    s = run_simulation(config, tmp_path).summary
    assert s["a2_err"] < 0.001
    assert s["a2"] == pytest.approx(s["a2_theory"], abs=max(0.0025, 4 * s["a2_err"]))
