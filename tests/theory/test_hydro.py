"""Linear fluctuating hydrodynamics: M(k), C(k) and the structure factors S(k).

Three levels: the batched Kronecker solve against SciPy's Lyapunov solver on
a hand-built M, C (``naive.py``); exact limits (equilibrium, k -> 0 leading
terms of ``Eq:SnnApp``/``Eq:SnTApp``, k -> infinity, transverse mode); and
the paper's closed forms ``Eq:SnnFull``/``Eq:SnTFull``.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drivengas.theory import enskog, hydro
from tests.theory import naive

# Two direct solvers of the same system: SciPy's Bartels-Stewart (Schur)
# Lyapunov solver loses more digits than the 16 x 16 Kronecker solve (measured:
# 2e-9 relative at phi = 0.016, alpha = 0.5, k = 2, where Kronecker and the
# closed form agree to 1e-16); 1e-8 relative to max|S| covers k in [1e-3, 30].
SOLVER = 1e-8
# The Kronecker solve against the closed form: both are direct formulas.
CLOSED_FORM = 1e-10
# ... whose round-off grows like eps (k l*)^2 beyond the hydrodynamic range
CONDITIONING = 1e-14
# Equilibrium identities hold to round-off of the solve.
EQUILIBRIUM = 1e-10
# k^2 S(k) - A = O(k^2) near k = 0, on the scale of the mean free path l*:
# take k = 1e-4 / max(l*, R) and Richardson-extrapolate k and 2k, which removes
# the k^2 term (measured residual < 1e-8; without it up to 4e-6 at phi = 0.3).
# Smaller k is limited by the Lyapunov solver's round-off (~1e-6 at k = 1e-5).
SMALL_K = 1e-4
LEADING = 1e-6
# Large-k corrections fall as 1/k^2 (measured 4.5e-6 at k = 100): at k = 1e3, ~5e-8.
LARGE_K = 1e3
LARGE_K_TOL = 1e-6

STATES = [(0.05, 0.9), (0.236, 0.8), (0.4, 0.6), (0.6, 0.95), (0.7, 0.3)]
K_GRID = np.geomspace(1e-3, 30.0, 25)
hyp = settings(max_examples=25, deadline=None)


def coeffs(phi, alpha, **kw):
    return hydro.HydroCoefficients.from_state(phi, alpha, **kw)


def k2_limit(c, m22="corrected"):
    """lim k->0 of k^2 S(k), naive Lyapunov at k and 2k, Richardson-extrapolated."""
    k = SMALL_K / max(float(enskog.mean_free_path(c.phi, c.R)), c.R)
    s1 = k**2 * naive.lyapunov_structure_factors(k, c, m22)[0]
    s2 = (2 * k) ** 2 * naive.lyapunov_structure_factors(2 * k, c, m22)[0]
    return (4 * s1 - s2) / 3


def test_matrices_are_the_papers():
    c = coeffs(0.3, 0.8, temperature=1.7, noise=0.4)
    k = np.array([0.03, 0.7, 4.0])
    M, C = hydro.m_matrix(k, c), hydro.c_matrix(k, c)
    assert M.shape == C.shape == (3, 4, 4)
    for i, kk in enumerate(k):
        Mn, Cn = naive.hydro_matrices(float(kk), c)
        np.testing.assert_allclose(M[i], Mn, rtol=1e-14, atol=0)
        np.testing.assert_allclose(C[i], Cn, rtol=1e-14, atol=0)


@pytest.mark.parametrize("phi,alpha", STATES)
def test_structure_factors_match_scipy_lyapunov(phi, alpha):
    c = coeffs(phi, alpha)
    S = hydro.structure_factors(K_GRID, c)
    ref = naive.lyapunov_structure_factors(K_GRID, c)
    assert S.shape == (K_GRID.size, 4, 4)
    for i in range(K_GRID.size):
        scale = np.max(np.abs(ref[i]))
        np.testing.assert_allclose(S[i], ref[i], rtol=0, atol=SOLVER * scale)
        # S is Hermitian (it is <delta a delta b^*>)
        np.testing.assert_allclose(S[i], S[i].conj().T, rtol=0, atol=SOLVER * scale)
    # the steady equation itself: M S + S M^H = C
    M, C = hydro.m_matrix(K_GRID, c), hydro.c_matrix(K_GRID, c)
    resid = M @ S + S @ np.swapaxes(M.conj(), -1, -2) - C
    assert np.max(np.abs(resid)) <= SOLVER * np.max(np.abs(C))


def test_structure_factors_broadcast_over_k_shape():
    c = coeffs(0.3, 0.8)
    k = np.geomspace(0.01, 3, 6).reshape(2, 3)
    S = hydro.structure_factors(k, c)
    assert S.shape == (2, 3, 4, 4)
    np.testing.assert_allclose(
        S.reshape(6, 4, 4), hydro.structure_factors(k.ravel(), c), rtol=1e-13
    )


@pytest.mark.parametrize("phi", [0.05, 0.236, 0.45, 0.7])
def test_equilibrium_limit(phi):
    """alpha = 1, Gamma = 0: S_nn = n/g', S_TT = T^2/n, S_ll = S_tt = T/rho, S_nT = 0 at every k."""
    T = 1.9
    c = coeffs(phi, 1.0, temperature=T, noise=0.0)
    n, rho = phi / np.pi, phi / np.pi
    k = np.array([1e-3, 0.1, 1.0, 30.0])
    S = hydro.structure_factors(k, c)
    np.testing.assert_allclose(S[:, 0, 0].real, n / enskog.dg_dn(phi), rtol=EQUILIBRIUM)
    np.testing.assert_allclose(S[:, 1, 1].real, T**2 / n, rtol=EQUILIBRIUM)
    np.testing.assert_allclose(S[:, 2, 2].real, T / rho, rtol=EQUILIBRIUM)
    np.testing.assert_allclose(S[:, 3, 3].real, T / rho, rtol=EQUILIBRIUM)
    off = S.copy()
    off[:, range(4), range(4)] = 0.0
    assert np.max(np.abs(off)) <= EQUILIBRIUM * np.max(np.abs(S))
    eq = hydro.equilibrium_structure_factors(c)
    assert eq["nn"] == pytest.approx(n / enskog.dg_dn(phi), rel=EQUILIBRIUM)
    assert eq["TT"] == pytest.approx(T**2 / n, rel=EQUILIBRIUM)
    assert eq["ll"] == eq["tt"] == pytest.approx(T / rho, rel=EQUILIBRIUM)
    assert eq["nT"] == 0.0
    # the closed forms have the same limit
    snn, snt = hydro.closed_form_structure_factors(k, c)
    np.testing.assert_allclose(snn, n / enskog.dg_dn(phi), rtol=EQUILIBRIUM)
    np.testing.assert_allclose(snt, 0.0, atol=EQUILIBRIUM * T)


