"""The fluctuation-induced force: p(l), and the force on intruders of any layout.

Level 1: the paper's two-disk and two-ellipse formulas, written independently
in ``naive.py`` with SciPy quadratures (live for the cheap ``leading``
integrand; stored in ``data/force_reference.json`` with provenance for the
expensive full ones, recomputed under ``-m validation``).  Level 2: exact
properties of the recipe (symmetries, Newton's third law, the G_inf formula,
the sign of the leading reading).  Level 3: the paper's phi_c ~ 0.57.
"""

from __future__ import annotations

import json
import math
import pathlib

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy import integrate

from drivengas.geometry import Box, Disk, Ellipse, validate_intruders
from drivengas.theory import enskog, force, hydro
from tests.theory import naive

# The package's quadrature reaches ~1e-8 (QuadratureOptions); the naive
# reference is converged to ~1e-9: the task's acceptance level is 1e-6.
NAIVE = 1e-6
# Two evaluations of the same integrals along different but equivalent
# routes (moved, rotated, relabelled layouts): only round-off in the free
# lengths (~1e-13 R) and the surface pieces' adaptivity separate them.
SYMMETRY = 1e-9
# G(k) from the closed form against the SciPy Lyapunov G: see test_hydro SOLVER.
INTEGRAND = 1e-8
# dblquad tolerance for p(l) when compared directly at NAIVE (1e-6): two digits of margin.
NAIVE_P = 1e-8
# A formula identity evaluated in floating point.
EXACT = 1e-12

L = 200.0
BOX = Box.square(L)
DATA = json.loads((pathlib.Path(__file__).parent / "data" / "force_reference.json").read_text())
hyp = settings(max_examples=20, deadline=None)


def coeffs(phi=0.236, alpha=0.8):
    return hydro.HydroCoefficients.from_state(phi, alpha)


def B_force(layout, c, structure, box=BOX):
    return force.intruder_forces(layout, box, c, structure)[1, 0]


def leading_G(c):
    A = force.leading_amplitude(c)
    return lambda k: A / k**2


# --- the integrand -----------------------------------------------------------------


@pytest.mark.parametrize("phi,alpha", [(0.05, 0.9), (0.236, 0.8), (0.6, 0.5)])
def test_pressure_integrand_against_lyapunov(phi, alpha):
    c = coeffs(phi, alpha)
    gp, gpp = float(enskog.dg_dn(phi)), float(enskog.d2g_dn2(phi))
    k = np.geomspace(1e-2, 10, 9)
    ref = naive.pressure_integrand_lyapunov(k, c, gp, gpp)
    full = force.pressure_integrand(k, c, "full")
    scale = np.max(np.abs(ref))
    np.testing.assert_allclose(full, ref, rtol=0, atol=INTEGRAND * scale)
    # G_inf = T g'' n / (2 g'), the equilibrium value (S_nn = n / g', S_nT = 0)
    g_inf = c.temperature * gpp * c.n / (2 * gp)
    assert force.large_k_integrand(c) == pytest.approx(g_inf, rel=EXACT)
    np.testing.assert_allclose(
        force.pressure_integrand(k, c, "nonequilibrium"), full - g_inf, rtol=EXACT
    )
    assert force.pressure_integrand(np.array([1e3]), c, "full")[0] == pytest.approx(g_inf, rel=1e-5)
    # leading: A / k^2 with A = lim k^2 G
    A = force.leading_amplitude(c)
    np.testing.assert_allclose(force.pressure_integrand(k, c, "leading"), A / k**2, rtol=EXACT)
    kk = 1e-4 / max(float(enskog.mean_free_path(phi)), 1.0)
    g1, g2 = (
        naive.pressure_integrand_lyapunov(np.array([kk, 2 * kk]), c, gp, gpp)
        * np.array([kk, 2 * kk]) ** 2
    )
    assert (4 * g1 - g2) / 3 == pytest.approx(A, rel=1e-6)


# --- p(l) ------------------------------------------------------------------------------


