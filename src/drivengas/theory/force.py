"""Fluctuation pressure and the fluctuation-induced force on immobile intruders.

Contract: :class:`FluctuationPressure` turns a free length along one axis
into the mean fluctuation pressure on a surface point; :func:`intruder_forces`
integrates it over the surface of every intruder of a periodic layout.

The recipe (paper, ``Eq:PressureExp3``, ``Eq:PressureDiff``,
``Eq:EffectiveForce``, ``Eq:PressureDiffEllipses``, ``Eq:ForceEllipse``),
generalised to any number of disks and ellipses anywhere in the box:

* The mean pressure excess is the second-order expansion of p = g(n) T
  averaged over the fluctuations (``Eq:PressureExp2``), with the integrand

      G(k) = g'(n) S_nT(k) + (1/2) T g''(n) S_nn(k)          [energy].

* A surface point whose free length along x is ``l`` (the distance, along
  the line through it, to the next intruder surface or to the periodic image
  of its own intruder) sees the modes with |k_x| >= 2 pi / l::

      p(l) = Integral over 2 pi / l <= |k_x| <= k_max, k_perp <= |k_y| <= k_max
             of d^2k / (2 pi)^2 G(|k|)
           = Q(2 pi / l) / pi^2,
      Q(q) = Integral_q^k_max dk_x Integral_k_perp^k_max dk_y G(sqrt(k_x^2 + k_y^2)),

  the k-space normalisation of ``docs/physics/corrections.md``, section 5
  (both signs of k_x and k_y, so the factor 4 / (2 pi)^2).  The cut-offs are
  ``k_max = 2 pi / max(l*, 2R)`` (paper, after ``Eq:PressureExp3``), l* the
  Enskog mean free path, and
  ``k_perp = 2 pi / L_perp``, the smallest mode of the box across the force
  direction (the paper's k_min(y), which it leaves open).  A free length
  shorter than 2 pi / k_max holds no hydrodynamic mode: p = 0 there.

* The force along x on an intruder is exact for the pressure field so
  defined: F_x = Integral dy [p(l_left(y)) - p(l_right(y))] over the
  intruder's y-range, because for a convex body -oint p n_x ds equals that
  integral.  F_y likewise with the roles of x and y exchanged.  For two
  intruders on the x axis l_left, l_right are the paper's D_in, D_out
  (``Eq:Din-Dout``, and x1..x4 of section V for ellipses); where only one
  intruder covers a height both free lengths are L - (its chord) and that
  height does not contribute, which is the paper's restriction to
  [-y_max, y_max].

Structure-factor readings (``structure=``):

``"leading"``
    The 1/k^2 forms ``Eq:SnnApp``, ``Eq:SnTApp``: G = A / k^2, so the sign
    of the force is that of -A(phi) for every distance and shape; A changes
    sign at phi = 0.5707 for every alpha (the paper's "phi_c ~ 0.57").
``"full"``
    The complete Lyapunov S(k) (``Eq:SnnFull``, ``Eq:SnTFull`` with the
    corrections of ``docs/physics/corrections.md``), used as the paper's recipe says.  At
    large k, S tends to its equilibrium value, G to
    G_inf = T g'' n / (2 g') > 0, and that constant adds a force
    proportional to 1/D_in - 1/D_out that is attractive at every density.
``"nonequilibrium"``
    The full S(k) minus its k -> infinity limit, G - G_inf: only the
    long-range, nonequilibrium part of the fluctuations, since an
    equilibrium gas exerts no long-range force.

Any other G(k), for instance one built from a simulation's measured
structure factors, goes in through ``integrand=`` of
:class:`FluctuationPressure`, :class:`ForceCalculator` and
:func:`intruder_forces`: the recipe (modes, cut-offs, surface integral)
stays the same, and the reading then only names the cut-off convention.

All lengths are in units of R, the force in units of T/R per unit length of
the (2D) intruder: with the state's temperature T = T_MF (the default of
:meth:`HydroCoefficients.from_state`) the force is in T_MF/R, the unit of
the paper's figures.

Computation: compiled kernels (:mod:`drivengas.theory._kernels`) do the
arithmetic, this module checks, allocates and holds the tables.  The
state's constants (g', g'', A, G_inf, k_max) are computed once per state
(:class:`IntegrandState`); a table of p(l) is one compiled call that
evaluates G(k) on its grid, a closed form for the three readings; the
surface integrals of every requested intruder and axis are one compiled
call on rows [x, y, c1, c2, c3] of the intruders' quadratic forms, so that
disks, ellipses and any other centred conic share them.  A custom
``integrand=`` is the one step in Python: it is called once per table, on
the whole grid of wave numbers, and the rest of the path is the same.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Literal, cast

import numpy as np

from drivengas import reference
from drivengas.geometry import Axis, Box, Disk, Ellipse, Intruder, Sphere, validate_intruders
from drivengas.theory import enskog, hydro
from drivengas.theory._kernels import pressure as _pressure
from drivengas.theory._kernels import surface as _surface

Structure = Literal["leading", "full", "nonequilibrium"]
Integrand = Callable[[np.ndarray], np.ndarray]  # G(k) [energy] at wave numbers k [1/R]
STRUCTURES: tuple[Structure, ...] = ("leading", "full", "nonequilibrium")


def integrand_weights(coeffs: hydro.HydroCoefficients) -> tuple[float, float]:
    """(g', T g'' / 2) of Enskog's g(n): G = g' S_nT + (T g'' / 2) S_nn (``Eq:PressureExp3``).

    :func:`drivengas.theory.hydro.integrand_weights`, in either dimension.
    """
    return hydro.integrand_weights(coeffs)


def pressure_integrand(
    k: np.ndarray, coeffs: hydro.HydroCoefficients, structure: Structure
) -> np.ndarray:
    """G(k) = g'(n) S_nT(k) + T g''(n) S_nn(k) / 2 [energy], the integrand of ``Eq:PressureExp3``.

    Parameters
    ----------
    k : numpy.ndarray
        Wave numbers > 0 [1/R].
    coeffs : HydroCoefficients
        The state point.
    structure : {"leading", "full", "nonequilibrium"}
        Which structure factors; see the module docstring.
    """
    k = np.asarray(k, dtype=float)
    if structure == "leading":
        return leading_amplitude(coeffs) / k**2
    check_structure(structure)
    G = hydro.pressure_integrand_full(k, coeffs)
    if structure == "nonequilibrium":
        G = G - large_k_integrand(coeffs)
    return G


def leading_amplitude(coeffs: hydro.HydroCoefficients) -> float:
    """A = g'(n) A_nT + T g''(n) A_nn / 2 [energy / R^2]: G ~ A / k^2 as k -> 0.

    A_nn, A_nT are the coefficients of ``Eq:SnnApp``, ``Eq:SnTApp``
    (:func:`drivengas.theory.hydro.leading_amplitude`).  Since
    A_nT / A_nn = -(2T/3) d ln f / dn, the sign of A depends on phi alone:
    in 2D A < 0 (repulsion) below phi = 0.5707, A > 0 above, for every alpha.
    """
    return hydro.leading_amplitude(coeffs)


def leading_q_integral(q: np.ndarray, k_perp: float, k_max: float) -> np.ndarray:
    """Q(q) / A for G = A / k^2 in closed form (dimensionless).

    Integral_q^K dk_x Integral_p^K dk_y / k^2
    = Ti_2(K/q) - Ti_2(p/q) - Ti_2(1) + Ti_2(p/K), with K = k_max,
    p = k_perp and Ti_2(z) = Integral_0^z arctan(t)/t dt = Im Li_2(i z) the
    inverse tangent integral.  Slower than the table (complex dilogarithms);
    the reference the table is tested against.
    """
    from scipy.special import spence

    def ti2(z: np.ndarray | float) -> np.ndarray:
        # scipy's spence(w) is Li_2(1 - w).
        return np.imag(spence(1.0 - 1j * np.asarray(z, dtype=complex)))

    q = np.asarray(q, dtype=float)
    return ti2(k_max / q) - ti2(k_perp / q) - ti2(1.0) + ti2(k_perp / k_max)


def large_k_integrand(coeffs: hydro.HydroCoefficients) -> float:
    """G_inf = lim_{k->inf} G(k) = T g''(n) n / (2 g'(n)) [energy] (equilibrium S_nn, S_nT = 0).

    :func:`drivengas.theory.hydro.large_k_integrand`.
    """
    return hydro.large_k_integrand(coeffs)


def check_structure(structure: str) -> None:
    """Raise ValueError unless ``structure`` is one of :data:`STRUCTURES`."""
    if structure not in STRUCTURES:
        raise ValueError(f"structure = {structure!r} is not one of {', '.join(STRUCTURES)}")


def k_max(phi_gas: float, R: float = 1.0) -> float:
    """Hydrodynamic cut-off k_max = 2 pi / max(l*, 2R) [1/R] (paper, after ``Eq:PressureExp3``).

    l* is the Enskog mean free path of the gas at area fraction ``phi_gas``
    (2D; :func:`drivengas.theory.hydro.hydrodynamic_cutoff` of a state in
    either dimension is the same number).
    """
    return 2.0 * np.pi / max(float(enskog.mean_free_path(phi_gas, R)), 2.0 * R)


@lru_cache(maxsize=8)
def _gauss_legendre(n: int) -> tuple[np.ndarray, np.ndarray]:
    return np.polynomial.legendre.leggauss(n)


@dataclass(frozen=True)
class QuadratureOptions:
    """Resolution of the force integrals (defaults reach ~1e-8 relative; tests check 1e-6).

    Attributes
    ----------
    chebyshev_degree : int
        Degree of the Chebyshev interpolant of q H(q) in ln q.
    ky_nodes : int
        Gauss-Legendre nodes of the inner k integral (in ln k).
    surface_nodes : int
        Gauss-Legendre nodes n per piece of an intruder's surface (the
        error estimate uses n and 2n).
    rtol : float
        Tolerance of a surface piece, relative to the integral of |p| on it.
    max_depth : int
        Most halvings of a surface piece.
    """

    chebyshev_degree: int = 32
    ky_nodes: int = 40
    surface_nodes: int = 16
    rtol: float = 1e-8
    max_depth: int = 12


_DEFAULT_OPTIONS = QuadratureOptions()


class IntegrandState:
    """What the pressure tables take from the state point, computed once per state.

    A :class:`ForceCalculator` builds one and shares it between its tables
    (one per box direction); each quantity is computed when first needed.

    Parameters
    ----------
    coeffs : HydroCoefficients
        The state point.

    Attributes
    ----------
    g_prime : float
        g'(n) = (dp/dn)_T / T (dimensionless).
    half_t_g_second : float
        T g''(n) / 2 [energy R^2].
    k_max : float
        The hydrodynamic cut-off [1/R] (:func:`k_max`).
    """

    def __init__(self, coeffs: hydro.HydroCoefficients) -> None:
        self.coeffs = coeffs
        self.g_prime, self.half_t_g_second = hydro.integrand_weights(coeffs)
        self.k_max = hydro.hydrodynamic_cutoff(coeffs)
        self._amplitude: float | None = None
        self._g_inf: float | None = None
        self._state: np.ndarray | None = None

    @property
    def amplitude(self) -> float:
        """A of the ``leading`` reading, G ~ A / k^2 [energy / R^2] (:func:`leading_amplitude`)."""
        if self._amplitude is None:
            weights = (self.g_prime, self.half_t_g_second)
            self._amplitude = hydro.leading_amplitude(self.coeffs, weights)
        return self._amplitude

    @property
    def g_inf(self) -> float:
        """G_inf = lim_{k->inf} G(k) [energy] (:func:`large_k_integrand`)."""
        if self._g_inf is None:
            weights = (self.g_prime, self.half_t_g_second)
            self._g_inf = hydro.large_k_integrand(self.coeffs, weights)
        return self._g_inf

    @property
    def state(self) -> np.ndarray:
        """The coefficients of M(k) and C(k) (:func:`drivengas.theory.hydro.state_vector`)."""
        if self._state is None:
            self._state = hydro.state_vector(self.coeffs)
        return self._state

    def constants(self, structure: Structure) -> np.ndarray:
        """The integrand's constants for ``structure``, as the table kernel reads them."""
        # the order of _pressure.AMPLITUDE, G_PRIME, HALF_T_G_SECOND, G_SUBTRACTED
        if structure == "leading":
            return np.array([self.amplitude, 0.0, 0.0, 0.0])
        subtracted = self.g_inf if structure == "nonequilibrium" else 0.0
        return np.array([0.0, self.g_prime, self.half_t_g_second, subtracted])


class FluctuationPressure:
    """Mean fluctuation pressure p(l) on a surface point with free length ``l``.

    p(l) = Q(2 pi / l) / pi^2 (module docstring), with Q tabulated once per
    state point as the integral of a Chebyshev interpolant of q H(q) in ln q,
    exact to the interpolant's accuracy for every l.  The table is one
    float64 array (:attr:`table`; layout in
    :mod:`drivengas.theory._kernels.pressure`) built by compiled code; a
    custom ``integrand`` is called once, from Python, on the whole grid of
    wave numbers the table needs, and the rest of the path is the same.

    Parameters
    ----------
    coeffs : HydroCoefficients
        The state point (its temperature sets the unit of p).
    structure : {"leading", "full", "nonequilibrium"}
        Structure-factor reading.
    length_along : float
        Box side along the force direction [R]: free lengths are < it.
    length_across : float
        Box side across it [R]: k_perp = 2 pi / length_across.
    options : QuadratureOptions, optional
        Resolution.
    integrand : callable, optional
        G(k) [energy] for an array of wave numbers [1/R], used instead of
        the reading's :func:`pressure_integrand` (by quadrature, also for
        ``"leading"``).  It is called once, with a 1D array of
        (chebyshev_degree + 1) x ky_nodes wave numbers in [k_perp, sqrt(2) k_max],
        and must be smooth in ln k on [k_perp, k_max] for the default
        resolution to hold.
    state : IntegrandState, optional
        The state's constants, if already computed (:class:`ForceCalculator`
        shares one between its tables); default: from ``coeffs``.

    Attributes
    ----------
    k_max, k_perp, q_min : float
        The cut-offs and the smallest q = 2 pi / length_along [1/R].
    table : numpy.ndarray
        The table: bounds, then the Chebyshev coefficients of Q.
    """

    def __init__(
        self,
        coeffs: hydro.HydroCoefficients,
        structure: Structure,
        length_along: float,
        length_across: float,
        options: QuadratureOptions | None = None,
        integrand: Integrand | None = None,
        state: IntegrandState | None = None,
    ) -> None:
        check_structure(structure)
        self.coeffs = coeffs
        self.structure = structure
        self.options = options or _DEFAULT_OPTIONS
        self.integrand = integrand
        self.state = IntegrandState(coeffs) if state is None else state
        self.k_max = self.state.k_max
        self.k_perp = 2.0 * math.pi / length_across
        self.q_min = 2.0 * math.pi / length_along
        if not (self.k_perp < self.k_max and self.q_min < self.k_max):
            for name, value in (
                ("box side across", self.k_perp),
                ("box side along", self.q_min),
            ):
                if not value < self.k_max:
                    raise ValueError(
                        f"the {name} the force ({2 * np.pi / value:g} R) holds no hydrodynamic "
                        f"mode: it must exceed 2 pi / k_max = {2 * np.pi / self.k_max:g} R"
                    )
        self.table = self._tabulate()

    def _tabulate(self) -> np.ndarray:
        """The table of Q: H(q) at the Chebyshev points in ln q, then its antiderivative.

        H(q) = Integral_k_perp^k_max dk_y G(sqrt(q^2 + k_y^2)) by Gauss-Legendre
        in ln k_y; for ``structure="leading"`` exactly:
        H = (A / q) [arctan(k_max / q) - arctan(k_perp / q)].
        """
        deg = self.options.chebyshev_degree
        nodes, transform_t = _chebyshev_nodes(deg)
        table = np.empty(_pressure.HEADER + deg + 2)
        G = _NO_GRID
        if self.integrand is not None:
            kind = _pressure.GRID
            ky, weights = _ky_rule(self.options.ky_nodes, self.k_perp, self.k_max)
            q = np.empty(nodes.size)
            _pressure.chebyshev_q(nodes, self.q_min, self.k_max, q)
            k = np.sqrt(q[:, None] ** 2 + ky[None, :] ** 2)
            G = np.asarray(self.integrand(k.ravel()), dtype=float).reshape(k.shape)
            G = np.ascontiguousarray(G)
            constants, state = _NO_CONSTANTS, _NO_CONSTANTS
        elif self.structure == "leading":
            kind, ky, weights = _pressure.LEADING, nodes, nodes
            constants, state = self.state.constants("leading"), _NO_CONSTANTS
        else:
            kind = _pressure.CLOSED_FORM
            ky, weights = _ky_rule(self.options.ky_nodes, self.k_perp, self.k_max)
            constants, state = self.state.constants(self.structure), self.state.state
        _pressure.build_table(
            kind, nodes, transform_t, ky, weights, G, constants, state,
            self.q_min, self.k_perp, self.k_max, table,
        )  # fmt: skip
        return table

    def q_integral(self, q: np.ndarray) -> np.ndarray:
        """Q(q) [energy / R^2]; q clipped to [q_min, k_max], Q(k_max) = 0."""
        q = np.asarray(q, dtype=float)
        out = np.empty(q.size)
        _pressure.q_integrals(self.table, np.ascontiguousarray(q.ravel()), out)
        return out.reshape(q.shape)

    def __call__(self, free_length: np.ndarray) -> np.ndarray:
        """p(l) = Q(2 pi / l) / pi^2 [energy / R^2] for free lengths ``l`` [R]."""
        lengths = np.asarray(free_length, dtype=float)
        out = np.empty(lengths.size)
        _pressure.pressures(self.table, np.ascontiguousarray(lengths.ravel()), out)
        return out.reshape(lengths.shape)


_NO_GRID = np.empty((0, 0))
_NO_CONSTANTS = np.zeros(_pressure.CONSTANTS)
_NO_TABLE = np.zeros(_pressure.HEADER + 2)


@lru_cache(maxsize=8)
def _chebyshev_nodes(degree: int) -> tuple[np.ndarray, np.ndarray]:
    """Chebyshev points of the first kind and the transposed matrix from values to coefficients."""
    N = degree + 1
    angles = np.pi * (np.arange(N) + 0.5) / N
    transform = (2.0 / N) * np.cos(np.multiply.outer(np.arange(N), angles))
    transform[0] *= 0.5
    return np.cos(angles), np.ascontiguousarray(transform.T)


def _ky_rule(n: int, k_perp: float, k_max: float) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes k_y in ln k_y on [k_perp, k_max] and their weights times d ln k_y."""
    x, w = _gauss_legendre(n)
    lo, hi = math.log(k_perp), math.log(k_max)
    half = 0.5 * (hi - lo)
    return np.exp(lo + half * (x + 1.0)), w * half


def _other_axis(axis: Axis) -> Axis:
    return "y" if axis == "x" else "x"


def _axis_index(axis: str) -> int:
    # any axis but "x" is y, as in the box frame's two columns
    return 0 if axis == "x" else 1


def _bodies(intruders: Sequence[Intruder]) -> np.ndarray:
    """Rows [x, y, c1, c2, c3] of the intruders, the kernels' description of a shape."""
    flat = [v for b in intruders for v in (b.x, b.y, *b.quadratic_form)]
    return np.array(flat, dtype=float).reshape(-1, _surface.COLUMNS)


def _images_arrays(
    images: list[tuple[int, float]], n_bodies: int
) -> tuple[np.ndarray, np.ndarray, int]:
    """:func:`facing_images` as the kernels take them: intruders, shifts [R], count."""
    image_of = np.zeros(max(3 * (n_bodies - 1), len(images), 1), dtype=np.int64)
    shift = np.zeros(image_of.size)
    for m, (j, s) in enumerate(images):
        image_of[m], shift[m] = _checked_index(j, n_bodies), s
    return image_of, shift, len(images)


def facing_images(
    intruders: Sequence[Intruder], index: int, axis: Axis, box: Box
) -> list[tuple[int, float]]:
    """The other intruders' periodic images that share lines along ``axis`` with ``index``.

    Returns (j, shift) pairs: image j sits at its centre plus ``shift`` [R]
    across ``axis``, and its range across ``axis`` overlaps intruder
    ``index``'s.  Only these can shorten a free length.
    """
    index = _checked_index(index, len(intruders))
    bodies = _bodies(intruders)
    image_of = np.empty(max(3 * (len(intruders) - 1), 1), dtype=np.int64)
    shift = np.empty(image_of.size)
    count = _surface.facing_images(
        bodies, index, _axis_index(axis), box.length(_other_axis(axis)), image_of, shift
    )
    return [(int(image_of[m]), float(shift[m])) for m in range(count)]


def free_lengths(
    intruders: Sequence[Intruder],
    index: int,
    coordinate: np.ndarray,
    axis: Axis,
    box: Box,
    images: list[tuple[int, float]] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Free lengths on both sides of intruder ``index`` along ``axis`` [R].

    Parameters
    ----------
    intruders : sequence of Disk or Ellipse
        The layout, non-overlapping in the periodic box.
    index : int
        The intruder whose surface is probed.
    coordinate : numpy.ndarray
        Perpendicular coordinates of the lines (y for ``axis="x"``), inside
        the intruder's own range [R].
    axis : {"x", "y"}
        Direction of the lines.
    box : Box
        The periodic box.
    images : list of (int, float), optional
        :func:`facing_images`, if already known.

    Returns
    -------
    before, after : numpy.ndarray
        Distance from the intruder's entry point back to the previous surface
        on the line (``D_in`` for B of the paper's pair) and from its exit
        point on to the next one (``D_out``), periodic images included; a line
        that meets no other intruder gives L - chord on both sides.
    """
    index = _checked_index(index, len(intruders))
    if images is None:
        images = facing_images(intruders, index, axis, box)
    image_of, shift, count = _images_arrays(images, len(intruders))
    coordinate = np.asarray(coordinate, dtype=float)
    before, after = np.empty(coordinate.size), np.empty(coordinate.size)
    _surface.free_lengths_at(
        _bodies(intruders), index, np.ascontiguousarray(coordinate.ravel()),
        _axis_index(axis), box.length(axis), image_of, shift, count, before, after,
    )  # fmt: skip
    return before.reshape(coordinate.shape), after.reshape(coordinate.shape)


def _checked_index(index: int, n: int) -> int:
    """``index`` in [0, n), negative ones counted from the end; IndexError beyond."""
    if not -n <= index < n:
        raise IndexError(f"intruder index {index} is out of range for {n} intruders")
    return int(index) % n


@lru_cache(maxsize=8)
def _surface_rule(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Nested Gauss-Legendre rules with n and 2n nodes in theta of y = c + h sin theta.

    Returns sin theta, the weights times dy/dtheta / h for both rules
    (first n, then 2n nodes), and the order that sorts the nodes.
    """
    x1, w1 = _gauss_legendre(n)
    x2, w2 = _gauss_legendre(2 * n)
    theta = 0.5 * np.pi * np.concatenate((x1, x2))
    jacobian = 0.5 * np.pi * np.cos(theta)
    return np.sin(theta), w1 * jacobian[:n], w2 * jacobian[n:], np.argsort(np.sin(theta))


def axis_force(
    intruders: Sequence[Intruder],
    index: int,
    axis: Axis,
    box: Box,
    pressure: FluctuationPressure,
) -> float:
    """Force along ``axis`` on intruder ``index`` [energy / R].

    F_x = Integral dy [p(l_before(y)) - p(l_after(y))], zero when no other
    intruder shares a line with this one.  The range of y is cut into smooth
    pieces at the ends of the other intruders' ranges and where a free length
    crosses 2 pi / k_max (below it p = 0: a kink, found among the nodes and
    refined by Brent's method).  Each piece is integrated by Gauss-Legendre in
    theta of y = c + h sin theta, which removes the square-root behaviour of
    chords at the ends of a range, with n and 2n nodes at once; pieces whose
    two results differ by more than ``options.rtol`` times the integral of |p|
    are halved, level by level.  One compiled call
    (:func:`drivengas.theory._kernels.surface.axis_force`) does all of it.
    """
    index = _checked_index(index, len(intruders))
    column = _axis_index(axis)
    requests = np.array([[index, column]], dtype=np.int64)
    table = pressure.table
    out = _integrate(intruders, _box_lengths(box), requests, table, table, pressure.options)
    return float(out[index, column])


def _box_lengths(box: Box) -> np.ndarray:
    return np.array([box.lx, box.ly])


@lru_cache(maxsize=64)
def _requests(
    n: int,
    indices: tuple[int, ...] | None,
    axes: tuple[str, ...],
    axis_index: Callable[[str], int] | None = None,
) -> tuple[np.ndarray, tuple[int, ...]]:
    """Rows (intruder, axis) to compute, and the axes among them.

    ``axis_index``: the column of an axis name (default the box frame's x, y;
    :mod:`drivengas.theory.spheres` passes its x, y, z).
    """
    rows = range(n) if indices is None else [_checked_index(i, n) for i in indices]
    column_of = _axis_index if axis_index is None else axis_index
    columns = [column_of(axis) for axis in axes]
    requests = np.array([(i, c) for i in rows for c in columns], dtype=np.int64).reshape(-1, 2)
    return requests, tuple(sorted(set(columns)))


def _integrate(
    intruders: Sequence[Intruder],
    lengths: np.ndarray,
    requests: np.ndarray,
    table_x: np.ndarray,
    table_y: np.ndarray,
    options: QuadratureOptions,
) -> np.ndarray:
    """Forces (n, 2): the compiled surface integrals of rows (i, axis) of ``requests``, else NaN."""
    out = np.empty((len(intruders), 2))
    _surface.forces(
        _bodies(intruders), lengths, requests, table_x, table_y,
        *_surface_rule(int(options.surface_nodes)), float(options.rtol), int(options.max_depth),
        out,
    )  # fmt: skip
    return out


def _integrate_torques(
    intruders: Sequence[Intruder],
    lengths: np.ndarray,
    indices: np.ndarray,
    table_x: np.ndarray,
    table_y: np.ndarray,
    options: QuadratureOptions,
) -> np.ndarray:
    """Torques (n,): the compiled moments of the surface integrals of ``indices``, else NaN."""
    out = np.empty(len(intruders))
    _surface.torques(
        _bodies(intruders), lengths, indices, table_x, table_y,
        *_surface_rule(int(options.surface_nodes)), float(options.rtol), int(options.max_depth),
        out,
    )  # fmt: skip
    return out


class ForceCalculator:
    """Fluctuation-induced forces at one state point, for any number of layouts.

    Holds the state's constants (:class:`IntegrandState`) and its pressure
    tables p(l) (one per box direction, built on first use) so that many
    layouts, such as the orientation map of the paper's Fig. 7, share them.

    Parameters
    ----------
    coeffs : HydroCoefficients
        The gas state; with T = 1 (T_MF) forces are in T_MF / R.
    box : Box
        The periodic box (sides in R).
    structure : {"leading", "full", "nonequilibrium"}
        Structure-factor reading (module docstring).
    options : QuadratureOptions, optional
        Resolution.
    integrand : callable, optional
        G(k) instead of the reading's (see :class:`FluctuationPressure`).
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
        self.coeffs, self.box, self.structure = coeffs, box, structure
        self.options = options or _DEFAULT_OPTIONS
        self.integrand = integrand
        self._state: IntegrandState | None = None
        self._tables: dict[str, FluctuationPressure] = {}
        self._lengths = _box_lengths(box)

    def pressure(self, axis: Axis) -> FluctuationPressure:
        """The table p(l) for forces along ``axis``."""
        if axis not in self._tables:
            if self.box.lx == self.box.ly and self._tables:
                self._tables[axis] = next(iter(self._tables.values()))
            else:
                if self._state is None:
                    self._state = IntegrandState(self.coeffs)
                along, across = (
                    self.box.length(axis),
                    self.box.length(_other_axis(axis)),
                )
                self._tables[axis] = FluctuationPressure(
                    self.coeffs, self.structure, along, across, self.options, self.integrand,
                    self._state,
                )  # fmt: skip
        return self._tables[axis]

    def forces(
        self,
        intruders: Sequence[Intruder],
        validate: bool = True,
        indices: Sequence[int] | None = None,
        axes: Sequence[Axis] = ("x", "y"),
    ) -> np.ndarray:
        """Force on every intruder, shape (n_intruders, 2) [T / R]; see :func:`intruder_forces`."""
        if validate:
            validate_intruders(list(intruders), self.box)
        n = len(intruders)
        requests, columns = _requests(n, None if indices is None else tuple(indices), tuple(axes))
        if requests.shape[0] == 0:
            return np.full((n, 2), np.nan)
        table_x = self.pressure("x").table if 0 in columns else _NO_TABLE
        table_y = self.pressure("y").table if 1 in columns else _NO_TABLE
        return _integrate(intruders, self._lengths, requests, table_x, table_y, self.options)

    def torques(
        self,
        intruders: Sequence[Intruder],
        validate: bool = True,
        indices: Sequence[int] | None = None,
    ) -> np.ndarray:
        """Torque on every intruder about its centre, shape (n,) [T] (:func:`intruder_torques`)."""
        if validate:
            validate_intruders(list(intruders), self.box)
        n = len(intruders)
        rows = range(n) if indices is None else [_checked_index(i, n) for i in indices]
        chosen = np.array(list(rows), dtype=np.int64)
        if chosen.size == 0:
            return np.full(n, np.nan)
        table_x, table_y = self.pressure("x").table, self.pressure("y").table
        return _integrate_torques(intruders, self._lengths, chosen, table_x, table_y, self.options)


def intruder_forces(
    intruders: Sequence[Intruder] | Sequence[Sphere],
    box: Box,
    coeffs: hydro.HydroCoefficients,
    structure: Structure = "nonequilibrium",
    options: QuadratureOptions | None = None,
    validate: bool = True,
    indices: Sequence[int] | None = None,
    axes: Sequence[Axis] = ("x", "y"),
    integrand: Integrand | None = None,
) -> np.ndarray:
    """Fluctuation-induced force on every intruder, shape (n_intruders, 2) [T / R].

    Parameters
    ----------
    intruders : sequence of Disk or Ellipse
        Immobile intruders in the periodic box (coordinates in R).
    box : Box
        The periodic box (sides in R).
    coeffs : HydroCoefficients
        The gas state; with T = 1 (T_MF) the force is in T_MF / R.
    structure : {"leading", "full", "nonequilibrium"}
        Structure-factor reading (module docstring).
    options : QuadratureOptions, optional
        Resolution.
    validate : bool, default True
        Check that the intruders fit and do not overlap.
    indices : sequence of int, optional
        Compute only these rows (the others are NaN).  Default: all.
    axes : sequence of {"x", "y"}, default both
        Compute only these components (the others are NaN).
    integrand : callable, optional
        G(k) instead of the reading's (see :class:`FluctuationPressure`).

    Returns
    -------
    numpy.ndarray
        Row i is (F_x, F_y) on intruder i, in the box frame; for a
        three-dimensional box (spheres, ``coeffs`` with ``dimensions=3``)
        (F_x, F_y, F_z), by :func:`drivengas.theory.spheres.sphere_forces`,
        with every component unless ``axes`` names some.

    Notes
    -----
    The free lengths are measured along the box's axes (the recipe's lines
    parallel to x for F_x, to y for F_y), so the force depends on how a
    layout sits in the box: two disks whose axis is turned by theta from x
    feel a force that falls with theta, points along x, and vanishes at 45
    degrees, where no line parallel to a side meets both (R_I = 10 R,
    D_AB = 30 R).  The gas knows no such axes; for a pair off the axes take
    the force of the same pair turned onto one (``docs/physics/force.md``,
    "Where the recipe holds").
    """
    if box.dimensions == 3:
        from drivengas.theory import spheres

        chosen = spheres.AXES if tuple(axes) == ("x", "y") else tuple(axes)
        return spheres.sphere_forces(
            cast(Sequence[Sphere], intruders), box, coeffs, structure, options, validate,
            indices, chosen, integrand,
        )  # fmt: skip
    calculator = ForceCalculator(coeffs, box, structure, options, integrand)
    return calculator.forces(cast(Sequence[Intruder], intruders), validate, indices, axes)


def intruder_torques(
    intruders: Sequence[Intruder],
    box: Box,
    coeffs: hydro.HydroCoefficients,
    structure: Structure = "nonequilibrium",
    options: QuadratureOptions | None = None,
    validate: bool = True,
    indices: Sequence[int] | None = None,
    integrand: Integrand | None = None,
) -> np.ndarray:
    """Fluctuation-induced torque on every intruder about its centre, shape (n,) [T].

    The same surface, pressures and quadrature as the force (module
    docstring): at a surface point with outward normal n the recipe's
    pressures are p_x, from the free length along x on the side the point
    faces, and p_y, from the free length along y.  A smooth intruder
    receives only the normal stress n.P.n = p_x n_x^2 + p_y n_y^2 (the gas
    collides with it without friction, as in the simulation), so

        tau = -oint (p_x n_x^2 + p_y n_y^2) (r - c) x n ds,

    positive counter-clockwise (from +x towards +y), in T per unit length
    of the (2D) intruder times R, i.e. in T_MF with T = T_MF.  It is zero for
    every disk (its normal points through the centre) and for every layout
    that a reflection of the box maps onto itself with the intruder in
    place (two ellipses at 0 or 90 degrees on a line parallel to a side, an
    ellipse alone on the box's diagonal).  Unlike the force, it depends on
    the pressure on the lines that meet no other intruder (there p_x =
    p(L - chord) on both sides), so a lone ellipse at another angle feels
    a small torque from the box's periodic images.

    Parameters are those of :func:`intruder_forces`; ``indices`` selects
    rows (the others are NaN).
    """
    calculator = ForceCalculator(coeffs, box, structure, options, integrand)
    return calculator.torques(intruders, validate, indices)


# --- the paper's configurations -------------------------------------------------

# The names of drivengas.reference under which the theory has always offered them.
REFERENCE_N_PARTICLES = reference.N_PARTICLES
REFERENCE_BOX = reference.BOX
REFERENCE_PHI = reference.PHI_BOX
REFERENCE_ALPHA = reference.ALPHA
REFERENCE_INTRUDER_RADIUS = reference.INTRUDER_RADIUS
REFERENCE_DISTANCE = reference.DISTANCE


def pair_layout(
    distance: float,
    box: Box,
    shape: Literal["disk", "ellipse"] = "disk",
    radius: float = REFERENCE_INTRUDER_RADIUS,
    a: float | None = None,
    b: float | None = None,
    theta_a: float = 0.0,
    theta_b: float = 0.0,
) -> tuple[Intruder, Intruder]:
    """Intruders A and B of the paper: centres at (L/2 -+ D_AB/2, L_y/2) [R].

    B is to the right of A, so a positive x force on B is repulsive.
    ``theta_a``, ``theta_b`` in radians; ``a``, ``b`` default to the paper's
    a = 2b = 10 R for ellipses.
    """
    if not distance > 0:
        raise ValueError(f"distance = {distance} must be > 0 (in R)")
    xa, xb = 0.5 * (box.lx - distance), 0.5 * (box.lx + distance)
    y = 0.5 * box.ly
    if shape == "disk":
        return Disk(xa, y, radius), Disk(xb, y, radius)
    if shape == "ellipse":
        a = 10.0 if a is None else a
        b = 5.0 if b is None else b
        return Ellipse(xa, y, a, b, theta_a), Ellipse(xb, y, a, b, theta_b)
    raise ValueError(f"shape = {shape!r} is not one of disk, ellipse")
