"""The compiled force path: each kernel against an independent evaluation of the same step.

The whole path against the vectorised NumPy route of ``force_numpy.py`` (to
round-off); its pieces against NumPy, SciPy and ``geometry`` bit for bit
where they perform the same operations (chords, the floor modulo, Brent's
iterates, Clenshaw's recurrence, complex division), and to round-off where
the order of a sum differs.  The Enskog functions' scalar route against
their array route, bit for bit.
"""

from __future__ import annotations

import inspect
import math

import numpy as np
import pytest
from numpy.polynomial import chebyshev as cheb
from scipy.optimize import brentq

from drivengas.geometry import Box, Disk, Ellipse, validate_intruders
from drivengas.theory import enskog, force, hydro
from drivengas.theory._kernels import numeric
from drivengas.theory._kernels import pressure as kp
from drivengas.theory._kernels import structure as ks
from drivengas.theory._kernels import surface as ksurf
from tests.theory import force_numpy

# The two routes perform the same arithmetic in a different order (sums over
# nodes, complex products, the Chebyshev series): round-off, relative to the
# largest force of a layout.  The closed-form S(k) cancels to ~1e-13 between
# its terms, which the nonequilibrium reading's G - G_inf amplifies.
ROUTES = 1e-12
L = 200.0
BOX = Box.square(L)


def coeffs(phi=0.3, alpha=0.7):
    return hydro.HydroCoefficients.from_state(phi, alpha)


def random_layouts(box, count, seed):
    rng = np.random.default_rng(seed)
    layouts = []
    while len(layouts) < count:
        n = int(rng.integers(2, 5))
        b = rng.uniform(2.0, 9.0, n)
        layout = [
            Ellipse(rng.uniform(0, box.lx), rng.uniform(0, box.ly), bi * r, bi, t)
            for bi, r, t in zip(b, rng.uniform(1.0, 2.5, n), rng.uniform(0, np.pi, n), strict=True)
        ]
        try:
            validate_intruders(layout, box)
        except ValueError:
            continue
        if all(force.facing_images(layout, i, "x", box) for i in range(n)):
            layouts.append(layout)  # every intruder feels a force along x
    return layouts


LAYOUTS = {
    "disks": (0.236, 0.8, BOX, list(force.pair_layout(30.0, BOX))),
    # l* = 10.3 R > the gap near y = 0: a kink on each side of B
    "disks-kink": (0.05, 0.8, BOX, list(force.pair_layout(21.0, BOX))),
    "ellipses-kink": (
        0.236,
        0.8,
        BOX,
        list(force.pair_layout(21.5, BOX, "ellipse", a=10, b=5, theta_a=0.0, theta_b=0.25)),
    ),
    "three-disks": (0.3, 0.8, BOX, [Disk(L / 2 + s * 35.0, L / 2, 10.0) for s in (-1, 0, 1)]),
    **{
        f"random-{i}": (0.3, 0.7, Box(100.0, 80.0), layout)
        for i, layout in enumerate(random_layouts(Box(100.0, 80.0), 3, seed=11))
    },
}


@pytest.mark.parametrize("structure", force.STRUCTURES)
@pytest.mark.parametrize("name", list(LAYOUTS))
def test_forces_match_the_numpy_route(name, structure):
    phi, alpha, box, layout = LAYOUTS[name]
    c = coeffs(phi, alpha)
    got = force.intruder_forces(layout, box, c, structure)
    ref = force_numpy.intruder_forces(layout, box, c, structure)
    scale = np.max(np.abs(ref))
    assert scale > 0
    np.testing.assert_allclose(got, ref, rtol=0, atol=ROUTES * scale)


@pytest.mark.parametrize("max_depth", [0, 3, 12])
def test_adaptive_halving_matches_the_numpy_route(max_depth):
    """Few surface nodes and a tight tolerance: pieces are halved down to max_depth."""
    c = coeffs(0.236, 0.8)
    options = force.QuadratureOptions(surface_nodes=3, rtol=1e-13, max_depth=max_depth)
    _, _, box, layout = LAYOUTS["ellipses-kink"]
    got = force.intruder_forces(layout, box, c, "nonequilibrium", options)
    ref = force_numpy.intruder_forces(layout, box, c, "nonequilibrium", options)
    np.testing.assert_allclose(got, ref, rtol=0, atol=ROUTES * np.max(np.abs(ref)))


