"""Linear fluctuating hydrodynamics of the driven gas: M(k), C(k) and S(k).

Contract: a :class:`HydroCoefficients` holds the Enskog coefficients of one
state point; every function of ``k`` [1/length] broadcasts over the shape of
``k`` and appends the matrix axes.

The fields are ordered (n, T, v_l, v_t) as in ``Eq:FourierHydroEqs``.  The
steady structure factors solve the Lyapunov equation (``Eq:Sevolution``)

    M(k) S(k) + S(k) M(k)^H = C(k),

where M^T(-k) of the paper equals the Hermitian conjugate M^H(k), because
every odd power of k in M comes with a factor i.  Choices and corrections
(``docs/physics/corrections.md``), each tested in
``tests/theory/test_hydro.py``:

* M22 = 2 kappa k^2 / (D n) + 3 omega (1 - alpha^2) / (2 D): the paper prints
  (1 - alpha)^2, but linearising zeta T ~ n chi T^{3/2} gives (1 - alpha^2),
  and only then are ``Eq:SnnApp``/``Eq:SnTApp`` the k -> 0 limit of
  ``Eq:SnnFull``/``Eq:SnTFull``.
* "eta", "eta_l" are kinematic viscosities nu = eta_s / rho and
  nu_l = (eta_s + eta_b) / rho in 2D, ((4/3) eta_s + eta_b) / rho in 3D
  (2 (D - 1) / D eta_s + eta_b in D dimensions); "c" is the thermal
  conductivity kappa.
* ``Eq:SnnFull``/``Eq:SnTFull`` hold as printed, with the complex M_ij
  (:func:`closed_form_structure_factors`).
* The temperature of the coefficients is the steady temperature of the
  theory, T_MF in the paper.  The simulated gas's T_s exceeds it by the
  kinetic energy of its long-wavelength flow (~ ln L; the colliding pairs'
  m v_n^2 / 4 stays within 3-4 % of T_MF: ``validation/temperature_balance.py``,
  ``docs/physics/corrections.md``, section 8), which the mean field leaves out; and
  Gamma is the noise strength that makes it steady
  (``docs/physics/corrections.md``, section 4) unless given explicitly.
* Optional, not in the paper: the shot noise of the collisional energy
  losses in C22 (``collisional_noise=True``; see :func:`collisional_loss_noise`).

Dimensions: D is the coefficients' ``dimensions`` (2, the paper's, or 3),
wherever it appears in M and C; the Enskog quantities are those of
:func:`drivengas.theory.enskog.for_dimensions` (hard disks or hard
spheres).  In 3D the velocity has one longitudinal and two transverse
components; each transverse one obeys the equation of the single
transverse mode of 2D, decoupled from the rest (M44 = nu k^2, C44), so the
4 x 4 system of (n, T, v_l, v_t) holds every structure factor of the 5 x 5
one, S_tt of either transverse component included
(``docs/physics/three-dimensions.md``).
"""

from __future__ import annotations

from dataclasses import dataclass
from types import ModuleType

import numpy as np
from numpy.typing import ArrayLike

from drivengas.theory import enskog
from drivengas.theory._kernels import structure as _structure

D = enskog.DIMENSION
"""The paper's dimension, the default of :meth:`HydroCoefficients.from_state`."""


