"""Linear fluctuating hydrodynamics in three dimensions, the pressure integrand and the transition.

Against the plain reference ``naive_3d.py`` (five Cartesian fields, a wave
vector in a generic direction, SciPy's Lyapunov solver), the exact limits
(equilibrium, k -> 0 leading terms, k -> infinity, transverse modes), and
the two-dimensional results, which ``dimensions=2`` leaves to the bit.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from drivengas.geometry import Box
from drivengas.theory import enskog, force, hard_spheres, hydro, transition
from drivengas.theory._kernels import structure as ks
from tests.theory import naive_3d

# SciPy's Schur-based Lyapunov solver against the Kronecker solve (as in 2D).
SOLVER = 1e-8
CLOSED_FORM = 1e-10
EQUILIBRIUM = 1e-10
# k^2 S(k) at k = 1e-4 / max(l*, R) and 2k, Richardson-extrapolated (as in 2D).
SMALL_K = 1e-4
LEADING = 1e-6
LARGE_K = 1e3
LARGE_K_TOL = 1e-6

STATES = [(0.02, 0.9), (0.1, 0.8), (0.3, 0.6), (0.45, 0.95), (0.494, 0.3)]
K_GRID = np.geomspace(1e-3, 30.0, 13)
DIRECTIONS = [(0.3, -0.5, 0.81), (0.0, 0.0, 1.0), (1.0, 1.0, 1.0)]


def coeffs(phi, alpha, **kw):
    return hydro.HydroCoefficients.from_state(phi, alpha, dimensions=3, **kw)


def unit(direction):
    u = np.asarray(direction, dtype=float)
    return u / np.linalg.norm(u)


@pytest.mark.parametrize("phi,alpha", STATES)
def test_coefficients_are_the_hard_sphere_enskog_ones(phi, alpha):
    T, R, m = 1.4, 1.0, 1.0
    c = coeffs(phi, alpha, temperature=T)
    assert c.dimensions == 3 and c.eos is hard_spheres
    assert c.n == pytest.approx(phi / (4.0 / 3.0 * math.pi), rel=1e-15)
    assert c.pressure == float(hard_spheres.pressure(phi, T, R))
    assert c.omega == float(hard_spheres.collision_frequency(phi, T, R, m))
    assert c.nu_l == float(hard_spheres.longitudinal_kinematic_viscosity(phi, T, R, m))
    assert c.kappa == float(hard_spheres.thermal_conductivity(phi, T, R, m))
    # the default noise makes T the mean-field temperature: Gamma = m zeta T / 2
    zeta = (1 - alpha**2) * c.omega / 3
    assert c.noise == pytest.approx(m * zeta * T / 2, rel=1e-13)
    assert hydro.state_vector(c)[ks.DIMENSIONS] == 3.0


@pytest.mark.parametrize("phi,alpha", STATES)
@pytest.mark.parametrize("direction", DIRECTIONS)
def test_four_by_four_system_is_the_five_field_one(phi, alpha, direction):
    """(n, T, v_l, v_t) hold S of the five Cartesian fields; the two transverse modes are equal."""
    c = coeffs(phi, alpha)
    S = hydro.structure_factors(K_GRID, c)
    for i, k in enumerate(K_GRID):
        ref = naive_3d.mode_structure_factors(k * unit(direction), c)
        scale = np.max(np.abs(ref))
        np.testing.assert_allclose(S[i], ref[:4, :4], rtol=0, atol=SOLVER * scale)
        assert ref[4, 4].real == pytest.approx(S[i, 3, 3].real, rel=SOLVER)
        # the second transverse mode is uncorrelated with every other field
        assert np.max(np.abs(ref[4, :4])) <= SOLVER * scale
        assert np.max(np.abs(ref[:4, 4])) <= SOLVER * scale


@pytest.mark.parametrize("phi,alpha", STATES)
def test_matrices_have_d_3_where_d_appears(phi, alpha):
    c = coeffs(phi, alpha, temperature=1.7, noise=0.4)
    k = np.array([0.05, 1.3])
    M, C = hydro.m_matrix(k, c), hydro.c_matrix(k, c)
    for i, kk in enumerate(k):
        Mc, Cc = naive_3d.cartesian_matrices([kk, 0.0, 0.0], c)
        keep = [0, 1, 2, 3]  # n, T, v_x = v_l, v_y = v_t
        np.testing.assert_allclose(M[i], Mc[np.ix_(keep, keep)], rtol=1e-14, atol=0)
        np.testing.assert_allclose(C[i], Cc[np.ix_(keep, keep)], rtol=1e-14, atol=0)


@pytest.mark.parametrize("phi", [0.05, 0.3, 0.494])
def test_equilibrium_limit(phi):
    """alpha = 1, Gamma = 0: S_nn = n/g', S_TT = 2T^2/(3n), S_ll = S_tt = T/rho, S_nT = 0."""
    T = 1.9
    c = coeffs(phi, 1.0, temperature=T, noise=0.0)
    n = phi / (4.0 / 3.0 * math.pi)
    gp = (1 + 4 * phi + 4 * phi**2 - 4 * phi**3 + phi**4) / (1 - phi) ** 4
    want = {"nn": n / gp, "TT": 2 * T**2 / (3 * n), "ll": T / n, "tt": T / n, "nT": 0.0}
    eq = hydro.equilibrium_structure_factors(c)
    for key, value in want.items():
        assert eq[key] == pytest.approx(value, rel=EQUILIBRIUM, abs=0)
    k = np.array([1e-3, 0.1, 1.0, 30.0])
    for kk in k:
        ref = naive_3d.mode_structure_factors(kk * unit((1, 2, 2)), c)
        diag = [want["nn"], want["TT"], want["ll"], want["tt"], want["tt"]]
        np.testing.assert_allclose(np.diag(ref).real, diag, rtol=SOLVER)
        off = ref - np.diag(np.diag(ref))
        assert np.max(np.abs(off)) <= SOLVER * np.max(np.abs(ref))
    S = hydro.structure_factors(k, c)
    np.testing.assert_allclose(np.diagonal(S, axis1=1, axis2=2).real, [diag[:4]] * k.size,
                               rtol=EQUILIBRIUM)  # fmt: skip
    snn, snt = hydro.closed_form_structure_factors(k, c)
    np.testing.assert_allclose(snn, want["nn"], rtol=EQUILIBRIUM)
    np.testing.assert_allclose(snt, 0.0, atol=EQUILIBRIUM * T)