@pytest.mark.parametrize("structure", force.STRUCTURES)
def test_fluctuation_pressure_against_dblquad(structure):
    c = coeffs(0.3, 0.7)
    P = force.FluctuationPressure(c, structure, L, 150.0)
    kmax, kperp = force.k_max(0.3), 2 * math.pi / 150.0
    assert P.k_max == kmax and P.k_perp == pytest.approx(kperp)

    def G(k):
        return float(force.pressure_integrand(np.array([k]), c, structure)[0])

    lengths = np.array([2.5, 40.0, 170.0])
    got = P(lengths)
    for length, value in zip(lengths, got, strict=True):
        ref = naive.pressure_dblquad(length, G, kperp, kmax, epsrel=NAIVE_P)
        assert value == pytest.approx(ref, rel=NAIVE)
    # shorter than 2 pi / k_max = 2 R: no mode, no pressure
    # (to round-off of the Chebyshev series at its end point)
    np.testing.assert_allclose(
        P(np.array([0.5, 1.9, 2 * math.pi / kmax])), 0.0, atol=EXACT * np.max(np.abs(got))
    )


@pytest.mark.parametrize("phi", [0.05, 0.3, 0.65])
def test_leading_table_against_closed_form(phi):
    c = coeffs(phi)
    P = force.FluctuationPressure(c, "leading", L, L)
    q = np.geomspace(P.q_min, P.k_max, 30)
    A = force.leading_amplitude(c)
    np.testing.assert_allclose(
        P.q_integral(q),
        A * force.leading_q_integral(q, P.k_perp, P.k_max),
        rtol=NAIVE,
        atol=NAIVE * abs(A),
    )


@pytest.mark.parametrize("q", [0.05, 0.5, 2.0])
def test_leading_q_integral_against_dblquad(q):
    """Ti_2 closed form of Int_q^K dk_x Int_p^K dk_y / k^2."""
    K, p = math.pi, 2 * math.pi / L
    ref, _ = integrate.dblquad(lambda y, x: 1 / (x * x + y * y), q, K, p, K, epsabs=0, epsrel=1e-11)
    assert force.leading_q_integral(np.array(q), p, K) == pytest.approx(ref, rel=1e-9)


@pytest.mark.parametrize("phi", [0.05, 0.236, 0.6])
def test_full_minus_nonequilibrium_pressure_is_the_g_inf_term(phi):
    c = coeffs(phi)
    full = force.FluctuationPressure(c, "full", L, L)
    neq = force.FluctuationPressure(c, "nonequilibrium", L, L)
    kmax, kperp = full.k_max, full.k_perp
    lengths = np.array([1.0, 2 * math.pi / kmax * 1.01, 7.0, 30.0, 120.0, 199.0])
    q = 2 * math.pi / lengths
    expected = force.large_k_integrand(c) * np.clip(kmax - q, 0, None) * (kmax - kperp) / math.pi**2
    scale = force.large_k_integrand(c) * (kmax - kperp) ** 2 / math.pi**2
    np.testing.assert_allclose(full(lengths) - neq(lengths), expected, rtol=0, atol=1e-9 * scale)


def test_box_too_small_raises():
    with pytest.raises(ValueError, match="box side across"):
        force.FluctuationPressure(coeffs(0.05), "full", L, 5.0)  # 2 pi / k_max = l* = 10.3 R


# --- the paper's pairs against the naive formulas ---------------------------------------


@pytest.mark.parametrize(
    "phi,alpha,distance",
    [
        (0.236, 0.8, 30.0),
        (0.05, 0.8, 30.0),
        (0.3, 0.8, 21.0),
        (0.6, 0.6, 45.0),
        (0.45, 0.9, 100.0 - 7.0),
    ],
)
def test_disk_pair_leading_against_naive(phi, alpha, distance):
    """Includes kinks: l* > 10 R at phi = 0.05 and D_in < 2 R at D_AB = 21."""
    c = coeffs(phi, alpha)
    ref = naive.disk_pair_force(leading_G(c), distance, 10.0, L, force.k_max(phi))
    assert B_force(force.pair_layout(distance, BOX), c, "leading") == pytest.approx(ref, rel=NAIVE)


