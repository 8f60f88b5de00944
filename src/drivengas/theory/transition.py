"""The transition density phi_c where the force between two intruders changes sign.

Contract: :func:`transition_densities` lists every sign change of the force
on intruder B in phi in [0.01, 0.75] (below 0.01 the mean free path
outgrows the paper's box), or, with ``dimensions=3``, in the volume
fraction in [0.01, 0.494] between two spheres; :func:`transition_density`
returns the first (the repulsion-to-attraction threshold of the paper's
Fig. 3b), or None; :func:`beyond_fluid_range` says whether a phi_c lies
past the hard-disk (hard-sphere) fluid.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from drivengas.geometry import MAX_GAS_PHI, Box, Intruder, Sphere, validate_intruders
from drivengas.theory import enskog, hard_spheres, hydro
from drivengas.theory.force import (
    REFERENCE_ALPHA,
    REFERENCE_BOX,
    REFERENCE_DISTANCE,
    REFERENCE_INTRUDER_RADIUS,
    QuadratureOptions,
    Structure,
    check_structure,
    intruder_forces,
    pair_layout,
)

PHI_SCAN = np.concatenate((np.linspace(0.01, 0.7, 24), [enskog.MAX_PHI]))
"""Area fractions at which the force's sign is sampled before refinement."""

PHI_SCAN_3D = np.concatenate((np.linspace(0.01, 0.49, 17), [hard_spheres.MAX_PHI]))
"""Volume fractions at which the force between spheres is sampled (the same step, 0.03)."""


def phi_scan(dimensions: int = 2) -> np.ndarray:
    """:data:`PHI_SCAN` (2D) or :data:`PHI_SCAN_3D` (3D); ValueError for other ``dimensions``."""
    enskog.for_dimensions(dimensions)
    return PHI_SCAN if dimensions == 2 else PHI_SCAN_3D


def beyond_fluid_range(phi_gas: float, dimensions: int = 2) -> bool:
    """Whether the gas's packing fraction ``phi_gas`` lies beyond the fluid of ``dimensions``.

    In 2D: beyond the hard-disk fluid, > MAX_GAS_PHI (below).  In 3D: beyond
    the freezing point of hard spheres, eta > 0.494 (Hoover & Ree 1968,
    :data:`drivengas.theory.hard_spheres.MAX_PHI`), which is also the
    largest volume fraction the theory accepts; a phi_c there is a root of
    the formulas only, as :func:`leading_transition_density` in 3D.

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
        Area (volume) fraction of the homogeneous gas [1].
    dimensions : {2, 3}, default 2
        Spatial dimension.

    Returns
    -------
    bool
        True when phi_gas > :data:`~drivengas.geometry.MAX_GAS_PHI` (2D),
        > :data:`~drivengas.theory.hard_spheres.MAX_PHI` (3D).
    """
    if enskog.for_dimensions(dimensions) is hard_spheres:
        return bool(phi_gas > hard_spheres.MAX_PHI)
    return bool(phi_gas > MAX_GAS_PHI)


def force_along_pair(
    phi_gas: float,
    alpha: float,
    intruders: Sequence[Intruder] | Sequence[Sphere],
    box: Box,
    structure: Structure,
    options: QuadratureOptions | None = None,
    collisional_noise: bool = False,
) -> float:
    """x force on the second intruder [T_MF / R], the repulsive one for :func:`pair_layout`.

    ``phi_gas`` is the homogeneous gas's area fraction, or its volume
    fraction when ``box`` is three-dimensional (then the intruders are
    spheres, :func:`drivengas.theory.spheres.sphere_forces`);
    ``collisional_noise``: see
    :meth:`drivengas.theory.hydro.HydroCoefficients.from_state`.
    """
    coeffs = hydro.HydroCoefficients.from_state(
        phi_gas, alpha, collisional_noise=collisional_noise, dimensions=box.dimensions
    )
    if box.dimensions == 3:
        from drivengas.theory import spheres

        forces = spheres.sphere_forces(
            list(intruders),  # type: ignore[arg-type]
            box,
            coeffs,
            structure,
            options,
            validate=False,
            indices=[1],
            axes=["x"],
        )
        return float(forces[1, 0])
    forces = intruder_forces(
        intruders,  # type: ignore[arg-type]
        box,
        coeffs,
        structure,
        options,
        validate=False,
        indices=[1],
        axes=["x"],
    )
    return float(forces[1, 0])


def reference_pair(
    distance: float, box: Box, radius: float = REFERENCE_INTRUDER_RADIUS
) -> tuple[Intruder, Intruder] | tuple[Sphere, Sphere]:
    """The paper's pair at ``distance`` [R] along x: two disks, or two spheres in a 3D ``box``.

    Radius ``radius`` [R] (the paper's 10 R), centred on the box's centre
    line, B on the positive side (:func:`drivengas.theory.force.pair_layout`,
    :func:`drivengas.theory.spheres.sphere_pair`).
    """
    if box.dimensions == 3:
        from drivengas.theory import spheres

        return spheres.sphere_pair(distance, box, radius)
    return pair_layout(distance, box, radius=radius)