@pytest.mark.parametrize("structure", force.STRUCTURES)
def test_pressure_table_matches_the_numpy_route(structure):
    c = coeffs(0.3, 0.7)
    P = force.FluctuationPressure(c, structure, L, 150.0)
    ref = force_numpy.Pressure(c, structure, L, 150.0)
    lengths = np.geomspace(0.5, 199.0, 40)
    np.testing.assert_allclose(
        P(lengths), ref(lengths), rtol=0, atol=ROUTES * np.max(np.abs(ref(lengths)))
    )
    # the antiderivative's coefficients, NumPy's chebint against the kernel's
    table = P.table[kp.HEADER :]
    np.testing.assert_allclose(table, ref.coef, rtol=0, atol=ROUTES * np.max(np.abs(ref.coef)))
    q = np.geomspace(P.q_min / 2, 2 * P.k_max, 30)  # clipped outside [q_min, k_max]
    np.testing.assert_allclose(
        P.q_integral(q), ref.q_integral(q), rtol=0, atol=ROUTES * np.max(np.abs(ref.q_integral(q)))
    )
    assert P.q_integral(np.array([P.k_max, 3 * P.k_max])) == pytest.approx([0.0, 0.0], abs=1e-15)


def test_a_custom_integrand_is_called_once_on_the_tables_grid():
    c = coeffs(force.REFERENCE_PHI, force.REFERENCE_ALPHA)
    options = force.QuadratureOptions(chebyshev_degree=20, ky_nodes=30)
    calls = []

    def G(k):
        calls.append(k.copy())
        return np.where(k > 0.3, force.pressure_integrand(k, c, "nonequilibrium"), 0.0)

    layout = force.pair_layout(30.0, BOX)
    got = force.intruder_forces(layout, BOX, c, "nonequilibrium", options, integrand=G)
    assert len(calls) == 1  # one square box: one table for both axes
    (k,) = calls
    P = force.FluctuationPressure(c, "nonequilibrium", L, L, options, G)
    assert k.shape == ((options.chebyshev_degree + 1) * options.ky_nodes,)
    assert np.all(k >= P.k_perp) and np.all(k <= math.sqrt(2) * P.k_max * (1 + 1e-15))
    ref = force_numpy.intruder_forces(layout, BOX, c, "nonequilibrium", options, G)
    np.testing.assert_allclose(got, ref, rtol=0, atol=ROUTES * np.max(np.abs(ref)))


def test_chords_equal_geometrys():
    rng = np.random.default_rng(5)
    shapes = [Disk(30.0, 40.0, 7.0), Ellipse(60.0, 20.0, 9.0, 3.0, 0.7), Ellipse(10, 90, 5, 5, 2.0)]
    bodies = force._bodies(shapes)
    for j, shape in enumerate(shapes):
        for axis, name in ((0, "x"), (1, "y")):
            perp = "y" if name == "x" else "x"
            centre, half = (shape.y, shape.half_extent(perp)) if name == "x" else (
                shape.x, shape.half_extent(perp))  # fmt: skip
            lines = np.concatenate(
                (centre + half * rng.uniform(-1.2, 1.2, 200), [centre - half, centre + half])
            )
            lo, hi = shape.chord(lines, name)
            got = np.array([ksurf.chord(bodies, j, float(t), axis) for t in lines])
            np.testing.assert_array_equal(got[:, 0], lo)
            np.testing.assert_array_equal(got[:, 1], hi)
            assert np.isnan(lo).any() and (~np.isnan(lo)).any()


def test_wrap_is_the_floor_modulo():
    rng = np.random.default_rng(2)
    d = np.concatenate(
        (rng.uniform(-L, L, 2000), rng.uniform(-5 * L, 5 * L, 200), -rng.uniform(0, 1e-13, 50),
         [0.0, -0.0, -1e-300, L, -L, 2 * L, -L * (1 - 1e-16)])
    )  # fmt: skip
    got = np.array([numeric.floor_mod(float(x), L) for x in d])
    np.testing.assert_array_equal(got.view(np.uint64), np.mod(d, L).view(np.uint64))


