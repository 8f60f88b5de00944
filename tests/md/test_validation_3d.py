"""Hard spheres against exact and kinetic-theory results (opt in: ``pytest -m validation``).

Reference numbers, with errors, from ``python validation/three_dimensions.py``
(docs/validation/three-dimensions.md); these tests run shorter versions.
"""

import math
import tempfile

import numpy as np
import pytest

from drivengas.config import load_config
from drivengas.geometry import Box
from drivengas.md import Simulation
from drivengas.md.runner import run_simulation
from drivengas.theory import hard_spheres

D = 3
SIGMA = 2.0  # contact distance [R]
# Kolafa, Labik & Malijevsky's fit reproduces their NVT and NVE data to a few
# 1e-5 in Z below eta = 0.45 (PCCP 6, 2335, 2004): a relative 1e-4 is generous.
KLM_RELATIVE = 1e-4


def cube(n: int, eta: float) -> Box:
    """The periodic cube of ``n`` spheres of radius 1 at volume fraction ``eta`` [R]."""
    return Box.cube((n * 4.0 / 3.0 * math.pi / eta) ** (1.0 / 3.0))


def elastic_z(n: int, eta: float, collisions: int, seed: int = 3):
    """Z, its standard error (20 blocks) and the identity ratios of an elastic NVE run.

    T = 2 KE / (3 (N - 1)): the total momentum is zero, 3 (N - 1) degrees of
    freedom.  The identity is omega sigma sqrt(m / T) = (2 D / sqrt(pi)) (Z - 1).
    """
    sim = Simulation(cube(n, eta), n, seed=seed)
    sim.run(collisions=200 * n)
    T = 2.0 * sim.state.kinetic_energy() / (D * (n - 1))
    zs, ratios = [], []
    for _ in range(20):
        r = sim.run(collisions=collisions // 20)
        z = r.compressibility_factor(T)
        zs.append(z)
        ratios.append(
            r.collision_frequency * SIGMA / math.sqrt(T) / (2 * D * (z - 1) / math.sqrt(math.pi))
        )
    sim.check_no_overlap()
    assert 2.0 * sim.state.kinetic_energy() / (D * (n - 1)) == pytest.approx(T, rel=1e-10)
    return float(np.mean(zs)), float(np.std(zs, ddof=1) / math.sqrt(len(zs))), np.array(ratios)


@pytest.mark.validation
@pytest.mark.parametrize("eta", [0.2, 0.3, 0.4, 0.45])
def test_hard_sphere_pressure_against_kolafa_labik_malijevsky(eta):
    # The NVE pressure of N spheres differs from the thermodynamic limit by
    # O(1/N); two sizes are extrapolated to N = infinity assuming Z_N = Z + c / N.
    n1, n2 = 1000, 4000
    z1, e1, _ = elastic_z(n1, eta, 10_000_000)
    z2, e2, ratios = elastic_z(n2, eta, 10_000_000)
    w = n2 / (n2 - n1)
    z_inf, err = w * z2 - (w - 1) * z1, math.hypot(w * e2, (w - 1) * e1)
    klm = float(hard_spheres.compressibility_factor_klm(eta))
    assert abs(z_inf - klm) < 3 * math.hypot(err, KLM_RELATIVE * klm), (z1, z2, z_inf, err, klm)
    # N = 4000 alone is within its shift c / N of the limit: |c| < 2 here
    assert abs(z2 - klm) < 3 * e2 + 2.0 / n2 + KLM_RELATIVE * klm, (z2, e2, klm)
    # the identity holds to the ratio's own error (it is exact for elastic spheres)
    ratio, ratio_err = ratios.mean(), ratios.std(ddof=1) / math.sqrt(len(ratios))
    assert abs(ratio - 1.0) < max(4 * ratio_err, 2e-4), (ratio, ratio_err)


@pytest.mark.validation
def test_free_cooling_spheres_follow_haffs_law():
    """An undriven inelastic gas of spheres cools as T0 / (1 + t / t0)^2, t0 = 2 / zeta(T0).

    eta = 0.1, alpha = 0.9, N = 4000, from an equilibrated elastic gas, over t0 / 2
    (before clustering): sqrt(T0 / T) - 1 is linear in t, with the slope of
    Enskog's zeta = (1 - alpha^2) omega / 3 times van Noije & Ernst's Sonine
    factor 1 + 3 a2 / 16 to a few per cent (precollisional correlations lower
    it slightly, as in 2D).  A wrong restitution rule or collision rate misses
    the bounds by a factor.
    """
    n, eta, alpha, slopes = 4000, 0.1, 0.9, []
    box = cube(n, eta)
    for seed in range(4):
        elastic = Simulation(box, n, temperature=1.0, seed=seed)
        elastic.run(collisions=20 * n)
        while elastic.overlaps(tol=0.0):  # a pair just collided sits at 2R to round-off
            elastic.run(collisions=n // 10)
        sim = Simulation(box, n, alpha=alpha, positions=elastic.positions(), seed=seed)
        sim.set_velocities(elastic.velocities())
        T0 = sim.temperature_with_drift()
        t0 = 2.0 / float(hard_spheres.cooling_rate(sim.phi_gas, alpha, T0))
        times, temps = [0.0], [T0]
        for _ in range(20):
            sim.run(time=t0 / 40)
            times.append(sim.time)
            temps.append(sim.temperature_with_drift())
        t, y = np.array(times), np.sqrt(T0 / np.array(temps)) - 1.0
        assert y[-1] > 0.4  # it cooled by more than a factor 2
        slope = (t @ y) / (t @ t)
        assert np.max(np.abs(y - slope * t)) < 0.01  # Haff's form
        slopes.append(slope * t0)
    sonine = 1.0 + 3.0 * float(hard_spheres.sonine_a2(alpha, "free_cooling")) / 16.0
    assert 0.95 * sonine < np.mean(slopes) < 1.005 * sonine, slopes


def _driven(box: float, alpha: float, cpp: int, seed: int, *extra: str) -> dict:
    config = load_config(
        assignments=[
            "system.dimensions=3",
            f"system.box={box}",
            "intruders=[]",
            f"system.alpha={alpha}",
            f"run.collisions_per_particle={cpp}",
            "run.equilibration=500",
            f"run.seed={seed}",
            *extra,
        ]
    )
    with tempfile.TemporaryDirectory() as out:
        return run_simulation(config, out).summary


@pytest.mark.validation
@pytest.mark.parametrize("alpha", [0.8, 0.5])
def test_dilute_driven_spheres_a2_against_van_noije_ernst(alpha):
    """At eta = 0.02 the global a2 is van Noije & Ernst's (first Sonine approximation, d = 3).

    The local a2 (about each cell's own flow) is not measured in 3D; the dilute
    gas is nearly homogeneous on the scale of its box, so its global a2 is the
    local one.  Bounds: the Sonine approximation's own accuracy (a few 1e-3
    at these alpha) or four standard errors.
    """
    s = _driven(80.0, alpha, 6000, 5, "system.phi=0.02")
    assert s["dimensions"] == 3
    assert s["a2_theory"] == pytest.approx(float(hard_spheres.sonine_a2(alpha)), rel=1e-12)
    assert s["a2_err"] < 0.001
    assert s["a2"] == pytest.approx(s["a2_theory"], abs=max(0.0025, 4 * s["a2_err"]))
    # dilute: T_s is T_MF but for the small flow energy and the a2 correction of zeta
    assert s["temperature"] == pytest.approx(1.0, abs=0.03)


@pytest.mark.validation
def test_driven_spheres_temperature_and_energy_balance():
    """The default 3D state (N = 3000, L = 40 R, eta = 0.196, alpha = 0.8): T_s / T_MF and Z.

    The kicks put 3 Gamma per particle per time in (D = 3 components), the
    collisions take (omega / 2) (1 - alpha^2) T_coll out: balanced to 1 %.
    T_s is above T_MF by the kinetic energy of the stirred-up flow, which
    colliding neighbours share and do not dissipate (T_coll < T_s), and Z is
    a few per cent below Enskog's, as in 2D.
    """
    s = _driven(40.0, 0.8, 4000, 4)
    t_mf = s["t_mf"]
    omega = s["collision_frequency"] * math.sqrt(t_mf)  # [1 / time]
    loss_rate = 0.5 * omega * (1 - 0.8**2) * s["collision_temperature"] * t_mf
    assert loss_rate == pytest.approx(3 * s["noise"], rel=0.01)
    injected = s["t_mf"] * s["n_particles"]
    assert abs(s["energy_balance"]) < 1e-9 * injected * s["measured_collisions_per_particle"]
    assert 1.0 < s["temperature"] < 1.08
    assert s["collision_temperature"] < s["temperature"] - 3 * s["temperature_err"]
    assert s["z"] == pytest.approx(s["z_enskog"], rel=0.05)
    assert abs(s["a2"]) < 0.02