@pytest.mark.parametrize("phi,alpha", STATES)
def test_closed_forms_equal_lyapunov(phi, alpha):
    c = coeffs(phi, alpha)
    S = hydro.structure_factors(K_GRID, c)
    snn, snt = hydro.closed_form_structure_factors(K_GRID, c)
    np.testing.assert_allclose(snn, S[:, 0, 0].real, rtol=CLOSED_FORM)
    bound = np.sqrt(S[:, 0, 0].real * S[:, 1, 1].real)
    assert np.all(np.abs(snt - S[:, 0, 1].real) <= CLOSED_FORM * bound)


@pytest.mark.parametrize("phi,alpha", STATES)
def test_small_k_limit_is_the_leading_term(phi, alpha):
    """k^2 S_nn -> A_nn, k^2 S_nT -> A_nT: the paper's 1/k^2 forms with D = 3."""
    c = coeffs(phi, alpha)
    k = SMALL_K / max(float(hard_spheres.mean_free_path(phi)), c.R)
    lim = naive_3d.small_k_limit(c, (0.3, -0.5, 0.81), k)
    a_nn, a_nt = hydro.snn_leading_coefficient(c), hydro.snt_leading_coefficient(c)
    assert a_nn > 0
    assert lim[0, 0].real == pytest.approx(a_nn, rel=LEADING)
    assert lim[0, 1].real == pytest.approx(a_nt, rel=LEADING)
    # S_nT / S_nn -> -(2T/3) d ln f / dn, the temperature slaved to the density
    assert a_nt / a_nn == pytest.approx(-2 * c.temperature / 3 * c.dlnf_dn, rel=1e-12)
    # the transverse modes: S_tt = T/rho + n Gamma / (rho^2 nu k^2), k^2 S_tt -> n Gamma/(rho^2 nu)
    a_tt = c.n * c.noise / (c.rho**2 * c.nu)
    assert lim[3, 3].real == pytest.approx(a_tt, rel=LEADING)
    assert lim[4, 4].real == pytest.approx(a_tt, rel=LEADING)