def test_kinks_are_scipys_brentq():
    """Brent's method in the kernel takes SciPy's iterates: the same root, bit for bit."""
    c = coeffs(0.05, 0.8)
    layout = force.pair_layout(21.0, BOX)
    bodies = force._bodies(layout)
    images = force.facing_images(layout, 1, "x", BOX)
    image_of, shift, count = force._images_arrays(images, len(layout))
    cutoff = 2 * math.pi / force.k_max(c.phi_gas)

    def excess(t, side):
        lengths = ksurf.free_lengths(bodies, 1, t, 0, L, image_of, shift, count)
        return lengths[side] - cutoff

    y = L / 2  # the pair's axis: D_in = 1 R there, 21 R at the rim, across l* = 10.3 R
    brackets = [(y, y + 9.9), (y - 9.9, y), (y + 9.9, y)]
    for a, b in brackets:
        assert excess(a, 0) * excess(b, 0) < 0
        got = ksurf._cutoff_crossing(bodies, 1, 0, L, image_of, shift, count, 0, cutoff, a, b)
        ref = brentq(excess, a, b, args=(0,), xtol=1e-13 * (1 + abs(b)))
        assert got == ref
        assert abs(excess(got, 0)) < 1e-9


def test_clenshaw_is_numpys_chebval():
    rng = np.random.default_rng(8)
    coef = rng.normal(size=34)
    t = np.concatenate((rng.uniform(-1, 1, 100), [-1.0, 1.0, 0.0]))
    out = np.empty(t.size)
    kp._clenshaw_many(coef, t, out)
    np.testing.assert_array_equal(out, cheb.chebval(t, coef))
    assert kp._clenshaw(coef, 0.3) == cheb.chebval(0.3, coef)


@pytest.mark.parametrize("phi,alpha", [(0.05, 0.9), (0.236, 0.8), (0.6, 0.5)])
def test_compiled_integrand_equals_hydros(phi, alpha):
    """G(k) from the compiled closed form against NumPy's, on the table's grid."""
    c = coeffs(phi, alpha)
    state = force.IntegrandState(c)
    P = force.FluctuationPressure(c, "full", L, L)
    q = np.empty(33)
    kp.chebyshev_q(force._chebyshev_nodes(32)[0], P.q_min, P.k_max, q)
    ky, _ = force._ky_rule(40, P.k_perp, P.k_max)
    k = np.sqrt(q[:, None] ** 2 + ky[None, :] ** 2)
    for structure, subtracted in (("full", 0.0), ("nonequilibrium", state.g_inf)):
        G = np.empty(k.shape)
        ks.integrand_grid(q, ky, state.state, state.g_prime, state.half_t_g_second, subtracted, G)
        ref = force.pressure_integrand(k, c, structure)
        full = force.pressure_integrand(k, c, "full")
        np.testing.assert_allclose(G, ref, rtol=0, atol=ROUTES * np.max(np.abs(full)))


def test_real_quotients_divide_as_numpy():
    rng = np.random.default_rng(4)
    a, b, d = (rng.normal(size=(3, 500)) + 1j * rng.normal(size=(3, 500))) * rng.lognormal(
        0, 4, (3, 500)
    )
    d[:50] = d[:50].real  # real denominators take the first branch
    got = np.array([ks.real_quotients(x, y, z) for x, y, z in zip(a, b, d, strict=True)])
    np.testing.assert_array_equal(got[:, 0], (a / d).real)
    np.testing.assert_array_equal(got[:, 1], (b / d).real)


ENSKOG = [
    name
    for name, f in inspect.getmembers(enskog, inspect.isfunction)
    if not name.startswith("_")
    and f.__module__ == enskog.__name__
    and set(inspect.signature(f).parameters) <= {"phi", "n", "T", "alpha", "noise", "R", "m"}
]


