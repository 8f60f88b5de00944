"""Slow, obviously-correct references for the three-dimensional theory tests.

Written from the linearised hydrodynamic equations (paper,
``Eq:LinearHydroEqs`` with D = 3 and the corrections of
``docs/physics/corrections.md``), not from ``src/``: the five fields
(n, T, v_x, v_y, v_z) in Cartesian components, for a wave vector in any
direction, solved by SciPy's general Lyapunov solver.  Nothing here knows
that the velocity splits into one longitudinal and two transverse modes;
:func:`mode_structure_factors` rotates the result into that basis only to
compare it with the package's 4 x 4 system.  The only things taken from the
package are the Enskog coefficients of a state (:class:`HydroCoefficients`,
tested against the formulas in ``test_hard_spheres.py``).
"""

from __future__ import annotations

import numpy as np
from scipy import linalg

D = 3  # spatial dimension


def cartesian_matrices(kvec, c) -> tuple[np.ndarray, np.ndarray]:
    """M(k) and C(k) for the fields (n, T, v_x, v_y, v_z), wave vector ``kvec``.

    d/dt a = -M a + noise, <noise noise^*> = C, from

        dn/dt   = -n div v
        dT/dt   = (2 kappa / (D n)) lap T - (2 p / (D n)) div v - delta(zeta T)
        dv/dt   = -grad p / rho + nu lap v + (nu_l - nu) grad div v,

    with delta(zeta T) = zeta T (dlnf/dn delta n + (3/2) delta T / T),
    zeta = (1 - alpha^2) omega / D, p = g(n) T, and the noise of the bath
    (2 n Gamma / rho^2 per velocity component, 8 T Gamma / (D rho) in T)
    plus the thermal noise of the heat flux and of the stress
    (fluctuation-dissipation: 2 T / rho times the viscous operator).
    """
    k = np.asarray(kvec, dtype=float)
    k2 = float(k @ k)
    T, n, rho, p = c.temperature, c.n, c.rho, c.pressure
    zeta = (1.0 - c.alpha**2) * c.omega / D
    M = np.zeros((5, 5), dtype=complex)
    M[1, 0] = zeta * T * c.dlnf_dn
    M[1, 1] = 2.0 * c.kappa * k2 / (D * n) + 1.5 * zeta
    for j in range(3):
        M[0, 2 + j] = 1j * n * k[j]
        M[1, 2 + j] = 1j * 2.0 * p / (D * n) * k[j]
        M[2 + j, 0] = 1j * k[j] * c.dp_drho / n  # (dp/dn)_T / rho
        M[2 + j, 1] = 1j * k[j] * p / (rho * T)  # (dp/dT)_n / rho
        for i in range(3):
            M[2 + j, 2 + i] = c.nu * k2 * (i == j) + (c.nu_l - c.nu) * k[j] * k[i]
    C = np.zeros((5, 5))
    C[1, 1] = 8.0 * T * c.noise / (D * rho) + 8.0 * c.kappa * T**2 * k2 / (D**2 * n**2)
    for j in range(3):
        for i in range(3):
            bath = 2.0 * n * c.noise / rho**2 * (i == j)
            stress = 2.0 * T / rho * (c.nu * k2 * (i == j) + (c.nu_l - c.nu) * k[j] * k[i])
            C[2 + j, 2 + i] = bath + stress
    return M, C


def cartesian_structure_factors(kvec, c) -> np.ndarray:
    """S (5 x 5) solving M S + S M^H = C, fields (n, T, v_x, v_y, v_z)."""
    M, C = cartesian_matrices(kvec, c)
    return linalg.solve_continuous_lyapunov(M, C.astype(complex))


def mode_basis(kvec) -> np.ndarray:
    """Rows k_hat, e1, e2: an orthonormal basis with the first along ``kvec``."""
    k = np.asarray(kvec, dtype=float)
    k_hat = k / np.linalg.norm(k)
    helper = np.eye(3)[int(np.argmin(np.abs(k_hat)))]
    e1 = np.cross(k_hat, helper)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(k_hat, e1)
    return np.array([k_hat, e1, e2])


def mode_structure_factors(kvec, c) -> np.ndarray:
    """The Cartesian S rotated to the fields (n, T, v_l, v_t1, v_t2)."""
    U = np.eye(5)
    U[2:, 2:] = mode_basis(kvec)
    S = cartesian_structure_factors(kvec, c)
    return U @ S @ U.T


def small_k_limit(c, direction, k: float) -> np.ndarray:
    """lim k->0 of k^2 S (5 x 5 modes), from k and 2k, Richardson-extrapolated."""
    u = np.asarray(direction, dtype=float)
    u = u / np.linalg.norm(u)
    s1 = k**2 * mode_structure_factors(k * u, c)
    s2 = (2 * k) ** 2 * mode_structure_factors(2 * k * u, c)
    return (4 * s1 - s2) / 3
