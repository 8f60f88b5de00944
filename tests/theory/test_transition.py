"""The density phi_c where the force between the two disks changes sign."""

from __future__ import annotations

import pytest

from drivengas.geometry import Box, Disk
from drivengas.theory import enskog, force, hydro, transition

# brentq on A(phi) to 1e-14; the scan-and-refine of transition_density to xtol = 1e-7.
ROOT = 1e-6
# The paper: "phi_c ~ 0.57 for alpha = 0.8" (Sec. III, from the leading terms),
# i.e. two significant digits.
PAPER_PHI_C = 0.57
PAPER_DIGITS = 0.005
# Relative step around a root at which the sign of the force is checked.
STEP = 1e-3


def test_leading_transition_density_value():
    phi_c = transition.leading_transition_density()
    assert phi_c == pytest.approx(0.5707424, abs=1e-7)
    assert phi_c == pytest.approx(PAPER_PHI_C, abs=PAPER_DIGITS)
    # it is the root of A(phi) / (A_nn T) = g''/2 - (2/3) g' dlnf/dn (unit R)
    for alpha in (0.3, 0.8, 0.99):
        for T in (0.5, 1.0):
            c = hydro.HydroCoefficients.from_state(phi_c, alpha, temperature=T)
            A = force.leading_amplitude(c)
            scale = abs(0.5 * T * float(enskog.d2g_dn2(phi_c)) * hydro.snn_leading_coefficient(c))
            assert abs(A) < 1e-10 * scale


@pytest.mark.parametrize("alpha", [0.6, 0.8, 0.9])
@pytest.mark.parametrize("distance", [30.0, 55.0])
def test_leading_reading_transition_is_universal(alpha, distance):
    phi_c = transition.transition_density(alpha, distance, "leading")
    assert phi_c == pytest.approx(transition.leading_transition_density(), abs=ROOT)
    assert transition.transition_densities(alpha, distance, "leading") == [phi_c]


@pytest.mark.parametrize("alpha", [0.6, 0.8])
def test_full_reading_has_no_transition(alpha):
    assert transition.transition_density(alpha, 30.0, "full") is None
    assert transition.transition_densities(alpha, 30.0, "full") == []


@pytest.mark.parametrize("alpha,distance", [(0.8, 30.0), (0.6, 45.0), (0.9, 25.0)])
def test_nonequilibrium_root_is_a_sign_change(alpha, distance):
    roots = transition.transition_densities(alpha, distance, "nonequilibrium")
    assert roots, "the nonequilibrium reading changes sign at alpha = 0.8 (measured phi_c = 0.441)"
    box = Box.square(force.REFERENCE_BOX)
    layout = force.pair_layout(distance, box)
    for phi_c in roots:
        below = transition.force_along_pair(
            phi_c * (1 - STEP), alpha, layout, box, "nonequilibrium"
        )
        above = transition.force_along_pair(
            phi_c * (1 + STEP), alpha, layout, box, "nonequilibrium"
        )
        assert below * above < 0
    assert transition.transition_density(alpha, distance, "nonequilibrium") == roots[0]
    # repulsive (F_B > 0) below the first root
    assert transition.force_along_pair(0.5 * roots[0], alpha, layout, box, "nonequilibrium") > 0


def test_collisional_noise_moves_only_the_nonequilibrium_root():
    # the extra noise is in the temperature equation: it leaves the k -> 0
    # limit of S_nn, S_nT (momentum noise alone), hence the leading reading,
    # and changes the finite-k structure the nonequilibrium reading integrates
    leading = transition.transition_densities(0.8, 30.0, "leading", collisional_noise=True)
    assert leading == transition.transition_densities(0.8, 30.0, "leading")
    roots = transition.transition_densities(0.8, 30.0, "nonequilibrium", collisional_noise=True)
    paper = transition.transition_densities(0.8, 30.0, "nonequilibrium")
    assert len(roots) == len(paper) == 1
    assert abs(roots[0] - paper[0]) > 100 * ROOT
    box = Box.square(force.REFERENCE_BOX)
    layout = force.pair_layout(30.0, box)
    below, above = (
        transition.force_along_pair(roots[0] * f, 0.8, layout, box, "nonequilibrium", None, True)
        for f in (1 - STEP, 1 + STEP)
    )
    assert below > 0 > above


def test_elastic_gas_has_no_transition():
    assert transition.transition_densities(1.0, 30.0, "nonequilibrium") == []
    assert transition.transition_densities(1.0, 30.0, "leading") == []


def test_custom_layout_and_box():
    box = Box(150.0, 120.0)
    layout = (Disk(50.0, 60.0, 8.0), Disk(80.0, 60.0, 8.0))
    phi_c = transition.transition_density(0.8, structure="leading", box=box, intruders=layout)
    assert phi_c == pytest.approx(transition.leading_transition_density(), abs=ROOT)


def test_bad_inputs_raise():
    with pytest.raises(ValueError, match="1.1"):
        transition.transition_density(1.1, 30.0)
    with pytest.raises(ValueError, match="'guess'"):
        transition.transition_density(0.8, 30.0, "guess")
    with pytest.raises(ValueError, match="overlap"):
        transition.transition_density(0.8, 15.0)


def test_identically_vanishing_force_is_not_a_transition():
    # L = 60 R, R_I = 3 R, D_AB = 9 R: at low density the cut-off 2 pi / l* admits no
    # mode between the intruders, so the force is exactly zero there, with no sign change.
    box = Box.square(60.0)
    layout = force.pair_layout(9.0, box, radius=3.0)
    low = transition.force_along_pair(transition.PHI_SCAN[0], 0.8, layout, box, "leading")
    assert low == 0.0
    roots = transition.transition_densities(0.8, 9.0, "leading", box, layout)
    assert roots == pytest.approx([transition.leading_transition_density()], abs=1e-6)