@pytest.mark.parametrize("name", ENSKOG)
def test_enskog_scalars_are_the_arrays_bits(name):
    """A float in gives a float out, with the bits of the same element of an array."""
    f = getattr(enskog, name)
    params = list(inspect.signature(f).parameters)
    rng = np.random.default_rng(9)
    values = {
        "phi": rng.uniform(1e-3, 0.75, 300), "n": rng.uniform(1e-3, 0.2, 300),
        "T": rng.lognormal(0, 1, 300), "alpha": rng.uniform(0.05, 1.0, 300),
        "noise": rng.lognormal(0, 2, 300), "R": rng.choice([0.5, 1.0, 2.0], 300),
        "m": rng.choice([1.0, 3.0], 300),
    }  # fmt: skip
    array = np.asarray(f(*(values[p] for p in params)))
    for i in range(0, 300, 7):
        scalar = f(*(float(values[p][i]) for p in params))
        for s, a in zip(np.atleast_1d(scalar), np.atleast_1d(array[..., i]), strict=True):
            assert np.float64(s).view(np.uint64) == np.float64(a).view(np.uint64)
    scalar = f(*(float(values[p][0]) for p in params))
    assert all(isinstance(s, float) for s in (scalar if isinstance(scalar, tuple) else (scalar,)))


def test_integrand_state_is_the_public_functions():
    c = coeffs(0.236, 0.8)
    state = force.IntegrandState(c)
    assert (state.g_prime, state.half_t_g_second) == force.integrand_weights(c)
    assert state.amplitude == force.leading_amplitude(c)
    assert state.g_inf == force.large_k_integrand(c)
    assert state.k_max == force.k_max(c.phi_gas, c.R)
    np.testing.assert_array_equal(state.state, hydro.state_vector(c))
    # one state for both tables of a calculator, even in a rectangular box
    calc = force.ForceCalculator(c, Box(200.0, 150.0), "full")
    assert calc.pressure("x").state is calc.pressure("y").state
    assert calc.pressure("x") is not calc.pressure("y")


def test_requests_indices_and_axes():
    c = coeffs()
    layout = [
        Disk(60.0, 80.0, 9.0),
        Ellipse(95.0, 88.0, 11.0, 4.0, 0.6),
        Ellipse(75, 120, 8, 5, 2.2),
    ]
    calc = force.ForceCalculator(c, BOX, "nonequilibrium")
    every = calc.forces(layout)
    some = calc.forces(layout, indices=[-1, 0], axes=["y"])
    assert np.all(np.isnan(some[:, 0])) and np.isnan(some[1, 1])
    assert some[2, 1] == every[2, 1] and some[0, 1] == every[0, 1]
    assert np.all(np.isnan(calc.forces(layout, indices=[])))
    with pytest.raises(IndexError, match="index 3 is out of range for 3 intruders"):
        calc.forces(layout, indices=[3])
    with pytest.raises(IndexError, match="-4"):
        force.free_lengths(layout, -4, np.array([80.0]), "x", BOX)
    P = calc.pressure("x")
    assert force.axis_force(layout, 1, "x", BOX, P) == every[1, 0]


def test_phi_gas_and_its_alias():
    """The theory's area fraction is the gas's, phi_gas; phi= names it too."""
    c = hydro.HydroCoefficients.from_state(phi_gas=0.3, alpha=0.8)
    assert c == hydro.HydroCoefficients.from_state(0.3, 0.8)
    assert c == hydro.HydroCoefficients.from_state(phi=0.3, alpha=0.8)
    assert c.phi == c.phi_gas == 0.3
    with pytest.raises(TypeError, match="not both"):
        hydro.HydroCoefficients.from_state(0.3, 0.8, phi=0.3)
    with pytest.raises(TypeError, match="alpha"):
        hydro.HydroCoefficients.from_state(0.3)
    k = np.array([0.1, 1.0])
    from drivengas.theory import figures

    one = figures.structure_factor_curves(k, phi_gas=0.2)
    other = figures.structure_factor_curves(k, phi=0.2)
    assert one.attrs["phi"] == 0.2
    np.testing.assert_array_equal(one.S_nn.values, other.S_nn.values)
