"""The fluctuation-induced force on spheres: the 3D p(l) and the surface integral.

Level 1: p(l) against SciPy's tplquad of G over the k-space box, the inner
integral of the ``leading`` reading against dblquad; the surface integral
against a nested quad in Cartesian coordinates (``naive_spheres.py``, live for
one layout, stored with provenance in ``data/sphere_force_reference.json``
for the slow ones, recomputed under ``-m validation``) and, for a pair on
an axis, against the axisymmetric 2 pi rho d rho integral.  Level 2: exact
properties (Newton's third law, the symmetries of the box, the G_inf term,
the sign of the leading reading).
"""

from __future__ import annotations

import json
import math
import pathlib
import warnings

import numpy as np
import pytest
from scipy import integrate

from drivengas.geometry import Box, Disk, Sphere, validate_intruders
from drivengas.theory import hydro, spheres
from tests.theory import naive_spheres

# The package's quadratures reach ~1e-9 (QuadratureOptions); the references are
# converged to ~1e-9 or better: the acceptance level is 1e-6.
NAIVE = 1e-6
# The same integrals along different but equivalent routes (moved, relabelled,
# mirrored layouts): only round-off and the adaptivity separate them.
SYMMETRY = 1e-9
# A formula identity in floating point.
EXACT = 1e-12
# tplquad's tolerance when p(l) is compared at NAIVE: two digits of margin.
NAIVE_P = 1e-8

L = 60.0
CUBE = Box.cube(L)
BOX = Box(60.0, 50.0, 55.0)
THREE = [Sphere(3.0, 4.0, 52.0, 5.0), Sphere(57.0, 48.5, 3.0, 4.0), Sphere(7.0, 30.0, 50.0, 6.0)]
DATA = json.loads(
    (pathlib.Path(__file__).parent / "data" / "sphere_force_reference.json").read_text()
)


def coeffs(phi=0.2, alpha=0.8):
    return hydro.HydroCoefficients.from_state(phi, alpha, dimensions=3)


def G_of(c, structure):
    return lambda k: float(spheres.pressure_integrand(np.array([k]), c, structure)[0])


# --- p(l) -------------------------------------------------------------------------------


@pytest.mark.parametrize("structure", spheres.STRUCTURES)
def test_pressure_against_tplquad(structure):
    c = coeffs(0.2, 0.7)
    P = spheres.SpherePressure(c, structure, 60.0, (50.0, 70.0))
    kmax = spheres.k_max(c)
    assert P.k_max == kmax and P.k_perp == pytest.approx((2 * math.pi / 50, 2 * math.pi / 70))
    cutoff = 2 * math.pi / kmax
    lengths = np.array([1.2 * cutoff, 10.0])
    got = P(lengths)
    for length, value in zip(lengths, got, strict=True):
        ref = naive_spheres.pressure_tplquad(length, G_of(c, structure), P.k_perp, kmax, NAIVE_P)
        assert value == pytest.approx(ref, rel=NAIVE)
    # no mode shorter than 2 pi / k_max (to the Chebyshev series' round-off at its end)
    np.testing.assert_allclose(
        P(np.array([0.3, 0.99 * cutoff, cutoff])), 0.0, atol=EXACT * np.max(np.abs(got))
    )


@pytest.mark.parametrize("q", [2 * math.pi / 60, 0.3, 1.5])
def test_leading_inner_integral_against_dblquad(q):
    """H(q) = Int dk_y Int dk_z A / k^2: the k_z integral in closed form, k_y by Gauss-Legendre."""
    c = coeffs()
    P = spheres.SpherePressure(c, "leading", 60.0, (50.0, 70.0))
    A, K = spheres.leading_amplitude(c), P.k_max
    ref, _ = integrate.dblquad(
        lambda kz, ky: A / (q * q + ky * ky + kz * kz),
        P.k_perp[0], K, P.k_perp[1], K, epsabs=0, epsrel=1e-12,
    )  # fmt: skip
    assert P.inner_integral(np.array([q]))[0] == pytest.approx(ref, rel=1e-10)