@pytest.mark.parametrize("phi,alpha", STATES)
def test_closed_forms_equal_lyapunov(phi, alpha):
    """Eq:SnnFull and Eq:SnTFull as printed (M22 corrected) are the (n,n), (n,T) elements."""
    c = coeffs(phi, alpha)
    S = hydro.structure_factors(K_GRID, c)
    snn, snt = hydro.closed_form_structure_factors(K_GRID, c)
    np.testing.assert_allclose(snn, S[:, 0, 0].real, rtol=CLOSED_FORM)
    # S_nT -> 0 at large k: compare on the scale of the Cauchy-Schwarz bound sqrt(S_nn S_TT)
    bound = np.sqrt(S[:, 0, 0].real * S[:, 1, 1].real)
    assert np.all(np.abs(snt - S[:, 0, 1].real) <= CLOSED_FORM * bound)
    assert np.all(np.abs(S[:, 0, 1].real) <= bound)
    np.testing.assert_array_equal(hydro.snn_full(K_GRID, c), snn)
    np.testing.assert_array_equal(hydro.snt_full(K_GRID, c), snt)


@pytest.mark.parametrize("phi,alpha", STATES)
def test_small_k_limit_is_the_leading_term(phi, alpha):
    """k^2 S_nn -> A_nn of Eq:SnnApp, k^2 S_nT -> A_nT of Eq:SnTApp (naive Lyapunov at small k)."""
    c = coeffs(phi, alpha)
    lim = k2_limit(c)
    a_nn, a_nt = hydro.snn_leading_coefficient(c), hydro.snt_leading_coefficient(c)
    assert lim[0, 0].real == pytest.approx(a_nn, rel=LEADING)
    assert lim[0, 1].real == pytest.approx(a_nt, rel=LEADING)
    k = np.array([0.5, 2.0])
    np.testing.assert_allclose(hydro.snn_leading(k, c), a_nn / k**2, rtol=1e-14)
    np.testing.assert_allclose(hydro.snt_leading(k, c), a_nt / k**2, rtol=1e-14)
    # S_nT / S_nn -> -(2T/3) d ln f / dn (docs/physics/hydrodynamics.md, section 5)
    ratio = -2 * c.temperature / 3 * enskog.dlnf_dn(phi)
    assert lim[0, 1].real / lim[0, 0].real == pytest.approx(ratio, rel=LEADING)
    assert a_nt / a_nn == pytest.approx(ratio, rel=1e-12)


