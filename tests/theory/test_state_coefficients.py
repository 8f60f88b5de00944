"""Every Enskog quantity of a state in one pass, and the HydroCoefficients built from it.

:func:`drivengas.theory.enskog.state_coefficients` is compared with the
single-quantity functions of each dimension's module (the readable
reference: the same floats, in 2D and in 3D), with the
d-dimensional formulas of :mod:`drivengas.theory.hard_spheres` at d = 2
and 3 (an independent form of the same physics), and
:meth:`HydroCoefficients.from_state` with the fields those functions give.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from drivengas.theory import enskog, hard_spheres, hydro

# The d-dimensional formulas against their expansion in phi.
ROUND_OFF = 1e-13

STATES_2D = [(phi, alpha) for phi in (0.05, 0.2, 0.36, 0.5, 0.7) for alpha in (0.5, 0.8, 1.0)]
STATES_3D = [(phi, alpha) for phi in (0.05, 0.2, 0.35, 0.49) for alpha in (0.5, 0.8, 1.0)]
# (T, R, m): reduced units, and a gas where none of them is 1.
SCALES = [(1.0, 1.0, 1.0), (2.3, 0.7, 1.9)]


def reference(eos, name, phi, alpha, T, R, m):
    """The field ``name`` of :class:`StateCoefficients` from the function of that name."""
    f = getattr(eos, name)
    if name in ("contact_value", "compressibility_factor", "df_dn", "dg_dn"):
        return f(phi)
    if name in ("number_density", "d2g_dn2", "dlnf_dn", "mean_free_path"):
        return f(phi, R)
    if name == "pressure":
        return f(phi, T, R)
    if name == "dp_drho":
        return f(phi, T, m)
    if name in ("cooling_rate", "noise_for_temperature"):
        return f(phi, alpha, T, R, m)
    return f(phi, T, R, m)


def test_every_field_has_its_reference_function():
    for eos in (enskog, hard_spheres):
        for name in enskog.StateCoefficients._fields:
            assert callable(getattr(eos, name)), (eos.__name__, name)


@pytest.mark.parametrize(
    ("dimensions", "phi", "alpha"),
    [(2, *s) for s in STATES_2D] + [(3, *s) for s in STATES_3D],
)
@pytest.mark.parametrize(("T", "R", "m"), SCALES)
def test_every_field_is_its_reference_function_to_the_bit(dimensions, phi, alpha, T, R, m):
    eos = enskog.for_dimensions(dimensions)
    s = enskog.state_coefficients(phi, alpha, T, R, m, dimensions=dimensions)
    for name, value in s._asdict().items():
        assert value == reference(eos, name, phi, alpha, T, R, m), name
    assert eos.state_coefficients(phi, alpha, T, R, m) == s


@pytest.mark.parametrize("dimensions", [2, 3])
@pytest.mark.parametrize(("T", "R", "m"), SCALES)
def test_transport_is_the_d_dimensional_enskog_formulas(dimensions, T, R, m):
    # hard_spheres' *_in functions: the unexpanded Garzo-Dufty forms in any d.
    d = dimensions
    eos = enskog.for_dimensions(d)
    for phi in (0.05, 0.3, 0.45):
        s = enskog.state_coefficients(phi, 0.7, T, R, m, d)
        chi = eos.contact_value(phi)
        rho = s.number_density * m
        expected = {
            "collision_frequency": hard_spheres.collision_frequency_in(phi, chi, T, R, m, d),
            "mean_free_path": hard_spheres.mean_free_path_in(phi, chi, R, d),
            "shear_viscosity": hard_spheres.shear_viscosity_in(phi, chi, T, R, m, d),
            "bulk_viscosity": hard_spheres.bulk_viscosity_in(phi, chi, T, R, m, d),
            "thermal_conductivity": hard_spheres.thermal_conductivity_in(phi, chi, T, R, m, d),
            "longitudinal_kinematic_viscosity": hard_spheres.longitudinal_viscosity_in(
                phi, chi, T, R, m, d
            )
            / rho,
            "noise_for_temperature": m
            * hard_spheres.gamma_loss_in(R, m, d)
            * (1 - 0.7**2)
            * s.number_density
            * chi
            * T**1.5
            / d,
        }
        for name, value in expected.items():
            assert getattr(s, name) == pytest.approx(value, rel=ROUND_OFF), (d, phi, name)
        # the steady state: Gamma = m zeta T / 2
        assert s.noise_for_temperature == pytest.approx(m * s.cooling_rate * T / 2, rel=ROUND_OFF)


def test_arrays_broadcast_as_the_single_states():
    phi = np.array([0.1, 0.3, 0.6])
    s = enskog.state_coefficients(phi, 0.8, 1.5)
    for i, p in enumerate(phi):
        one = enskog.state_coefficients(float(p), 0.8, 1.5)
        for name in s._fields:
            assert np.shape(getattr(s, name)) == phi.shape, name
            assert getattr(s, name)[i] == pytest.approx(getattr(one, name), rel=ROUND_OFF), name


def test_other_dimensions_are_refused():
    with pytest.raises(ValueError, match="must be 2 or 3"):
        enskog.state_coefficients(0.3, 0.8, dimensions=4)


def _hydro_reference(eos, phi, alpha, T, R, m):
    """The fields of HydroCoefficients from the single-quantity functions."""
    n = eos.number_density(phi, R)
    return {
        "n": n,
        "rho": n * m,
        "noise": eos.noise_for_temperature(phi, alpha, T, R, m),
        "pressure": eos.pressure(phi, T, R),
        "dp_drho": eos.dp_drho(phi, T, m),
        "omega": eos.collision_frequency(phi, T, R, m),
        "dlnf_dn": eos.dlnf_dn(phi, R),
        "nu": eos.kinematic_viscosity(phi, T, R, m),
        "nu_l": eos.longitudinal_kinematic_viscosity(phi, T, R, m),
        "kappa": eos.thermal_conductivity(phi, T, R, m),
        "dg_dn": eos.dg_dn(phi),
        "d2g_dn2": eos.d2g_dn2(phi, R),
        "mean_free_path": eos.mean_free_path(phi, R),
    }


@pytest.mark.parametrize(
    ("dimensions", "phi", "alpha"),
    [(2, *s) for s in STATES_2D] + [(3, *s) for s in STATES_3D],
)
@pytest.mark.parametrize(("T", "R", "m"), SCALES)
def test_hydro_coefficients_are_the_reference_functions(dimensions, phi, alpha, T, R, m):
    c = hydro.HydroCoefficients.from_state(phi, alpha, T, R=R, m=m, dimensions=dimensions)
    eos = enskog.for_dimensions(dimensions)
    for name, ref in _hydro_reference(eos, phi, alpha, T, R, m).items():
        value = getattr(c, name)
        assert type(value) is float, name
        assert value == ref, name
    # what the force recipe reads from the fields
    assert hydro.integrand_weights(c) == (eos.dg_dn(phi), 0.5 * T * eos.d2g_dn2(phi, R))
    assert hydro.hydrodynamic_cutoff(c) == 2 * math.pi / max(eos.mean_free_path(phi, R), 2 * R)


@pytest.mark.parametrize("dimensions", [2, 3])
def test_from_state_is_the_dataclass_its_constructor_makes(dimensions):
    c = hydro.HydroCoefficients.from_state(0.3, 0.8, 1.2, noise=0.4, dimensions=dimensions)
    names = [f.name for f in dataclasses.fields(c)]
    assert sorted(vars(c)) == sorted(names)
    rebuilt = hydro.HydroCoefficients(**{name: getattr(c, name) for name in names})
    assert rebuilt == c and hash(rebuilt) == hash(c)
    assert dataclasses.replace(c) == c
    assert c.noise == 0.4
    with pytest.raises(dataclasses.FrozenInstanceError):
        c.alpha = 0.5  # type: ignore[misc]


def test_leading_coefficients_keep_their_forms():
    # Eq:SnnApp and Eq:SnTApp written out, against the shared-bracket evaluation.
    for dimensions, phi in ((2, 0.36), (2, 0.65), (3, 0.3)):
        c = hydro.HydroCoefficients.from_state(phi, 0.8, dimensions=dimensions)
        n, p, T, rho, D = c.n, c.pressure, c.temperature, c.rho, c.dimensions
        inel = 1 - c.alpha**2
        bracket = (2 * n * p * c.dlnf_dn - 3 * rho * c.dp_drho) * (
            6 * p**2
            + 2 * D * n**2 * p * T * c.dlnf_dn
            + 9 * inel * n * c.nu_l * c.omega * rho * T / 2
        )
        a_nn = -27 * c.omega**2 * T**2 * n**3 * rho * inel**2 / (4 * D * bracket)
        a_nt = 9 * c.omega**2 * T**3 * n**3 * rho * inel**2 * c.dlnf_dn / (2 * D * bracket)
        assert hydro.snn_leading_coefficient(c) == pytest.approx(a_nn, rel=ROUND_OFF)
        assert hydro.snt_leading_coefficient(c) == pytest.approx(a_nt, rel=ROUND_OFF)
        gp, half_t_gpp = hydro.integrand_weights(c)
        assert hydro.leading_amplitude(c) == pytest.approx(
            gp * a_nt + half_t_gpp * a_nn, rel=1e-12, abs=1e-15 * abs(gp * a_nt)
        )
