"""Enskog theory of the three-dimensional hard-sphere gas, and its mean-field cooling.

Contract: the names and contracts of :mod:`drivengas.theory.enskog`, for
spheres: every function takes the volume fraction ``phi`` (eta,
dimensionless) and, where needed, the temperature ``T`` [energy], sphere
radius ``R`` [length] and mass ``m`` [mass], and returns a float for single
numbers, a NumPy array broadcast over its inputs otherwise.
:func:`drivengas.theory.enskog.for_dimensions` returns this module for
d = 3.  Below them, the d-dimensional Enskog formulas (``*_in`` functions,
argument ``dimensions``): the three-dimensional collision frequency and
cooling evaluate them at d = 3, the transport coefficients and the mean
free path are their closed forms at d = 3 (as :mod:`~drivengas.theory.enskog`'s
at d = 2), equal to them to round-off (tested).

Conventions (``docs/physics/three-dimensions.md``): k_B = 1, dimension
D = 3, diameter sigma = 2R, number density n = phi / (4/3 pi R^3), mass
density rho = n m, energy per particle (3/2) T.  Transport coefficients are
those of elastic hard spheres in Enskog's first Sonine approximation
(Chapman & Cowling, *The Mathematical Theory of Non-uniform Gases*, 3rd ed.
1970, ch. 16; the elastic limit of Garzo & Dufty, Phys. Rev. E 59, 5895
(1999), at d = 3), as in 2D.  The coefficient mu of the heat flux
J = -kappa grad T - mu grad n is proportional to the inelasticity (Garzo &
Dufty 1999) and zero in this elastic limit: the theory has no mu, in 3D as
in 2D.

The equation of state is Carnahan & Starling's (J. Chem. Phys. 51, 635,
1969):

    chi(phi) = (1 - phi/2) / (1 - phi)^3,        f(n) = n chi,
    Z = p / (n T) = (1 + phi + phi^2 - phi^3) / (1 - phi)^3 = 1 + 4 phi chi,
    g(n) = n Z = n + 4 phi f(n).

It is 0.1-0.3 % below the accurate equation of state of Kolafa, Labik &
Malijevsky (:func:`compressibility_factor_klm`) in the fluid; it is the
theory's equation of state, and KLM the reference a simulation's pressure is
tested against.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from drivengas.theory import enskog as _enskog
from drivengas.theory.enskog import (
    StateCoefficients,
    _sqrt,
    _value,
    scaled_temperature_evolution,
    sonine_a2_in,
)

DIMENSION = 3
"""Spatial dimension D of the gas."""

MAX_PHI = 0.494
"""Largest volume fraction the theory accepts: the freezing point of hard spheres.

Hoover & Ree, J. Chem. Phys. 49, 3609 (1968): the fluid coexists with the
crystal from eta = 0.494 (freezing) to 0.545 (melting); beyond 0.494 the
stable state is no longer the homogeneous fluid whose Enskog coefficients
the theory uses (later free-energy calculations move the point by less
than 0.003, e.g. 0.4917 of Fernandez et al., Phys. Rev. Lett. 108, 165701
(2012)).
"""

_SQRT_PI = math.sqrt(math.pi)
_SQRT_2 = math.sqrt(2.0)
_phi = _value


# --- the state of the gas ------------------------------------------------------


def number_density(phi: ArrayLike, R: float = 1.0) -> np.ndarray:
    """Number density n = phi / (4/3 pi R^3) [1/length^3]."""
    return _phi(phi) / (4.0 / 3.0 * np.pi * R**3)


def volume_fraction(n: ArrayLike, R: float = 1.0) -> np.ndarray:
    """Volume fraction phi = 4/3 pi R^3 n (dimensionless) of number density ``n``."""
    return 4.0 / 3.0 * np.pi * R**3 * np.asarray(n, dtype=float)


packing_fraction = volume_fraction
"""The packing fraction of number density ``n``: in 3D, :func:`volume_fraction`."""


def contact_value(phi: ArrayLike) -> np.ndarray:
    """Pair correlation at contact chi(phi) = (1 - phi/2) / (1 - phi)^3 (Carnahan-Starling) [1]."""
    phi = _phi(phi)
    return (1.0 - phi / 2.0) / (1.0 - phi) ** 3


def f_n(phi: ArrayLike, R: float = 1.0) -> np.ndarray:
    """The paper's f(n) = n chi(phi) [1/length^3] (``Eq:fn`` in 3D)."""
    return number_density(phi, R) * contact_value(phi)


