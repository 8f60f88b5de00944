"""Enskog quantities and mean-field cooling (docs/physics/hydrodynamics.md, sections 1-3)."""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from drivengas.theory import enskog

# Closed forms that are algebraically identical: only round-off separates them.
EXACT = 1e-12
# Central differences with relative step h = 1e-5 in n: truncation ~ (h phi / (1 - phi))^2
# times O(10) ~ 1e-9 at phi = 0.7, round-off ~ eps / h ~ 1e-11.
FINITE_DIFFERENCE = 1e-8
FD_STEP = 1e-5
# solve_ivp with rtol = 1e-11 against the inverted implicit solution.
ODE = 1e-8
# "Large" scaled time: |T~ - 1| decays as exp(-3 tau / 2) near the fixed point.
LARGE_TAU = 40.0

PHIS = [0.01, 0.1, 0.236, 0.4, 0.55, 0.7]
phi_st = st.floats(0.005, 0.74)
hyp = settings(max_examples=40, deadline=None)


@pytest.mark.parametrize("phi", PHIS)
def test_contact_value_and_compressibility(phi):
    chi = (1 - 7 * phi / 16) / (1 - phi) ** 2
    assert enskog.contact_value(phi) == pytest.approx(chi, rel=EXACT)
    Z = (1 + phi**2 / 8) / (1 - phi) ** 2
    assert enskog.compressibility_factor(phi) == pytest.approx(Z, rel=EXACT)
    # Z = 1 + 2 phi chi exactly (Henderson; docs/physics/hydrodynamics.md, section 1)
    assert Z == pytest.approx(1 + 2 * phi * chi, rel=EXACT)


@hyp
@given(phi=phi_st, R=st.floats(0.3, 3.0))
def test_g_is_n_plus_2_phi_f(phi, R):
    n = phi / (np.pi * R**2)
    assert enskog.number_density(phi, R) == pytest.approx(n, rel=EXACT)
    assert enskog.area_fraction(n, R) == pytest.approx(phi, rel=EXACT)
    g = enskog.g_n(phi, R)
    assert g == pytest.approx(n + 2 * phi * enskog.f_n(phi, R), rel=EXACT)
    assert enskog.pressure(phi, 2.5, R) == pytest.approx(2.5 * g, rel=EXACT)


def _derivative(fun, phi, R=1.0):
    """Central difference in n of fun(phi(n))."""
    n = phi / (np.pi * R**2)
    h = FD_STEP * n
    up, down = np.pi * R**2 * (n + h), np.pi * R**2 * (n - h)
    return (fun(up) - fun(down)) / (2 * h)


@pytest.mark.parametrize("phi", PHIS)
@pytest.mark.parametrize("R", [1.0, 1.7])
def test_analytic_derivatives_match_finite_differences(phi, R):
    gp = _derivative(lambda p: enskog.g_n(p, R), phi, R)
    assert enskog.dg_dn(phi) == pytest.approx(gp, rel=FINITE_DIFFERENCE)
    gpp = _derivative(lambda p: enskog.dg_dn(p), phi, R)
    assert enskog.d2g_dn2(phi, R) == pytest.approx(gpp, rel=FINITE_DIFFERENCE)
    fp = _derivative(lambda p: enskog.f_n(p, R), phi, R)
    assert enskog.df_dn(phi) == pytest.approx(fp, rel=FINITE_DIFFERENCE)
    assert enskog.dlnf_dn(phi, R) == pytest.approx(fp / enskog.f_n(phi, R), rel=FINITE_DIFFERENCE)


@hyp
@given(phi=phi_st, T=st.floats(0.01, 100.0), m=st.floats(0.2, 5.0))
def test_dp_drho(phi, T, m):
    assert enskog.dp_drho(phi, T, m) == pytest.approx(T * enskog.dg_dn(phi) / m, rel=EXACT)


