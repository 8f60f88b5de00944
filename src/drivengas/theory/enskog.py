"""Enskog theory of the two-dimensional hard-disk gas, and its mean-field cooling.

Contract: every function takes the area fraction ``phi`` (dimensionless) and,
where needed, the temperature ``T`` [energy], disk radius ``R`` [length] and
mass ``m`` [mass], and returns a float for single numbers, a NumPy array
broadcast over its inputs otherwise.  In drivengas's reduced units R = m = 1
and temperatures are in T_MF (see :mod:`drivengas.units`), but no function
here assumes that.  ``phi`` is the area fraction of a homogeneous gas, the
state's ``phi_gas`` in the rest of :mod:`drivengas.theory` (for a simulation,
the gas's share of the area outside the intruders, not the box's).

Conventions (``docs/physics/hydrodynamics.md``, sections 1-3): k_B = 1,
dimension D = 2, diameter sigma = 2R, number density n = phi / (pi R^2), mass
density rho = n m.  Transport coefficients are those of elastic hard disks
(Gass 1971; the elastic, d = 2 limit of Jenkins & Richman 1985 and of Garzo &
Dufty 1999), as the paper prescribes for weak inelasticity.

The equation of state is Henderson's, which the paper calls Verlet-Levesque
(``Eq:Verlet-Levesque``, ``Eq:fn``):

    chi(phi) = (1 - 7 phi / 16) / (1 - phi)^2,     f(n) = n chi,
    Z = p / (n T) = (1 + phi^2 / 8) / (1 - phi)^2 = 1 + 2 phi chi,
    g(n) = n Z = n + 2 phi f(n).

It is good to ~0.5 % up to phi = 0.5 and ~1 % at phi = 0.6; it is the
theory's equation of state, not an exact reference.
"""

from __future__ import annotations

import math
import sys
from types import ModuleType
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

DIMENSION = 2
"""Spatial dimension D of the gas."""

MAX_PHI = 0.75
"""Largest area fraction the theory accepts (hard-disk crystallisation sets in
near 0.70; the paper's phase diagrams stop below 0.75)."""


def _value(x: ArrayLike) -> np.ndarray:
    # A single number goes on as a Python float: the same IEEE operations, and
    # bits, as a NumPy array's, at a tenth of the cost of NumPy scalars.
    # Squares of an input are written x * x below, as NumPy squares an array
    # (x**2 of a scalar calls pow(), which can differ from x * x in the last bit).
    if type(x) is float:
        return x  # type: ignore[return-value]
    if isinstance(x, (float, int)):
        return float(x)  # type: ignore[return-value]
    return np.asarray(x, dtype=float)


def _sqrt(x: ArrayLike) -> np.ndarray:
    # math.sqrt of a float, np.sqrt otherwise: both the correctly rounded root.
    if type(x) is float and x >= 0.0:
        return math.sqrt(x)  # type: ignore[return-value]
    return np.sqrt(x)


_phi = _value
_SQRT_PI = math.sqrt(math.pi)
_SQRT_2 = math.sqrt(2.0)


def number_density(phi: ArrayLike, R: float = 1.0) -> np.ndarray:
    """Number density n = phi / (pi R^2) [1/length^2]."""
    return _phi(phi) / (np.pi * R**2)


def area_fraction(n: ArrayLike, R: float = 1.0) -> np.ndarray:
    """Area fraction phi = pi R^2 n (dimensionless) of number density ``n``."""
    return np.pi * R**2 * np.asarray(n, dtype=float)


packing_fraction = area_fraction
"""The packing fraction of number density ``n``: the area fraction in 2D (:func:`area_fraction`)."""


def contact_value(phi: ArrayLike) -> np.ndarray:
    """Pair correlation at contact chi(phi) = (1 - 7 phi/16) / (1 - phi)^2 (Henderson) [1]."""
    phi = _phi(phi)
    return (1.0 - 7.0 * phi / 16.0) / (1.0 - phi) ** 2


def f_n(phi: ArrayLike, R: float = 1.0) -> np.ndarray:
    """The paper's f(n) = n chi(phi) [1/length^2] (``Eq:fn``)."""
    return number_density(phi, R) * contact_value(phi)


def df_dn(phi: ArrayLike) -> np.ndarray:
    """df/dn = (1 + phi/8) / (1 - phi)^3 (dimensionless)."""
    phi = _phi(phi)
    return (1.0 + phi / 8.0) / (1.0 - phi) ** 3


