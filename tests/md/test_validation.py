"""Long physics validations (opt in: pytest -m validation)."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from drivengas.md import Simulation

DATA = json.loads((Path(__file__).parent / "data" / "hard_disk_eos.json").read_text())


@pytest.mark.validation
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