@pytest.mark.parametrize(
    "a,b,theta_a,theta_b,distance",
    [
        (10, 5, 0.3, 1.2, 30.0),
        (10, 5, math.pi / 2, math.pi / 2, 30.0),
        (10, 5, 0.0, 0.0, 30.0),
        (8, 3, 0.4, 2.5, 26.0),
        (10, 5, 0.0, 0.25, 21.5),  # D_in < 2 pi / k_max = 2 R near y = 0: a kink
    ],
)
def test_ellipse_pair_leading_against_naive(a, b, theta_a, theta_b, distance):
    c = coeffs(0.236, 0.8)
    ref = naive.ellipse_pair_force(
        leading_G(c), a, b, theta_a, theta_b, distance, L, force.k_max(0.236)
    )
    layout = force.pair_layout(distance, BOX, "ellipse", a=a, b=b, theta_a=theta_a, theta_b=theta_b)
    assert B_force(layout, c, "leading") == pytest.approx(ref, rel=NAIVE)


def _layout_of(case):
    if case["shape"] == "disk":
        return force.pair_layout(case["distance"], BOX)
    return force.pair_layout(
        case["distance"],
        BOX,
        "ellipse",
        a=case["a"],
        b=case["b"],
        theta_a=case["theta_a"],
        theta_b=case["theta_b"],
    )


@pytest.mark.parametrize(
    "case", DATA["cases"], ids=lambda c: f"{c['shape']}-{c['structure']}-{c['phi']}"
)
def test_pairs_against_stored_naive_reference(case):
    c = coeffs(case["phi"], case["alpha"])
    got = B_force(_layout_of(case), c, case["structure"])
    assert got == pytest.approx(case["force_on_B_x"], rel=NAIVE)


@pytest.mark.validation
@pytest.mark.slow
# dblquad may warn about round-off on the nonequilibrium integrand (G - G_inf
# cancels at large k); the comparison at NAIVE below is the real check.
@pytest.mark.filterwarnings("ignore::scipy.integrate.IntegrationWarning")
@pytest.mark.parametrize(
    "case", DATA["cases"], ids=lambda c: f"{c['shape']}-{c['structure']}-{c['phi']}"
)
def test_recompute_naive_reference(case):
    """Regenerates each stored value from naive.py (20-100 s each); opt in with -m validation."""
    import importlib.util

    spec = importlib.util.spec_from_file_location(
        "gen", pathlib.Path(__file__).parent / "data" / "generate_force_reference.py"
    )
    gen = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(gen)
    assert gen.reference_force(case) == pytest.approx(case["force_on_B_x"], rel=NAIVE)


def test_full_minus_nonequilibrium_force_for_the_pair():
    """F_full - F_neq = (G_inf (k_max - k_perp) / pi^2) Int dy [2 pi / D_out - 2 pi / D_in]."""
    c = coeffs(0.236)
    layout = force.pair_layout(30.0, BOX)
    diff = B_force(layout, c, "full") - B_force(layout, c, "nonequilibrium")
    kmax, kperp = force.k_max(0.236), 2 * math.pi / L

    def integrand(y):
        chord = 2 * math.sqrt(100 - y * y)
        return 2 * math.pi / (L - 30 - chord) - 2 * math.pi / (30 - chord)

    ref = (
        force.large_k_integrand(c)
        * (kmax - kperp)
        / math.pi**2
        * integrate.quad(integrand, -10, 10, epsrel=1e-12)[0]
    )
    assert diff == pytest.approx(ref, rel=NAIVE)
    assert diff < 0  # the G_inf term is attractive


# --- exact properties ----------------------------------------------------------------------


@pytest.mark.parametrize("structure", force.STRUCTURES)
def test_pair_symmetries(structure):
    c = coeffs(0.3)
    F = force.intruder_forces(force.pair_layout(30.0, BOX), BOX, c, structure)
    assert F[0, 0] == -F[1, 0] != 0.0  # Newton's third law of the recipe
    assert F[0, 1] == 0.0 and F[1, 1] == 0.0  # on the x axis
    half = force.intruder_forces(force.pair_layout(L / 2, BOX), BOX, c, structure)
    assert np.all(np.abs(half) <= SYMMETRY * abs(F[1, 0]))  # D_AB = L/2
    A, B = force.pair_layout(30.0, BOX)
    np.testing.assert_array_equal(force.intruder_forces([B, A], BOX, c, structure), F[::-1])