@pytest.mark.parametrize("phi", [0.05, 0.2, 0.45])
def test_leading_pressure_is_monotone_with_the_sign_of_A(phi):
    """p(l) = (A / pi^3) Int over a box that grows with l of 1/k^2 > 0."""
    c = coeffs(phi)
    P = spheres.SpherePressure(c, "leading", L, (L, L))
    A = spheres.leading_amplitude(c)
    cutoff = 2 * math.pi / P.k_max
    lengths = np.linspace(1.001 * cutoff, 0.999 * L, 400)
    p = P(lengths)
    assert np.all(np.sign(p) == np.sign(A))
    assert np.all(np.diff(np.abs(p)) > 0)


@pytest.mark.parametrize("phi", [0.05, 0.2, 0.45])
def test_full_minus_nonequilibrium_pressure_is_the_g_inf_term(phi):
    """A constant G_inf adds G_inf (K - q)(K - k_y0)(K - k_z0) / pi^3."""
    c = coeffs(phi)
    full = spheres.SpherePressure(c, "full", 60.0, (50.0, 70.0))
    neq = spheres.SpherePressure(c, "nonequilibrium", 60.0, (50.0, 70.0))
    K, (py, pz) = full.k_max, full.k_perp
    lengths = np.array([1.0, 2 * math.pi / K * 1.01, 7.0, 30.0, 59.0])
    q = 2 * math.pi / lengths
    g_inf = spheres.large_k_integrand(c)
    expected = g_inf * np.clip(K - q, 0, None) * (K - py) * (K - pz) / math.pi**3
    scale = g_inf * K**3 / math.pi**3
    np.testing.assert_allclose(full(lengths) - neq(lengths), expected, rtol=0, atol=1e-9 * scale)


def test_box_too_small_raises():
    # at phi = 0.01 the mean free path is 23 R
    with pytest.raises(ValueError, match="box side across"):
        spheres.SpherePressure(coeffs(0.01), "full", 60.0, (60.0, 5.0))


# --- forces against the references -----------------------------------------------------


@pytest.mark.parametrize("structure", spheres.STRUCTURES)
@pytest.mark.parametrize("distance", [10.5, 12.0, 20.0, 37.0])
def test_pair_on_an_axis_against_the_axisymmetric_integral(structure, distance):
    """The polar 2D quadrature against 2 pi Int rho d rho; D_AB = 10.5: D_in < 2 pi / k_max."""
    c = coeffs()
    calc = spheres.SphereForceCalculator(c, CUBE, structure)
    P = calc.pressure("x")
    got = calc.forces(spheres.sphere_pair(distance, CUBE, 5.0))
    ref = naive_spheres.pair_force_axisymmetric(P, distance, 5.0, L, 2 * math.pi / P.k_max)
    assert got[1, 0] == pytest.approx(ref, rel=NAIVE)
    # Newton's third law and no force across the axis
    assert got[0, 0] == pytest.approx(-got[1, 0], rel=EXACT)
    assert np.all(got[:, 1:] == 0.0)


def _floor(P, radius):
    return 1e-13 * abs(float(P(np.array([30.0]))[0])) * radius**2


def test_three_spheres_across_the_periodic_boundary_against_naive():
    """Images across two faces, a third sphere shadowing along y; p(l) is the package's table."""
    c = coeffs(0.2)
    validate_intruders(THREE, BOX)
    calc = spheres.SphereForceCalculator(c, BOX, "leading")
    got = calc.forces(THREE)
    P = calc.pressure("y")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", integrate.IntegrationWarning)
        ref = naive_spheres.axis_force(THREE, 0, "y", BOX.sides, P, 1e-9, _floor(P, 5.0))
    assert got[0, 1] == pytest.approx(ref, rel=NAIVE)
    assert np.all(got[:, 1] != 0.0)  # C shadows A and B along y


@pytest.mark.parametrize(
    "case", DATA["cases"], ids=lambda c: f"{c['structure']}-{c['phi']}-{len(c['spheres'])}"
)
def test_against_stored_naive_reference(case):
    bodies = [Sphere(*row) for row in case["spheres"]]
    c = coeffs(case["phi"], case["alpha"])
    got = spheres.sphere_forces(bodies, Box(*case["box"]), c, case["structure"])
    np.testing.assert_allclose(got[0], case["force_on_first"], rtol=NAIVE)


