"""The transition density phi_c where the force between two intruders changes sign.

Contract: :func:`transition_densities` lists every sign change of the force
on intruder B in phi in [0.01, 0.75] (below 0.01 the mean free path
outgrows the paper's box); :func:`transition_density` returns the
first (the repulsion-to-attraction threshold of the paper's Fig. 3b), or None;
:func:`beyond_fluid_range` says whether a phi_c lies past the hard-disk fluid.
"""

from __future__ import annotations

import numpy as np

from drivengas.geometry import MAX_GAS_PHI, Box, Intruder, validate_intruders
from drivengas.theory import enskog, hydro
from drivengas.theory.force import (
    REFERENCE_ALPHA,
    REFERENCE_BOX,
    REFERENCE_DISTANCE,
    QuadratureOptions,
    Structure,
    check_structure,
    intruder_forces,
    pair_layout,
)

PHI_SCAN = np.concatenate((np.linspace(0.01, 0.7, 24), [enskog.MAX_PHI]))
"""Area fractions at which the force's sign is sampled before refinement."""


def beyond_fluid_range(phi_gas: float) -> bool:
    """Whether the gas's area fraction ``phi_gas`` lies beyond the hard-disk fluid, > MAX_GAS_PHI.

    The fluid of hard disks ends at its liquid-hexatic transition, a
    first-order one with coexistence over phi = 0.700-0.716 (Bernard &
    Krauth, Phys. Rev. Lett. 107, 155704 (2011)); beyond it the gas is no
    longer the homogeneous fluid whose Enskog equation of state and transport
    coefficients the theory uses, and a simulation cannot start from a fluid
    (:data:`~drivengas.geometry.MAX_GAS_PHI` = 0.70 is that limit).  The
    theory's formulas go on to :data:`~drivengas.theory.enskog.MAX_PHI`, so
    a phi_c in (0.70, 0.75] is the formulas' root, not a prediction for a
    granular fluid.

    Parameters
    ----------
    phi_gas : float
        Area fraction of the homogeneous gas [1].

    Returns
    -------
    bool
        True when phi_gas > :data:`~drivengas.geometry.MAX_GAS_PHI`.
    """
    return bool(phi_gas > MAX_GAS_PHI)


def force_along_pair(
    phi_gas: float,
    alpha: float,
    intruders: tuple[Intruder, ...],
    box: Box,
    structure: Structure,
    options: QuadratureOptions | None = None,
    collisional_noise: bool = False,
) -> float:
    """x force on the second intruder [T_MF / R], the repulsive one for :func:`pair_layout`.

    ``phi_gas`` is the homogeneous gas's area fraction; ``collisional_noise``:
    see :meth:`drivengas.theory.hydro.HydroCoefficients.from_state`.
    """
    coeffs = hydro.HydroCoefficients.from_state(phi_gas, alpha, collisional_noise=collisional_noise)
    forces = intruder_forces(
        intruders,
        box,
        coeffs,
        structure,
        options,
        validate=False,
        indices=[1],
        axes=["x"],
    )
    return float(forces[1, 0])


def transition_densities(
    alpha: float = REFERENCE_ALPHA,
    distance: float = REFERENCE_DISTANCE,
    structure: Structure = "nonequilibrium",
    box: Box | None = None,
    intruders: tuple[Intruder, ...] | None = None,
    options: QuadratureOptions | None = None,
    xtol: float = 1e-7,
    collisional_noise: bool = False,
) -> list[float]:
    """Every area fraction in (0.01, 0.75] where the force on intruder B changes sign.

    The force is sampled on :data:`PHI_SCAN` and each sign change refined
    by Brent's method to ``xtol``.  Sign changes between two samples that
    cancel (two roots closer than the sampling step, 0.03) are not seen, nor
    are ranges where the force vanishes identically without changing sign.

    Parameters
    ----------
    alpha : float
        Restitution coefficient.
    distance : float
        Centre-to-centre distance D_AB [R] of the paper's pair (ignored when
        ``intruders`` is given).
    structure : {"leading", "full", "nonequilibrium"}
        Structure-factor reading.
    box : Box, optional
        Default: the paper's square box of side 200 R.
    intruders : tuple of Disk or Ellipse, optional
        Default: two disks of radius 10 R at ``distance`` (:func:`pair_layout`).
        The force is the x force on the second.
    options : QuadratureOptions, optional
        Resolution of the force integrals.
    xtol : float
        Absolute tolerance on phi_c.
    collisional_noise : bool, default False
        Add the shot noise of the collisional energy losses to the
        temperature equation (not in the paper;
        :func:`drivengas.theory.hydro.collisional_loss_noise`).

    Returns
    -------
    list of float
        Ascending phi_c values; empty when the force keeps its sign.
    """
    from scipy.optimize import brentq

    check_structure(structure)
    if not 0.0 < alpha <= 1.0:
        raise ValueError(f"alpha = {alpha} is outside the allowed range (0, 1]")
    box = box or Box.square(REFERENCE_BOX)
    if intruders is None:
        intruders = pair_layout(distance, box)
    validate_intruders(list(intruders), box)
    if alpha == 1.0 and structure != "full":
        return []  # elastic: no nonequilibrium fluctuations, G = 0 identically

    def force(phi_gas: float) -> float:
        return force_along_pair(
            phi_gas, alpha, intruders, box, structure, options, collisional_noise
        )

    values = np.array([force(p) for p in PHI_SCAN])
    # Exactly zero samples are skipped: in a small box at low density the mean free
    # path exceeds every free length, no mode fits between the intruders and the
    # force vanishes identically; a zero is a transition only if the sign differs
    # on its two sides, which the bracket over the neighbouring nonzero samples finds.
    nonzero = np.flatnonzero(values != 0.0)
    roots = [
        float(brentq(force, PHI_SCAN[i], PHI_SCAN[j], xtol=xtol))
        for i, j in zip(nonzero[:-1], nonzero[1:], strict=True)
        if values[i] * values[j] < 0
    ]
    return sorted(roots)


def transition_density(
    alpha: float = REFERENCE_ALPHA,
    distance: float = REFERENCE_DISTANCE,
    structure: Structure = "nonequilibrium",
    box: Box | None = None,
    intruders: tuple[Intruder, ...] | None = None,
    options: QuadratureOptions | None = None,
    collisional_noise: bool = False,
) -> float | None:
    """The lowest phi_c of :func:`transition_densities`, or None without a sign change."""
    roots = transition_densities(
        alpha, distance, structure, box, intruders, options, collisional_noise=collisional_noise
    )
    return roots[0] if roots else None


def leading_transition_density() -> float:
    """phi_c of the ``leading`` reading: the root of A(phi), the same for every alpha and distance.

    A = g' A_nT + T g'' A_nn / 2 and A_nT / A_nn = -(2T/3) d ln f / dn give
    phi g''/(pi R^2) / 2 = (2/3) g'(n) n d ln f/dn; the paper quotes
    phi_c ~ 0.57 for alpha = 0.8.
    """
    from scipy.optimize import brentq

    def amplitude_sign(phi: float) -> float:
        # A / (A_nn T) [R^2]; A_nn > 0.
        return 0.5 * float(enskog.d2g_dn2(phi)) - (2.0 / 3.0) * float(enskog.dg_dn(phi)) * float(
            enskog.dlnf_dn(phi)
        )

    return float(brentq(amplitude_sign, 0.05, 0.74, xtol=1e-14))