def dlnf_dn(phi: ArrayLike, R: float = 1.0) -> np.ndarray:
    """d ln f / dn [length^2]; enters M21 and the small-k ratio S_nT / S_nn."""
    return df_dn(phi) / f_n(phi, R)


def compressibility_factor(phi: ArrayLike) -> np.ndarray:
    """Z = p / (n T) = (1 + phi^2 / 8) / (1 - phi)^2 (Henderson) [1]."""
    phi = _phi(phi)
    return (1.0 + phi * phi / 8.0) / (1.0 - phi) ** 2


VIRIAL_COEFFICIENTS_2D: tuple[tuple[float, float], ...] = (
    (1.0, 0.0),
    (4.0 / 3.0 - math.sqrt(3.0) / math.pi, 0.0),  # B3 / B2^2, exact
    (2.0 - 4.5 * math.sqrt(3.0) / math.pi + 10.0 / math.pi**2, 0.0),  # B4 / B2^3, exact
    (0.33355604, 1e-8),
    (0.1988425, 4.2e-6),
    (0.1148728, 4.3e-6),
    (0.0649930, 3.4e-6),
    (0.0362193, 3.5e-6),
    (0.0199537, 8.0e-6),
)
"""Reduced virial coefficients (B_k / B_2^(k-1), error) of hard disks, k = 2 ... 10.

Clisby & McCoy, J. Stat. Phys. 122, 15 (2006), Table 1 (D = 2; B5 ... B10
by Monte Carlo, errors in their last digits), with B3 and B4 from their
exact forms (16/3 - 4 sqrt(3)/pi and 16 - 36 sqrt(3)/pi + 80/pi^2 in units of
the disk's area, i.e. 0.782004 and 0.532232 in units of B2 = pi sigma^2 / 2).
"""