def transition_densities(
    alpha: float = REFERENCE_ALPHA,
    distance: float = REFERENCE_DISTANCE,
    structure: Structure = "nonequilibrium",
    box: Box | None = None,
    intruders: Sequence[Intruder] | Sequence[Sphere] | None = None,
    options: QuadratureOptions | None = None,
    xtol: float = 1e-7,
    collisional_noise: bool = False,
    dimensions: int = 2,
) -> list[float]:
    """Every area fraction in (0.01, 0.75] where the force on intruder B changes sign.

    With ``dimensions=3``: every volume fraction in (0.01, 0.494] where the
    force between two spheres changes sign.  The force is sampled on
    :data:`PHI_SCAN` (:data:`PHI_SCAN_3D`) and each sign change refined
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
        Default: the paper's square box of side 200 R (in 3D the cube of
        side 200 R).
    intruders : tuple of Disk or Ellipse, or of Sphere, optional
        Default: two disks (spheres) of radius 10 R at ``distance``
        (:func:`reference_pair`).  The force is the x force on the second.
    options : QuadratureOptions, optional
        Resolution of the force integrals.
    xtol : float
        Absolute tolerance on phi_c.
    collisional_noise : bool, default False
        Add the shot noise of the collisional energy losses to the
        temperature equation (not in the paper;
        :func:`drivengas.theory.hydro.collisional_loss_noise`).
    dimensions : {2, 3}, default 2
        Spatial dimension; a given ``box`` must have as many sides.

    Returns
    -------
    list of float
        Ascending phi_c values; empty when the force keeps its sign.
    """
    from scipy.optimize import brentq

    check_structure(structure)
    scan = phi_scan(dimensions)
    if not 0.0 < alpha <= 1.0:
        raise ValueError(f"alpha = {alpha} is outside the allowed range (0, 1]")
    if box is None:
        box = Box.square(REFERENCE_BOX) if dimensions == 2 else Box.cube(REFERENCE_BOX)
    elif box.dimensions != dimensions:
        raise ValueError(
            f"box {box.sides} has {box.dimensions} sides: dimensions = {dimensions} needs "
            f"{dimensions}"
        )
    if intruders is None:
        intruders = reference_pair(distance, box)
    validate_intruders(list(intruders), box)
    if alpha == 1.0 and structure != "full":
        return []  # elastic: no nonequilibrium fluctuations, G = 0 identically

    def force(phi_gas: float) -> float:
        return force_along_pair(
            phi_gas, alpha, intruders, box, structure, options, collisional_noise
        )

    values = np.array([force(p) for p in scan])
    # Exactly zero samples are skipped: in a small box at low density the mean free
    # path exceeds every free length, no mode fits between the intruders and the
    # force vanishes identically; a zero is a transition only if the sign differs
    # on its two sides, which the bracket over the neighbouring nonzero samples finds.
    nonzero = np.flatnonzero(values != 0.0)
    roots = [
        float(brentq(force, scan[i], scan[j], xtol=xtol))
        for i, j in zip(nonzero[:-1], nonzero[1:], strict=True)
        if values[i] * values[j] < 0
    ]
    return sorted(roots)


def transition_density(
    alpha: float = REFERENCE_ALPHA,
    distance: float = REFERENCE_DISTANCE,
    structure: Structure = "nonequilibrium",
    box: Box | None = None,
    intruders: Sequence[Intruder] | Sequence[Sphere] | None = None,
    options: QuadratureOptions | None = None,
    collisional_noise: bool = False,
    dimensions: int = 2,
) -> float | None:
    """The lowest phi_c of :func:`transition_densities`, or None without a sign change."""
    roots = transition_densities(
        alpha,
        distance,
        structure,
        box,
        intruders,
        options,
        collisional_noise=collisional_noise,
        dimensions=dimensions,
    )
    return roots[0] if roots else None


def leading_transition_density(dimensions: int = 2) -> float:
    """phi_c of the ``leading`` reading: the root of A(phi), the same for every alpha and distance.

    A = g' A_nT + T g'' A_nn / 2 and A_nT / A_nn = -(2T/3) d ln f / dn (in
    any dimension) give g''/2 = (2/3) g'(n) d ln f/dn.  In 2D (Henderson)
    the root is phi_c = 0.5707, the paper's "phi_c ~ 0.57 for alpha = 0.8".
    In 3D (Carnahan-Starling) the condition is the polynomial
    (eta^2 - 4 eta + 2)(eta^4 - 2 eta^3 + 3 eta^2 - eta - 1) = 0, whose root
    in (0, 1) is eta_c = 2 - sqrt(2) = 0.5858: beyond the hard-sphere fluid
    (freezing at 0.494, :func:`beyond_fluid_range`), so in the leading
    reading the force between spheres is repulsive at every fluid density.
    """
    from scipy.optimize import brentq

    eos = enskog.for_dimensions(dimensions)

    def amplitude_sign(phi: float) -> float:
        # A / (A_nn T) [R^D]; A_nn > 0.
        return 0.5 * float(eos.d2g_dn2(phi)) - (2.0 / 3.0) * float(eos.dg_dn(phi)) * float(
            eos.dlnf_dn(phi)
        )

    return float(brentq(amplitude_sign, 0.05, 0.74, xtol=1e-14))
