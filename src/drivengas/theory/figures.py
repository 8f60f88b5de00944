"""The paper's theory figures as xarray Datasets.

Contract: each ``force_vs_*`` / ``*_map`` / ``transition_diagram`` function
computes one figure's data and returns a Dataset whose variables carry
``units`` and ``long_name`` and whose attributes record the state point, so
that :func:`drivengas.io.write_dataset` stores it with its provenance and
:mod:`drivengas.plot` draws it.

Forces are on intruder B along x [T_MF/R], positive = repulsive, for the
paper's pair (:func:`drivengas.theory.force.pair_layout`): A and B on the x
axis, D_AB apart, in a square box of side 200 R, gas at phi = 3000 pi / 200^2,
alpha = 0.8 unless given.

Every function takes ``collisional_noise`` (default False: the paper's
theory), passed to :meth:`drivengas.theory.hydro.HydroCoefficients.from_state`
and recorded as the attribute ``collisional_noise`` (0 or 1).  The gas's
area fraction is ``phi_gas`` (also accepted as ``phi=``; default the
paper's), recorded as the attribute ``phi``.

The ``*_3d`` functions are the same figures for two spheres in a cube
(:mod:`drivengas.theory.spheres`), ``phi`` then the volume fraction and the
attribute ``dimensions`` = 3; :func:`finite_size` puts 2D and 3D side by
side, against the box side.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import xarray as xr
from numpy.typing import ArrayLike

from drivengas.geometry import Box
from drivengas.theory import hydro
from drivengas.theory.force import (
    REFERENCE_ALPHA,
    REFERENCE_BOX,
    REFERENCE_DISTANCE,
    REFERENCE_INTRUDER_RADIUS,
    REFERENCE_PHI,
    STRUCTURES,
    ForceCalculator,
    QuadratureOptions,
    Structure,
    pair_layout,
)
from drivengas.theory.spheres import SphereForceCalculator, sphere_pair
from drivengas.theory.transition import transition_density

FORCE_ATTRS = {"units": "T_MF/R", "long_name": "force on intruder B along x (positive: repulsive)"}


def _structure_coord(structures: Sequence[Structure]) -> xr.DataArray:
    return xr.DataArray(
        list(structures),
        dims="structure",
        attrs={"long_name": "structure-factor reading"},
    )


def _state_attrs(
    phi_gas: float | None,
    alpha: float | None,
    box: Box,
    collisional_noise: bool,
    **extra: object,
) -> dict[str, object]:
    attrs: dict[str, object] = {
        "box_lx": box.lx,
        "box_ly": box.ly,
        "length_unit": "R (gas-disk radius)",
        "force_unit": "T_MF/R",
        "k_space": "d^2k/(2 pi)^2 over both signs of k_x, k_y; k_perp = 2 pi/L; "
        "k_max = 2 pi/max(l*, 2R)",
        # netCDF attributes hold no booleans
        "collisional_noise": int(collisional_noise),
    }
    # the attribute keeps its name: phi, the gas's area fraction
    extra.update(phi=phi_gas, alpha=alpha)
    attrs.update({k: v for k, v in extra.items() if v is not None})
    return attrs


def structure_factor_curves(
    k: ArrayLike | None = None,
    phi_gas: float | None = None,
    alpha: float = REFERENCE_ALPHA,
    box_side: float = REFERENCE_BOX,
    collisional_noise: bool = False,
    *,
    phi: float | None = None,
    dimensions: int = 2,
) -> xr.Dataset:
    """S_nn, S_nT, S_TT, S_ll (longitudinal) and S_tt (transverse velocity) against k.

    ``full`` is the Lyapunov solution, ``leading`` the 1/k^2 forms of
    ``Eq:SnnApp``/``Eq:SnTApp`` (NaN for the other components), and
    ``equilibrium`` the k -> infinity limit.  Default k: from 2 pi / L to 2 pi / R.
    With ``dimensions`` = 3 those of hard spheres (phi the volume fraction,
    S per R^3, S_tt per transverse component), in a cube of side ``box_side``.
    """
    phi_gas = hydro.phi_gas_argument(phi_gas, phi, REFERENCE_PHI)
    box, _, _ = _pair_geometry(dimensions, box_side)
    coeffs = hydro.HydroCoefficients.from_state(
        phi_gas, alpha, collisional_noise=collisional_noise, dimensions=dimensions
    )
    if k is None:
        k = np.geomspace(2.0 * np.pi / box_side, 2.0 * np.pi, 200)
    k = np.asarray(k, dtype=float)
    S = hydro.structure_factors(k, coeffs).real
    eq = hydro.equilibrium_structure_factors(coeffs)
    names = {"nn": (0, 0), "nT": (0, 1), "TT": (1, 1), "ll": (2, 2), "tt": (3, 3)}
    d = dimensions
    units = {
        "nn": f"1/R^{d}",
        "nT": "T_MF",
        "TT": f"T_MF^2 R^{d}",
        "ll": f"T_MF R^{d}/m",
        "tt": f"T_MF R^{d}/m",
    }
    long_names = {
        "nn": "density-density S_nn",
        "nT": "density-temperature S_nT",
        "TT": "temperature-temperature S_TT",
        "ll": "longitudinal velocity S_par",
        "tt": "transverse velocity S_perp",
    }
    leading = {
        "nn": hydro.snn_leading(k, coeffs),
        "nT": hydro.snt_leading(k, coeffs),
    }
    data = {}
    for name, (i, j) in names.items():
        values = np.stack(
            (
                S[:, i, j],
                leading.get(name, np.full(k.size, np.nan)),
                np.full(k.size, eq[name]),
            )
        )
        data[f"S_{name}"] = (
            ("model", "k"),
            values,
            {"units": units[name], "long_name": long_names[name]},
        )
    return xr.Dataset(
        data,
        coords={
            "model": ("model", ["full", "leading", "equilibrium"]),
            "k": ("k", k, {"units": "1/R", "long_name": "wave number |k|"}),
        },
        attrs=_dimension_attrs(
            _state_attrs(phi_gas, alpha, box, collisional_noise, figure="S(k)", t_mf=1.0),
            dimensions,
            box_side,
        ),
    )


def _pair_geometry(dimensions: int, box_side: float):
    """The box, the pair maker (distance, box, radius) and the force calculator of a dimension."""
    if dimensions == 3:
        return Box.cube(box_side), sphere_pair, SphereForceCalculator
    if dimensions != 2:
        raise ValueError(f"dimensions = {dimensions!r} must be 2 or 3")
    return Box.square(box_side), lambda d, box, r: pair_layout(d, box, radius=r), ForceCalculator


def _fraction_name(dimensions: int) -> str:
    return "area fraction" if dimensions == 2 else "volume fraction"


def _dimension_attrs(attrs: dict[str, object], dimensions: int, box_side: float):
    return attrs if dimensions == 2 else _attrs_3d(attrs, box_side)


def force_vs_distance(
    distances: ArrayLike | None = None,
    phi_gas: float | None = None,
    alpha: float = REFERENCE_ALPHA,
    structures: Sequence[Structure] = STRUCTURES,
    box_side: float = REFERENCE_BOX,
    radius: float = REFERENCE_INTRUDER_RADIUS,
    options: QuadratureOptions | None = None,
    collisional_noise: bool = False,
    *,
    phi: float | None = None,
    dimensions: int = 2,
) -> xr.Dataset:
    """Force between two disks against their distance D_AB (paper Fig. 3a, and its log-log inset).

    Default distances: 80 values from just over contact (2 R_I + 0.5 R) to
    L/2, where the force vanishes by symmetry.  ``dimensions=3``: two
    spheres in a cube, ``phi_gas`` a volume fraction.
    """
    phi_gas = hydro.phi_gas_argument(phi_gas, phi, REFERENCE_PHI)
    box, make_pair, calculator = _pair_geometry(dimensions, box_side)
    if distances is None:
        distances = np.linspace(2 * radius + 0.5, 0.5 * box_side, 80)
    distances = np.asarray(distances, dtype=float)
    coeffs = hydro.HydroCoefficients.from_state(
        phi_gas, alpha, collisional_noise=collisional_noise, dimensions=dimensions
    )
    force = np.empty((len(structures), distances.size))
    for i, structure in enumerate(structures):
        calc = calculator(coeffs, box, structure, options)
        for j, d in enumerate(distances):
            layout = make_pair(float(d), box, radius)
            force[i, j] = calc.forces(layout, indices=[1], axes=["x"])[1, 0]
    figure = "3a" if dimensions == 2 else "3a in 3D"
    return xr.Dataset(
        {"force": (("structure", "distance"), force, FORCE_ATTRS)},
        coords={
            "structure": _structure_coord(structures),
            "distance": ("distance", distances, {"units": "R", "long_name": "D_AB"}),
        },
        attrs=_dimension_attrs(
            _state_attrs(
                phi_gas, alpha, box, collisional_noise, figure=figure, intruder_radius=radius
            ),
            dimensions,
            box_side,
        ),
    )


def force_vs_phi(
    phis: ArrayLike | None = None,
    alpha: float = REFERENCE_ALPHA,
    distance: float = REFERENCE_DISTANCE,
    structures: Sequence[Structure] = STRUCTURES,
    box_side: float = REFERENCE_BOX,
    radius: float = REFERENCE_INTRUDER_RADIUS,
    options: QuadratureOptions | None = None,
    collisional_noise: bool = False,
    *,
    dimensions: int = 2,
) -> xr.Dataset:
    """Force between two disks against the area fraction (paper Fig. 3b), with phi_c per reading.

    ``dimensions=3``: two spheres against the volume fraction, by default
    48 values in [0.02, 0.49], the hard-sphere fluid; phi_c is NaN where the
    force keeps its sign (every reading, at the default state:
    :func:`drivengas.theory.transition.transition_density`).
    """
    box, make_pair, calculator = _pair_geometry(dimensions, box_side)
    if phis is None:
        phis = np.linspace(0.02, 0.74, 73) if dimensions == 2 else np.linspace(0.02, 0.49, 48)
    phis = np.asarray(phis, dtype=float)
    layout = make_pair(distance, box, radius)
    force = np.empty((len(structures), phis.size))
    phi_c = np.full(len(structures), np.nan)
    for i, structure in enumerate(structures):
        for j, phi_gas in enumerate(phis):
            coeffs = hydro.HydroCoefficients.from_state(
                float(phi_gas), alpha, collisional_noise=collisional_noise, dimensions=dimensions
            )
            calc = calculator(coeffs, box, structure, options)
            force[i, j] = calc.forces(layout, validate=j == 0, indices=[1], axes=["x"])[1, 0]
        root = transition_density(
            alpha, distance, structure, box, layout, options, collisional_noise,
            dimensions=dimensions,
        )  # fmt: skip
        phi_c[i] = np.nan if root is None else root
    fraction = _fraction_name(dimensions)
    return xr.Dataset(
        {
            "force": (("structure", "phi"), force, FORCE_ATTRS),
            "phi_c": (
                "structure",
                phi_c,
                {"units": "1", "long_name": f"{fraction} where the force changes sign"},
            ),
        },
        coords={
            "structure": _structure_coord(structures),
            "phi": ("phi", phis, {"units": "1", "long_name": fraction}),
        },
        attrs=_dimension_attrs(
            _state_attrs(
                None,
                alpha,
                box,
                collisional_noise,
                figure="3b" if dimensions == 2 else "3b in 3D",
                distance=distance,
                intruder_radius=radius,
            ),  # fmt: skip
            dimensions,
            box_side,
        ),
    )


def force_vs_eccentricity(
    b_values: ArrayLike | None = None,
    area_radius: float = REFERENCE_INTRUDER_RADIUS,
    theta: float = 0.5 * np.pi,
    phi_gas: float | None = None,
    alpha: float = REFERENCE_ALPHA,
    distance: float = REFERENCE_DISTANCE,
    structures: Sequence[Structure] = STRUCTURES,
    box_side: float = REFERENCE_BOX,
    options: QuadratureOptions | None = None,
    collisional_noise: bool = False,
    *,
    phi: float | None = None,
) -> xr.Dataset:
    """Force between two ellipses of constant area pi a b = pi R_I^2 (paper Fig. 5).

    Both ellipses at orientation ``theta`` [rad] (paper: pi/2, major axes
    along y); ``force_ratio`` is the force over that between the two disks of
    radius R_I.  Plot it against ``eccentricity`` (Fig. 5a) or ``b`` (5b).
    """
    phi_gas = hydro.phi_gas_argument(phi_gas, phi, REFERENCE_PHI)
    box = Box.square(box_side)
    if b_values is None:
        b_values = np.linspace(2.0, area_radius, 41)
    b = np.asarray(b_values, dtype=float)
    a = area_radius**2 / b
    coeffs = hydro.HydroCoefficients.from_state(phi_gas, alpha, collisional_noise=collisional_noise)
    force = np.empty((len(structures), b.size))
    circle = np.empty(len(structures))
    for i, structure in enumerate(structures):
        calc = ForceCalculator(coeffs, box, structure, options)
        circle[i] = calc.forces(pair_layout(distance, box, radius=area_radius), indices=[1])[1, 0]
        for j in range(b.size):
            layout = pair_layout(
                distance, box, "ellipse", a=a[j], b=b[j], theta_a=theta, theta_b=theta
            )
            force[i, j] = calc.forces(layout, indices=[1], axes=["x"])[1, 0]
    return xr.Dataset(
        {
            "force": (("structure", "b"), force, FORCE_ATTRS),
            "force_ratio": (
                ("structure", "b"),
                force / circle[:, None],
                {"units": "1", "long_name": "F / F(two disks of equal area)"},
            ),
            "circle_force": ("structure", circle, FORCE_ATTRS),
        },
        coords={
            "structure": _structure_coord(structures),
            "b": ("b", b, {"units": "R", "long_name": "semi-minor axis b"}),
            "a": ("b", a, {"units": "R", "long_name": "semi-major axis a"}),
            "eccentricity": (
                "b",
                np.sqrt(1.0 - (b / a) ** 2),
                {"units": "1", "long_name": "eccentricity"},
            ),
        },
        attrs=_state_attrs(
            phi_gas, alpha, box, collisional_noise, figure="5", distance=distance, theta=theta
        ),
    )


def force_vs_orientation(
    thetas: ArrayLike | None = None,
    a: float = 10.0,
    b: float = 5.0,
    phi_gas: float | None = None,
    alpha: float = REFERENCE_ALPHA,
    distance: float = REFERENCE_DISTANCE,
    structures: Sequence[Structure] = STRUCTURES,
    box_side: float = REFERENCE_BOX,
    options: QuadratureOptions | None = None,
    collisional_noise: bool = False,
    *,
    phi: float | None = None,
) -> xr.Dataset:
    """Force between two ellipses against theta_A (paper Fig. 6).

    ``mode`` "parallel" is theta_B = theta_A, "mirror" is theta_B = pi -
    theta_A; ``force_ratio`` is over the force at theta_A = theta_B = 0.
    Angles in radians.
    """
    phi_gas = hydro.phi_gas_argument(phi_gas, phi, REFERENCE_PHI)
    box = Box.square(box_side)
    if thetas is None:
        thetas = np.linspace(0.0, np.pi, 91)
    thetas = np.asarray(thetas, dtype=float)
    modes = ("parallel", "mirror")
    coeffs = hydro.HydroCoefficients.from_state(phi_gas, alpha, collisional_noise=collisional_noise)
    force = np.empty((len(structures), len(modes), thetas.size))
    at_zero = np.empty(len(structures))
    for i, structure in enumerate(structures):
        calc = ForceCalculator(coeffs, box, structure, options)
        zero = pair_layout(distance, box, "ellipse", a=a, b=b, theta_a=0.0, theta_b=0.0)
        at_zero[i] = calc.forces(zero, indices=[1], axes=["x"])[1, 0]
        for m, mode in enumerate(modes):
            for j, ta in enumerate(thetas):
                tb = ta if mode == "parallel" else np.pi - ta
                layout = pair_layout(distance, box, "ellipse", a=a, b=b, theta_a=ta, theta_b=tb)
                force[i, m, j] = calc.forces(layout, indices=[1], axes=["x"])[1, 0]
    return xr.Dataset(
        {
            "force": (("structure", "mode", "theta_a"), force, FORCE_ATTRS),
            "force_ratio": (
                ("structure", "mode", "theta_a"),
                force / at_zero[:, None, None],
                {"units": "1", "long_name": "F / F(theta_A = theta_B = 0)"},
            ),
        },
        coords={
            "structure": _structure_coord(structures),
            "mode": ("mode", list(modes), {"long_name": "theta_B = theta_A or pi - theta_A"}),
            "theta_a": ("theta_a", thetas, {"units": "rad", "long_name": "theta_A"}),
        },
        attrs=_state_attrs(
            phi_gas, alpha, box, collisional_noise, figure="6", distance=distance, a=a, b=b
        ),
    )


def orientation_map(
    n_angles: int = 91,
    a: float = 10.0,
    b: float = 5.0,
    phi_gas: float | None = None,
    alpha: float = REFERENCE_ALPHA,
    distance: float = REFERENCE_DISTANCE,
    structure: Structure = "nonequilibrium",
    box_side: float = REFERENCE_BOX,
    options: QuadratureOptions | None = None,
    collisional_noise: bool = False,
    *,
    phi: float | None = None,
) -> xr.Dataset:
    """Force between two ellipses over theta_A x theta_B in [0, pi]^2 (paper Fig. 7).

    ``n_angles`` = 91 samples each angle every 2 degrees.  Only the x force
    on B is computed (the paper's F).
    """
    phi_gas = hydro.phi_gas_argument(phi_gas, phi, REFERENCE_PHI)
    box = Box.square(box_side)
    thetas = np.linspace(0.0, np.pi, n_angles)
    coeffs = hydro.HydroCoefficients.from_state(phi_gas, alpha, collisional_noise=collisional_noise)
    calc = ForceCalculator(coeffs, box, structure, options)
    force = np.empty((n_angles, n_angles))
    for i, ta in enumerate(thetas):
        for j, tb in enumerate(thetas):
            layout = pair_layout(distance, box, "ellipse", a=a, b=b, theta_a=ta, theta_b=tb)
            force[i, j] = calc.forces(layout, validate=False, indices=[1], axes=["x"])[1, 0]
    return xr.Dataset(
        {"force": (("theta_a", "theta_b"), force, FORCE_ATTRS)},
        coords={
            "theta_a": ("theta_a", thetas, {"units": "rad", "long_name": "theta_A"}),
            "theta_b": ("theta_b", thetas, {"units": "rad", "long_name": "theta_B"}),
        },
        attrs=_state_attrs(
            phi_gas,
            alpha,
            box,
            collisional_noise,
            figure="7",
            distance=distance,
            a=a,
            b=b,
            structure=structure,
        ),
    )


def transition_diagram(
    alphas: ArrayLike | None = None,
    distances: ArrayLike | None = None,
    structures: Sequence[Structure] = ("leading", "nonequilibrium"),
    box_side: float = REFERENCE_BOX,
    radius: float = REFERENCE_INTRUDER_RADIUS,
    options: QuadratureOptions | None = None,
    collisional_noise: bool = False,
) -> xr.Dataset:
    """phi_c(alpha, D_AB): where the force between two disks changes sign (NaN: never).

    The ``full`` reading is attractive at every density (no phi_c), so it
    is left out by default.
    """
    box = Box.square(box_side)
    alphas = np.asarray(np.linspace(0.5, 0.98, 13) if alphas is None else alphas, dtype=float)
    if distances is None:
        distances = np.linspace(2 * radius + 2.0, 0.45 * box_side, 12)
    distances = np.asarray(distances, dtype=float)
    phi_c = np.full((len(structures), alphas.size, distances.size), np.nan)
    for s, structure in enumerate(structures):
        for i, alpha in enumerate(alphas):
            for j, d in enumerate(distances):
                layout = pair_layout(float(d), box, radius=radius)
                root = transition_density(
                    float(alpha), float(d), structure, box, layout, options, collisional_noise
                )
                phi_c[s, i, j] = np.nan if root is None else root
    return xr.Dataset(
        {
            "phi_c": (
                ("structure", "alpha", "distance"),
                phi_c,
                {"units": "1", "long_name": "transition area fraction phi_c"},
            )
        },
        coords={
            "structure": _structure_coord(structures),
            "alpha": ("alpha", alphas, {"units": "1", "long_name": "restitution coefficient"}),
            "distance": ("distance", distances, {"units": "R", "long_name": "D_AB"}),
        },
        attrs=_state_attrs(
            None, None, box, collisional_noise, figure="phase diagram", intruder_radius=radius
        ),
    )


# --- three dimensions ---------------------------------------------------------------
# Two spheres of radius R_I on the x axis of a cube (spheres.sphere_pair), at the
# paper's numbers read in 3D: volume fraction 0.2356, D_AB = 30 R, R_I = 10 R,
# L = 200 R, alpha = 0.8.


def _attrs_3d(attrs: dict[str, object], box_side: float) -> dict[str, object]:
    attrs.update(
        dimensions=3,
        box_lz=box_side,
        k_space="d^3k/(2 pi)^3 over both signs of k_x, k_y, k_z; k_y0 = 2 pi/L_y, "
        "k_z0 = 2 pi/L_z; k_max = 2 pi/max(l*, 2R)",
    )
    return attrs


def force_vs_distance_3d(*args, **kwargs) -> xr.Dataset:
    """:func:`force_vs_distance` of two spheres (Fig. 3a in 3D); ``phi_gas`` a volume fraction."""
    return force_vs_distance(*args, dimensions=3, **kwargs)


def force_vs_phi_3d(*args, **kwargs) -> xr.Dataset:
    """:func:`force_vs_phi` of two spheres against the volume fraction (Fig. 3b in 3D)."""
    return force_vs_phi(*args, dimensions=3, **kwargs)


def transition_diagram_3d(
    alphas: ArrayLike | None = None,
    distances: ArrayLike | None = None,
    structures: Sequence[Structure] = ("leading", "nonequilibrium"),
    box_side: float = REFERENCE_BOX,
    radius: float = REFERENCE_INTRUDER_RADIUS,
    options: QuadratureOptions | None = None,
    collisional_noise: bool = False,
) -> xr.Dataset:
    """phi_c(alpha, D_AB) between two spheres (NaN: no sign change in the hard-sphere fluid).

    The leading reading's phi_c is 2 - sqrt(2) = 0.586 at every alpha and
    distance, beyond freezing (0.494), so its column is NaN throughout
    (:func:`drivengas.theory.transition.leading_transition_density`).
    """
    box = Box.cube(box_side)
    alphas = np.asarray(np.linspace(0.5, 0.98, 7) if alphas is None else alphas, dtype=float)
    if distances is None:
        distances = np.linspace(2 * radius + 2.0, 0.45 * box_side, 6)
    distances = np.asarray(distances, dtype=float)
    phi_c = np.full((len(structures), alphas.size, distances.size), np.nan)
    for s, structure in enumerate(structures):
        for i, alpha in enumerate(alphas):
            for j, d in enumerate(distances):
                pair = sphere_pair(float(d), box, radius)
                root = transition_density(
                    float(alpha), float(d), structure, box, pair, options, collisional_noise,
                    dimensions=3,
                )  # fmt: skip
                phi_c[s, i, j] = np.nan if root is None else root
    return xr.Dataset(
        {
            "phi_c": (
                ("structure", "alpha", "distance"),
                phi_c,
                {"units": "1", "long_name": "transition volume fraction phi_c"},
            )
        },
        coords={
            "structure": _structure_coord(structures),
            "alpha": ("alpha", alphas, {"units": "1", "long_name": "restitution coefficient"}),
            "distance": ("distance", distances, {"units": "R", "long_name": "D_AB"}),
        },
        attrs=_attrs_3d(
            _state_attrs(
                None,
                None,
                box,
                collisional_noise,
                figure="phase diagram in 3D",
                intruder_radius=radius,
            ),  # fmt: skip
            box_side,
        ),
    )


FINITE_SIZE_RATIOS = (2.0, 3.0, 4.0, 6.0, 8.0, 12.0, 16.0)
"""Box sides L / D_AB of :func:`finite_size`: the doublings 2-4-8-16 and 3-6-12."""


def doubling_increments(ratios: ArrayLike, force: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """F(2L) - F(L) along the last axis of ``force`` for every L whose double is sampled.

    Returns the L / D_AB of each increment's lower end and the increments
    (same units as ``force``).
    """
    ratios = np.asarray(ratios, dtype=float)
    force = np.asarray(force, dtype=float)
    lower = [i for i, r in enumerate(ratios) if np.any(np.isclose(ratios, 2 * r, rtol=1e-12))]
    upper = [int(np.flatnonzero(np.isclose(ratios, 2 * ratios[i], rtol=1e-12))[0]) for i in lower]
    return ratios[lower], force[..., upper] - force[..., lower]


def extrapolated_limit(box_sides: ArrayLike, force: ArrayLike) -> np.ndarray:
    """F(L -> infinity) of a 3D force: F = F_inf + (a ln L + b) / L through the three largest L.

    The form of the approach in 3D (``docs/physics/three-dimensions-force.md``):
    the modes that a box of side L removes from the free lengths' integrals
    are slabs of width ~ 2 pi / L, each weighing ~ ln L with G ~ A / k^2.
    ``box_sides`` [R] along the last axis of ``force``; returns F_inf in the
    units of ``force``.
    """
    sides = np.asarray(box_sides, dtype=float)
    force = np.asarray(force, dtype=float)
    last = np.argsort(sides)[-3:]
    L = sides[last]
    design = np.stack((np.ones(3), np.log(L) / L, 1.0 / L), axis=1)
    return np.linalg.solve(design, np.moveaxis(force[..., last], -1, 0))[0]


def finite_size(
    ratios: ArrayLike = FINITE_SIZE_RATIOS,
    phi_gas: float | None = None,
    alpha: float = REFERENCE_ALPHA,
    distance: float = REFERENCE_DISTANCE,
    radius: float = REFERENCE_INTRUDER_RADIUS,
    structures: Sequence[Structure] = STRUCTURES,
    options: QuadratureOptions | None = None,
    collisional_noise: bool = False,
    *,
    phi: float | None = None,
) -> xr.Dataset:
    """Force between two intruders against the box side L, in 2D (disks) and 3D (spheres).

    The paper's outlook: the force grows as ln L in 2D and tends to a limit
    in 3D.  Both at the same numbers: packing fraction ``phi_gas`` (area
    fraction in 2D, volume fraction in 3D; default 0.2356), D_AB and R_I,
    L = ratio D_AB in a square or a cube; at ratio 2 the pair sits midway
    between its images and the force vanishes.

    Besides ``force``: ``log_slope_2d``, dF/d ln L as L -> infinity in 2D,
    -A R_I / pi from the leading amplitude A of the 2D gas (the same for
    every reading: only the 1/k^2 part of G grows with the box;
    ``docs/physics/three-dimensions-force.md``), and ``limit_3d``, the 3D
    force extrapolated to L -> infinity (:func:`extrapolated_limit`).
    """
    phi_gas = hydro.phi_gas_argument(phi_gas, phi, REFERENCE_PHI)
    ratios = np.asarray(ratios, dtype=float)
    if ratios.ndim != 1 or ratios.size < 3 or not np.all(np.isfinite(ratios) & (ratios > 0)):
        raise ValueError(
            f"ratios = {ratios.tolist()} must be three or more positive, finite L / D_AB: "
            "the 3D limit is extrapolated from the three largest"
        )
    force = np.empty((2, len(structures), ratios.size))
    for d, dimensions in enumerate((2, 3)):
        coeffs = hydro.HydroCoefficients.from_state(
            phi_gas, alpha, collisional_noise=collisional_noise, dimensions=dimensions
        )
        for i, structure in enumerate(structures):
            for j, ratio in enumerate(ratios):
                side = float(ratio * distance)
                if dimensions == 2:
                    box = Box.square(side)
                    pair2 = pair_layout(distance, box, radius=radius)
                    calc2 = ForceCalculator(coeffs, box, structure, options)
                    f = calc2.forces(pair2, indices=[1], axes=["x"])
                else:
                    box = Box.cube(side)
                    pair3 = sphere_pair(distance, box, radius)
                    calc3 = SphereForceCalculator(coeffs, box, structure, options)
                    f = calc3.forces(pair3, indices=[1], axes=["x"])
                force[d, i, j] = f[1, 0]
    coeffs_2d = hydro.HydroCoefficients.from_state(
        phi_gas, alpha, collisional_noise=collisional_noise
    )
    slope = -hydro.leading_amplitude(coeffs_2d) * radius / np.pi
    return xr.Dataset(
        {
            "force": (("dimensions", "structure", "ratio"), force, FORCE_ATTRS),
            "log_slope_2d": (
                (),
                slope,
                {"units": "T_MF/R", "long_name": "asymptotic dF/d ln L in 2D, -A R_I / pi"},
            ),
            "limit_3d": (
                "structure",
                extrapolated_limit(ratios * distance, force[1]),
                {**FORCE_ATTRS, "long_name": "3D force extrapolated to L -> infinity"},
            ),
        },
        coords={
            "dimensions": ("dimensions", [2, 3], {"long_name": "spatial dimension"}),
            "structure": _structure_coord(structures),
            "ratio": ("ratio", ratios, {"units": "1", "long_name": "L / D_AB"}),
            "box": ("ratio", ratios * distance, {"units": "R", "long_name": "box side L"}),
        },
        attrs={
            "length_unit": "R (gas-particle radius)",
            "force_unit": "T_MF/R",
            "figure": "finite size",
            "phi": phi_gas,
            "alpha": alpha,
            "distance": distance,
            "intruder_radius": radius,
            "collisional_noise": int(collisional_noise),
        },
    )