@dataclass(frozen=True)
class HydroCoefficients:
    """Enskog coefficients of one state point of the driven gas.

    Build it with :meth:`from_state`; all fields are in the units of the
    arguments (reduced units: R = m = 1, T in T_MF).

    Units of length are those of R; a density is per length^D, D =
    :attr:`dimensions`.

    Attributes
    ----------
    phi_gas : float
        Area (2D) or volume (3D) fraction of the homogeneous gas (``phi`` is
        the same number).
    alpha : float
        Normal restitution coefficient.
    temperature : float
        Steady temperature T [energy].
    noise : float
        Noise strength Gamma of ``Eq:NoiseCorr`` [mass^2 length^2 / time^3].
    n, rho : float
        Number density [1/length^D] and mass density [mass/length^D].
    pressure : float
        p = g(n) T [energy/length^D].
    dp_drho : float
        (dp/drho)_T [velocity^2].
    omega : float
        Enskog collision frequency [1/time].
    dlnf_dn : float
        d ln f / dn [length^D].
    nu, nu_l : float
        Kinematic shear and longitudinal viscosities [length^2/time].
    kappa : float
        Thermal conductivity [1/(length^(D-2) time)].
    dg_dn : float
        g'(n) = (dp/dn)_T / T of the equation of state (dimensionless).
    d2g_dn2 : float
        g''(n) [length^D].
    mean_free_path : float
        Enskog mean free path l* [length].
    collisional_noise : bool
        Whether C22 includes the shot noise of the collisional energy losses
        (:func:`collisional_loss_noise`); False is the paper's theory.
    dimensions : int
        Spatial dimension D of the gas, 2 (hard disks) or 3 (hard spheres).
    """

    phi_gas: float
    alpha: float
    temperature: float
    noise: float
    R: float
    m: float
    n: float
    rho: float
    pressure: float
    dp_drho: float
    omega: float
    dlnf_dn: float
    nu: float
    nu_l: float
    kappa: float
    dg_dn: float
    d2g_dn2: float
    mean_free_path: float
    collisional_noise: bool = False
    dimensions: int = 2

    @property
    def phi(self) -> float:
        """The homogeneous gas's area (2D) or volume (3D) fraction, :attr:`phi_gas`."""
        return self.phi_gas

    @property
    def eos(self) -> ModuleType:
        """The Enskog module of :attr:`dimensions` (:func:`.enskog.for_dimensions`)."""
        return enskog.for_dimensions(self.dimensions)

    @classmethod
    def from_state(
        cls,
        phi_gas: float | None = None,
        alpha: float | None = None,
        temperature: float = 1.0,
        noise: float | None = None,
        R: float = 1.0,
        m: float = 1.0,
        collisional_noise: bool = False,
        *,
        phi: float | None = None,
        dimensions: int = 2,
    ) -> HydroCoefficients:
        """Coefficients at gas area (volume) fraction ``phi_gas`` and restitution ``alpha``.

        Parameters
        ----------
        phi_gas : float
            Area fraction of the homogeneous gas, in (0, 0.75] (2D), or its
            volume fraction, in (0, 0.494] (3D, the hard-sphere fluid:
            :data:`drivengas.theory.hard_spheres.MAX_PHI`); ``phi=`` is
            accepted for it.
        alpha : float
            Normal restitution coefficient, in (0, 1].
        temperature : float, default 1
            Steady temperature [energy]; 1 is T_MF in reduced units.
        noise : float, optional
            Gamma.  Default: the noise for which ``temperature`` is the
            mean-field steady temperature (:func:`enskog.noise_for_temperature`).
            Give ``noise=0`` with ``alpha=1`` for the equilibrium gas.
        R, m : float, default 1
            Disk (sphere) radius [length] and mass [mass].
        collisional_noise : bool, default False
            Add the shot noise of the collisional energy losses to C22
            (:func:`collisional_loss_noise`); the paper's theory leaves it out.
        dimensions : {2, 3}, default 2
            Spatial dimension: hard disks (:mod:`~drivengas.theory.enskog`)
            or hard spheres (:mod:`~drivengas.theory.hard_spheres`).

        Raises
        ------
        ValueError
            For ``dimensions`` other than 2 or 3, or an argument out of its range.

        Notes
        -----
        The Enskog quantities come from one pass,
        :func:`drivengas.theory.enskog.state_coefficients`, each the float of
        the single-quantity function of the dimension's module.
        """
        phi = phi_gas_argument(phi_gas, phi)
        if alpha is None:
            raise TypeError("HydroCoefficients.from_state() needs alpha")
        eos = enskog.for_dimensions(dimensions)
        if not 0.0 < phi <= eos.MAX_PHI:
            raise ValueError(f"phi_gas = {phi} is outside the allowed range (0, {eos.MAX_PHI}]")
        if not 0.0 < alpha <= 1.0:
            raise ValueError(f"alpha = {alpha} is outside the allowed range (0, 1]")
        if not temperature > 0.0:
            raise ValueError(f"temperature = {temperature} must be > 0")
        if noise is not None and noise < 0.0:
            raise ValueError(f"noise = {noise} must be >= 0")
        phi, alpha, temperature = float(phi), float(alpha), float(temperature)
        R, m = float(R), float(m)
        s = enskog.state_coefficients(phi, alpha, temperature, R, m, dimensions)
        n = s.number_density
        fields = {
            "phi_gas": phi,
            "alpha": alpha,
            "temperature": temperature,
            "noise": s.noise_for_temperature if noise is None else float(noise),
            "R": R,
            "m": m,
            "n": n,
            "rho": n * m,
            "pressure": s.pressure,
            "dp_drho": s.dp_drho,
            "omega": s.collision_frequency,
            "dlnf_dn": s.dlnf_dn,
            "nu": s.kinematic_viscosity,
            "nu_l": s.longitudinal_kinematic_viscosity,
            "kappa": s.thermal_conductivity,
            "dg_dn": s.dg_dn,
            "d2g_dn2": s.d2g_dn2,
            "mean_free_path": s.mean_free_path,
            "collisional_noise": bool(collisional_noise),
            "dimensions": int(dimensions),
        }
        # The generated __init__ of a frozen dataclass sets its 20 fields one
        # object.__setattr__ at a time, a tenth of the time of a leading-order
        # force at one state; every field is given here and there is no
        # __post_init__, so filling the instance's dict at once builds the
        # same instance (tests/theory/test_state_coefficients.py).
        coeffs = object.__new__(cls)
        coeffs.__dict__.update(fields)
        return coeffs