@hyp
@given(phi=phi_st, T=st.floats(0.01, 100.0), R=st.floats(0.3, 3.0), m=st.floats(0.2, 5.0))
def test_collision_frequency_and_mean_free_path(phi, T, R, m):
    omega = enskog.collision_frequency(phi, T, R, m)
    n, sigma, chi = phi / (np.pi * R**2), 2 * R, enskog.contact_value(phi)
    assert omega == pytest.approx(2 * np.sqrt(np.pi) * n * sigma * chi * np.sqrt(T / m), rel=EXACT)
    # mean free path = mean speed sqrt(pi T / 2m) / omega, independent of T
    assert enskog.mean_free_path(phi, R) == pytest.approx(
        np.sqrt(np.pi * T / (2 * m)) / omega, rel=EXACT
    )
    assert enskog.mean_free_time(phi, T, R, m) == pytest.approx(1 / omega, rel=EXACT)
    # exact hard-disk identity omega sigma sqrt(m/T) = 4 (Z - 1) / sqrt(pi)
    # (docs/physics/hydrodynamics.md, section 2)
    Z = enskog.compressibility_factor(phi)
    assert omega * sigma * np.sqrt(m / T) == pytest.approx(4 * (Z - 1) / np.sqrt(np.pi), rel=EXACT)


@pytest.mark.parametrize("phi", PHIS)
def test_transport_coefficients(phi):
    T, R, m = 1.3, 1.0, 1.0
    chi, sigma = enskog.contact_value(phi), 2 * R
    eta0 = np.sqrt(m * T / np.pi) / (2 * sigma)
    eta_s = eta0 * (1 / chi + 2 * phi + (1 + 8 / np.pi) * phi**2 * chi)
    eta_b = eta0 * 16 / np.pi * phi**2 * chi
    kappa = 4 * eta0 / m * (1 / chi + 3 * phi + (9 / 4 + 4 / np.pi) * phi**2 * chi)
    rho = phi / np.pi * m
    assert enskog.shear_viscosity(phi, T) == pytest.approx(eta_s, rel=EXACT)
    assert enskog.bulk_viscosity(phi, T) == pytest.approx(eta_b, rel=EXACT)
    assert enskog.thermal_conductivity(phi, T) == pytest.approx(kappa, rel=EXACT)
    assert enskog.kinematic_viscosity(phi, T) == pytest.approx(eta_s / rho, rel=EXACT)
    assert enskog.longitudinal_kinematic_viscosity(phi, T) == pytest.approx(
        (eta_s + eta_b) / rho, rel=EXACT
    )


@hyp
@given(
    phi=phi_st,
    alpha=st.floats(0.05, 0.999),
    noise=st.floats(1e-4, 1e3),
    R=st.floats(0.5, 2.0),
    m=st.floats(0.5, 2.0),
)
def test_t_mf_and_noise_are_inverse(phi, alpha, noise, R, m):
    T = enskog.t_mf(phi, alpha, noise, R, m)
    assert enskog.noise_for_temperature(phi, alpha, T, R, m) == pytest.approx(noise, rel=1e-10)
    # steady state: kicks 2 Gamma / m = collisions zeta T (docs/physics/corrections.md, 4)
    zeta = enskog.cooling_rate(phi, alpha, T, R, m)
    assert noise == pytest.approx(m * zeta * T / 2, rel=1e-10)
    # Eq:EnergyLoss with gamma = 2 sqrt(pi) R / sqrt(m) is zeta T
    loss = enskog.gamma_loss(R, m) * (1 - alpha**2) * enskog.f_n(phi, R) * T**1.5
    assert loss == pytest.approx(zeta * T, rel=1e-10)
    assert loss == pytest.approx(2 * noise / m, rel=1e-10)


def _scaled_ode(T0, taus):
    sol = solve_ivp(
        lambda t, y: 1 - np.abs(y) ** 1.5,
        (0, taus[-1]),
        [T0],
        t_eval=taus,
        rtol=1e-11,
        atol=1e-13,
        method="DOP853",
    )
    return sol.y[0]