def test_circular_ellipse_equals_disk():
    c = coeffs(0.3)
    for structure in force.STRUCTURES:
        disk = B_force(force.pair_layout(27.0, BOX), c, structure)
        ell = B_force(
            force.pair_layout(27.0, BOX, "ellipse", a=10, b=10, theta_a=0.4, theta_b=2.0),
            c,
            structure,
        )
        assert ell == pytest.approx(disk, rel=SYMMETRY)


def _layout():
    """Three intruders, no symmetry, so that every force component is nonzero."""
    return [
        Disk(60.0, 80.0, 9.0),
        Ellipse(95.0, 88.0, 11.0, 4.0, 0.6),
        Ellipse(75.0, 120.0, 8.0, 5.0, 2.2),
    ]


def _transform(layout, f):
    out = []
    for s in layout:
        x, y, t = f(s.x, s.y, getattr(s, "theta", 0.0))
        out.append(Disk(x, y, s.radius) if isinstance(s, Disk) else Ellipse(x, y, s.a, s.b, t))
    return out


@pytest.fixture(scope="module")
def calc():
    return force.ForceCalculator(coeffs(0.3, 0.7), BOX, "nonequilibrium")


def test_reference_layout_has_both_components(calc):
    F = calc.forces(_layout())
    # A faces B along x and C along y; B and C share no line
    assert np.all(np.abs(F[[0, 1], 0]) > 1e-6) and np.all(np.abs(F[[0, 2], 1]) > 1e-6)
    assert F[1, 1] == 0.0 and F[2, 0] == 0.0


def test_translation_with_periodic_wrap(calc):
    F = calc.forces(_layout())
    moved = _transform(_layout(), lambda x, y, t: ((x + 137.0) % L, (y + 100.0) % L, t))
    assert any(abs(s.x - L) < s.half_extent("x") or s.x < s.half_extent("x") for s in moved) or any(
        s.y + s.half_extent("y") > L or s.y < s.half_extent("y") for s in moved
    )
    np.testing.assert_allclose(
        calc.forces(moved), F, rtol=SYMMETRY, atol=SYMMETRY * np.max(np.abs(F))
    )


def test_rotation_by_90_degrees(calc):
    F = calc.forces(_layout())
    # (x, y) -> (L - y, x) rotates by +90 degrees: F -> (-F_y, F_x)
    rot = _transform(_layout(), lambda x, y, t: (L - y, x, t + math.pi / 2))
    np.testing.assert_allclose(
        calc.forces(rot),
        np.column_stack((-F[:, 1], F[:, 0])),
        rtol=SYMMETRY,
        atol=SYMMETRY * np.max(np.abs(F)),
    )
    # reflection on the diagonal (x, y) -> (y, x): swaps F_x and F_y
    ref = _transform(_layout(), lambda x, y, t: (y, x, math.pi / 2 - t))
    np.testing.assert_allclose(
        calc.forces(ref), F[:, ::-1], rtol=SYMMETRY, atol=SYMMETRY * np.max(np.abs(F))
    )


def test_mirror_symmetry(calc):
    F = calc.forces(_layout())
    mx = _transform(_layout(), lambda x, y, t: (L - x, y, math.pi - t))
    np.testing.assert_allclose(
        calc.forces(mx), F * [-1, 1], rtol=SYMMETRY, atol=SYMMETRY * np.max(np.abs(F))
    )
    my = _transform(_layout(), lambda x, y, t: (x, L - y, -t))
    np.testing.assert_allclose(
        calc.forces(my), F * [1, -1], rtol=SYMMETRY, atol=SYMMETRY * np.max(np.abs(F))
    )


@pytest.fixture(scope="module")
def leading_calc():
    return force.ForceCalculator(coeffs(0.3, 0.7), BOX, "leading")