def phi_gas_argument(
    phi_gas: float | None, phi: float | None, default: float | None = None
) -> float:
    """The gas's area fraction from ``phi_gas`` or from ``phi``, the keyword it is also known by.

    Raises TypeError if both or, without a ``default``, neither are given.
    """
    if phi is not None:
        if phi_gas is not None:
            raise TypeError("give the gas's area fraction once: phi_gas or phi, not both")
        return phi
    if phi_gas is not None:
        return phi_gas
    if default is None:
        raise TypeError("the gas's area fraction phi_gas is missing")
    return default


def state_vector(coeffs: HydroCoefficients) -> np.ndarray:
    """The coefficients M(k) and C(k) depend on, as one float64 array.

    Indexed by the constants of :mod:`drivengas.theory._kernels.structure`,
    the form in which the compiled integrand receives them; units those of
    the fields of :class:`HydroCoefficients`.
    """
    c = coeffs
    s = np.empty(_structure.STATE_SIZE)
    s[_structure.TEMPERATURE] = c.temperature
    s[_structure.DENSITY] = c.n
    s[_structure.MASS_DENSITY] = c.rho
    s[_structure.INELASTICITY] = 1.0 - c.alpha**2
    s[_structure.OMEGA] = c.omega
    s[_structure.DLNF_DN] = c.dlnf_dn
    s[_structure.KAPPA] = c.kappa
    s[_structure.PRESSURE] = c.pressure
    s[_structure.DP_DRHO] = c.dp_drho
    s[_structure.NU] = c.nu
    s[_structure.NU_L] = c.nu_l
    s[_structure.NOISE] = c.noise
    s[_structure.DIMENSIONS] = c.dimensions
    c22_local = 8.0 * c.temperature * c.noise / (c.dimensions * c.rho)
    if c.collisional_noise:
        c22_local = c22_local + collisional_loss_noise(c)
    s[_structure.C22_LOCAL] = c22_local
    return s


def _matrix_elements(k: np.ndarray, c: HydroCoefficients) -> dict[str, np.ndarray]:
    """The nonzero elements of M(k) (``Eq:Mmatrix``, with M22 corrected)."""
    names = ("M13", "M21", "M22", "M23", "M31", "M32", "M33", "M44")
    return dict(zip(names, _structure.matrix_elements(k, state_vector(c)), strict=True))


def collisional_loss_noise(coeffs: HydroCoefficients) -> float:
    """Shot noise of the collisional energy losses, in C22 [energy^2 length^2/time].

    Not in the paper, whose C22 (``Eq:C22C33C44``, after van Noije et al.,
    PRE 59, 4326, 1999) holds the bath's energy noise and the heat-flux
    noise only; that the local cooling rate fluctuates, and that this
    matters for the energy fluctuations of a granular gas, is Brey, Maynar
    & Garcia de Soria's (PRE 79, 051305, 2009).  Here the simplest
    estimate: collisions as independent events (Campbell's theorem) at the
    rate n omega / 2 per area, each losing Delta E = (1 - alpha^2) m v_n^2 / 4
    with the Maxwellian collision statistics of the normal approach speed
    (m v_n^2 / (4 T) exponential with mean 1), so <Delta E^2> =
    2 (1 - alpha^2)^2 T^2; with delta T = (2 / D) delta e / n, as the bath's
    term in the paper's C22 follows from its kicks,

        C22_coll = (2 / D)^2 (n omega / 2) <Delta E^2> / n^2
                 = (4 / D^2) omega (1 - alpha^2)^2 T^2 / n,

    which is (1 - alpha^2) times the bath's 8 T Gamma / (D rho) in the steady
    state Gamma = m zeta T / 2 (0.36 x at alpha = 0.8), zero when elastic,
    and independent of k (the losses conserve momentum, so the noise does
    not enter the velocity equations at this order).
    """
    c = coeffs
    return 4.0 * c.omega * (1.0 - c.alpha**2) ** 2 * c.temperature**2 / (c.dimensions**2 * c.n)


