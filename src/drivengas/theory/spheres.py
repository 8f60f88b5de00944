"""Fluctuation pressure and the fluctuation-induced force on spheres in a periodic 3D box.

Contract: :class:`SpherePressure` turns a free length along one axis into
the mean fluctuation pressure on a surface point; :func:`sphere_forces`
integrates it over the surface of every sphere of a periodic layout.

The recipe is that of :mod:`drivengas.theory.force` carried to three
dimensions (``docs/physics/three-dimensions-force.md`` derives each step):

* The integrand is G(k) = g'(n) S_nT(k) + (1/2) T g''(n) S_nn(k) [energy]
  (``Eq:PressureExp3``) with the hard-sphere g(n) and the 3D structure
  factors.

* A surface point whose free length along x is ``l`` sees the modes with
  |k_x| >= 2 pi / l::

      p(l) = Integral over 2 pi / l <= |k_x| <= k_max, k_y0 <= |k_y| <= k_max,
             k_z0 <= |k_z| <= k_max of d^3k / (2 pi)^3 G(|k|)
           = Q(2 pi / l) / pi^3,
      Q(q) = Integral_q^k_max dk_x H(k_x),
      H(k_x) = Integral_k_y0^k_max dk_y Integral_k_z0^k_max dk_z G(|k|),

  over both signs of each component (the factor 8 / (2 pi)^3).  The
  cut-offs: k_max = 2 pi / max(l*, 2R) with the hard-sphere mean free path
  l*, and k_y0 = 2 pi / L_y, k_z0 = 2 pi / L_z, each the lowest mode of the
  box along its own axis (for forces along y: k_z0 and k_x0, and so on).
  A free length shorter than 2 pi / k_max holds no mode: p = 0 there.

* The force along x on a sphere is exact for the pressure field so
  defined: F_x = Integral over its projected disk in the (y, z) plane of
  [p(l_before(y, z)) - p(l_after(y, z))] dy dz, because for a convex body
  -oint p n_x dS equals that integral; F_y and F_z likewise.  A line that
  meets no other sphere has equal free lengths (L - chord) on both sides
  and adds nothing.

Readings (``structure=``) as in 2D: ``"leading"`` (G = A / k^2, the sign
of the force that of -A), ``"full"`` (the complete S(k), G -> G_inf at
large k) and ``"nonequilibrium"`` (G - G_inf); ``integrand=`` takes any
other G(k).

Units: lengths in R, p in T / R^3, forces in T / R (with T = T_MF, in
T_MF / R).

Computation: the table of p(l) is that of the 2D force
(:mod:`drivengas.theory._kernels.pressure`: a Chebyshev interpolant of
q H(q) in ln q, integrated once), with the 3D inner integral H(q) computed
here: for ``leading`` the k_z integral in closed form and k_y by
Gauss-Legendre in ln k_y; otherwise a Gauss-Legendre product rule in
(ln k_y, ln k_z) on G evaluated once on the whole grid.  The surface
integrals are one compiled call (:mod:`drivengas.theory._kernels.surface_3d`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Literal

import numpy as np

from drivengas.geometry import Axis3, Box, Sphere, validate_intruders
from drivengas.theory import hydro
from drivengas.theory._kernels import pressure as _pressure
from drivengas.theory._kernels import surface_3d as _surface
from drivengas.theory.force import STRUCTURES as STRUCTURES  # re-exported
from drivengas.theory.force import (
    Integrand,
    QuadratureOptions,
    Structure,
    _chebyshev_nodes,
    _checked_index,
    _ky_rule,
    _requests,
    _surface_rule,
    check_structure,
)

__all__ = [
    "AXES",
    "SphereForceCalculator",
    "SpherePressure",
    "SphereState",
    "free_lengths",
    "k_max",
    "large_k_integrand",
    "leading_amplitude",
    "pressure_integrand",
    "sphere_forces",
    "sphere_pair",
]

AXES: tuple[Axis3, ...] = ("x", "y", "z")
_DEFAULT_OPTIONS = QuadratureOptions()


def _check_coefficients(coeffs: hydro.HydroCoefficients) -> None:
    dimensions = getattr(coeffs, "dimensions", 2)
    if dimensions != 3:
        raise ValueError(
            f"the coefficients are those of a {dimensions}D gas: the force on spheres needs "
            "HydroCoefficients.from_state(..., dimensions=3)"
        )


def _check_box(box: Box) -> None:
    if box.dimensions != 3:
        raise ValueError(f"the box {box.sides} is two-dimensional: spheres need a 3D box")


# --- the integrand in three dimensions --------------------------------------------


def leading_amplitude(coeffs: hydro.HydroCoefficients) -> float:
    """A [energy / R^2] of G ~ A / k^2 as k -> 0 in 3D (:func:`.hydro.leading_amplitude`)."""
    _check_coefficients(coeffs)
    return hydro.leading_amplitude(coeffs)


def large_k_integrand(coeffs: hydro.HydroCoefficients) -> float:
    """G_inf = T g'' n / (2 g') [energy] in 3D (:func:`.hydro.large_k_integrand`)."""
    _check_coefficients(coeffs)
    return hydro.large_k_integrand(coeffs)


def pressure_integrand(
    k: np.ndarray, coeffs: hydro.HydroCoefficients, structure: Structure
) -> np.ndarray:
    """G(k) [energy] of the 3D gas in the reading ``structure``, for wave numbers k > 0 [1/R].

    ``leading``: A / k^2; ``full``: g' S_nT + (T g'' / 2) S_nn of the
    closed-form S(k) (:func:`drivengas.theory.hydro.pressure_integrand_full`);
    ``nonequilibrium``: that minus G_inf.
    """
    _check_coefficients(coeffs)
    check_structure(structure)
    k = np.asarray(k, dtype=float)
    if structure == "leading":
        return hydro.leading_amplitude(coeffs) / k**2
    G = np.real(hydro.pressure_integrand_full(k, coeffs))
    if structure == "nonequilibrium":
        G = G - hydro.large_k_integrand(coeffs)
    return np.asarray(G, dtype=float)


def k_max(coeffs: hydro.HydroCoefficients) -> float:
    """k_max = 2 pi / max(l*, 2R) [1/R], l* the hard-sphere mean free path (3D coefficients)."""
    return hydro.hydrodynamic_cutoff(coeffs)


class SphereState:
    """What the 3D pressure tables take from the state point, computed when first needed.

    Parameters
    ----------
    coeffs : HydroCoefficients
        The state point of the 3D gas.
    """

    def __init__(self, coeffs: hydro.HydroCoefficients) -> None:
        self.coeffs = coeffs
        self.k_max = hydro.hydrodynamic_cutoff(coeffs)
        self._amplitude: float | None = None

    @property
    def amplitude(self) -> float:
        """A of G ~ A / k^2 [energy / R^2] (:func:`leading_amplitude`)."""
        if self._amplitude is None:
            self._amplitude = leading_amplitude(self.coeffs)
        return self._amplitude


# --- p(l) ----------------------------------------------------------------------


class SpherePressure:
    """Mean fluctuation pressure p(l) = Q(2 pi / l) / pi^3 on a surface point with free length l.

    Parameters
    ----------
    coeffs : HydroCoefficients
        The state point of the 3D gas (its temperature sets the unit of p).
    structure : {"leading", "full", "nonequilibrium"}
        Structure-factor reading.
    length_along : float
        Box side along the force [R]: free lengths are below it, and the
        table starts at q_min = 2 pi / length_along.
    lengths_across : (float, float)
        The two box sides across the force [R]: k_y0, k_z0 = 2 pi / each.
    options : QuadratureOptions, optional
        Resolution (``ky_nodes`` is the Gauss-Legendre order in each of
        ln k_y and ln k_z).
    integrand : callable, optional
        G(k) [energy] for a 1D array of wave numbers [1/R], used instead of
        the reading's (then also for ``"leading"``); called once, on
        (chebyshev_degree + 1) ky_nodes^2 wave numbers in [k0, sqrt(3) k_max].
    state : SphereState, optional
        The state's constants, if already computed.

    Attributes
    ----------
    k_max, q_min : float
        The cut-off and the smallest q [1/R].
    k_perp : tuple of float
        (k_y0, k_z0) of the two axes across the force [1/R].
    table : numpy.ndarray
        The table of :mod:`drivengas.theory._kernels.pressure`, holding Q / pi.
    """

    def __init__(
        self,
        coeffs: hydro.HydroCoefficients,
        structure: Structure,
        length_along: float,
        lengths_across: tuple[float, float],
        options: QuadratureOptions | None = None,
        integrand: Integrand | None = None,
        state: SphereState | None = None,
    ) -> None:
        check_structure(structure)
        _check_coefficients(coeffs)
        self.coeffs = coeffs
        self.structure = structure
        self.options = options or _DEFAULT_OPTIONS
        self.integrand = integrand
        self.state = SphereState(coeffs) if state is None else state
        self.k_max = self.state.k_max
        self.q_min = 2.0 * math.pi / length_along
        self.k_perp = (2.0 * math.pi / lengths_across[0], 2.0 * math.pi / lengths_across[1])
        for name, value in (
            ("box side along", self.q_min),
            ("first box side across", self.k_perp[0]),
            ("second box side across", self.k_perp[1]),
        ):
            if not value < self.k_max:
                raise ValueError(
                    f"the {name} the force ({2 * math.pi / value:g} R) holds no hydrodynamic "
                    f"mode: it must exceed 2 pi / k_max = {2 * math.pi / self.k_max:g} R"
                )
        self.table = self._tabulate()

    def inner_integral(self, q: np.ndarray) -> np.ndarray:
        """H(q) = Integral_k_y0^k_max dk_y Integral_k_z0^k_max dk_z G(sqrt(q^2 + k_y^2 + k_z^2)).

        [energy / R^2: G is an energy, dk_y dk_z an inverse area]; for ``leading`` the k_z integral
        in closed form, (A / a) arctan((k_max - k_z0) a / (a^2 + k_max k_z0))
        with a = sqrt(q^2 + k_y^2), and k_y by Gauss-Legendre in ln k_y;
        otherwise a product rule in (ln k_y, ln k_z).
        """
        q = np.asarray(q, dtype=float)
        n = self.options.ky_nodes
        K = self.k_max
        ky, wy = _ky_rule(n, self.k_perp[0], K)
        if self.integrand is None and self.structure == "leading":
            pz = self.k_perp[1]
            a = np.sqrt(q[..., None] ** 2 + ky**2)
            spread = np.arctan((K - pz) * a / (a * a + K * pz))
            return self.state.amplitude * np.sum(spread / a * (ky * wy), axis=-1)
        kz, wz = _ky_rule(n, self.k_perp[1], K)
        k = np.sqrt(q[..., None, None] ** 2 + ky[:, None] ** 2 + kz[None, :] ** 2)
        G = self._G(k.ravel()).reshape(k.shape)
        return np.einsum("...jl,j,l->...", G, ky * wy, kz * wz)

    def _G(self, k: np.ndarray) -> np.ndarray:
        if self.integrand is not None:
            return np.asarray(self.integrand(k), dtype=float)
        return pressure_integrand(k, self.coeffs, self.structure)

    def _tabulate(self) -> np.ndarray:
        """The table of Q / pi: H / pi at the Chebyshev points in ln q, then its antiderivative.

        H enters the 2D table builder as a grid of one column with unit
        weight (its ``GRID`` kind sums G k_y w over the column: H itself).
        """
        deg = self.options.chebyshev_degree
        nodes, transform_t = _chebyshev_nodes(deg)
        q = np.empty(nodes.size)
        _pressure.chebyshev_q(nodes, self.q_min, self.k_max, q)
        H = np.ascontiguousarray((self.inner_integral(q) / math.pi)[:, None])
        table = np.empty(_pressure.HEADER + deg + 2)
        one = np.ones(1)
        _pressure.build_table(
            _pressure.GRID, nodes, transform_t, one, one, H, _NO_CONSTANTS, _NO_CONSTANTS,
            self.q_min, self.k_perp[0], self.k_max, table,
        )  # fmt: skip
        return table

    def q_integral(self, q: np.ndarray) -> np.ndarray:
        """Q(q) [energy / R^3]; q clipped to [q_min, k_max], Q(k_max) = 0."""
        q = np.asarray(q, dtype=float)
        out = np.empty(q.size)
        _pressure.q_integrals(self.table, np.ascontiguousarray(q.ravel()), out)
        return math.pi * out.reshape(q.shape)

    def __call__(self, free_length: np.ndarray) -> np.ndarray:
        """p(l) = Q(2 pi / l) / pi^3 [energy / R^3] for free lengths ``l`` [R]."""
        lengths = np.asarray(free_length, dtype=float)
        out = np.empty(lengths.size)
        _pressure.pressures(self.table, np.ascontiguousarray(lengths.ravel()), out)
        return out.reshape(lengths.shape)


_NO_CONSTANTS = np.zeros(_pressure.CONSTANTS)
_NO_TABLE = np.zeros(_pressure.HEADER + 2)


# --- geometry ---------------------------------------------------------------------


def _axis_index(axis: str) -> int:
    if axis not in AXES:
        raise ValueError(f"axis = {axis!r} is not one of x, y, z")
    return AXES.index(axis)  # type: ignore[arg-type]


def _across(axis: int) -> tuple[int, int]:
    """The two axes across ``axis``, in the kernel's order (u, v)."""
    return (axis + 1) % 3, (axis + 2) % 3


def _bodies(spheres: Sequence[Sphere]) -> np.ndarray:
    """Rows [x, y, z, r] of the spheres, the kernel's description."""
    flat = [v for s in spheres for v in (s.x, s.y, s.z, s.radius)]
    return np.array(flat, dtype=float).reshape(-1, _surface.COLUMNS)


def _check_spheres(spheres: Sequence[object]) -> None:
    for i, body in enumerate(spheres):
        if not isinstance(body, Sphere):
            shape = getattr(body, "shape", type(body).__name__)
            raise ValueError(f"intruder {i} is a {shape}: a 3D box holds spheres only")


def free_lengths(
    spheres: Sequence[Sphere],
    index: int,
    u: np.ndarray,
    v: np.ndarray,
    axis: Axis3,
    box: Box,
) -> tuple[np.ndarray, np.ndarray]:
    """Free lengths on both sides of sphere ``index`` along ``axis`` [R].

    Parameters
    ----------
    spheres : sequence of Sphere
        The layout, non-overlapping in the periodic box.
    index : int
        The sphere whose surface is probed.
    u, v : numpy.ndarray
        The lines' coordinates across ``axis`` [R], inside the sphere's
        projected disk: (y, z) for x, (z, x) for y, (x, y) for z.
    axis : {"x", "y", "z"}
        Direction of the lines.
    box : Box
        The periodic 3D box.

    Returns
    -------
    before, after : numpy.ndarray
        From the entry point back to the previous surface on the line, and
        from the exit point on to the next, periodic images included; a line
        meeting no other sphere gives L - chord on both sides.
    """
    _check_box(box)
    index = _checked_index(index, len(spheres))
    u, v = np.broadcast_arrays(np.asarray(u, dtype=float), np.asarray(v, dtype=float))
    before, after = np.empty(u.size), np.empty(u.size)
    _surface.free_lengths_at(
        _bodies(spheres), index, np.ascontiguousarray(u.ravel()), np.ascontiguousarray(v.ravel()),
        _axis_index(axis), np.array(box.sides, dtype=float), before, after,
    )  # fmt: skip
    return before.reshape(u.shape), after.reshape(u.shape)


# --- forces -------------------------------------------------------------------------


class SphereForceCalculator:
    """Fluctuation-induced forces on spheres at one state point, for any number of layouts.

    Holds the state's constants and the pressure tables (one per box axis,
    shared between axes with the same sides, built on first use).

    Parameters
    ----------
    coeffs : HydroCoefficients
        The 3D gas state (``dimensions=3``); with T = 1 (T_MF) forces are in T_MF / R.
    box : Box
        The periodic 3D box (sides in R).
    structure : {"leading", "full", "nonequilibrium"}
        Structure-factor reading.
    options : QuadratureOptions, optional
        Resolution.
    integrand : callable, optional
        G(k) instead of the reading's (see :class:`SpherePressure`).
    """

    def __init__(
        self,
        coeffs: hydro.HydroCoefficients,
        box: Box,
        structure: Structure = "nonequilibrium",
        options: QuadratureOptions | None = None,
        integrand: Integrand | None = None,
    ) -> None:
        check_structure(structure)
        _check_box(box)
        _check_coefficients(coeffs)
        self.coeffs, self.box, self.structure = coeffs, box, structure
        self.options = options or _DEFAULT_OPTIONS
        self.integrand = integrand
        self._state: SphereState | None = None
        self._tables: dict[tuple[float, float, float], SpherePressure] = {}
        self._lengths = np.array(box.sides, dtype=float)

    def pressure(self, axis: Axis3) -> SpherePressure:
        """The table p(l) for forces along ``axis``."""
        a = _axis_index(axis)
        u, v = _across(a)
        sides = self.box.sides
        # the table is symmetric in the two sides across; sorted, a cube's three axes share one
        across = (min(sides[u], sides[v]), max(sides[u], sides[v]))
        key = (sides[a], *across)
        if key not in self._tables:
            if self._state is None:
                self._state = SphereState(self.coeffs)
            self._tables[key] = SpherePressure(
                self.coeffs, self.structure, sides[a], across, self.options,
                self.integrand, self._state,
            )  # fmt: skip
        return self._tables[key]

    def forces(
        self,
        spheres: Sequence[Sphere],
        validate: bool = True,
        indices: Sequence[int] | None = None,
        axes: Sequence[Axis3] = AXES,
    ) -> np.ndarray:
        """Force on every sphere, shape (n, 3) [T / R]; see :func:`sphere_forces`."""
        _check_spheres(spheres)
        if validate:
            validate_intruders(list(spheres), self.box)
        n = len(spheres)
        requests, columns = _requests(
            n, None if indices is None else tuple(indices), tuple(axes), _axis_index
        )
        if requests.shape[0] == 0:
            return np.full((n, 3), np.nan)
        tables = [self.pressure(AXES[c]).table if c in columns else _NO_TABLE for c in range(3)]
        out = np.empty((n, 3))
        o = self.options
        _surface.forces(
            _bodies(spheres), self._lengths, requests, *tables,
            *_surface_rule(int(o.surface_nodes)), float(o.rtol), int(o.max_depth), out,
        )  # fmt: skip
        return out


def sphere_forces(
    intruders: Sequence[Sphere],
    box: Box,
    coeffs: hydro.HydroCoefficients,
    structure: Structure = "nonequilibrium",
    options: QuadratureOptions | None = None,
    validate: bool = True,
    indices: Sequence[int] | None = None,
    axes: Sequence[Axis3] = AXES,
    integrand: Integrand | None = None,
) -> np.ndarray:
    """Fluctuation-induced force on every sphere, shape (n, 3) [T / R].

    Parameters
    ----------
    intruders : sequence of Sphere
        Immobile spheres in the periodic box (coordinates in R).
    box : Box
        The periodic 3D box (sides in R).
    coeffs : HydroCoefficients
        The 3D gas state; with T = 1 (T_MF) the force is in T_MF / R.
    structure : {"leading", "full", "nonequilibrium"}
        Structure-factor reading (module docstring).
    options : QuadratureOptions, optional
        Resolution.
    validate : bool, default True
        Check that the spheres fit and do not overlap.
    indices : sequence of int, optional
        Compute only these rows (the others are NaN).  Default: all.
    axes : sequence of {"x", "y", "z"}, default all three
        Compute only these components (the others are NaN).
    integrand : callable, optional
        G(k) instead of the reading's (see :class:`SpherePressure`).

    Returns
    -------
    numpy.ndarray
        Row i is (F_x, F_y, F_z) on sphere i, in the box frame.
    """
    calculator = SphereForceCalculator(coeffs, box, structure, options, integrand)
    return calculator.forces(intruders, validate, indices, axes)


def sphere_pair(
    distance: float, box: Box, radius: float, axis: Literal["x", "y", "z"] = "x"
) -> tuple[Sphere, Sphere]:
    """Spheres A and B of radius ``radius`` [R], ``distance`` [R] apart along ``axis``.

    Centred on the box's centre line: for ``axis="x"`` at
    (L_x/2 -+ D/2, L_y/2, L_z/2).  B is on the positive side of A, so a
    positive force on B along ``axis`` is repulsive.
    """
    if not distance > 0:
        raise ValueError(f"distance = {distance} must be > 0 (in R)")
    a = _axis_index(axis)
    centre = [0.5 * s for s in box.sides]
    first, second = list(centre), list(centre)
    first[a] -= 0.5 * distance
    second[a] += 0.5 * distance
    return (
        Sphere(first[0], first[1], first[2], radius),
        Sphere(second[0], second[1], second[2], radius),
    )