def virial_compressibility_factor(phi: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Z of elastic hard disks from the virial series to B10, and an error estimate.

    Z = 1 + sum_{k=2}^{10} (B_k / B_2^(k-1)) (2 phi)^(k-1), since B_2 n = 2 phi.
    The error adds the coefficients' own errors to an estimate of the
    truncated tail: the B_k fall off by a nearly constant ratio r (0.55 for
    k = 9, 10), so the rest is taken as the geometric continuation of the
    last term, t_10 r x / (1 - r x) with x = 2 phi, counted in full as the
    error.  That is small (< 2e-4) up to phi = 0.3 and grows fast beyond (the
    series converges for phi < ~0.5 only): a primary reference for the
    dilute and moderately dense fluid, where it is independent of any fitted
    equation of state.

    Returns
    -------
    z, error : numpy.ndarray
    """
    x = 2.0 * _phi(phi)
    z = np.ones_like(x)
    var = np.zeros_like(x)
    for k, (b, err) in enumerate(VIRIAL_COEFFICIENTS_2D, start=2):
        z = z + b * x ** (k - 1)
        var = var + (err * x ** (k - 1)) ** 2
    ratio = VIRIAL_COEFFICIENTS_2D[-1][0] / VIRIAL_COEFFICIENTS_2D[-2][0]
    last = VIRIAL_COEFFICIENTS_2D[-1][0] * x**9
    with np.errstate(divide="ignore"):
        tail = np.where(ratio * x < 1.0, last * ratio * x / (1.0 - ratio * x), np.inf)
    return z, np.sqrt(var) + tail


def collisional_compressibility_factor(phi: ArrayLike, alpha: ArrayLike = 1.0) -> np.ndarray:
    """Enskog Z = p / (n T) = 1 + (1 + alpha) phi chi(phi) of inelastic disks (2D).

    A collision transfers (1 + alpha)/2 of the elastic momentum, so the
    collisional part of the pressure scales by (1 + alpha)/2; at alpha = 1 it
    is :func:`compressibility_factor` exactly.  The kinetic temperature is
    T, the velocity distribution taken as Maxwellian.
    """
    phi = _phi(phi)
    return 1.0 + (1.0 + _value(alpha)) * phi * contact_value(phi)


def g_n(phi: ArrayLike, R: float = 1.0) -> np.ndarray:
    """g(n) = n Z = p / T [1/length^2] (``Eq:Verlet-Levesque``)."""
    return number_density(phi, R) * compressibility_factor(phi)


def dg_dn(phi: ArrayLike) -> np.ndarray:
    """g'(n) = (1 + phi + 3 phi^2/8 - phi^3/8) / (1 - phi)^3 = (dp/dn)_T / T."""
    phi = _phi(phi)
    return (1.0 + phi + 3.0 * (phi * phi) / 8.0 - phi**3 / 8.0) / (1.0 - phi) ** 3


def d2g_dn2(phi: ArrayLike, R: float = 1.0) -> np.ndarray:
    """g''(n) = pi R^2 (4 + 11 phi / 4) / (1 - phi)^4 [length^2]."""
    phi = _phi(phi)
    return np.pi * R**2 * (4.0 + 11.0 * phi / 4.0) / (1.0 - phi) ** 4


def pressure(phi: ArrayLike, T: ArrayLike, R: float = 1.0) -> np.ndarray:
    """Pressure p = g(n) T [energy/length^2] (``Eq:Verlet-Levesque``)."""
    return g_n(phi, R) * _value(T)


def dp_drho(phi: ArrayLike, T: ArrayLike, m: float = 1.0) -> np.ndarray:
    """Isothermal (dp/drho)_T = T g'(n) / m [velocity^2]."""
    return _value(T) * dg_dn(phi) / m


def collision_frequency(phi: ArrayLike, T: ArrayLike, R: float = 1.0, m: float = 1.0) -> np.ndarray:
    """Enskog collision frequency per particle omega = 2 sqrt(pi) n sigma chi sqrt(T/m) [1/time].

    With sigma = 2R this is omega = 4 sqrt(pi) R f(n) sqrt(T/m), the omega of
    ``Eq:Mmatrix`` (``omega ~ f(n) sqrt(T)``).
    """
    sigma = 2.0 * R
    return (
        2.0 * _SQRT_PI * number_density(phi, R) * sigma * contact_value(phi) * _sqrt(_value(T) / m)
    )


def mean_free_path(phi: ArrayLike, R: float = 1.0) -> np.ndarray:
    """Enskog mean free path l* = 1 / (2 sqrt(2) n sigma chi) [length].

    Equal to the mean speed sqrt(pi T / (2 m)) over ``collision_frequency``;
    independent of temperature.
    """
    return 1.0 / (2.0 * _SQRT_2 * number_density(phi, R) * 2.0 * R * contact_value(phi))


def mean_free_time(phi: ArrayLike, T: ArrayLike, R: float = 1.0, m: float = 1.0) -> np.ndarray:
    """Mean free time tau* = 1 / omega [time]."""
    return 1.0 / collision_frequency(phi, T, R, m)


def _eta0(T: ArrayLike, R: float, m: float) -> np.ndarray:
    # Dilute 2D hard-disk shear viscosity (Gass 1971).
    return _sqrt(m * _value(T) / np.pi) / (2.0 * 2.0 * R)


def shear_viscosity(phi: ArrayLike, T: ArrayLike, R: float = 1.0, m: float = 1.0) -> np.ndarray:
    """Enskog shear viscosity eta_s = eta_0 [1/chi + 2 phi + (1 + 8/pi) phi^2 chi] [mass/time].

    eta_0 = sqrt(m T / pi) / (2 sigma) (2D, Gass 1971).  This is the dynamic
    viscosity; the paper's "eta" is the kinematic one (``kinematic_viscosity``).
    """
    phi = _phi(phi)
    chi = contact_value(phi)
    return _eta0(T, R, m) * (1.0 / chi + 2.0 * phi + (1.0 + 8.0 / np.pi) * (phi * phi) * chi)


def bulk_viscosity(phi: ArrayLike, T: ArrayLike, R: float = 1.0, m: float = 1.0) -> np.ndarray:
    """Enskog bulk viscosity eta_b = eta_0 (16 / pi) phi^2 chi [mass/time]."""
    phi = _phi(phi)
    return _eta0(T, R, m) * (16.0 / np.pi) * (phi * phi) * contact_value(phi)


def thermal_conductivity(
    phi: ArrayLike, T: ArrayLike, R: float = 1.0, m: float = 1.0
) -> np.ndarray:
    """Enskog thermal conductivity kappa = kappa_0 [1/chi + 3 phi + (9/4 + 4/pi) phi^2 chi].

    kappa_0 = 4 eta_0 / m [1/(length time)] with k_B = 1; the heat flux is
    J = -kappa grad T.  This is the paper's "c" in ``Eq:Mmatrix`` and
    ``Eq:C22C33C44``.
    """
    phi = _phi(phi)
    chi = contact_value(phi)
    kappa0 = 4.0 * _eta0(T, R, m) / m
    return kappa0 * (1.0 / chi + 3.0 * phi + (9.0 / 4.0 + 4.0 / np.pi) * (phi * phi) * chi)


def kinematic_viscosity(phi: ArrayLike, T: ArrayLike, R: float = 1.0, m: float = 1.0) -> np.ndarray:
    """Kinematic shear viscosity nu = eta_s / rho [length^2/time]: the paper's "eta".

    ``docs/physics/corrections.md``, section 3: in ``Eq:Mmatrix`` and
    ``Eq:C22C33C44`` the viscosities multiply k^2 in a velocity equation, so
    they must be kinematic.
    """
    rho = number_density(phi, R) * m
    return shear_viscosity(phi, T, R, m) / rho


def longitudinal_kinematic_viscosity(
    phi: ArrayLike, T: ArrayLike, R: float = 1.0, m: float = 1.0
) -> np.ndarray:
    """Longitudinal kinematic viscosity nu_l = (eta_s + eta_b) / rho [length^2/time].

    The paper's "eta_l" in 2D: the stress of a compression is
    eta_s (2 - 2/D) + eta_b = eta_s + eta_b for D = 2.
    """
    rho = number_density(phi, R) * m
    return (shear_viscosity(phi, T, R, m) + bulk_viscosity(phi, T, R, m)) / rho


def gamma_loss(R: float = 1.0, m: float = 1.0) -> float:
    """The constant gamma of ``Eq:EnergyLoss``: 2 sqrt(pi) R / sqrt(m) [length / mass^(1/2)].

    Derivation: a collision loses (1 - alpha^2) T on average, so the energy
    loss per particle is zeta T with zeta = (1 - alpha^2) omega / D; with
    ``collision_frequency`` this is gamma (1 - alpha^2) f(n) T^{3/2}.
    """
    return 2.0 * _SQRT_PI * R / _sqrt(_value(m))


def cooling_rate(
    phi: ArrayLike, alpha: ArrayLike, T: ArrayLike, R: float = 1.0, m: float = 1.0
) -> np.ndarray:
    """Homogeneous cooling rate zeta = (1 - alpha^2) omega / D [1/time] (dT/dt = -zeta T)."""
    alpha = _value(alpha)
    return (1.0 - alpha * alpha) * collision_frequency(phi, T, R, m) / DIMENSION


def t_mf(
    phi: ArrayLike, alpha: ArrayLike, noise: ArrayLike, R: float = 1.0, m: float = 1.0
) -> np.ndarray:
    """Mean-field steady temperature T_MF = [D Gamma / (m gamma (1 - alpha^2) f(n))]^{2/3} [energy].

    ``noise`` is Gamma of ``Eq:NoiseCorr`` [mass^2 length^2 / time^3].  In 2D
    this is the balance of 2 Gamma / m (kicks) against zeta T (collisions),
    ``docs/physics/corrections.md``, section 4.
    """
    alpha = _value(alpha)
    noise = _value(noise)
    loss = m * gamma_loss(R, m) * (1.0 - alpha * alpha) * f_n(phi, R)
    return (DIMENSION * noise / loss) ** (2.0 / 3.0)


def noise_for_temperature(
    phi: ArrayLike, alpha: ArrayLike, T: ArrayLike, R: float = 1.0, m: float = 1.0
) -> np.ndarray:
    """Noise strength Gamma [mass^2 length^2 / time^3] whose mean-field steady temperature is ``T``.

    Gamma = m zeta(T) T / 2 = m gamma (1 - alpha^2) f(n) T^{3/2} / D, the
    inverse of :func:`t_mf`.
    """
    alpha = _value(alpha)
    T = _value(T)
    return m * gamma_loss(R, m) * (1.0 - alpha * alpha) * f_n(phi, R) * T**1.5 / DIMENSION


def _scaled_time_function(s: np.ndarray) -> np.ndarray:
    # Left side of Eq:Tevolution in s = sqrt(T / T_MF):
    # ln[(1 + s + s^2) / (1 - s)^2] - 2 sqrt(3) arctan[(2 s + 1) / sqrt(3)];
    # it grows by 3 per unit of tau on both sides of s = 1.
    return np.log((1.0 + s + s * s) / (1.0 - s) ** 2) - 2.0 * np.sqrt(3.0) * np.arctan(
        (2.0 * s + 1.0) / np.sqrt(3.0)
    )


def scaled_temperature_evolution(tau: ArrayLike, T0: float) -> np.ndarray:
    """Mean-field T(tau) / T_MF from T(0) / T_MF = ``T0`` (``Eq:Tevolution``).

    Solves dT~/dtau = 1 - T~^{3/2} with T~ = T / T_MF and scaled time
    tau = D Gamma t / (m T_MF), by inverting the paper's implicit solution

        G(s) = ln[(1 + s + s^2) / (1 - s)^2] - 2 sqrt(3) arctan[(2s + 1)/sqrt(3)]
             = 3 tau + G(s0),        s = sqrt(T~),

    with a bracketed root search on whichever side of s = 1 the start lies
    (the paper writes (1 - 2 sqrt(T~) + T~) for (1 - s)^2, which also covers a
    start above T_MF, where the gas cools towards it).

    Parameters
    ----------
    tau : array_like
        Scaled times >= 0 (dimensionless).
    T0 : float
        Initial temperature in units of T_MF, >= 0.

    Returns
    -------
    numpy.ndarray
        T(tau) / T_MF, the shape of ``tau``.
    """
    from scipy.optimize import brentq

    tau = np.asarray(tau, dtype=float)
    if np.any(tau < 0):
        raise ValueError(f"tau must be >= 0, got min {tau.min()}")
    if not T0 >= 0:
        raise ValueError(f"T0 must be >= 0 (in units of T_MF), got {T0}")
    s0 = float(np.sqrt(T0))
    if s0 == 1.0:
        return np.ones_like(tau)
    # Write s = 1 -+ exp(-u): G is then monotone in u with G ~ 2u + const near
    # s = 1, so the root is bracketed without losing digits as s -> 1.
    side = -1.0 if s0 < 1.0 else 1.0
    u0 = -np.log(abs(s0 - 1.0))
    g0 = float(_scaled_time_function(np.asarray(s0)))
    g_offset = np.log(3.0) - 2.0 * np.pi / np.sqrt(3.0)
    out = np.empty(tau.size)
    for i, t in enumerate(tau.ravel()):
        target = g0 + 3.0 * t
        u_hi = max(u0, 0.5 * (target - g_offset)) + 20.0
        if t == 0.0:
            out[i] = s0
        elif 0.5 * (target - g_offset) > 40.0:  # |s - 1| < 1e-17
            out[i] = 1.0
        else:

            def residual(u: float, target: float = target) -> float:
                s = 1.0 + side * np.exp(-u)
                return float(_scaled_time_function(np.asarray(s))) - target

            u = brentq(residual, u0, u_hi, xtol=1e-14, rtol=1e-15)
            out[i] = 1.0 + side * np.exp(-u)
    return (out**2).reshape(tau.shape)


def temperature_evolution(
    t: ArrayLike,
    T0: float,
    phi: float,
    alpha: float,
    noise: float,
    R: float = 1.0,
    m: float = 1.0,
) -> np.ndarray:
    """Mean-field temperature T(t) [energy] from T(0) = ``T0`` (``Eq:Tevolution``).

    dT/dt = D Gamma / m - gamma (1 - alpha^2) f(n) T^{3/2}; see
    :func:`scaled_temperature_evolution` for the method.  ``t`` in time units,
    ``noise`` is Gamma.
    """
    T_mf = float(t_mf(phi, alpha, noise, R, m))
    tau = DIMENSION * noise * np.asarray(t, dtype=float) / (m * T_mf)
    return T_mf * scaled_temperature_evolution(tau, T0 / T_mf)


def haff_temperature(
    t: ArrayLike, T0: float, phi: float, alpha: float, R: float = 1.0, m: float = 1.0
) -> np.ndarray:
    """Haff's law for free cooling: T(t) = T0 / (1 + t / t0)^2, t0 = 2 / zeta(T0) [energy]."""
    t0 = 2.0 / cooling_rate(phi, alpha, T0, R, m)
    return T0 / (1.0 + np.asarray(t, dtype=float) / t0) ** 2


def sonine_a2(alpha: ArrayLike, driving: str = "white_noise") -> np.ndarray:
    """First Sonine coefficient a2 of the velocity distribution, D = 2 (van Noije & Ernst 1998).

    a2 = <v^4> / (2 <v^2>^2) - 1 in 2D.  ``driving`` is ``"white_noise"``
    (the heated steady state) or ``"free_cooling"`` (the homogeneous cooling
    state).  Granular Matter 1, 57 (1998), Eqs. for d = 2; the formulas in
    any d are :func:`sonine_a2_in`.
    """
    return sonine_a2_in(alpha, driving, DIMENSION)


def sonine_a2_in(alpha: ArrayLike, driving: str, dimensions: int) -> np.ndarray:
    """First Sonine coefficient a2 of the velocity distribution in ``dimensions`` d.

    van Noije & Ernst, Granular Matter 1, 57 (1998); a2 = d <v^4> /
    ((d + 2) <v^2>^2) - 1 (dimensionless):

        white noise:   16 (1 - a)(1 - 2 a^2) / (73 + 56 d - 24 d a - 105 a + 30 (1 - a) a^2),
        free cooling:  16 (1 - a)(1 - 2 a^2) / (9 + 24 d + (8 d - 41) a + 30 (1 - a) a^2),

    with a = ``alpha``; ``driving`` as in :func:`sonine_a2`.
    """
    a = np.asarray(alpha, dtype=float)
    d = dimensions
    num = 16.0 * (1.0 - a) * (1.0 - 2.0 * a**2)
    if driving == "white_noise":
        den = 73.0 + 56.0 * d - 24.0 * d * a - 105.0 * a + 30.0 * (1.0 - a) * a**2
    elif driving == "free_cooling":
        den = 9.0 + 24.0 * d + (8.0 * d - 41.0) * a + 30.0 * (1.0 - a) * a**2
    else:
        raise ValueError(f"driving must be 'white_noise' or 'free_cooling', got {driving!r}")
    return num / den


def for_dimensions(dimensions: int) -> ModuleType:
    """The Enskog module of a gas in ``dimensions`` 2 (this one) or 3 (:mod:`.hard_spheres`).

    Both modules hold the same names with the same contracts (``phi`` the
    area or the volume fraction), so that code written for one dimension
    reads the other's equation of state, transport coefficients and
    mean-field temperature from ``for_dimensions(d)``.

    Raises
    ------
    ValueError
        When ``dimensions`` is not 2 or 3.
    """
    if dimensions == 2:
        return sys.modules[__name__]
    if dimensions == 3:
        # imported here: hard_spheres imports this module's helpers
        from drivengas.theory import hard_spheres

        return hard_spheres
    raise ValueError(f"dimensions = {dimensions!r} must be 2 or 3")


# --- every coefficient of a state, in one pass -----------------------------------


class StateCoefficients(NamedTuple):
    """The Enskog quantities of one state, as :func:`state_coefficients` returns them.

    Each field bears the name of the function of the dimension's module
    (:func:`for_dimensions`) that computes it alone, and is that function's
    float, in 2D and in 3D.  Units: a density is per length^D, D the
    dimension; k_B = 1.

    Attributes
    ----------
    number_density : float
        n = phi / v_D(R), v_D(R) the volume of a disk (sphere) [1/length^D].
    contact_value : float
        chi(phi), the pair correlation at contact (dimensionless).
    compressibility_factor : float
        Z = p / (n T) (dimensionless).
    pressure : float
        p = n Z T [energy/length^D].
    df_dn, dg_dn : float
        f'(n) = d(n chi)/dn and g'(n) = d(n Z)/dn (dimensionless).
    d2g_dn2 : float
        g''(n) [length^D].
    dlnf_dn : float
        f'(n) / (n chi) [length^D].
    dp_drho : float
        (dp/drho)_T = T g'(n) / m [velocity^2].
    collision_frequency : float
        omega [1/time].
    mean_free_path : float
        l* = <|v|> / omega [length].
    cooling_rate : float
        zeta = (1 - alpha^2) omega / D [1/time].
    noise_for_temperature : float
        Gamma = m zeta T / 2, the noise whose mean-field steady temperature
        is T [mass^2 length^2 / time^3].
    shear_viscosity, bulk_viscosity : float
        eta_s and eta_b [mass/(length^(D-2) time)].
    thermal_conductivity : float
        kappa [1/(length^(D-2) time)].
    kinematic_viscosity : float
        nu = eta_s / rho [length^2/time].
    longitudinal_kinematic_viscosity : float
        nu_l = (2 (1 - 1/D) eta_s + eta_b) / rho [length^2/time].
    """

    number_density: float
    contact_value: float
    compressibility_factor: float
    pressure: float
    df_dn: float
    dg_dn: float
    d2g_dn2: float
    dlnf_dn: float
    dp_drho: float
    collision_frequency: float
    mean_free_path: float
    cooling_rate: float
    noise_for_temperature: float
    shear_viscosity: float
    bulk_viscosity: float
    thermal_conductivity: float
    kinematic_viscosity: float
    longitudinal_kinematic_viscosity: float


class _DimensionConstants(NamedTuple):
    # The numbers of the d-dimensional Enskog formulas, each computed as the
    # dimension's single-quantity function computes it (hard_spheres' *_in
    # ones for omega, V_d and gamma; the closed forms of this module and of
    # hard_spheres for l* and the transport), so that the one pass gives
    # their floats in 2D and in 3D.
    ball_pi: float  # pi^(d/2): V_d(R) = pi^(d/2) R^d / Gamma(d/2 + 1)
    ball_gamma: float  # Gamma(d/2 + 1)
    collision: float  # 2 pi^((d-1)/2) / Gamma(d/2): omega / (n sigma^(d-1) chi sqrt(T/m))
    loss: float  # pi^((d-1)/2) / Gamma(d/2): gamma sqrt(m) / sigma^(d-1)
    free_path: float  # sqrt(2) pi^((d-1)/2) / Gamma((d+1)/2): 1 / (l* n sigma^(d-1) chi)
    viscosity: float  # (d+2)/8 Gamma(d/2) pi^((2-d)/2): eta_0 sigma^(d-1) / sqrt(m T / pi)
    bulk: float  # 2^(2d+2) / (pi (d+2)): eta_b / (eta_0 phi^2 chi)
    shear_1: float  # 2^(d+1) / (d+2): the phi term of eta_s / eta_0
    shear_2: float  # (2^d / (d+2))^2 (1 + 4d/pi): its phi^2 chi term
    conductivity: float  # d (d+2) / (2 (d-1)): kappa_0 m / eta_0
    conductivity_1: float  # 3 2^d / (d+2): the phi term of kappa / kappa_0
    conductivity_2: float  # (3 2^(d-1) / (d+2))^2 + 2^(2d+2) (d-1) / (pi (d+2)^2)
    longitudinal: float  # 2 (d-1) / d: of eta_s in the longitudinal viscosity

    @classmethod
    def of(cls, d: int) -> _DimensionConstants:
        # Gamma(d/2) pi^((2-d)/2), exactly: 1 in 2D, 1/2 in 3D (math.gamma
        # and pi^(1/2) would leave the last bit of 1/2 to chance).
        reduced_gamma = {2: 1.0, 3: 0.5}[d]
        return cls(
            ball_pi=math.pi ** (d / 2.0),
            ball_gamma=math.gamma(d / 2.0 + 1.0),
            collision=2.0 * math.pi ** ((d - 1) / 2.0) / math.gamma(d / 2.0),
            loss=math.pi ** ((d - 1) / 2.0) / math.gamma(d / 2.0),
            free_path=_SQRT_2 * math.pi ** ((d - 1) / 2.0) / math.gamma((d + 1) / 2.0),
            viscosity=(d + 2) / 8.0 * reduced_gamma,
            bulk=2.0 ** (2 * d + 2) / (math.pi * (d + 2)),
            shear_1=2.0 ** (d + 1) / (d + 2),
            shear_2=2.0 ** (2 * d) / (d + 2) ** 2 * (1.0 + 4.0 * d / math.pi),
            conductivity=d * (d + 2) / (2.0 * (d - 1)),
            conductivity_1=3.0 * 2.0**d / (d + 2),
            conductivity_2=9.0 * 2.0 ** (2 * d - 2) / (d + 2) ** 2
            + 2.0 ** (2 * d + 2) * (d - 1) / (math.pi * (d + 2) ** 2),
            longitudinal=2.0 * (d - 1) / d,
        )


_CONSTANTS = {d: _DimensionConstants.of(d) for d in (2, 3)}


def state_coefficients(
    phi: ArrayLike,
    alpha: ArrayLike,
    T: ArrayLike = 1.0,
    R: float = 1.0,
    m: float = 1.0,
    dimensions: int = DIMENSION,
) -> StateCoefficients:
    """Every Enskog quantity of a state, in one pass, in 2D (hard disks) or 3D (hard spheres).

    The equation of state (n, chi, Z, f', g', g'') comes from the
    dimension's module, :func:`for_dimensions`; the collision frequency, the
    transport coefficients and the cooling are the d-dimensional Enskog
    formulas of :mod:`~drivengas.theory.hard_spheres` (``*_in``, the elastic
    limit of Garzo & Dufty, PRE 59, 5895, 1999), expanded in powers of phi
    and evaluated with chi, eta_0 and sigma^(d-1) computed once::

        omega  = (2 pi^((d-1)/2) / Gamma(d/2)) n sigma^(d-1) chi sqrt(T/m),  n = phi / V_d(R),
        l*     = <|v|> / omega,   <|v|> = sqrt(2T/m) Gamma((d+1)/2) / Gamma(d/2),
        eta_0  = ((d+2)/8) Gamma(d/2) pi^(-(d-1)/2) sigma^(1-d) sqrt(m T),
        eta_b  = eta_0 2^(2d+2) phi^2 chi / (pi (d+2)),
        eta_s  = eta_0 [1/chi + 2^(d+1) phi / (d+2) + (2^d/(d+2))^2 phi^2 chi]
                 + d eta_b / (d+2),
        kappa  = (d (d+2) eta_0 / (2 (d-1) m)) [1/chi + 3 2^d phi / (d+2)
                 + ((3 2^(d-1)/(d+2))^2 + 2^(2d+2) (d-1)/(pi (d+2)^2)) phi^2 chi],
        zeta   = (1 - alpha^2) omega / d,     Gamma = m gamma (1 - alpha^2) n chi T^(3/2) / d,

    gamma = pi^((d-1)/2) sigma^(d-1) / (Gamma(d/2) sqrt(m)) (``Eq:EnergyLoss``).
    The heat-flux coefficient mu of Garzo & Dufty vanishes in this elastic
    limit and is not part of the theory.  The single-quantity functions of
    each module stay the readable reference: every field is the float its
    namesake returns, in 2D and in 3D, and the d-dimensional ``*_in``
    formulas to round-off (tests/theory/test_state_coefficients.py).

    Parameters
    ----------
    phi : array_like
        Area (2D) or volume (3D) fraction of the homogeneous gas.
    alpha : array_like
        Normal restitution coefficient.
    T : array_like, default 1
        Temperature [energy].
    R, m : float, default 1
        Disk (sphere) radius [length] and mass [mass].
    dimensions : {2, 3}, default 2
        Spatial dimension D.

    Returns
    -------
    StateCoefficients
        Floats for a single state, arrays broadcast over the inputs otherwise.

    Raises
    ------
    ValueError
        When ``dimensions`` is not 2 or 3.
    """
    eos = for_dimensions(dimensions)
    c = _CONSTANTS[dimensions]
    phi, alpha, T = _phi(phi), _value(alpha), _value(T)
    n = eos.number_density(phi, R)
    chi = eos.contact_value(phi)
    z = eos.compressibility_factor(phi)
    fp = eos.df_dn(phi)
    gp = eos.dg_dn(phi)
    rho = n * m
    sigma = 2.0 * R
    surface = sigma ** (dimensions - 1)
    inelasticity = 1.0 - alpha * alpha
    # omega counts the pairs with n = phi / V_d(R), V_d the volume of the d-ball
    omega = c.collision * (phi / (c.ball_pi * R**dimensions / c.ball_gamma)) * surface
    omega = omega * chi * _sqrt(T / m)
    eta_0 = c.viscosity * _sqrt(m * T / np.pi) / surface
    pp = phi * phi
    eta_b = eta_0 * c.bulk * pp * chi
    inverse_chi = 1.0 / chi
    eta_s = eta_0 * (inverse_chi + c.shear_1 * phi + c.shear_2 * pp * chi)
    kappa_0 = c.conductivity * eta_0 / m
    kappa = kappa_0 * (inverse_chi + c.conductivity_1 * phi + c.conductivity_2 * pp * chi)
    gamma = c.loss * surface / _sqrt(m)
    return StateCoefficients(
        number_density=n,
        contact_value=chi,
        compressibility_factor=z,
        pressure=n * z * T,
        df_dn=fp,
        dg_dn=gp,
        d2g_dn2=eos.d2g_dn2(phi, R),
        dlnf_dn=fp / (n * chi),
        dp_drho=T * gp / m,
        collision_frequency=omega,
        mean_free_path=1.0 / (c.free_path * n * surface * chi),
        cooling_rate=inelasticity * omega / dimensions,
        noise_for_temperature=m * gamma * inelasticity * (n * chi) * T**1.5 / dimensions,
        shear_viscosity=eta_s,
        bulk_viscosity=eta_b,
        thermal_conductivity=kappa,
        kinematic_viscosity=eta_s / rho,
        longitudinal_kinematic_viscosity=(c.longitudinal * eta_s + eta_b) / rho,
    )