@pytest.mark.validation
@pytest.mark.slow
@pytest.mark.parametrize(
    "case", DATA["cases"], ids=lambda c: f"{c['structure']}-{c['phi']}-{len(c['spheres'])}"
)
def test_recompute_naive_reference(case):
    """Regenerates each stored value (10-15 s a component); opt in with -m validation."""
    import importlib.util

    spec = importlib.util.spec_from_file_location(
        "gen", pathlib.Path(__file__).parent / "data" / "generate_sphere_force_reference.py"
    )
    gen = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(gen)
    np.testing.assert_allclose(gen.reference_forces(case), case["force_on_first"], rtol=NAIVE)


def test_free_lengths_against_brute_force():
    rng = np.random.default_rng(7)
    for index, body in enumerate(THREE):
        for axis in "xyz":
            a = "xyz".index(axis)
            centre = np.array(body.center)
            rho = body.radius * np.sqrt(rng.random(50))
            t = 2 * math.pi * rng.random(50)
            u = centre[(a + 1) % 3] + rho * np.cos(t)
            v = centre[(a + 2) % 3] + rho * np.sin(t)
            before, after = spheres.free_lengths(THREE, index, u, v, axis, BOX)
            for k in range(u.size):
                ref = naive_spheres.free_lengths(THREE, index, u[k], v[k], axis, BOX.sides)
                np.testing.assert_allclose((before[k], after[k]), ref, rtol=EXACT, atol=EXACT)


# --- exact properties ------------------------------------------------------------------


def test_lone_sphere_feels_no_force():
    got = spheres.sphere_forces([Sphere(10.0, 50.0, 3.0, 7.0)], BOX, coeffs(), "full")
    assert np.all(got == 0.0)


def _permuted(bodies, box, shift):
    """Coordinates relabelled cyclically: new axis b holds old axis order[b] = (b - shift) % 3."""
    order = [(a - shift) % 3 for a in range(3)]
    new_box = Box(*[box.sides[o] for o in order])
    new = [Sphere(*[b.center[o] for o in order], b.radius) for b in bodies]
    return new, new_box, order


@pytest.mark.parametrize("structure", ["leading", "nonequilibrium"])
def test_relabelling_the_axes(structure):
    """A pair along y or z in a cube, and a layout of a box relabelled: the forces relabel."""
    c = coeffs(0.3)
    along_x = spheres.sphere_forces(spheres.sphere_pair(14.0, CUBE, 5.0), CUBE, c, structure)
    for axis in ("y", "z"):
        pair = spheres.sphere_pair(14.0, CUBE, 5.0, axis=axis)
        got = spheres.sphere_forces(pair, CUBE, c, structure)
        a = "xyz".index(axis)
        assert got[1, a] == pytest.approx(along_x[1, 0], rel=SYMMETRY)
    diagonal = [Sphere(20.0, 21.0, 22.0, 5.0), Sphere(26.0, 27.5, 27.0, 4.0)]
    layouts = [(diagonal, BOX), (THREE, BOX)]
    for bodies, box in layouts:
        ref = spheres.sphere_forces(bodies, box, c, structure)
        for shift in (1, 2):
            new, new_box, order = _permuted(bodies, box, shift)
            got = spheres.sphere_forces(new, new_box, c, structure)
            np.testing.assert_allclose(
                got, ref[:, order], rtol=SYMMETRY, atol=SYMMETRY * np.abs(ref).max()
            )


def test_translation_with_periodic_wrap_and_mirror():
    c = coeffs(0.2)
    ref = spheres.sphere_forces(THREE, BOX, c, "nonequilibrium")
    shift = np.array([17.3, -41.1, 29.9])
    moved = [Sphere(*((np.array(b.center) + shift) % np.array(BOX.sides)), b.radius) for b in THREE]
    got = spheres.sphere_forces(moved, BOX, c, "nonequilibrium")
    np.testing.assert_allclose(got, ref, rtol=SYMMETRY, atol=SYMMETRY * np.abs(ref).max())
    mirrored = [Sphere(BOX.lx - b.x, b.y, b.z, b.radius) for b in THREE]
    got = spheres.sphere_forces(mirrored, BOX, c, "nonequilibrium")
    np.testing.assert_allclose(
        got, ref * np.array([-1.0, 1.0, 1.0]), rtol=SYMMETRY, atol=SYMMETRY * np.abs(ref).max()
    )


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_total_force_vanishes(seed):
    """Along every line the free lengths of its spheres telescope: Sum_i F_i = 0."""
    rng = np.random.default_rng(seed)
    bodies: list[Sphere] = []
    while len(bodies) < 4:
        trial = Sphere(*(rng.random(3) * np.array(BOX.sides)), 3.0 + 4.0 * rng.random())
        try:
            validate_intruders([*bodies, trial], BOX)
        except ValueError:
            continue
        bodies.append(trial)
    got = spheres.sphere_forces(bodies, BOX, coeffs(0.3, 0.6), "nonequilibrium")
    assert np.abs(got.sum(axis=0)).max() <= 1e-8 * np.abs(got).sum()