@pytest.mark.parametrize("T0", [0.0, 0.3, 1.0, 2.5, 9.0])
def test_scaled_temperature_evolution_matches_ode(T0):
    taus = np.array([0.0, 0.01, 0.1, 0.5, 1.0, 2.0, 4.0, 8.0])
    got = enskog.scaled_temperature_evolution(taus, T0)
    np.testing.assert_allclose(got, _scaled_ode(T0, taus), rtol=ODE, atol=ODE)
    late = enskog.scaled_temperature_evolution(np.array([LARGE_TAU, 1e3]), T0)
    np.testing.assert_allclose(late, 1.0, atol=1e-12)
    assert got.shape == taus.shape


def test_scaled_temperature_evolution_is_monotone_towards_one():
    taus = np.linspace(0, 6, 61)
    up = enskog.scaled_temperature_evolution(taus, 0.2)
    down = enskog.scaled_temperature_evolution(taus, 4.0)
    assert np.all(np.diff(up) > 0) and np.all(up < 1)
    assert np.all(np.diff(down) < 0) and np.all(down > 1)


def test_temperature_evolution_matches_dimensional_ode():
    phi, alpha, noise, R, m, T0 = 0.3, 0.8, 0.37, 1.2, 0.8, 0.05
    gamma = enskog.gamma_loss(R, m)
    f = float(enskog.f_n(phi, R))

    def rhs(t, y):  # Eq:Tintegration's dT/dt = D Gamma / m - gamma (1 - alpha^2) f T^1.5
        return 2 * noise / m - gamma * (1 - alpha**2) * f * abs(y) ** 1.5

    ts = np.array([0.0, 0.1, 0.5, 1.0, 3.0, 10.0])
    sol = solve_ivp(rhs, (0, ts[-1]), [T0], t_eval=ts, rtol=1e-11, atol=1e-14, method="DOP853")
    got = enskog.temperature_evolution(ts, T0, phi, alpha, noise, R, m)
    np.testing.assert_allclose(got, sol.y[0], rtol=ODE)


def test_haff_law_matches_ode():
    phi, alpha, T0 = 0.2, 0.7, 2.0
    ts = np.array([0.0, 0.5, 2.0, 10.0, 50.0])
    sol = solve_ivp(
        lambda t, y: -enskog.cooling_rate(phi, alpha, abs(y)) * y,
        (0, ts[-1]),
        [T0],
        t_eval=ts,
        rtol=1e-11,
        atol=1e-14,
        method="DOP853",
    )
    np.testing.assert_allclose(enskog.haff_temperature(ts, T0, phi, alpha), sol.y[0], rtol=ODE)


@pytest.mark.parametrize("driving", ["white_noise", "free_cooling"])
def test_sonine_a2_exact_zeros(driving):
    assert enskog.sonine_a2(1.0, driving) == 0.0
    assert enskog.sonine_a2(1 / np.sqrt(2), driving) == pytest.approx(0.0, abs=1e-15)
    # a2 < 0 between 1/sqrt(2) and 1, > 0 below (van Noije & Ernst 1998)
    assert enskog.sonine_a2(0.9, driving) < 0 < enskog.sonine_a2(0.5, driving)


