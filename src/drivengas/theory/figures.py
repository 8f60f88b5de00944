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
) -> xr.Dataset:
    """S_nn, S_nT, S_TT, S_ll (longitudinal) and S_tt (transverse velocity) against k.

    ``full`` is the Lyapunov solution, ``leading`` the 1/k^2 forms of
    ``Eq:SnnApp``/``Eq:SnTApp`` (NaN for the other components), and
    ``equilibrium`` the k -> infinity limit.  Default k: from 2 pi / L to 2 pi / R.
    """
    phi_gas = hydro.phi_gas_argument(phi_gas, phi, REFERENCE_PHI)
    coeffs = hydro.HydroCoefficients.from_state(phi_gas, alpha, collisional_noise=collisional_noise)
    if k is None:
        k = np.geomspace(2.0 * np.pi / box_side, 2.0 * np.pi, 200)
    k = np.asarray(k, dtype=float)
    S = hydro.structure_factors(k, coeffs).real
    eq = hydro.equilibrium_structure_factors(coeffs)
    names = {"nn": (0, 0), "nT": (0, 1), "TT": (1, 1), "ll": (2, 2), "tt": (3, 3)}
    units = {
        "nn": "1/R^2",
        "nT": "T_MF",
        "TT": "T_MF^2 R^2",
        "ll": "T_MF R^2/m",
        "tt": "T_MF R^2/m",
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
        attrs=_state_attrs(
            phi_gas, alpha, Box.square(box_side), collisional_noise, figure="S(k)", t_mf=1.0
        ),
    )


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
) -> xr.Dataset:
    """Force between two disks against their distance D_AB (paper Fig. 3a, and its log-log inset).

    Default distances: 80 values from just over contact (2 R_I + 0.5 R) to
    L/2, where the force vanishes by symmetry.
    """
    phi_gas = hydro.phi_gas_argument(phi_gas, phi, REFERENCE_PHI)
    box = Box.square(box_side)
    if distances is None:
        distances = np.linspace(2 * radius + 0.5, 0.5 * box_side, 80)
    distances = np.asarray(distances, dtype=float)
    coeffs = hydro.HydroCoefficients.from_state(phi_gas, alpha, collisional_noise=collisional_noise)
    force = np.empty((len(structures), distances.size))
    for i, structure in enumerate(structures):
        calc = ForceCalculator(coeffs, box, structure, options)
        for j, d in enumerate(distances):
            layout = pair_layout(float(d), box, radius=radius)
            force[i, j] = calc.forces(layout, indices=[1], axes=["x"])[1, 0]
    return xr.Dataset(
        {"force": (("structure", "distance"), force, FORCE_ATTRS)},
        coords={
            "structure": _structure_coord(structures),
            "distance": ("distance", distances, {"units": "R", "long_name": "D_AB"}),
        },
        attrs=_state_attrs(
            phi_gas, alpha, box, collisional_noise, figure="3a", intruder_radius=radius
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
) -> xr.Dataset:
    """Force between two disks against the area fraction (paper Fig. 3b), with phi_c per reading."""
    box = Box.square(box_side)
    if phis is None:
        phis = np.linspace(0.02, 0.74, 73)
    phis = np.asarray(phis, dtype=float)
    layout = pair_layout(distance, box, radius=radius)
    force = np.empty((len(structures), phis.size))
    phi_c = np.full(len(structures), np.nan)
    for i, structure in enumerate(structures):
        for j, phi_gas in enumerate(phis):
            coeffs = hydro.HydroCoefficients.from_state(
                float(phi_gas), alpha, collisional_noise=collisional_noise
            )
            calc = ForceCalculator(coeffs, box, structure, options)
            force[i, j] = calc.forces(layout, validate=j == 0, indices=[1], axes=["x"])[1, 0]
        root = transition_density(
            alpha, distance, structure, box, layout, options, collisional_noise
        )
        phi_c[i] = np.nan if root is None else root
    return xr.Dataset(
        {
            "force": (("structure", "phi"), force, FORCE_ATTRS),
            "phi_c": (
                "structure",
                phi_c,
                {"units": "1", "long_name": "area fraction where the force changes sign"},
            ),
        },
        coords={
            "structure": _structure_coord(structures),
            "phi": ("phi", phis, {"units": "1", "long_name": "area fraction"}),
        },
        attrs=_state_attrs(
            None,
            alpha,
            box,
            collisional_noise,
            figure="3b",
            distance=distance,
            intruder_radius=radius,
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