@pytest.mark.parametrize("phi,alpha", [(0.05, 0.9), (0.2, 0.8), (0.45, 0.5)])
def test_leading_sign_is_minus_sign_of_amplitude(phi, alpha):
    """G = A / k^2: the force is linear in A, repulsive for A < 0 (every 3D fluid state)."""
    c = coeffs(phi, alpha)
    A = spheres.leading_amplitude(c)
    assert A < 0
    pair = spheres.sphere_pair(16.0, CUBE, 5.0)
    f = spheres.sphere_forces(pair, CUBE, c, "leading")[1, 0]
    assert np.sign(f) == -np.sign(A)
    flipped = spheres.sphere_forces(pair, CUBE, c, "leading", integrand=lambda k: -A / k**2)
    assert flipped[1, 0] == pytest.approx(-f, rel=SYMMETRY)


@pytest.mark.parametrize("structure", spheres.STRUCTURES)
def test_integrand_hook_reproduces_each_reading(structure):
    c = coeffs(0.3)
    pair = spheres.sphere_pair(13.0, CUBE, 5.0)
    ref = spheres.sphere_forces(pair, CUBE, c, structure)[1, 0]
    got = spheres.sphere_forces(
        pair, CUBE, c, structure, integrand=lambda k: spheres.pressure_integrand(k, c, structure)
    )[1, 0]
    assert got == pytest.approx(ref, rel=SYMMETRY)


def test_sphere_pair_positions():
    a, b = spheres.sphere_pair(12.0, BOX, 4.0, axis="y")
    assert a.center == (30.0, 19.0, 27.5) and b.center == (30.0, 31.0, 27.5)
    assert a.radius == b.radius == 4.0


def test_bad_inputs_raise():
    c3 = coeffs()
    with pytest.raises(ValueError, match="dimensions=3"):
        spheres.sphere_forces(THREE, BOX, hydro.HydroCoefficients.from_state(0.2, 0.8))
    with pytest.raises(ValueError, match="two-dimensional"):
        spheres.sphere_forces(THREE, Box.square(60.0), c3)
    with pytest.raises(ValueError, match="disk"):
        spheres.sphere_forces([Disk(3.0, 4.0, 2.0)], BOX, c3)
    with pytest.raises(ValueError, match="overlap"):
        spheres.sphere_forces([Sphere(10, 10, 10, 5), Sphere(19, 10, 10, 5)], BOX, c3)
    with pytest.raises(ValueError, match="axis"):
        spheres.sphere_forces(THREE, BOX, c3, axes=["w"])  # type: ignore[list-item]
    with pytest.raises(ValueError, match="distance"):
        spheres.sphere_pair(0.0, BOX, 4.0)


def test_intruder_forces_dispatches_a_three_dimensional_box():
    from drivengas.geometry import Box
    from drivengas.theory import force, hydro, spheres

    box = Box.cube(120.0)
    pair = spheres.sphere_pair(30.0, box, 8.0)
    coeffs = hydro.HydroCoefficients.from_state(0.2, 0.8, dimensions=3)
    direct = spheres.sphere_forces(pair, box, coeffs, "leading")
    np.testing.assert_array_equal(force.intruder_forces(pair, box, coeffs, "leading"), direct)
    only_x = force.intruder_forces(pair, box, coeffs, "leading", axes=("x",))
    np.testing.assert_array_equal(only_x[:, 0], direct[:, 0])
    assert np.isnan(only_x[:, 1:]).all()