def test_sonine_a2_by_hand_at_alpha_four_fifths():
    """Van Noije & Ernst's a2 (Granular Matter 1, 57 (1998)), d = 2, alpha = 4/5.

    numerator 16 (1 - a)(1 - 2 a^2) = 16 (1/5)(-7/25) = -112/125;
    white noise: 73 + 112 - 48 a - 105 a + 30 (1 - a) a^2 = 1661/25, a2 = -112/8305;
    free cooling: 9 + 48 + (16 - 41) a + 30 (1 - a) a^2 = 1021/25, a2 = -112/5105.
    """
    a = Fraction(4, 5)
    num = 16 * (1 - a) * (1 - 2 * a**2)
    assert num == Fraction(-112, 125)
    white = num / (73 + 56 * 2 - 24 * 2 * a - 105 * a + 30 * (1 - a) * a**2)
    cool = num / (9 + 24 * 2 + (8 * 2 - 41) * a + 30 * (1 - a) * a**2)
    assert white == Fraction(-112, 8305) and cool == Fraction(-112, 5105)
    assert enskog.sonine_a2(0.8, "white_noise") == pytest.approx(float(white), rel=EXACT)
    assert enskog.sonine_a2(0.8, "free_cooling") == pytest.approx(float(cool), rel=EXACT)
    assert enskog.sonine_a2(0.8) == pytest.approx(-0.0134858, rel=1e-5)


def test_bad_inputs_raise():
    with pytest.raises(ValueError, match="tau"):
        enskog.scaled_temperature_evolution([-1.0, 1.0], 0.5)
    with pytest.raises(ValueError, match="-0.5"):
        enskog.scaled_temperature_evolution([1.0], -0.5)
    with pytest.raises(ValueError, match="'shaken'"):
        enskog.sonine_a2(0.8, "shaken")


def _paper_G(T):
    """Left side of Eq:Tevolution, written from the paper, in T~ = T / T_MF."""
    s = np.sqrt(T)
    return np.log((1 + s + T) / (1 - 2 * s + T)) - 2 * np.sqrt(3) * np.arctan(
        (2 * s + 1) / np.sqrt(3)
    )


@hyp
@given(T0=st.floats(0.0, 20.0), tau=st.floats(1e-3, 3.0))
def test_scaled_evolution_satisfies_the_papers_implicit_solution(T0, tau):
    """Eq:Tevolution: G(T~(t)) = 3 D Gamma t / (m T_MF) - A, i.e. G(T~(tau)) - G(T0) = 3 tau."""
    from hypothesis import assume

    assume(abs(T0 - 1.0) > 1e-3)
    T = float(enskog.scaled_temperature_evolution(np.array([tau]), T0)[0])
    assume(abs(T - 1.0) > 1e-6)  # G diverges at T~ = 1: keep away from the round-off there
    assert _paper_G(T) - _paper_G(T0) == pytest.approx(3 * tau, rel=1e-7)


def test_virial_series_against_exact_coefficients_and_liu_fit():
    # B3/B2^2 and B4/B2^3 as Clisby & McCoy (2006) Table 1 lists them
    assert enskog.VIRIAL_COEFFICIENTS_2D[1][0] == pytest.approx(0.782004, abs=1e-6)
    assert enskog.VIRIAL_COEFFICIENTS_2D[2][0] == pytest.approx(0.53223180, abs=1e-8)
    # an independent reference, Liu's (2020) fit to MD (stated accurate to ~1e-3)
    for phi in (0.05, 0.1, 0.2, 0.3):
        z, err = enskog.virial_compressibility_factor(phi)
        liu = (1 + phi**2 / 8 + phi**3 / 18 - 4 * phi**4 / 21) / (1 - phi) ** 2
        assert abs(z - liu) < 1e-3 + err
    # second order: 1 + 2 phi + 4 (B3/B2^2) phi^2; Henderson has 3.125 for 3.128
    phi = 1e-5
    z, _ = enskog.virial_compressibility_factor(phi)
    assert (z - 1 - 2 * phi) / phi**2 == pytest.approx(3.128018, rel=1e-4)
    # the truncation estimate: negligible at phi = 0.3, useless near convergence
    assert enskog.virial_compressibility_factor(0.3)[1] < 2e-4
    assert enskog.virial_compressibility_factor(0.5)[1] > 1e-2
    assert np.isinf(enskog.virial_compressibility_factor(0.95)[1])
