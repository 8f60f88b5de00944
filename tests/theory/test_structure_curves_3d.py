"""The theory's S(k) curves of hard spheres (``structure_factor_curves(..., dimensions=3)``)."""

from __future__ import annotations

import numpy as np
import pytest

from drivengas.theory import hydro
from drivengas.theory.figures import structure_factor_curves


def test_the_3d_curves_are_the_hard_sphere_lyapunov_solution():
    k = np.geomspace(0.05, 2.0, 7)
    curves = structure_factor_curves(k, phi=0.25, alpha=0.7, box_side=60.0, dimensions=3)
    coeffs = hydro.HydroCoefficients.from_state(0.25, 0.7, dimensions=3)
    direct = hydro.structure_factors(k, coeffs).real
    np.testing.assert_allclose(curves["S_nn"].sel(model="full").values, direct[:, 0, 0])
    np.testing.assert_allclose(curves["S_tt"].sel(model="full").values, direct[:, 3, 3])
    assert curves["S_nn"].attrs["units"] == "1/R^3"
    assert curves.attrs["dimensions"] == 3


def test_the_3d_curves_reach_the_hard_sphere_equilibrium_at_large_k():
    curves = structure_factor_curves(np.array([50.0]), phi=0.2, alpha=0.8, dimensions=3)
    for name in ("S_nn", "S_ll", "S_tt"):
        full, limit = curves[name].sel(model=["full", "equilibrium"]).values[:, 0]
        assert full == pytest.approx(limit, rel=2e-3), name
    # and they are not the disks' curves at the same number
    disks = structure_factor_curves(np.array([50.0]), phi=0.2, alpha=0.8)
    assert disks["S_nn"].values[0, 0] != pytest.approx(curves["S_nn"].values[0, 0], rel=1e-2)