@pytest.mark.parametrize("phi,alpha", [(0.236, 0.8), (0.5, 0.6)])
def test_leading_terms_scale_with_noise_as_paper_says(phi, alpha):
    """At T = T_MF(Gamma): A_nn does not depend on Gamma, A_nT is proportional to Gamma^(2/3)."""
    noises = np.array([1e-3, 0.1, 1.0, 30.0])
    a_nn, a_nt = [], []
    for G in noises:
        T = float(enskog.t_mf(phi, alpha, G))
        c = coeffs(phi, alpha, temperature=T, noise=G)
        a_nn.append(hydro.snn_leading_coefficient(c))
        a_nt.append(hydro.snt_leading_coefficient(c))
        # and the Lyapunov limit itself
        assert k2_limit(c)[0, 0].real == pytest.approx(a_nn[-1], rel=LEADING)
        assert k2_limit(c)[0, 1].real == pytest.approx(a_nt[-1], rel=LEADING)
    np.testing.assert_allclose(a_nn, a_nn[0], rtol=1e-12)
    np.testing.assert_allclose(
        np.array(a_nt) / noises ** (2 / 3), a_nt[0] / noises[0] ** (2 / 3), rtol=1e-12
    )


def test_paper_misprint_of_m22_breaks_the_leading_limit():
    """With the printed (1 - alpha)^2 in M22, lim k^2 S_nn is not Eq:SnnApp.

    docs/physics/corrections.md, section 1.
    """
    c = coeffs(0.3, 0.8)
    a_nn = hydro.snn_leading_coefficient(c)
    good = k2_limit(c)
    bad = k2_limit(c, m22="misprint")
    assert good[0, 0].real == pytest.approx(a_nn, rel=LEADING)
    # measured: -8.4e-7 against A_nn = 2.8e-4: wrong by orders of magnitude, and the sign
    assert abs(bad[0, 0].real - a_nn) > 0.5 * abs(a_nn)
    assert abs(bad[0, 1].real - hydro.snt_leading_coefficient(c)) > 0.5 * abs(
        hydro.snt_leading_coefficient(c)
    )
    # the two agree at alpha = 1, where the two factors are both zero
    e = coeffs(0.3, 1.0, noise=0.0)
    np.testing.assert_allclose(
        naive.lyapunov_structure_factors(0.1, e, "misprint"),
        naive.lyapunov_structure_factors(0.1, e),
        rtol=1e-12,
    )


@pytest.mark.parametrize("phi,alpha", STATES)
def test_transverse_velocity_structure_factor(phi, alpha):
    c = coeffs(phi, alpha)
    S = hydro.structure_factors(K_GRID, c)
    by_hand = c.temperature / c.rho + c.n * c.noise / (c.rho**2 * c.nu * K_GRID**2)
    np.testing.assert_allclose(
        hydro.transverse_velocity_structure_factor(K_GRID, c), by_hand, rtol=1e-14
    )
    np.testing.assert_allclose(S[:, 3, 3].real, by_hand, rtol=SOLVER)
    # v_t decouples from the other fields
    np.testing.assert_allclose(S[:, 3, :3], 0.0, atol=SOLVER * np.max(np.abs(S)))


@pytest.mark.parametrize("phi,alpha", STATES)
def test_large_k_limit_is_equilibrium(phi, alpha):
    c = coeffs(phi, alpha)
    eq = hydro.equilibrium_structure_factors(c)
    S = hydro.structure_factors(np.array([LARGE_K]), c)[0].real
    assert S[0, 0] == pytest.approx(eq["nn"], rel=LARGE_K_TOL)
    assert S[1, 1] == pytest.approx(eq["TT"], rel=LARGE_K_TOL)
    assert S[2, 2] == pytest.approx(eq["ll"], rel=LARGE_K_TOL)
    assert S[3, 3] == pytest.approx(eq["tt"], rel=LARGE_K_TOL)
    assert abs(S[0, 1]) <= LARGE_K_TOL * eq["TT"]


@hyp
@given(phi=st.floats(0.01, 0.74), alpha=st.floats(0.1, 0.999), k=st.floats(1e-3, 30.0))
def test_closed_form_property(phi, alpha, k):
    c = coeffs(phi, alpha)
    S = hydro.structure_factors(np.array([k]), c)[0]
    snn, snt = hydro.closed_form_structure_factors(np.array([k]), c)
    # round-off grows with the conditioning, ~ (k l*)^2: measured 3.8e-10 at
    # phi = 0.01, k = 25 (k l* = 1250), far outside the hydrodynamic range
    kl = k * float(enskog.mean_free_path(phi))
    tol = max(CLOSED_FORM, CONDITIONING * kl**2)
    assert snn[0] == pytest.approx(S[0, 0].real, rel=tol)
    assert abs(snt[0] - S[0, 1].real) <= tol * np.sqrt(S[0, 0].real * S[1, 1].real)
    ref = naive.lyapunov_structure_factors(k, c)[0]
    np.testing.assert_allclose(S, ref, rtol=0, atol=SOLVER * np.max(np.abs(ref)))
    # density fluctuations are positive
    assert S[0, 0].real > 0 and S[1, 1].real > 0