@hyp
@given(
    st.lists(
        st.tuples(
            st.floats(0, L),
            st.floats(0, L),
            st.floats(3, 12),
            st.floats(1, 2.5),
            st.floats(0, math.pi),
        ),
        min_size=2,
        max_size=4,
    )
)
def test_total_force_vanishes(leading_calc, bodies):
    """Every gap on a line is 'after' for one intruder and 'before' for the next: sum F = 0."""
    layout = [Ellipse(x, y, b * r, b, t) for x, y, b, r, t in bodies]
    try:
        validate_intruders(layout, BOX)
    except ValueError:
        assume(False)
    F = leading_calc.forces(layout, validate=False)
    scale = max(np.max(np.abs(F)), 1e-300)
    np.testing.assert_allclose(F.sum(axis=0), 0.0, atol=1e-8 * scale)


def test_three_collinear_disks_and_nonadditivity():
    """Three identical disks at spacing d on the x axis.

    Exact for the recipe: the middle one feels nothing, the outer ones opposite
    forces, and F_right(three) - [F_pair(d) + F_pair(2d)]
    = Int dy [p(L - d - c(y)) - p(2d - c(y))], c = 2 sqrt(R_I^2 - y^2),
    which vanishes only at d = L/3: the force is not pairwise additive.
    """
    c = coeffs(0.3)
    calc = force.ForceCalculator(c, BOX, "nonequilibrium")
    P = calc.pressure("x")
    for d in (35.0, L / 3):
        three = [Disk(L / 2 + s * d, L / 2, 10.0) for s in (-1, 0, 1)]
        F = calc.forces(three)
        pair = calc.forces(force.pair_layout(d, BOX))[1, 0]
        pair_sum = pair + calc.forces(force.pair_layout(2 * d, BOX))[1, 0]
        assert abs(F[1, 0]) <= SYMMETRY * abs(pair)
        assert F[0, 0] == pytest.approx(-F[2, 0], rel=SYMMETRY, abs=SYMMETRY * abs(pair))
        if d == L / 3:  # equal gaps all round the periodic line: no force on anyone
            assert np.all(np.abs(F) <= SYMMETRY * abs(pair))

        def excess(y, d=d):
            chord = 2 * math.sqrt(max(100 - y * y, 0.0))
            return float(P(np.array([L - d - chord]))[0] - P(np.array([2 * d - chord]))[0])

        ref = integrate.quad(excess, -10, 10, epsrel=1e-11)[0]
        assert F[2, 0] - pair_sum == pytest.approx(ref, rel=NAIVE, abs=NAIVE * abs(pair))
        if d == 35.0:
            # record the non-additivity (phi = 0.3, alpha = 0.8, nonequilibrium): measured
            # F_three = 0.01353 against F_pair(35) + F_pair(70) = 0.01579 + 0.00717 = 0.02297
            assert F[2, 0] < 0.7 * pair_sum


# --- the readings -----------------------------------------------------------------------------


PHASE_C = 0.5707  # leading reading; the paper: "phi_c ~ 0.57 for alpha = 0.8" (Sec. III)


@pytest.mark.parametrize("alpha", [0.5, 0.8, 0.95])
def test_leading_sign_is_minus_sign_of_amplitude(alpha):
    box = BOX
    for phi in (0.05, 0.3, 0.55, 0.56, 0.58, 0.65, 0.74):
        c = coeffs(phi, alpha)
        A = force.leading_amplitude(c)
        F = B_force(force.pair_layout(30.0, box), c, "leading")
        assert np.sign(F) == -np.sign(A) != 0
        assert hydro.snn_leading_coefficient(c) > 0
    assert (
        force.leading_amplitude(coeffs(PHASE_C - 1e-3, alpha))
        < 0
        < force.leading_amplitude(coeffs(PHASE_C + 1e-3, alpha))
    )


def test_full_reading_is_attractive_at_every_density():
    for phi in np.linspace(0.02, 0.74, 9):
        c = coeffs(float(phi), 0.8)
        assert B_force(force.pair_layout(30.0, BOX), c, "full") < 0