def _noise_elements(k: np.ndarray, c: HydroCoefficients) -> dict[str, np.ndarray]:
    """The nonzero elements of C(k) (``Eq:C22C33C44``, kinematic viscosities).

    With ``c.collisional_noise``, C22 also holds :func:`collisional_loss_noise`.
    """
    names = ("C22", "C33", "C44")
    return dict(zip(names, _structure.noise_elements(k, state_vector(c)), strict=True))


def m_matrix(k: ArrayLike, coeffs: HydroCoefficients) -> np.ndarray:
    """Hydrodynamic matrix M(k) of ``Eq:Mmatrix`` [1/time], shape ``k.shape + (4, 4)``, complex."""
    k = np.asarray(k, dtype=float)
    e = _matrix_elements(k, coeffs)
    M = np.zeros(k.shape + (4, 4), dtype=complex)
    for name, value in e.items():
        M[..., int(name[1]) - 1, int(name[2]) - 1] = value
    return M


def c_matrix(k: ArrayLike, coeffs: HydroCoefficients) -> np.ndarray:
    """Noise matrix C(k) of ``Eq:C22C33C44``, shape ``k.shape + (4, 4)``, real.

    Units: C_TT [energy^2 length^2/time], C_ll = C_tt [length^4/time^3], with
    the noise correlations of ``Eq:zetaNoise``.
    """
    k = np.asarray(k, dtype=float)
    e = _noise_elements(k, coeffs)
    C = np.zeros(k.shape + (4, 4))
    for i, name in enumerate(("C22", "C33", "C44"), start=1):
        C[..., i, i] = e[name]
    return C


def structure_factors(k: ArrayLike, coeffs: HydroCoefficients) -> np.ndarray:
    """Steady structure-factor matrix S(k) from the Lyapunov equation (``Eq:Sevolution``).

    Solves M S + S M^H = C as the linear system
    (M kron 1 + 1 kron conj(M)) vec(S) = vec(C), batched over ``k``.  This is
    the ground truth that the closed forms are tested against.

    Parameters
    ----------
    k : array_like
        Wave numbers |k| > 0 [1/length].
    coeffs : HydroCoefficients
        The state point.

    Returns
    -------
    numpy.ndarray
        Hermitian S(k), shape ``k.shape + (4, 4)``, complex, fields ordered
        (n, T, v_l, v_t); S_nn [1/length^D], S_nT [energy], S_ll [velocity^2 length^D]
        (S as defined in ``Eq:StructDef``).
    """
    k = np.asarray(k, dtype=float)
    if np.any(k <= 0):
        raise ValueError("structure factors need k > 0")
    M = m_matrix(k, coeffs)
    C = c_matrix(k, coeffs).astype(complex)
    eye = np.eye(4)
    lhs = np.einsum("...ij,kl->...ikjl", M, eye) + np.einsum("ij,...kl->...ikjl", eye, M.conj())
    lhs = lhs.reshape(k.shape + (16, 16))
    vec = np.linalg.solve(lhs, C.reshape(k.shape + (16, 1)))
    S = vec.reshape(k.shape + (4, 4))
    return 0.5 * (S + np.swapaxes(S.conj(), -1, -2))


