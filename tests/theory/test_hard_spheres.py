"""Enskog theory of hard spheres: equation of state, transport, cooling, and d-generic forms.

Three levels: derivatives against finite differences and the equation of
state against independent references (the virial series of Clisby & McCoy,
Kolafa-Labik-Malijevsky); the d-dimensional formulas at d = 2 against the
two-dimensional module (the guard on their transcription) and at d = 3
against Chapman & Cowling's forms written out here; the mean-field
temperature against an ODE integration of the energy balance.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from drivengas.theory import enskog, hard_spheres, hydro

PHIS = [0.01, 0.1, 0.2, 0.3, 0.4, 0.45, 0.494]
# Central differences with relative step 1e-5: truncation ~1e-10, round-off ~1e-11.
FD = 1e-7
# d-generic formulas at d = 2 against the 2D module: the same numbers up to the
# order of the operations.
ROUND_OFF = 1e-13
# The ODE solver's tolerance and what it reaches.
ODE = 1e-7


def finite_difference(func, phi, R=1.0):
    """d func / dn at volume fraction ``phi``, by central differences in n."""
    n = float(hard_spheres.number_density(phi, R))
    h = 1e-5 * n
    up = float(func(hard_spheres.volume_fraction(n + h, R)))
    down = float(func(hard_spheres.volume_fraction(n - h, R)))
    return (up - down) / (2 * h)


@pytest.mark.parametrize("phi", PHIS)
@pytest.mark.parametrize("R", [1.0, 0.7])
def test_derivatives_are_finite_differences(phi, R):
    g = lambda p: hard_spheres.g_n(p, R)  # noqa: E731
    gp = lambda p: hard_spheres.dg_dn(p)  # noqa: E731
    f = lambda p: hard_spheres.f_n(p, R)  # noqa: E731
    lnf = lambda p: math.log(float(hard_spheres.f_n(p, R)))  # noqa: E731
    assert float(hard_spheres.dg_dn(phi)) == pytest.approx(finite_difference(g, phi, R), rel=FD)
    assert float(hard_spheres.d2g_dn2(phi, R)) == pytest.approx(
        finite_difference(gp, phi, R), rel=FD
    )
    assert float(hard_spheres.df_dn(phi)) == pytest.approx(finite_difference(f, phi, R), rel=FD)
    assert float(hard_spheres.dlnf_dn(phi, R)) == pytest.approx(
        finite_difference(lnf, phi, R), rel=FD
    )
    assert float(hard_spheres.dp_drho(phi, 1.7, 2.0)) == pytest.approx(
        1.7 * float(hard_spheres.dg_dn(phi)) / 2.0, rel=1e-15
    )


@pytest.mark.parametrize("phi", PHIS)
def test_carnahan_starling_forms(phi):
    chi = float(hard_spheres.contact_value(phi))
    Z = float(hard_spheres.compressibility_factor(phi))
    n = phi / (4.0 / 3.0 * math.pi)
    assert float(hard_spheres.number_density(phi)) == pytest.approx(n, rel=1e-15)
    # Z = 1 + B2 n chi with B2 n = 4 phi (the virial theorem of hard spheres)
    assert Z == pytest.approx(1.0 + 4.0 * phi * chi, rel=1e-14)
    assert float(hard_spheres.g_n(phi)) == pytest.approx(n * Z, rel=1e-14)
    assert float(hard_spheres.f_n(phi)) == pytest.approx(n * chi, rel=1e-14)
    assert float(hard_spheres.pressure(phi, 2.5)) == pytest.approx(2.5 * n * Z, rel=1e-14)
    assert float(hard_spheres.collisional_compressibility_factor(phi)) == pytest.approx(Z, 1e-14)
    for alpha in (0.3, 0.8):
        z_alpha = float(hard_spheres.collisional_compressibility_factor(phi, alpha))
        assert z_alpha - 1.0 == pytest.approx((1.0 + alpha) / 2.0 * (Z - 1.0), rel=1e-13)
    assert float(hard_spheres.volume_fraction(n)) == pytest.approx(phi, rel=1e-15)
    assert hard_spheres.packing_fraction is hard_spheres.volume_fraction


def test_exact_fourth_virial_coefficient():
    # Clisby & McCoy (2006), Table 1, D = 3: B4 / B2^3 = 0.2869495...
    assert hard_spheres.VIRIAL_COEFFICIENTS_3D[2][0] == pytest.approx(0.2869495, abs=1e-7)


def test_klm_reproduces_the_exact_virial_coefficients():
    """The series in x = phi/(1-phi), expanded in phi, starts with B2 ... B4 of hard spheres."""
    b = [c for c, _ in hard_spheres.VIRIAL_COEFFICIENTS_3D]
    # phi^(k-1) coefficient of Z is (B_k / B_2^(k-1)) 4^(k-1)
    expected = [1.0] + [b[k] * 4.0 ** (k + 1) for k in range(3)]
    x = np.polynomial.Polynomial([0.0] + [1.0] * 8)  # phi/(1-phi) to phi^8
    z = np.polynomial.Polynomial([0.0])
    for power, coefficient in hard_spheres.KLM_COEFFICIENTS:
        z = z + coefficient * (x**power).truncate(9)
    series = z.coef[:6]
    np.testing.assert_allclose(series[:4], expected, rtol=1e-7)
    # B5 and B6: the fit's own values, within 1e-4 of Clisby & McCoy's
    np.testing.assert_allclose(series[4:6], [b[3] * 4.0**4, b[4] * 4.0**5], rtol=1e-4)


@pytest.mark.parametrize("phi", [0.05, 0.1, 0.2, 0.3, 0.4, 0.45])
def test_klm_agrees_with_the_virial_series(phi):
    z_vir, err = hard_spheres.virial_compressibility_factor(phi)
    z_klm = float(hard_spheres.compressibility_factor_klm(phi))
    assert abs(z_klm - float(z_vir)) <= float(err) + 1e-6 * z_klm
    if phi <= 0.2:
        assert abs(z_klm - float(z_vir)) <= 1e-5 * z_klm


@pytest.mark.parametrize("phi", [0.2, 0.3, 0.4, 0.45])
def test_carnahan_starling_is_a_few_tenths_of_a_percent_low(phi):
    """Kolafa et al. (2004): CS underestimates Z by 0.1-0.3 % in the fluid."""
    z_cs = float(hard_spheres.compressibility_factor(phi))
    z_klm = float(hard_spheres.compressibility_factor_klm(phi))
    assert 1e-3 < (z_klm - z_cs) / z_klm < 3.5e-3


STATES = [(0.05, 1.0, 1.0, 1.0), (0.3, 1.7, 0.8, 2.0), (0.45, 0.4, 1.3, 0.5)]


@pytest.mark.parametrize("phi,T,R,m", STATES)
def test_d_generic_formulas_at_d_2_are_the_2d_modules(phi, T, R, m):
    chi = float(enskog.contact_value(phi))
    d = 2
    pairs = [
        (hard_spheres.collision_frequency_in(phi, chi, T, R, m, d),
         enskog.collision_frequency(phi, T, R, m)),
        (hard_spheres.mean_free_path_in(phi, chi, R, d), enskog.mean_free_path(phi, R)),
        (hard_spheres.gamma_loss_in(R, m, d), enskog.gamma_loss(R, m)),
        (hard_spheres.shear_viscosity_in(phi, chi, T, R, m, d),
         enskog.shear_viscosity(phi, T, R, m)),
        (hard_spheres.bulk_viscosity_in(phi, chi, T, R, m, d),
         enskog.bulk_viscosity(phi, T, R, m)),
        (hard_spheres.thermal_conductivity_in(phi, chi, T, R, m, d),
         enskog.thermal_conductivity(phi, T, R, m)),
        (hard_spheres.longitudinal_viscosity_in(phi, chi, T, R, m, d)
         / (float(enskog.number_density(phi, R)) * m),
         enskog.longitudinal_kinematic_viscosity(phi, T, R, m)),
        (phi / hard_spheres.ball_volume(R, d), enskog.number_density(phi, R)),
    ]  # fmt: skip
    for got, want in pairs:
        assert float(got) == pytest.approx(float(want), rel=ROUND_OFF)
    # the collision-pressure identity of 2D: omega sigma sqrt(m/T) = 4 (Z - 1) / sqrt(pi)
    omega = float(enskog.collision_frequency(phi, T, R, m))
    z = float(enskog.compressibility_factor(phi))
    identity = hard_spheres.collision_frequency_ratio_in(2) * (z - 1.0)
    assert omega * 2 * R * math.sqrt(m / T) == pytest.approx(identity, rel=ROUND_OFF)
    assert identity == pytest.approx(4.0 * (z - 1.0) / math.sqrt(math.pi), rel=1e-15)
    # and the Sonine coefficient of the 2D module is the d-generic one at d = 2
    for driving in ("white_noise", "free_cooling"):
        a = np.array([0.2, 0.6, 0.9, 1.0])
        np.testing.assert_array_equal(
            enskog.sonine_a2(a, driving), enskog.sonine_a2_in(a, driving, 2)
        )


@pytest.mark.parametrize("phi,T,R,m", STATES)
def test_three_dimensional_enskog_is_chapman_cowlings(phi, T, R, m):
    """The classical forms with b rho = B2 n = 4 phi (Chapman & Cowling, ch. 16, first order)."""
    sigma = 2 * R
    n = phi / (4.0 / 3.0 * math.pi * R**3)
    chi = (1 - phi / 2) / (1 - phi) ** 3
    y = 4 * phi * chi  # b rho chi
    eta0 = 5.0 / (16.0 * sigma**2) * math.sqrt(m * T / math.pi)
    kappa0 = 75.0 / (64.0 * sigma**2) * math.sqrt(T / (math.pi * m))
    eta_s = eta0 * 4 * phi * (1 / y + 4 / 5 + 4 / 25 * (1 + 12 / math.pi) * y)
    kappa = kappa0 * 4 * phi * (1 / y + 6 / 5 + 9 / 25 * (1 + 32 / (9 * math.pi)) * y)
    eta_b = 4.0 / 9.0 * n**2 * sigma**4 * chi * math.sqrt(math.pi * m * T)
    omega = 4 * math.sqrt(math.pi) * n * sigma**2 * chi * math.sqrt(T / m)
    rel = 1e-13
    assert float(hard_spheres.shear_viscosity(phi, T, R, m)) == pytest.approx(eta_s, rel=rel)
    assert float(hard_spheres.thermal_conductivity(phi, T, R, m)) == pytest.approx(kappa, rel=rel)
    assert float(hard_spheres.bulk_viscosity(phi, T, R, m)) == pytest.approx(eta_b, rel=rel)
    assert float(hard_spheres.kinematic_viscosity(phi, T, R, m)) == pytest.approx(
        eta_s / (n * m), rel=rel
    )
    assert float(hard_spheres.longitudinal_kinematic_viscosity(phi, T, R, m)) == pytest.approx(
        (4.0 / 3.0 * eta_s + eta_b) / (n * m), rel=rel
    )
    assert float(hard_spheres.dilute_shear_viscosity_in(T, R, m, 3)) == pytest.approx(eta0, rel)
    assert float(hard_spheres.dilute_thermal_conductivity_in(T, R, m, 3)) == pytest.approx(
        kappa0, rel=rel
    )
    assert float(hard_spheres.collision_frequency(phi, T, R, m)) == pytest.approx(omega, rel=rel)
    assert float(hard_spheres.mean_free_time(phi, T, R, m)) == pytest.approx(1 / omega, rel=rel)
    # l* = mean speed sqrt(8T/(pi m)) / omega = 1 / (sqrt(2) pi n sigma^2 chi)
    mfp = 1.0 / (math.sqrt(2.0) * math.pi * n * sigma**2 * chi)
    assert float(hard_spheres.mean_free_path(phi, R)) == pytest.approx(mfp, rel=rel)
    assert math.sqrt(8 * T / (math.pi * m)) / omega == pytest.approx(mfp, rel=rel)
    # omega sigma sqrt(m/T) = 6 (Z - 1) / sqrt(pi), exactly for the Enskog omega and Z
    z = float(hard_spheres.compressibility_factor(phi))
    assert omega * sigma * math.sqrt(m / T) == pytest.approx(
        6.0 * (z - 1.0) / math.sqrt(math.pi), rel=rel
    )
    assert hard_spheres.collision_frequency_ratio() == pytest.approx(6 / math.sqrt(math.pi), 1e-15)


@pytest.mark.parametrize("phi,alpha", [(0.05, 0.9), (0.3, 0.8), (0.45, 0.5)])
def test_energy_balance_and_mean_field_temperature(phi, alpha):
    R, m, noise = 1.3, 0.7, 0.37
    T_mf = float(hard_spheres.t_mf(phi, alpha, noise, R, m))
    omega = float(hard_spheres.collision_frequency(phi, T_mf, R, m))
    zeta = float(hard_spheres.cooling_rate(phi, alpha, T_mf, R, m))
    assert zeta == pytest.approx((1 - alpha**2) * omega / 3, rel=1e-14)
    # kicks raise T at 2 Gamma / m (velocity variance 2 Gamma dt / m^2 per component),
    # collisions lower it at zeta T: the steady state
    assert 2 * noise / m == pytest.approx(zeta * T_mf, rel=1e-13)
    # the paper's energy balance per particle: D Gamma / m = gamma (1 - alpha^2) f T^{3/2}
    loss = hard_spheres.gamma_loss(R, m) * (1 - alpha**2) * float(hard_spheres.f_n(phi, R))
    assert 3 * noise / m == pytest.approx(loss * T_mf**1.5, rel=1e-13)
    # ... which is the mean loss (1 - alpha^2) T per collision, omega / 2 collisions per particle
    assert loss * T_mf**1.5 == pytest.approx((1 - alpha**2) * T_mf * omega / 2, rel=1e-13)
    assert hard_spheres.gamma_loss(R, m) == pytest.approx(8 * math.sqrt(math.pi) * R**2 / m**0.5)
    assert float(hard_spheres.noise_for_temperature(phi, alpha, T_mf, R, m)) == pytest.approx(
        noise, rel=1e-13
    )


@pytest.mark.parametrize("T0", [0.2, 3.0])
def test_temperature_evolution_is_the_ode(T0):
    """dT/dt = 2 Gamma / m - zeta(T) T, integrated by SciPy, against the implicit solution."""
    phi, alpha, noise, R, m = 0.3, 0.8, 0.2, 1.0, 1.5
    T_mf = float(hard_spheres.t_mf(phi, alpha, noise, R, m))

    def rhs(_t, T):
        return [2 * noise / m - float(hard_spheres.cooling_rate(phi, alpha, T[0], R, m)) * T[0]]

    t = np.linspace(0.0, 6.0 * m * T_mf / (2 * noise), 13)
    ode = solve_ivp(rhs, (0, t[-1]), [T0 * T_mf], t_eval=t, rtol=1e-11, atol=1e-14)
    got = hard_spheres.temperature_evolution(t, T0 * T_mf, phi, alpha, noise, R, m)
    np.testing.assert_allclose(got, ode.y[0], rtol=ODE)
    assert got[-1] == pytest.approx(T_mf, rel=0.05)


def test_haff_law_is_the_ode():
    phi, alpha, T0 = 0.2, 0.7, 2.0

    def rhs(_t, T):
        return [-float(hard_spheres.cooling_rate(phi, alpha, T[0])) * T[0]]

    t = np.linspace(0.0, 50.0, 11)
    ode = solve_ivp(rhs, (0, t[-1]), [T0], t_eval=t, rtol=1e-11, atol=1e-14)
    np.testing.assert_allclose(hard_spheres.haff_temperature(t, T0, phi, alpha), ode.y[0], ODE)


def test_sonine_a2_in_three_dimensions():
    a = np.array([0.1, 0.5, 1 / math.sqrt(2), 0.8, 1.0])
    white = 16 * (1 - a) * (1 - 2 * a**2) / (73 + 168 - 72 * a - 105 * a + 30 * (1 - a) * a**2)
    free = 16 * (1 - a) * (1 - 2 * a**2) / (9 + 72 - 17 * a + 30 * (1 - a) * a**2)
    np.testing.assert_allclose(hard_spheres.sonine_a2(a), white, rtol=1e-14, atol=1e-17)
    np.testing.assert_allclose(hard_spheres.sonine_a2(a, "free_cooling"), free, 1e-14, 1e-17)
    # a2 vanishes when elastic and at alpha = 1/sqrt(2), and is negative between
    assert hard_spheres.sonine_a2(1.0) == 0.0
    assert abs(float(hard_spheres.sonine_a2(1 / math.sqrt(2)))) < 1e-16
    assert hard_spheres.sonine_a2(0.8) < 0
    with pytest.raises(ValueError, match="driving"):
        hard_spheres.sonine_a2(0.8, "shaken")


def test_for_dimensions():
    assert enskog.for_dimensions(2) is enskog
    assert enskog.for_dimensions(3) is hard_spheres
    for bad in (1, 4, "3", 2.5):
        with pytest.raises(ValueError, match=rf"dimensions = {bad!r} must be 2 or 3"):
            enskog.for_dimensions(bad)


def test_the_modules_offer_the_same_names():
    two_d_only = {"area_fraction", "VIRIAL_COEFFICIENTS_2D", "for_dimensions", "sonine_a2_in"}
    public = {
        name
        for name, value in vars(enskog).items()
        if not name.startswith("_")
        and getattr(value, "__module__", enskog.__name__) == enskog.__name__
        and (callable(value) or name.isupper())
    }
    assert public - two_d_only <= set(dir(hard_spheres))
    assert hard_spheres.DIMENSION == 3
    assert hard_spheres.MAX_PHI == 0.494


def test_hydro_coefficients_refuse_the_solid():
    with pytest.raises(
        ValueError, match=r"phi_gas = 0\.5 is outside the allowed range \(0, 0\.494\]"
    ):
        hydro.HydroCoefficients.from_state(0.5, 0.8, dimensions=3)
    with pytest.raises(ValueError, match="dimensions = 4 must be 2 or 3"):
        hydro.HydroCoefficients.from_state(0.3, 0.8, dimensions=4)
    # the same phi is a dense 2D fluid
    assert hydro.HydroCoefficients.from_state(0.5, 0.8).dimensions == 2