def test_nonequilibrium_reading_reproduces_the_paper_at_its_state():
    """Paper Sec. V: F_0 = 0.015 T_MF / R, repulsive (phi = 3000 pi / 200^2, alpha = 0.8, D = 30 R).

    The paper's simulation value, which its theory "slightly overestimates":
    assert only the sign and the order of magnitude.
    """
    c = coeffs(force.REFERENCE_PHI, force.REFERENCE_ALPHA)
    F = B_force(force.pair_layout(force.REFERENCE_DISTANCE, BOX), c, "nonequilibrium")
    assert 0.015 / 3 < F < 0.015 * 3


def test_integrand_hook_reproduces_each_reading_and_is_linear():
    """A G(k) passed in goes through the same recipe: the reading's own G gives its force,
    2 G gives twice it, and A / k^2 by quadrature gives the leading closed form."""
    c = coeffs(force.REFERENCE_PHI, force.REFERENCE_ALPHA)
    layout = force.pair_layout(force.REFERENCE_DISTANCE, BOX)
    for structure in ("nonequilibrium", "full"):
        own = force.intruder_forces(layout, BOX, c, structure)
        hooked = force.intruder_forces(
            layout, BOX, c, structure,
            integrand=lambda k, s=structure: force.pressure_integrand(k, c, s),
        )  # fmt: skip
        doubled = force.intruder_forces(
            layout, BOX, c, structure,
            integrand=lambda k, s=structure: 2.0 * force.pressure_integrand(k, c, s),
        )  # fmt: skip
        np.testing.assert_allclose(hooked, own, rtol=1e-10, atol=1e-14)
        np.testing.assert_allclose(doubled, 2.0 * own, rtol=1e-10, atol=1e-14)
    amplitude = force.leading_amplitude(c)
    closed = force.intruder_forces(layout, BOX, c, "leading")
    quadrature = force.intruder_forces(
        layout, BOX, c, "leading", integrand=lambda k: amplitude / k**2
    )
    np.testing.assert_allclose(quadrature, closed, rtol=1e-6, atol=1e-12)


# --- bad input ---------------------------------------------------------------------------------


def test_bad_inputs_raise():
    c = coeffs()
    with pytest.raises(ValueError, match=r"A .* and B .* overlap"):
        force.intruder_forces([Disk(100, 100, 10), Disk(115, 100, 10)], BOX, c)
    with pytest.raises(ValueError, match=r"intruder B is 210 R wide"):
        force.intruder_forces([Disk(20, 20, 5), Disk(100, 100, 105)], BOX, c)
    with pytest.raises(ValueError, match="1.5"):
        force.intruder_forces(force.pair_layout(30, BOX), BOX, coeffs(0.3, 1.5))
    with pytest.raises(ValueError, match="0.0"):
        coeffs(0.3, 0.0)
    with pytest.raises(ValueError, match="0.76"):
        coeffs(0.76, 0.8)
    with pytest.raises(ValueError, match="-0.1"):
        coeffs(-0.1, 0.8)
    with pytest.raises(ValueError, match="'bogus'"):
        force.intruder_forces(force.pair_layout(30, BOX), BOX, c, "bogus")
    with pytest.raises(ValueError, match="'bogus'"):
        force.FluctuationPressure(c, "bogus", L, L)
    with pytest.raises(ValueError, match="triangle"):
        force.pair_layout(30, BOX, "triangle")
    with pytest.raises(ValueError, match="-3"):
        force.pair_layout(-3, BOX)


def test_non_square_box_reflection_on_the_diagonal():
    """In a 200 x 150 box and its transpose, (x, y) -> (y, x) swaps F_x and F_y (two tables)."""
    box, tbox = Box(200.0, 150.0), Box(150.0, 200.0)
    c = coeffs(0.3, 0.7)
    F = force.intruder_forces(_layout(), box, c, "nonequilibrium")
    G = force.intruder_forces(
        _transform(_layout(), lambda x, y, t: (y, x, math.pi / 2 - t)), tbox, c, "nonequilibrium"
    )
    np.testing.assert_allclose(G, F[:, ::-1], rtol=SYMMETRY, atol=SYMMETRY * np.max(np.abs(F)))
    # and the box matters: along x the 200 R side, along y the 150 R side
    square = force.intruder_forces(_layout(), BOX, c, "nonequilibrium")
    assert not np.allclose(F, square, rtol=1e-3)