def closed_form_structure_factors(
    k: ArrayLike, coeffs: HydroCoefficients
) -> tuple[np.ndarray, np.ndarray]:
    """(S_nn, S_nT) in closed form, ``Eq:SnnFull`` and ``Eq:SnTFull``.

    The paper's expressions, evaluated with the complex M_ij of
    ``Eq:Mmatrix`` (M22 corrected); they share one denominator.  As printed
    (signs included) they equal the (n, n) and (n, T) elements of
    :func:`structure_factors` to round-off at every k, equilibrium limit
    included (tests/theory/test_hydro.py).
    """
    k = np.asarray(k, dtype=float)
    s = state_vector(coeffs)
    M13, M21, M22, M23, M31, M32, M33, _ = _structure.matrix_elements(k, s)
    C22, C33, _ = _structure.noise_elements(k, s)
    snn, snt, denominator = _structure.closed_form(M13, M21, M22, M23, M31, M32, M33, C22, C33)
    return np.real(snn / denominator), np.real(snt / denominator)


def snn_full(k: ArrayLike, coeffs: HydroCoefficients) -> np.ndarray:
    """S_nn(k) in closed form, ``Eq:SnnFull`` [1/length^2]."""
    return closed_form_structure_factors(k, coeffs)[0]


def snt_full(k: ArrayLike, coeffs: HydroCoefficients) -> np.ndarray:
    """S_nT(k) in closed form, ``Eq:SnTFull`` [energy]."""
    return closed_form_structure_factors(k, coeffs)[1]


def _leading_coefficients(c: HydroCoefficients) -> tuple[float, float]:
    # (A_nn, A_nT) of Eq:SnnApp and Eq:SnTApp, their common bracket and
    # factors computed once (each product in the order of the formula).
    n, p, T, rho, D = c.n, c.pressure, c.temperature, c.rho, c.dimensions
    inelasticity = 1.0 - c.alpha**2
    first = 2.0 * n * p * c.dlnf_dn - 3.0 * rho * c.dp_drho
    second = (
        6.0 * p**2
        + 2.0 * D * n**2 * p * T * c.dlnf_dn
        + 9.0 * inelasticity * n * c.nu_l * c.omega * rho * T / 2.0
    )
    bracket = first * second
    omega_2, n_3, inelasticity_2 = c.omega**2, n**3, inelasticity**2
    a_nn = -27.0 * omega_2 * T**2 * n_3 * rho * inelasticity_2
    a_nt = 9.0 * omega_2 * T**3 * n_3 * rho * inelasticity_2 * c.dlnf_dn
    return a_nn / (4.0 * D * bracket), a_nt / (2.0 * D * bracket)


def snn_leading_coefficient(coeffs: HydroCoefficients) -> float:
    """A_nn = lim_{k->0} k^2 S_nn(k), the coefficient of ``Eq:SnnApp`` [1/length^4].

    A_nn = -27 omega^2 T^2 n^3 rho (1 - alpha^2)^2 / (4 D B), with B the
    bracket common to A_nn and A_nT (``Eq:SnnApp``).
    Independent of Gamma at fixed T_MF-scaled state, as the paper notes.
    The paper's form holds in any dimension D (:attr:`HydroCoefficients.dimensions`):
    the k -> 0 limit of the closed form with D wherever M and C hold it and
    the steady Gamma = m zeta T / 2, zeta = (1 - alpha^2) omega / D
    (``docs/physics/three-dimensions.md``).
    """
    return _leading_coefficients(coeffs)[0]


def snt_leading_coefficient(coeffs: HydroCoefficients) -> float:
    """A_nT = lim_{k->0} k^2 S_nT(k), the coefficient of ``Eq:SnTApp`` [energy/length^2].

    A_nT = 9 omega^2 T^3 n^3 rho (1 - alpha^2)^2 (d ln f / dn) / (2 D B).
    """
    return _leading_coefficients(coeffs)[1]


def snn_leading(k: ArrayLike, coeffs: HydroCoefficients) -> np.ndarray:
    """S_nn(k) ~ A_nn / k^2, ``Eq:SnnApp`` [1/length^2]."""
    return snn_leading_coefficient(coeffs) / np.asarray(k, dtype=float) ** 2


def snt_leading(k: ArrayLike, coeffs: HydroCoefficients) -> np.ndarray:
    """S_nT(k) ~ A_nT / k^2, ``Eq:SnTApp`` [energy]."""
    return snt_leading_coefficient(coeffs) / np.asarray(k, dtype=float) ** 2


