"""Long physics validations (opt in: pytest -m validation)."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from drivengas.md import Simulation
from drivengas.theory import enskog

DATA = json.loads((Path(__file__).parent / "data" / "hard_disk_eos.json").read_text())


@pytest.mark.validation
@pytest.mark.ci
@pytest.mark.parametrize("case", DATA["cases"], ids=lambda c: f"phi={c['phi']}")
def test_hard_disk_equation_of_state(case):
    n, phi = 1000, case["phi"]
    sim = Simulation(math.sqrt(n * math.pi / phi), n, seed=3)
    sim.run(collisions=200 * n)
    # zero total momentum: 2(N - 1) degrees of freedom, T = KE / (N - 1)
    T = sim.state.kinetic_energy() / (n - 1)
    zs, ratio = [], []
    for _ in range(20):
        r = sim.run(collisions=1_000_000)
        z = r.compressibility_factor(T)
        zs.append(z)
        ratio.append(
            r.collision_frequency * 2.0 / math.sqrt(T) / (4 * (z - 1) / math.sqrt(math.pi))
        )
        sim.check_no_overlap()
    z, dz = np.mean(zs), np.std(zs, ddof=1) / math.sqrt(len(zs))
    assert abs(z / case["z"] - 1) < DATA["tolerance_relative"], (z, dz, case)
    assert np.mean(ratio) == pytest.approx(1.0, abs=5e-4)


def _elastic_z(n: int, phi: float, collisions: int, seed: int = 3) -> tuple[float, float]:
    """Z and its standard error (20 blocks) of an elastic NVE run, T = KE / (N - 1)."""
    sim = Simulation(math.sqrt(n * math.pi / phi), n, seed=seed)
    sim.run(collisions=200 * n)
    T = sim.state.kinetic_energy() / (n - 1)
    zs = [sim.run(collisions=collisions // 20).compressibility_factor(T) for _ in range(20)]
    return float(np.mean(zs)), float(np.std(zs, ddof=1) / math.sqrt(len(zs)))


@pytest.mark.validation
@pytest.mark.ci
@pytest.mark.parametrize("phi", [0.2, 0.3])
def test_equation_of_state_against_the_virial_series(phi):
    # Primary reference: the virial series to B10 (Clisby & McCoy 2006), exact to
    # ~1e-4 here.  The NVE pressure at N disks is low by O(1/N) (N = 1000: -7e-4
    # at phi = 0.2, more than the statistical error), so two sizes are extrapolated
    # to N = infinity assuming Z_N = Z + c / N.
    z1, e1 = _elastic_z(1000, phi, 20_000_000)
    z4, e4 = _elastic_z(4000, phi, 20_000_000)
    z_inf, err = (4 * z4 - z1) / 3, math.hypot(4 * e4, e1) / 3
    virial, truncation = enskog.virial_compressibility_factor(phi)
    assert abs(z_inf - virial) < 3 * math.hypot(err, truncation), (z1, z4, z_inf, err, virial)
    assert z1 < z4 + 2 * math.hypot(e1, e4)  # the finite-size shift has the expected sign