@hyp
@given(
    st.lists(
        st.tuples(
            st.floats(0, 100),
            st.floats(0, 80),
            st.floats(2, 8),
            st.floats(1, 6),
            st.floats(0, math.pi),
        ),
        min_size=2,
        max_size=4,
    ),
    st.floats(-0.999, 0.999),
    st.sampled_from(["x", "y"]),
)
def test_free_lengths_against_brute_force(bodies, t, axis):
    """Large intruders in a small box, so that two images of one intruder can face another."""
    box = Box(100.0, 80.0)
    layout = [Ellipse(x, y, b * r, b, th) for x, y, b, r, th in bodies if b * r < 39]
    assume(len(layout) >= 2)
    try:
        validate_intruders(layout, box)
    except ValueError:
        assume(False)
    body = layout[0]
    perp = "y" if axis == "x" else "x"
    centre = body.y if axis == "x" else body.x
    coord = centre + t * body.half_extent(perp)
    before, after = force.free_lengths(layout, 0, np.array([coord]), axis, box)
    shapes = [(s.x, s.y, s.a, s.b, s.theta) for s in layout]
    ref = naive.free_lengths_brute(shapes, 0, coord, axis, box.lx, box.ly)
    assert before[0] == pytest.approx(ref[0], abs=1e-9)
    assert after[0] == pytest.approx(ref[1], abs=1e-9)


def test_two_images_of_one_intruder_face_another():
    """A tall ellipse (y half-extent 45 R) in a 100 R box faces a disk and the disk's image."""
    box = Box.square(100.0)
    layout = [Ellipse(70.0, 50.0, 45.0, 5.0, math.pi / 2), Disk(30.0, 98.0, 10.0)]
    for y in (95.0, 6.0):  # the first line meets the disk, the second its image at y = -2
        before, after = force.free_lengths(layout, 0, np.array([y]), "x", box)
        shapes = [(70.0, 50.0, 45.0, 5.0, math.pi / 2), (30.0, 98.0, 10.0, 10.0, 0.0)]
        ref = naive.free_lengths_brute(shapes, 0, y, "x", 100.0, 100.0)
        assert (before[0], after[0]) == pytest.approx(ref, abs=1e-9)
        assert after[0] < 100.0 - 2 * 5.0 - 1.0  # the disk shortens it


@pytest.mark.parametrize("dimensions", [2, 3])
def test_the_recipe_measures_free_lengths_along_the_box_axes(dimensions):
    """A pair turned by theta from x: the force falls with theta, stays along x, and is 0 at 45 deg.

    The property ``docs/physics/force.md`` ("Where the recipe holds") states:
    at 45 degrees no line parallel to a side of the box meets both intruders
    (D_AB / sqrt(2) = 21.2 R > 2 R_I), so each sees only its own images.
    """
    from drivengas.geometry import Sphere

    gas = hydro.HydroCoefficients.from_state(0.2356, 0.8, dimensions=dimensions)
    box = Box(200.0, 200.0) if dimensions == 2 else Box.cube(200.0)
    along_x = []
    for degrees in (0.0, 20.0, 45.0):
        u = np.array([math.cos(math.radians(degrees)), math.sin(math.radians(degrees))])
        a, b = 100.0 - 15.0 * u, 100.0 + 15.0 * u
        if dimensions == 2:
            pair = [Disk(*a, 10.0), Disk(*b, 10.0)]
        else:
            pair = [Sphere(a[0], a[1], 100.0, 10.0), Sphere(b[0], b[1], 100.0, 10.0)]
        f_b = force.intruder_forces(pair, box, gas, "leading")[1]
        assert np.all(np.abs(f_b[1:]) < 1e-12)  # never across x
        along_x.append(f_b[0])
    assert along_x[0] > along_x[1] > 0.0
    assert abs(along_x[2]) < 1e-12