def equilibrium_structure_factors(coeffs: HydroCoefficients) -> dict[str, float]:
    """Equilibrium S at temperature T: S_nn = n/g'(n), S_TT = 2T^2/(D n), S_ll = S_tt = T/rho.

    These are also the k -> infinity limits of the driven S(k), where the
    noise terms of C(k) that grow as k^2 dominate.  S_nT = 0.
    """
    c = coeffs
    return {
        "nn": c.n / c.dg_dn,
        "TT": 2.0 * c.temperature**2 / (c.dimensions * c.n),
        "ll": c.temperature / c.rho,
        "tt": c.temperature / c.rho,
        "nT": 0.0,
    }


def transverse_velocity_structure_factor(k: ArrayLike, coeffs: HydroCoefficients) -> np.ndarray:
    """S_perp(k) = T/rho + n Gamma/(rho^2 nu k^2) [velocity^2 length^2] (van Noije et al. 1999)."""
    c = coeffs
    k = np.asarray(k, dtype=float)
    return c.temperature / c.rho + c.n * c.noise / (c.rho**2 * c.nu * k**2)


# --- the pressure-fluctuation integrand ------------------------------------------
# G(k) = g'(n) S_nT(k) + (T g''(n) / 2) S_nn(k) (Eq:PressureExp3) and the constants
# of the force recipe (drivengas.theory.force), in either dimension.


def integrand_weights(coeffs: HydroCoefficients) -> tuple[float, float]:
    """(g', T g'' / 2) of the gas's g(n): G = g' S_nT + (T g'' / 2) S_nn (``Eq:PressureExp3``).

    g' is dimensionless, T g'' / 2 in [energy length^D]; g is Henderson's
    (2D) or Carnahan-Starling's (3D), :attr:`HydroCoefficients.eos`.
    """
    return coeffs.dg_dn, 0.5 * coeffs.temperature * coeffs.d2g_dn2


def pressure_integrand_full(k: ArrayLike, coeffs: HydroCoefficients) -> np.ndarray:
    """G(k) = g' S_nT(k) + (T g'' / 2) S_nn(k) [energy] of the closed-form S(k), in D dimensions.

    The ``full`` reading of :func:`drivengas.theory.force.pressure_integrand`;
    subtract :func:`large_k_integrand` for ``nonequilibrium``.
    """
    snn, snt = closed_form_structure_factors(k, coeffs)
    gp, half_t_gpp = integrand_weights(coeffs)
    return gp * snt + half_t_gpp * snn


def leading_amplitude(
    coeffs: HydroCoefficients, weights: tuple[float, float] | None = None
) -> float:
    """A = g'(n) A_nT + T g''(n) A_nn / 2 [energy / length^2]: G ~ A / k^2 as k -> 0.

    A_nn, A_nT are :func:`snn_leading_coefficient`, :func:`snt_leading_coefficient`.
    Since A_nT / A_nn = -(2T/3) d ln f / dn in any D, the sign of A depends
    on phi alone: in 2D A < 0 (repulsion) below phi = 0.5707 and A > 0
    above, for every alpha; in 3D A < 0 below eta = 2 - sqrt(2) = 0.586,
    beyond the hard-sphere fluid (:func:`drivengas.theory.transition.leading_transition_density`).
    ``weights``: :func:`integrand_weights`, if already computed.
    """
    gp, half_t_gpp = integrand_weights(coeffs) if weights is None else weights
    a_nn, a_nt = _leading_coefficients(coeffs)
    return gp * a_nt + half_t_gpp * a_nn


def large_k_integrand(
    coeffs: HydroCoefficients, weights: tuple[float, float] | None = None
) -> float:
    """G_inf = lim_{k->inf} G(k) = T g''(n) n / (2 g'(n)) [energy] (equilibrium S_nn, S_nT = 0).

    ``weights``: :func:`integrand_weights`, if already computed.
    """
    half_t_gpp = (integrand_weights(coeffs) if weights is None else weights)[1]
    return half_t_gpp * equilibrium_structure_factors(coeffs)["nn"]


def hydrodynamic_cutoff(coeffs: HydroCoefficients) -> float:
    """k_max = 2 pi / max(l*, 2R) [1/length] (paper, after ``Eq:PressureExp3``).

    l* is the Enskog mean free path of the gas: 1 / (2 sqrt(2) n sigma chi)
    in 2D, 1 / (sqrt(2) pi n sigma^2 chi) in 3D; the same number as
    :func:`drivengas.theory.force.k_max` in 2D.
    """
    return 2.0 * np.pi / max(coeffs.mean_free_path, 2.0 * coeffs.R)