def df_dn(phi: ArrayLike) -> np.ndarray:
    """df/dn = d(phi chi)/d phi = (1 + phi - phi^2/2) / (1 - phi)^4 (dimensionless)."""
    phi = _phi(phi)
    return (1.0 + phi - phi * phi / 2.0) / (1.0 - phi) ** 4


def dlnf_dn(phi: ArrayLike, R: float = 1.0) -> np.ndarray:
    """d ln f / dn [length^3]; enters M21 and the small-k ratio S_nT / S_nn."""
    return df_dn(phi) / f_n(phi, R)


def compressibility_factor(phi: ArrayLike) -> np.ndarray:
    """Z = p / (n T) = (1 + phi + phi^2 - phi^3) / (1 - phi)^3 (Carnahan-Starling) [1]."""
    phi = _phi(phi)
    return (1.0 + phi + phi * phi - phi**3) / (1.0 - phi) ** 3


KLM_COEFFICIENTS: tuple[tuple[int, float], ...] = (
    (0, 1.0),
    (1, 4.0),
    (2, 6.0),
    (3, 2.3647684),
    (4, -0.8698551),
    (5, 1.1062803),
    (6, -1.1014221),
    (7, 0.66605866),
    (8, -0.03633431),
    (10, -0.20965164),
    (14, 0.10555569),
    (22, -0.00872380),
)
"""(power, coefficient) of Kolafa, Labik & Malijevsky's Z as a series in x = phi / (1 - phi).

J. Kolafa, S. Labik and A. Malijevsky, Phys. Chem. Chem. Phys. 6, 2335
(2004): a fit to molecular-dynamics Z of hard spheres (relative error
< 4e-5 at 95 % confidence, finite-size and ensemble corrections applied)
in the stable and metastable fluid, eta = 0.10-0.54, constrained to the
virial coefficients B2 ... B6.  Its first terms reproduce the exact B2,
B3, B4: 1 + 4x + 6x^2 + (B4 / (B2/4)^3 - 16) x^3 + ...
"""


def compressibility_factor_klm(phi: ArrayLike) -> np.ndarray:
    """Z of elastic hard spheres from Kolafa, Labik & Malijevsky's equation of state (2004).

    Z = Sum_j c_j x^j with x = phi / (1 - phi) and the (j, c_j) of
    :data:`KLM_COEFFICIENTS`.  The accurate reference for a simulation's
    pressure in the fluid (to a few 1e-5): Carnahan-Starling
    (:func:`compressibility_factor`) is 0.13 % below it at phi = 0.2,
    0.26 % at 0.3, 0.28 % at 0.4 and 0.12 % at freezing.  Not used by the
    theory, whose equation of state is Carnahan-Starling's.
    """
    phi = _phi(phi)
    x = phi / (1.0 - phi)
    z = 0.0 * x
    for power, coefficient in KLM_COEFFICIENTS:
        z = z + coefficient * x**power
    return z


_B4_3D = (
    2707.0 / 4480.0
    + 219.0 * math.sqrt(2.0) / (2240.0 * math.pi)
    - 4131.0 / (2240.0 * math.pi) * math.atan(1.0 / math.sqrt(2.0))
)

VIRIAL_COEFFICIENTS_3D: tuple[tuple[float, float], ...] = (
    (1.0, 0.0),
    (5.0 / 8.0, 0.0),  # B3 / B2^2, exact
    (_B4_3D, 0.0),  # B4 / B2^3, exact (Boltzmann; van Laar): 0.2869495
    (0.110252, 1e-6),
    (0.03888198, 9.1e-7),
    (0.01302354, 9.1e-7),
    (0.0041832, 1.1e-6),
    (0.0013094, 1.3e-6),
    (0.0004035, 1.5e-6),
)
"""Reduced virial coefficients (B_k / B_2^(k-1), error) of hard spheres, k = 2 ... 10.

Clisby & McCoy, J. Stat. Phys. 122, 15 (2006), Table 1 (D = 3; B5 ... B10
by Monte Carlo, errors in their last digits), with B3 and B4 from their
exact forms (B2 = 2 pi sigma^3 / 3 = 4 v, v the sphere's volume).
"""