@pytest.mark.parametrize("phi,alpha", STATES)
def test_transverse_and_large_k(phi, alpha):
    c = coeffs(phi, alpha)
    S = hydro.structure_factors(K_GRID, c)
    np.testing.assert_allclose(
        S[:, 3, 3].real, hydro.transverse_velocity_structure_factor(K_GRID, c), rtol=CLOSED_FORM
    )
    eq = hydro.equilibrium_structure_factors(c)
    big = hydro.structure_factors(np.array([LARGE_K]), c)[0]
    for i, key in enumerate(("nn", "TT", "ll", "tt")):
        assert big[i, i].real == pytest.approx(eq[key], rel=LARGE_K_TOL)


def test_two_dimensional_results_are_unchanged():
    """dimensions=2 is the default; the d-generic constants are force.py's to the bit in 2D."""
    for phi, alpha in [(0.05, 0.9), (0.236, 0.8), (0.7, 0.3)]:
        c = hydro.HydroCoefficients.from_state(phi, alpha)
        assert c.dimensions == 2 and c.eos is enskog
        assert c == hydro.HydroCoefficients.from_state(phi, alpha, dimensions=2)
        assert hydro.state_vector(c)[ks.DIMENSIONS] == 2.0
        assert hydro.integrand_weights(c) == force.integrand_weights(c)
        assert hydro.leading_amplitude(c) == force.leading_amplitude(c)
        assert hydro.large_k_integrand(c) == force.large_k_integrand(c)
        assert hydro.hydrodynamic_cutoff(c) == force.k_max(phi)
        np.testing.assert_array_equal(
            hydro.pressure_integrand_full(K_GRID, c), force.pressure_integrand(K_GRID, c, "full")
        )


# --- the pressure-fluctuation integrand ----------------------------------------------


def weights_by_differences(phi, T, R=1.0):
    """(g', T g''/2) from finite differences of g(n) = n Z_CS(n), written out here."""
    v = 4.0 / 3.0 * math.pi * R**3

    def g(n):
        e = n * v
        return n * (1 + e + e * e - e**3) / (1 - e) ** 3

    n, h, h2 = phi / v, 1e-5 * phi / v, 1e-4 * phi / v
    gp = (g(n + h) - g(n - h)) / (2 * h)
    gpp = (g(n + h2) - 2 * g(n) + g(n - h2)) / h2**2
    return gp, 0.5 * T * gpp


@pytest.mark.parametrize("phi,alpha", STATES)
def test_pressure_integrand_from_the_five_field_reference(phi, alpha):
    T = 1.0
    c = coeffs(phi, alpha, temperature=T)
    gp, half = weights_by_differences(phi, T)
    got_gp, got_half = hydro.integrand_weights(c)
    assert got_gp == pytest.approx(gp, rel=1e-8)
    assert got_half == pytest.approx(half, rel=1e-6)
    G = hydro.pressure_integrand_full(K_GRID, c)
    ref = np.array(
        [
            got_gp * S[0, 1].real + got_half * S[0, 0].real
            for S in (naive_3d.mode_structure_factors(k * unit((1, -2, 0.5)), c) for k in K_GRID)
        ]
    )
    np.testing.assert_allclose(G, ref, rtol=0, atol=SOLVER * np.max(np.abs(ref)))
    # G ~ A / k^2 at small k, G -> G_inf at large k
    k = SMALL_K / max(float(hard_spheres.mean_free_path(phi)), c.R)
    lim = naive_3d.small_k_limit(c, (1, -2, 0.5), k)
    A = got_gp * lim[0, 1].real + got_half * lim[0, 0].real
    assert hydro.leading_amplitude(c) == pytest.approx(A, rel=LEADING)
    g_inf = float(hydro.pressure_integrand_full(np.array([LARGE_K]), c)[0])
    assert hydro.large_k_integrand(c) == pytest.approx(g_inf, rel=LARGE_K_TOL)
    n = c.n
    assert hydro.large_k_integrand(c) == pytest.approx(got_half * n / got_gp, rel=1e-14)