def test_bad_inputs_raise():
    with pytest.raises(ValueError, match="0.8"):
        coeffs(0.8, 0.5)
    with pytest.raises(ValueError, match="1.2"):
        coeffs(0.3, 1.2)
    with pytest.raises(ValueError, match="-1"):
        coeffs(0.3, 0.8, temperature=-1.0)
    with pytest.raises(ValueError, match="-0.1"):
        coeffs(0.3, 0.8, noise=-0.1)
    with pytest.raises(ValueError, match="k > 0"):
        hydro.structure_factors([0.0, 1.0], coeffs(0.3, 0.8))


@pytest.mark.parametrize("alpha", [0.5, 0.8, 0.95])
def test_collisional_loss_noise_is_one_minus_alpha2_times_the_bath(alpha):
    c = hydro.HydroCoefficients.from_state(0.24, alpha, collisional_noise=True)
    bath = 8.0 * c.temperature * c.noise / (hydro.D * c.rho)  # the paper's k -> 0 C22
    assert hydro.collisional_loss_noise(c) == pytest.approx((1 - alpha**2) * bath, rel=1e-12)
    k = np.array([1e-3, 0.1, 1.0])
    plain = hydro.c_matrix(k, hydro.HydroCoefficients.from_state(0.24, alpha))
    np.testing.assert_allclose(
        hydro.c_matrix(k, c)[:, 1, 1] - plain[:, 1, 1], hydro.collisional_loss_noise(c), rtol=1e-12
    )
    assert hydro.collisional_loss_noise(hydro.HydroCoefficients.from_state(0.24, 1.0)) == 0.0


def test_collisional_loss_moments_by_monte_carlo():
    # <Delta E> = (1 - alpha^2) T and <Delta E^2> = 2 (1 - alpha^2)^2 T^2 over
    # collisions of Maxwellian pairs, each weighted by its rate |v_n| (m = 1)
    rng = np.random.default_rng(8)
    T, alpha, n = 1.3, 0.8, 2_000_000
    g = rng.normal(0.0, np.sqrt(2.0 * T), (n, 2))  # relative velocity
    angle = rng.uniform(0.0, 2.0 * np.pi, n)
    vn = g[:, 0] * np.cos(angle) + g[:, 1] * np.sin(angle)
    w = np.where(vn < 0.0, -vn, 0.0)
    loss = (1.0 - alpha**2) * vn**2 / 4.0
    mean = np.sum(w * loss) / np.sum(w)
    second = np.sum(w * loss**2) / np.sum(w)
    assert mean == pytest.approx((1 - alpha**2) * T, rel=3e-3)
    assert second == pytest.approx(2.0 * (1 - alpha**2) ** 2 * T**2, rel=1e-2)
    c = hydro.HydroCoefficients.from_state(0.24, alpha, temperature=T)
    # C22_coll = (2/D)^2 (n omega / 2) <Delta E^2> / n^2 with the sampled moment
    sampled = (2.0 / hydro.D) ** 2 * 0.5 * c.omega * second / c.n
    assert hydro.collisional_loss_noise(c) == pytest.approx(sampled, rel=1e-2)


def test_collisional_loss_noise_leaves_the_long_wavelength_limit_and_raises_s_tt():
    plain = hydro.HydroCoefficients.from_state(0.24, 0.8)
    noisy = hydro.HydroCoefficients.from_state(0.24, 0.8, collisional_noise=True)
    k = np.array([1e-4, 0.1, 0.5])
    a, b = hydro.structure_factors(k, plain).real, hydro.structure_factors(k, noisy).real
    # k -> 0: S_nn and S_nT ~ A / k^2 from the momentum noise alone (Eq:SnnApp, Eq:SnTApp)
    assert b[0, 0, 0] == pytest.approx(a[0, 0, 0], rel=1e-3)
    assert b[0, 0, 1] == pytest.approx(a[0, 0, 1], rel=1e-3)
    # more temperature fluctuation, most where the heat-flux noise (~k^2) is weak
    assert b[1, 1, 1] > 1.1 * a[1, 1, 1] and b[2, 1, 1] > a[2, 1, 1]
    np.testing.assert_allclose(b[:, 3, 3], a[:, 3, 3], rtol=1e-12)  # v_t decoupled
    snn, snt = hydro.closed_form_structure_factors(k, noisy)
    np.testing.assert_allclose(snn, b[:, 0, 0], rtol=1e-9)
    np.testing.assert_allclose(snt, b[:, 0, 1], rtol=1e-9)
