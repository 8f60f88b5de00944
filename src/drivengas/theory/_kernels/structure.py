"""M(k), C(k) and the closed-form S_nn, S_nT, written once for NumPy and for numba.

Contract: :func:`matrix_elements`, :func:`noise_elements` and
:func:`closed_form` are plain arithmetic on ``k`` (a NumPy array or, compiled,
a float) and the state vector ``s`` (:func:`drivengas.theory.hydro.state_vector`,
indexed by the constants below); :mod:`drivengas.theory.hydro` calls them
on arrays, :func:`integrand_grid` calls their compiled twins point by point.
The formulas, their equation numbers and corrections are documented in
:mod:`drivengas.theory.hydro`.
"""

from __future__ import annotations

import math

import numpy as np

from drivengas.theory._kernels._jit import jit

# The state vector: one float64 array, these indices (reduced units; D the dimension).
TEMPERATURE = 0  # T [energy]
DENSITY = 1  # n [1/length^D]
MASS_DENSITY = 2  # rho [mass/length^D]
INELASTICITY = 3  # 1 - alpha^2
OMEGA = 4  # Enskog collision frequency [1/time]
DLNF_DN = 5  # d ln f / dn [length^D]
KAPPA = 6  # thermal conductivity [1/(length^(D-2) time)]
PRESSURE = 7  # p [energy/length^D]
DP_DRHO = 8  # (dp/drho)_T [velocity^2]
NU = 9  # kinematic shear viscosity [length^2/time]
NU_L = 10  # kinematic longitudinal viscosity [length^2/time]
NOISE = 11  # Gamma [mass^2 length^2/time^3]
C22_LOCAL = 12  # the k-independent part of C22 [energy^2 length^D/time]
DIMENSIONS = 13  # D, the spatial dimension (2 or 3), as a float
STATE_SIZE = 14


def matrix_elements(k, s):  # type: ignore[no-untyped-def]
    """(M13, M21, M22, M23, M31, M32, M33, M44) of ``Eq:Mmatrix``, M22 corrected [1/time].

    M21 does not depend on k and is returned as a scalar.  D is read from the
    state (``s[DIMENSIONS]``), so one compiled kernel serves 2D and 3D.
    """
    T, n, D = s[TEMPERATURE], s[DENSITY], s[DIMENSIONS]
    inel, omega = s[INELASTICITY], s[OMEGA]
    k2 = k * k
    # The odd elements are i times a real number, formed in real arithmetic
    # (a complex division costs ~10 ns in numba).  x * (1 / d) is how NumPy
    # divides a complex array by a real d, so both routes give the same bits.
    return (
        1j * (k * n),
        inel * omega * T * s[DLNF_DN] / D,
        2.0 * s[KAPPA] * k2 / (D * n) + 3.0 * omega * inel / (2.0 * D),
        1j * (2.0 * k * s[PRESSURE] * (1.0 / (D * n))),
        1j * (k * s[DP_DRHO] * (1.0 / n)),
        1j * (k * s[PRESSURE] * (1.0 / (s[MASS_DENSITY] * T))),
        s[NU_L] * k2 + 0j,
        s[NU] * k2 + 0j,
    )


def noise_elements(k, s):  # type: ignore[no-untyped-def]
    """(C22, C33, C44) of ``Eq:C22C33C44`` with kinematic viscosities."""
    T, n, rho, noise = s[TEMPERATURE], s[DENSITY], s[MASS_DENSITY], s[NOISE]
    D = s[DIMENSIONS]
    k2 = k * k
    return (
        s[C22_LOCAL] + 8.0 * s[KAPPA] * T**2 * k2 / (D**2 * n**2),
        2.0 * n * noise / rho**2 + 2.0 * s[NU_L] * T * k2 / rho,
        2.0 * n * noise / rho**2 + 2.0 * s[NU] * T * k2 / rho,
    )


def closed_form(M13, M21, M22, M23, M31, M32, M33, C22, C33):  # type: ignore[no-untyped-def]
    """Numerators of S_nn and S_nT (``Eq:SnnFull``, ``Eq:SnTFull``) and their common denominator.

    The paper's expressions as printed, from the elements of M and C:
    S_nn = Re(numerator_nn / denominator), S_nT = Re(numerator_nT / denominator).
    """
    denominator = (
        2.0
        * (M22 * M31 - M21 * M32)
        * ((M22 + M33) * (M23 * M32 - M22 * M33) + M13 * (M21 * M32 + M31 * M33))
    )
    snn = M13 * (
        M22 * (M32 * M32) * C22
        + (M32 * M32) * M33 * C22
        - M22**3 * C33
        + M13 * M22 * M31 * C33
        - M13 * M21 * M32 * C33
        - M22**2 * M33 * C33
    )
    snt = M13 * (
        M31 * (-M32 * M33 * C22 + M22 * M23 * C33)
        + M21 * (-(M32 * M32) * C22 - M23 * M32 * C33 + M22 * (M22 + M33) * C33)
    )
    return snn, snt, denominator


def real_quotients(a: complex, b: complex, d: complex) -> tuple[float, float]:
    """(Re(a / d), Re(b / d)), dividing as NumPy divides complex numbers (Smith's method).

    The same bits as ``(a / d).real`` of NumPy arrays, with one reciprocal for both.
    """
    dr, di = d.real, d.imag
    if abs(dr) >= abs(di):
        if dr == 0.0 and di == 0.0:
            return a.real / abs(dr), b.real / abs(dr)
        rat = di / dr
        scl = 1.0 / (dr + di * rat)
        return (a.real + a.imag * rat) * scl, (b.real + b.imag * rat) * scl
    rat = dr / di
    scl = 1.0 / (di + dr * rat)
    return (a.real * rat + a.imag) * scl, (b.real * rat + b.imag) * scl


_matrix_elements = jit(matrix_elements)
_noise_elements = jit(noise_elements)
_closed_form = jit(closed_form)
_real_quotients = jit(real_quotients)


@jit
def integrand_grid(
    q: np.ndarray,
    ky: np.ndarray,
    s: np.ndarray,
    g_prime: float,
    half_t_g_second: float,
    g_subtracted: float,
    out: np.ndarray,
) -> None:
    """out[i, j] = G(sqrt(q_i^2 + ky_j^2)) = g' S_nT + (T g'' / 2) S_nn - G_sub [energy].

    ``g_subtracted`` is G_inf for the ``nonequilibrium`` reading, 0 for ``full``.
    """
    for i in range(q.size):
        for j in range(ky.size):
            k = math.sqrt(q[i] * q[i] + ky[j] * ky[j])
            M13, M21, M22, M23, M31, M32, M33, _ = _matrix_elements(k, s)
            C22, C33, _ = _noise_elements(k, s)
            snn, snt, denominator = _closed_form(M13, M21, M22, M23, M31, M32, M33, C22, C33)
            snn, snt = _real_quotients(snn, snt, denominator)
            out[i, j] = g_prime * snt + half_t_g_second * snn - g_subtracted