@pytest.mark.parametrize("phi", [0.001, 0.01, 0.05, 0.3, 0.494])
def test_hydrodynamic_cutoff(phi):
    R = 1.0
    c = coeffs(phi, 0.8)
    n = phi / (4.0 / 3.0 * math.pi * R**3)
    chi = (1 - phi / 2) / (1 - phi) ** 3
    mean_free_path = 1.0 / (math.sqrt(2.0) * math.pi * n * (2 * R) ** 2 * chi)
    want = 2 * math.pi / max(mean_free_path, 2 * R)
    assert hydro.hydrodynamic_cutoff(c) == pytest.approx(want, rel=1e-14)
    if phi >= 0.3:
        assert hydro.hydrodynamic_cutoff(c) == pytest.approx(math.pi / R)  # l* < 2R


def test_compiled_integrand_serves_both_dimensions():
    """integrand_grid reads D from the state: its G is hydro's, in 3D as in 2D."""
    q = np.geomspace(0.01, 3.0, 7)
    ky = np.geomspace(0.02, 3.0, 5)
    k = np.sqrt(q[:, None] ** 2 + ky[None, :] ** 2)
    for dims in (2, 3):
        c = hydro.HydroCoefficients.from_state(0.3, 0.7, dimensions=dims)
        gp, half = hydro.integrand_weights(c)
        out = np.empty((q.size, ky.size))
        ks.integrand_grid(q, ky, hydro.state_vector(c), gp, half, 0.0, out)
        np.testing.assert_allclose(out, hydro.pressure_integrand_full(k, c), rtol=1e-14, atol=0)
    G2 = hydro.pressure_integrand_full(k, hydro.HydroCoefficients.from_state(0.3, 0.7))
    assert np.max(np.abs(out - G2)) > 1e-3 * np.max(np.abs(G2))  # D changes the result


# --- the transition --------------------------------------------------------------------


def test_leading_transition_density_in_3d():
    """The root of g''/2 - (2/3) g' dlnf/dn with Carnahan-Starling is eta = 2 - sqrt(2)."""
    eta_c = transition.leading_transition_density(dimensions=3)
    assert eta_c == pytest.approx(2.0 - math.sqrt(2.0), abs=1e-12)
    # the polynomial of the condition, written out: its root in (0, 1)
    roots = np.roots(np.polymul([1, -4, 2], [1, -2, 3, -1, -1]))
    real = sorted(r.real for r in roots if abs(r.imag) < 1e-12 and 0 < r.real < 1)
    assert real == pytest.approx([eta_c], abs=1e-12)
    assert transition.beyond_fluid_range(eta_c, dimensions=3)
    assert not transition.beyond_fluid_range(0.49, dimensions=3)
    assert transition.beyond_fluid_range(0.5, dimensions=3)
    assert not transition.beyond_fluid_range(0.5)  # a 2D fluid
    # so A < 0 (repulsion in the leading reading) in the whole hard-sphere fluid
    for phi in np.linspace(0.01, hard_spheres.MAX_PHI, 12):
        assert hydro.leading_amplitude(coeffs(float(phi), 0.8)) < 0
    assert transition.leading_transition_density() == pytest.approx(0.5707424, abs=1e-7)


def test_leading_reading_between_spheres_keeps_its_sign():
    roots = transition.transition_densities(0.8, 30.0, "leading", dimensions=3)
    assert roots == []
    box = Box.cube(force.REFERENCE_BOX)
    pair = transition.reference_pair(30.0, box)
    assert [body.shape for body in pair] == ["sphere", "sphere"]
    assert transition.force_along_pair(0.3, 0.8, pair, box, "leading") > 0


def test_transition_refuses_mismatched_input():
    with pytest.raises(ValueError, match="dimensions = 4 must be 2 or 3"):
        transition.transition_densities(0.8, 30.0, "leading", dimensions=4)
    with pytest.raises(ValueError, match="dimensions = 3"):
        transition.transition_densities(0.8, 30.0, "leading", box=Box.square(200.0), dimensions=3)
    np.testing.assert_array_equal(transition.phi_scan(2), transition.PHI_SCAN)
    scan = transition.phi_scan(3)
    assert scan[0] == 0.01 and scan[-1] == hard_spheres.MAX_PHI
    assert np.all(np.diff(scan) > 0) and np.max(np.diff(scan)) <= 0.031