def virial_compressibility_factor(phi: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Z of elastic hard spheres from the virial series to B10, and an error estimate.

    Z = 1 + sum_{k=2}^{10} (B_k / B_2^(k-1)) (4 phi)^(k-1), since B_2 n = 4 phi.
    The error adds the coefficients' own errors to the truncated tail,
    taken as the geometric continuation of the last term with the ratio of
    the last two coefficients (0.31), counted in full: 1e-5 relative at
    phi = 0.2, 3e-4 at 0.3 and 4e-3 at 0.4, where the series stops being a
    useful reference (:func:`compressibility_factor_klm` goes on).

    Returns
    -------
    z, error : numpy.ndarray
    """
    x = 4.0 * np.asarray(phi, dtype=float)
    z = np.ones_like(x)
    var = np.zeros_like(x)
    for k, (b, err) in enumerate(VIRIAL_COEFFICIENTS_3D, start=2):
        z = z + b * x ** (k - 1)
        var = var + (err * x ** (k - 1)) ** 2
    ratio = VIRIAL_COEFFICIENTS_3D[-1][0] / VIRIAL_COEFFICIENTS_3D[-2][0]
    last = VIRIAL_COEFFICIENTS_3D[-1][0] * x**9
    with np.errstate(divide="ignore"):
        tail = np.where(ratio * x < 1.0, last * ratio * x / (1.0 - ratio * x), np.inf)
    return z, np.sqrt(var) + tail


def collisional_compressibility_factor(phi: ArrayLike, alpha: ArrayLike = 1.0) -> np.ndarray:
    """Enskog Z = p / (n T) = 1 + 2 (1 + alpha) phi chi(phi) of inelastic spheres (3D).

    A collision transfers (1 + alpha)/2 of the elastic momentum, so the
    collisional part 4 phi chi of Z scales by (1 + alpha)/2; at alpha = 1
    it is :func:`compressibility_factor` exactly.  The kinetic temperature
    is T, the velocity distribution taken as Maxwellian.
    """
    phi = _phi(phi)
    return 1.0 + 2.0 * (1.0 + _value(alpha)) * phi * contact_value(phi)


def g_n(phi: ArrayLike, R: float = 1.0) -> np.ndarray:
    """g(n) = n Z = p / T [1/length^3] (``Eq:Verlet-Levesque`` in 3D, Carnahan-Starling)."""
    return number_density(phi, R) * compressibility_factor(phi)


def dg_dn(phi: ArrayLike) -> np.ndarray:
    """g'(n) = (1 + 4 phi + 4 phi^2 - 4 phi^3 + phi^4) / (1 - phi)^4 = (dp/dn)_T / T."""
    phi = _phi(phi)
    p2 = phi * phi
    return (1.0 + 4.0 * phi + 4.0 * p2 - 4.0 * phi**3 + p2 * p2) / (1.0 - phi) ** 4


def d2g_dn2(phi: ArrayLike, R: float = 1.0) -> np.ndarray:
    """g''(n) = (4/3 pi R^3) (8 + 20 phi - 4 phi^2) / (1 - phi)^5 [length^3]."""
    phi = _phi(phi)
    return 4.0 / 3.0 * np.pi * R**3 * (8.0 + 20.0 * phi - 4.0 * (phi * phi)) / (1.0 - phi) ** 5


def pressure(phi: ArrayLike, T: ArrayLike, R: float = 1.0) -> np.ndarray:
    """Pressure p = g(n) T [energy/length^3]."""
    return g_n(phi, R) * _value(T)


def dp_drho(phi: ArrayLike, T: ArrayLike, m: float = 1.0) -> np.ndarray:
    """Isothermal (dp/drho)_T = T g'(n) / m [velocity^2]."""
    return _value(T) * dg_dn(phi) / m


# --- Enskog in d dimensions -------------------------------------------------------


def ball_volume(R: float, dimensions: int) -> float:
    """Volume pi^(d/2) R^d / Gamma(d/2 + 1) of a ball of radius ``R`` in ``dimensions`` d."""
    d = dimensions
    return math.pi ** (d / 2.0) * R**d / math.gamma(d / 2.0 + 1.0)


def collision_frequency_in(
    phi: ArrayLike, chi: ArrayLike, T: ArrayLike, R: float, m: float, dimensions: int
) -> np.ndarray:
    """Enskog collision frequency per particle in d dimensions [1/time].

    omega = n chi sigma^(d-1) Integral d sigma_hat <(g.sigma_hat) Theta(g.sigma_hat)>:
    the relative velocity g of a Maxwellian pair has the variance 2T/m per
    component, so <g_n Theta(g_n)> = sqrt(T / (pi m)) in every direction,
    and the unit sphere's area is 2 pi^(d/2) / Gamma(d/2):

        omega = (2 pi^((d-1)/2) / Gamma(d/2)) n sigma^(d-1) chi sqrt(T/m),

    2 sqrt(pi) n sigma chi sqrt(T/m) in 2D, 4 sqrt(pi) n sigma^2 chi sqrt(T/m)
    in 3D.  ``phi`` is the packing fraction, ``chi`` the contact value.
    """
    d = dimensions
    n = _phi(phi) / ball_volume(R, d)
    sigma = 2.0 * R
    prefactor = 2.0 * math.pi ** ((d - 1) / 2.0) / math.gamma(d / 2.0)
    return prefactor * n * sigma ** (d - 1) * _value(chi) * _sqrt(_value(T) / m)


def collision_frequency_ratio_in(dimensions: int) -> float:
    """C_d of the exact identity omega sigma sqrt(m/T) = C_d (Z - 1) of elastic hard spheres.

    The collisional (virial) pressure is the momentum the collisions carry
    across a distance sigma: each of the n omega / 2 collisions per volume
    and time transfers m g_n along r_ij = sigma sigma_hat, so
    p - n T = (n omega / 2) m sigma <g_n>_coll / d, where the mean normal
    approach speed of colliding pairs is <g_n^2 Theta> / <g_n Theta> =
    sqrt(pi T / m).  Hence Z - 1 = sqrt(pi) omega sigma sqrt(m/T) / (2 d) and

        C_d = 2 d / sqrt(pi):  4 / sqrt(pi) in 2D, 6 / sqrt(pi) in 3D.

    It holds for any equation of state, with the measured omega and Z (a
    check of a simulation), and the Enskog omega and Z = 1 + 2^(d-1) phi chi
    satisfy it identically.
    """
    return 2.0 * dimensions / _SQRT_PI


def mean_free_path_in(phi: ArrayLike, chi: ArrayLike, R: float, dimensions: int) -> np.ndarray:
    """Enskog mean free path l* = <|v|> / omega in d dimensions [length].

    <|v|> = sqrt(2T/m) Gamma((d+1)/2) / Gamma(d/2) is the mean speed of a
    Maxwellian: l* = 1 / (2 sqrt(2) n sigma chi) in 2D and
    1 / (sqrt(2) pi n sigma^2 chi) in 3D, independent of temperature.
    """
    d = dimensions
    mean_speed = _SQRT_2 * math.gamma((d + 1) / 2.0) / math.gamma(d / 2.0)
    return mean_speed / collision_frequency_in(phi, chi, 1.0, R, 1.0, d)


def gamma_loss_in(R: float, m: float, dimensions: int) -> float:
    """The constant gamma of ``Eq:EnergyLoss`` in d dimensions [length^(d-1) / mass^(1/2)].

    A collision loses (1 - alpha^2) T on average (the pair's
    (1 - alpha^2) m g_n^2 / 4, with <g_n^2>_coll = 4T/m), and each
    particle takes part in omega collisions per time, two per collision: the
    energy loss per particle is (1 - alpha^2) omega T / 2 =
    gamma (1 - alpha^2) f(n) T^{3/2} with

        gamma = (pi^((d-1)/2) / Gamma(d/2)) sigma^(d-1) / sqrt(m):

    2 sqrt(pi) R / sqrt(m) in 2D, 8 sqrt(pi) R^2 / sqrt(m) in 3D.  With the
    energy (d/2) T per particle the cooling rate is zeta = (1 - alpha^2) omega / d.
    """
    d = dimensions
    return math.pi ** ((d - 1) / 2.0) / math.gamma(d / 2.0) * (2.0 * R) ** (d - 1) / math.sqrt(m)


def dilute_shear_viscosity_in(T: ArrayLike, R: float, m: float, dimensions: int) -> np.ndarray:
    """Dilute hard-sphere shear viscosity in d dimensions [mass/(length^(d-2) time)].

    Enskog's (Chapman's) first Sonine approximation,

    eta_0 = ((d + 2) / 8) Gamma(d/2) pi^(-(d-1)/2) sigma^(1-d) sqrt(m T)
    (Garzo & Dufty 1999 at alpha = 1): sqrt(m T / pi) / (2 sigma)
    in 2D, (5 / (16 sigma^2)) sqrt(m T / pi) in 3D (Chapman & Cowling).
    """
    d = dimensions
    sigma = 2.0 * R
    prefactor = (d + 2) / 8.0 * math.gamma(d / 2.0) / math.pi ** ((d - 1) / 2.0)
    return prefactor * sigma ** (1 - d) * _sqrt(m * _value(T))


def dilute_thermal_conductivity_in(T: ArrayLike, R: float, m: float, dimensions: int) -> np.ndarray:
    """Dilute thermal conductivity kappa_0 = d (d + 2) eta_0 / (2 (d - 1) m).

    Units [1/(length^(d-2) time)] with k_B = 1: 4 eta_0 / m in 2D,
    (15/4) eta_0 / m = (75 / (64 sigma^2)) sqrt(T / (pi m)) in 3D.
    """
    d = dimensions
    return d * (d + 2) / (2.0 * (d - 1)) * dilute_shear_viscosity_in(T, R, m, d) / m


def bulk_viscosity_in(
    phi: ArrayLike, chi: ArrayLike, T: ArrayLike, R: float, m: float, dimensions: int
) -> np.ndarray:
    """Enskog bulk viscosity eta_b = eta_0 2^(2d+2) phi^2 chi / (pi (d + 2)).

    Units [mass/(length^(d-2) time)].  The elastic limit of Garzo &
    Dufty's (1999) gamma = eta_0 2^(2d+1) phi^2 chi (1 + alpha) (1 - a2/16)
    / (pi (d + 2)): 16 phi^2 chi / pi in 2D and 256 phi^2 chi / (5 pi) in
    3D, i.e. (4/9) n^2 sigma^4 chi sqrt(pi m T) (Chapman & Cowling).
    """
    d = dimensions
    phi = _phi(phi)
    factor = 2.0 ** (2 * d + 2) / (np.pi * (d + 2))
    return dilute_shear_viscosity_in(T, R, m, d) * factor * (phi * phi) * _value(chi)


def shear_viscosity_in(
    phi: ArrayLike, chi: ArrayLike, T: ArrayLike, R: float, m: float, dimensions: int
) -> np.ndarray:
    """Enskog shear viscosity in d dimensions [mass/(length^(d-2) time)].

        eta_s = eta_0 [(1/chi) (1 + 2^d phi chi / (d + 2))^2] + d eta_b / (d + 2),

    the kinetic and collisional-transfer parts of Enskog's first Sonine
    approximation (the elastic limit of Garzo & Dufty 1999) plus
    d / (d + 2) of :func:`bulk_viscosity_in`.  2D: eta_0 [1/chi + 2 phi +
    (1 + 8/pi) phi^2 chi]; 3D: eta_0 [1/chi + 16 phi / 5 + (64/25)(1 + 12/pi)
    phi^2 chi], Chapman & Cowling's (4/25)(1 + 12/pi) (b rho)^2 with b rho = 4 phi.
    """
    d = dimensions
    phi = _phi(phi)
    chi = _value(chi)
    transfer = 1.0 + 2.0**d * phi * chi / (d + 2)
    kinetic = dilute_shear_viscosity_in(T, R, m, d) * transfer * transfer / chi
    return kinetic + d / (d + 2.0) * bulk_viscosity_in(phi, chi, T, R, m, d)


def thermal_conductivity_in(
    phi: ArrayLike, chi: ArrayLike, T: ArrayLike, R: float, m: float, dimensions: int
) -> np.ndarray:
    """Enskog thermal conductivity in d dimensions [1/(length^(d-2) time)].

        kappa = kappa_0 [(1/chi) (1 + 3 2^(d-1) phi chi / (d + 2))^2
                         + 2^(2d+2) (d - 1) phi^2 chi / (pi (d + 2)^2)]

    (the elastic limit of Garzo & Dufty 1999).  2D: kappa_0
    [1/chi + 3 phi + (9/4 + 4/pi) phi^2 chi]; 3D: kappa_0 [1/chi + 24 phi / 5
    + (144/25)(1 + 32/(9 pi)) phi^2 chi], Chapman & Cowling's
    (9/25)(1 + 32/(9 pi)) (b rho)^2.  The heat flux is J = -kappa grad T.
    """
    d = dimensions
    phi = _phi(phi)
    chi = _value(chi)
    transfer = 1.0 + 3.0 * 2.0 ** (d - 1) * phi * chi / (d + 2)
    collisional = 2.0 ** (2 * d + 2) * (d - 1) / (np.pi * (d + 2) ** 2) * (phi * phi) * chi
    return dilute_thermal_conductivity_in(T, R, m, d) * (transfer * transfer / chi + collisional)


def longitudinal_viscosity_in(
    phi: ArrayLike, chi: ArrayLike, T: ArrayLike, R: float, m: float, dimensions: int
) -> np.ndarray:
    """Longitudinal viscosity 2 (1 - 1/d) eta_s + eta_b [mass/(length^(d-2) time)].

    The stress of a compression, sigma = eta_s (grad v + grad v^T - (2/d)
    div v) + eta_b div v, gives k^2 [2 (1 - 1/d) eta_s + eta_b] in the
    longitudinal velocity equation: eta_s + eta_b in 2D, 4/3 eta_s + eta_b
    in 3D.
    """
    d = dimensions
    shear = shear_viscosity_in(phi, chi, T, R, m, d)
    return 2.0 * (1.0 - 1.0 / d) * shear + bulk_viscosity_in(phi, chi, T, R, m, d)


# --- Enskog at d = 3 ---------------------------------------------------------------


def collision_frequency(phi: ArrayLike, T: ArrayLike, R: float = 1.0, m: float = 1.0) -> np.ndarray:
    """Enskog collision frequency per particle omega = 4 sqrt(pi) n sigma^2 chi sqrt(T/m) [1/time].

    :func:`collision_frequency_in` at d = 3; with sigma = 2R, omega =
    16 sqrt(pi) R^2 f(n) sqrt(T/m).
    """
    return collision_frequency_in(phi, contact_value(phi), T, R, m, DIMENSION)


def collision_frequency_ratio() -> float:
    """omega sigma sqrt(m/T) / (Z - 1) = 6 / sqrt(pi) of elastic hard spheres.

    :func:`collision_frequency_ratio_in` at d = 3 (dimensionless).
    """
    return collision_frequency_ratio_in(DIMENSION)


def mean_free_path(phi: ArrayLike, R: float = 1.0) -> np.ndarray:
    """Enskog mean free path l* = 1 / (sqrt(2) pi n sigma^2 chi) [length].

    Equal to the mean speed sqrt(8 T / (pi m)) over ``collision_frequency``
    (:func:`mean_free_path_in` at d = 3); independent of temperature.
    """
    sigma = 2.0 * R
    return 1.0 / (_SQRT_2 * np.pi * number_density(phi, R) * sigma**2 * contact_value(phi))


def mean_free_time(phi: ArrayLike, T: ArrayLike, R: float = 1.0, m: float = 1.0) -> np.ndarray:
    """Mean free time tau* = 1 / omega [time]."""
    return 1.0 / collision_frequency(phi, T, R, m)


def _eta0(T: ArrayLike, R: float, m: float) -> np.ndarray:
    # Dilute hard-sphere shear viscosity (Chapman & Cowling), dilute_shear_viscosity_in at d = 3.
    return 5.0 / 16.0 * _sqrt(m * _value(T) / np.pi) / (2.0 * R) ** 2


def shear_viscosity(phi: ArrayLike, T: ArrayLike, R: float = 1.0, m: float = 1.0) -> np.ndarray:
    """Enskog shear viscosity eta_s = eta_0 [1/chi + 16 phi/5 + (64/25)(1 + 12/pi) phi^2 chi].

    eta_0 = (5 / (16 sigma^2)) sqrt(m T / pi) [mass/(length time)];
    :func:`shear_viscosity_in` at d = 3, expanded in phi.  The dynamic
    viscosity; the hydrodynamics takes the kinematic one (:func:`kinematic_viscosity`).
    """
    phi = _phi(phi)
    chi = contact_value(phi)
    bracket = 1.0 / chi + 16.0 / 5.0 * phi + 64.0 / 25.0 * (1.0 + 12.0 / np.pi) * (phi * phi) * chi
    return _eta0(T, R, m) * bracket


def bulk_viscosity(phi: ArrayLike, T: ArrayLike, R: float = 1.0, m: float = 1.0) -> np.ndarray:
    """Enskog bulk viscosity eta_b = eta_0 (256 / (5 pi)) phi^2 chi [mass/(length time)]."""
    phi = _phi(phi)
    return _eta0(T, R, m) * (256.0 / (5.0 * np.pi)) * (phi * phi) * contact_value(phi)


def thermal_conductivity(
    phi: ArrayLike, T: ArrayLike, R: float = 1.0, m: float = 1.0
) -> np.ndarray:
    """Enskog thermal conductivity kappa of hard spheres [1/(length time)].

    kappa = kappa_0 [1/chi + 24 phi/5 + (144/25)(1 + 32/(9 pi)) phi^2 chi],
    kappa_0 = (15/4) eta_0 / m = (75 / (64 sigma^2)) sqrt(T / (pi m))
    [1/(length time)] with k_B = 1; :func:`thermal_conductivity_in` at
    d = 3, expanded in phi (the phi^2 chi coefficient written
    144/25 + 512/(25 pi)).  The paper's "c".
    """
    phi = _phi(phi)
    chi = contact_value(phi)
    kappa0 = 15.0 / 4.0 * _eta0(T, R, m) / m
    return kappa0 * (
        1.0 / chi + 24.0 / 5.0 * phi + (144.0 / 25.0 + 512.0 / (25.0 * np.pi)) * (phi * phi) * chi
    )


def kinematic_viscosity(phi: ArrayLike, T: ArrayLike, R: float = 1.0, m: float = 1.0) -> np.ndarray:
    """Kinematic shear viscosity nu = eta_s / rho [length^2/time]: the paper's "eta"."""
    rho = number_density(phi, R) * m
    return shear_viscosity(phi, T, R, m) / rho


def longitudinal_kinematic_viscosity(
    phi: ArrayLike, T: ArrayLike, R: float = 1.0, m: float = 1.0
) -> np.ndarray:
    """Longitudinal kinematic viscosity nu_l = (4/3 eta_s + eta_b) / rho [length^2/time].

    The paper's "eta_l" in 3D (:func:`longitudinal_viscosity_in`).
    """
    rho = number_density(phi, R) * m
    return (4.0 / 3.0 * shear_viscosity(phi, T, R, m) + bulk_viscosity(phi, T, R, m)) / rho


def gamma_loss(R: float = 1.0, m: float = 1.0) -> float:
    """The constant gamma of ``Eq:EnergyLoss`` in 3D: gamma = 8 sqrt(pi) R^2 / sqrt(m).

    The energy loss per particle is gamma (1 - alpha^2) f(n) T^{3/2}
    (:func:`gamma_loss_in`); with the energy (3/2) T per particle,
    dT/dt = -zeta T, zeta = (1 - alpha^2) omega / 3.
    """
    return gamma_loss_in(R, m, DIMENSION)


def cooling_rate(
    phi: ArrayLike, alpha: ArrayLike, T: ArrayLike, R: float = 1.0, m: float = 1.0
) -> np.ndarray:
    """Homogeneous cooling rate zeta = (1 - alpha^2) omega / 3 [1/time] (dT/dt = -zeta T)."""
    alpha = _value(alpha)
    return (1.0 - alpha * alpha) * collision_frequency(phi, T, R, m) / DIMENSION


def t_mf(
    phi: ArrayLike, alpha: ArrayLike, noise: ArrayLike, R: float = 1.0, m: float = 1.0
) -> np.ndarray:
    """Mean-field steady temperature T_MF = [3 Gamma / (m gamma (1 - alpha^2) f(n))]^{2/3} [energy].

    ``noise`` is Gamma of ``Eq:NoiseCorr`` [mass^2 length^2 / time^3].  The
    bath gives each particle the energy D Gamma / m = 3 Gamma / m per time
    (``Eq:EnergyGain``), the collisions take gamma (1 - alpha^2) f T^{3/2}
    (``Eq:EnergyLoss``, :func:`gamma_loss`): the paper's T_MF with D = 3.
    Equivalently 2 Gamma / m = zeta T, the balance of the temperature.
    """
    alpha = _value(alpha)
    noise = _value(noise)
    loss = m * gamma_loss(R, m) * (1.0 - alpha * alpha) * f_n(phi, R)
    return (DIMENSION * noise / loss) ** (2.0 / 3.0)


def noise_for_temperature(
    phi: ArrayLike, alpha: ArrayLike, T: ArrayLike, R: float = 1.0, m: float = 1.0
) -> np.ndarray:
    """Noise strength Gamma [mass^2 length^2 / time^3] whose mean-field steady temperature is ``T``.

    Gamma = m zeta(T) T / 2 = m gamma (1 - alpha^2) f(n) T^{3/2} / 3, the
    inverse of :func:`t_mf`.
    """
    alpha = _value(alpha)
    T = _value(T)
    return m * gamma_loss(R, m) * (1.0 - alpha * alpha) * f_n(phi, R) * T**1.5 / DIMENSION


def temperature_evolution(
    t: ArrayLike,
    T0: float,
    phi: float,
    alpha: float,
    noise: float,
    R: float = 1.0,
    m: float = 1.0,
) -> np.ndarray:
    """Mean-field temperature T(t) [energy] from T(0) = ``T0`` (``Eq:Tevolution`` in 3D).

    The energy balance 3 Gamma / m - gamma (1 - alpha^2) f T^{3/2} per
    particle changes T at 2/3 of it (energy (3/2) T per particle):
    dT/dt = 2 Gamma / m - zeta T, so dT~/dtau = 1 - T~^{3/2} with
    T~ = T / T_MF and tau = 2 Gamma t / (m T_MF).  The paper's scaled time
    D Gamma t / (m T_MF) is this one in 2D only.  Solved by
    :func:`scaled_temperature_evolution`; ``t`` in time units, ``noise`` is Gamma.
    """
    T_mf = float(t_mf(phi, alpha, noise, R, m))
    tau = 2.0 * noise * np.asarray(t, dtype=float) / (m * T_mf)
    return T_mf * scaled_temperature_evolution(tau, T0 / T_mf)


def haff_temperature(
    t: ArrayLike, T0: float, phi: float, alpha: float, R: float = 1.0, m: float = 1.0
) -> np.ndarray:
    """Haff's law for free cooling: T(t) = T0 / (1 + t / t0)^2, t0 = 2 / zeta(T0) [energy].

    dT/dt = -zeta(T) T with zeta proportional to sqrt(T), in any dimension.
    """
    t0 = 2.0 / cooling_rate(phi, alpha, T0, R, m)
    return T0 / (1.0 + np.asarray(t, dtype=float) / t0) ** 2


def sonine_a2(alpha: ArrayLike, driving: str = "white_noise") -> np.ndarray:
    """First Sonine coefficient a2 of the velocity distribution, D = 3 (van Noije & Ernst 1998).

    a2 = 3 <v^4> / (5 <v^2>^2) - 1 in 3D; ``driving`` is ``"white_noise"``
    or ``"free_cooling"`` (:func:`drivengas.theory.enskog.sonine_a2_in`).
    """
    return sonine_a2_in(alpha, driving, DIMENSION)


def state_coefficients(
    phi: ArrayLike, alpha: ArrayLike, T: ArrayLike = 1.0, R: float = 1.0, m: float = 1.0
) -> StateCoefficients:
    """Every Enskog quantity of the hard-sphere gas in one pass.

    :func:`drivengas.theory.enskog.state_coefficients` at d = 3: each field
    is the float of the function of this module that bears its name.
    """
    return _enskog.state_coefficients(phi, alpha, T, R, m, DIMENSION)
