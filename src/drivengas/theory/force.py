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

  the k-space normalisation of REFERENCE.md 1.5 (both signs of k_x and k_y,
  so the factor 4 / (2 pi)^2).  The cut-offs are ``k_max = 2 pi / max(l*, 2R)``
  (paper, after ``Eq:PressureExp3``), l* the Enskog mean free path, and
  ``k_perp = 2 pi / L_perp``, the smallest mode of the box across the force
  direction (the paper's k_min(y), which it leaves open).  A free length
  shorter than 2 pi / k_max holds no hydrodynamic mode: p = 0 there.

* The force along x on an intruder is exact for the pressure field so
  defined: F_x = Integral dy [p(l_left(y)) - p(l_right(y))] over the
  intruder's y-range, because for a convex body -oint p n_x ds equals that
  integral.  F_y likewise with the roles of x and y exchanged.  For two
  intruders on the x axis l_left, l_right are the paper's D_in, D_out
  (``Eq:Din-Dout``, and x1..x4 of section VI for ellipses); where only one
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
    corrections of REFERENCE.md 1), used as the paper's recipe says.  At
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
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Literal

import numpy as np
from numpy.polynomial import chebyshev as cheb

from drivengas.geometry import Axis, Box, Disk, Ellipse, Intruder, validate_intruders
from drivengas.theory import enskog, hydro

Structure = Literal["leading", "full", "nonequilibrium"]
Integrand = Callable[[np.ndarray], np.ndarray]  # G(k) [energy] at wave numbers k [1/R]
STRUCTURES: tuple[Structure, ...] = ("leading", "full", "nonequilibrium")


def integrand_weights(coeffs: hydro.HydroCoefficients) -> tuple[float, float]:
    """(g', T g'' / 2) of Enskog's g(n): G = g' S_nT + (T g'' / 2) S_nn (``Eq:PressureExp2``)."""
    gp = float(enskog.dg_dn(coeffs.phi))
    gpp = float(enskog.d2g_dn2(coeffs.phi, coeffs.R))
    return gp, 0.5 * coeffs.temperature * gpp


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
    snn, snt = hydro.closed_form_structure_factors(k, coeffs)
    gp, half_t_gpp = integrand_weights(coeffs)
    G = gp * snt + half_t_gpp * snn
    if structure == "nonequilibrium":
        G = G - large_k_integrand(coeffs)
    return G


def leading_amplitude(coeffs: hydro.HydroCoefficients) -> float:
    """A = g'(n) A_nT + T g''(n) A_nn / 2 [energy / R^2]: G ~ A / k^2 as k -> 0.

    A_nn, A_nT are the coefficients of ``Eq:SnnApp``, ``Eq:SnTApp``.  Since
    A_nT / A_nn = -(2T/3) d ln f / dn, the sign of A depends on phi alone:
    A < 0 (repulsion) below phi = 0.5707, A > 0 above, for every alpha.
    """
    gp, half_t_gpp = integrand_weights(coeffs)
    return gp * hydro.snt_leading_coefficient(coeffs) + half_t_gpp * (
        hydro.snn_leading_coefficient(coeffs)
    )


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
    """G_inf = lim_{k->inf} G(k) = T g''(n) n / (2 g'(n)) [energy] (equilibrium S_nn, S_nT = 0)."""
    return integrand_weights(coeffs)[1] * hydro.equilibrium_structure_factors(coeffs)["nn"]


def check_structure(structure: str) -> None:
    """Raise ValueError unless ``structure`` is one of :data:`STRUCTURES`."""
    if structure not in STRUCTURES:
        raise ValueError(f"structure = {structure!r} is not one of {', '.join(STRUCTURES)}")


def k_max(phi: float, R: float = 1.0) -> float:
    """Hydrodynamic cut-off k_max = 2 pi / max(l*, 2R) [1/R] (paper, after ``Eq:PressureExp3``)."""
    return 2.0 * np.pi / max(float(enskog.mean_free_path(phi, R)), 2.0 * R)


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


class FluctuationPressure:
    """Mean fluctuation pressure p(l) on a surface point with free length ``l``.

    p(l) = Q(2 pi / l) / pi^2 (module docstring), with Q tabulated once per
    state point as the integral of a Chebyshev interpolant of q H(q) in ln q,
    exact to the interpolant's accuracy for every l.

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
        ``"leading"``).  It must be smooth in ln k on [k_perp, k_max] for
        the default resolution to hold.

    Attributes
    ----------
    k_max, k_perp : float
        The cut-offs [1/R].
    """

    def __init__(
        self,
        coeffs: hydro.HydroCoefficients,
        structure: Structure,
        length_along: float,
        length_across: float,
        options: QuadratureOptions | None = None,
        integrand: Integrand | None = None,
    ) -> None:
        check_structure(structure)
        self.coeffs = coeffs
        self.structure = structure
        self.options = options or QuadratureOptions()
        self.integrand = integrand
        self.k_max = k_max(coeffs.phi, coeffs.R)
        self.k_perp = 2.0 * np.pi / length_across
        self.q_min = 2.0 * np.pi / length_along
        for name, value in (
            ("box side across", self.k_perp),
            ("box side along", self.q_min),
        ):
            if not value < self.k_max:
                raise ValueError(
                    f"the {name} the force ({2 * np.pi / value:g} R) holds no hydrodynamic "
                    f"mode: it must exceed 2 pi / k_max = {2 * np.pi / self.k_max:g} R"
                )
        self._u_domain = (np.log(self.q_min), np.log(self.k_max))
        self._amplitude = leading_amplitude(coeffs) if structure == "leading" else 0.0
        self._coef = self._tabulate()

    def _inner_integral(self, q: np.ndarray) -> np.ndarray:
        """H(q) = Integral_k_perp^k_max dk_y G(sqrt(q^2 + k_y^2)), Gauss-Legendre in ln k_y.

        For ``structure="leading"`` exactly: H = (A / q) [arctan(k_max / q) - arctan(k_perp / q)].
        """
        if self.structure == "leading" and self.integrand is None:
            return (self._amplitude / q) * (np.arctan(self.k_max / q) - np.arctan(self.k_perp / q))
        x, w = _gauss_legendre(self.options.ky_nodes)
        lo, hi = np.log(self.k_perp), np.log(self.k_max)
        half = 0.5 * (hi - lo)
        ky = np.exp(lo + half * (x + 1.0))
        k = np.sqrt(q[:, None] ** 2 + ky[None, :] ** 2)
        if self.integrand is None:
            G = pressure_integrand(k, self.coeffs, self.structure)
        else:
            G = np.asarray(self.integrand(k.ravel()), dtype=float).reshape(k.shape)
        return (G * ky[None, :]) @ (w * half)

    def _tabulate(self) -> np.ndarray:
        """Chebyshev coefficients (in t, ln q = mid + half t) of Q."""
        deg = self.options.chebyshev_degree
        lo, hi = self._u_domain
        nodes, transform = _chebyshev_nodes(deg)
        q = np.exp(lo + 0.5 * (hi - lo) * (nodes + 1.0))
        values = q * self._inner_integral(q)  # dQ/d ln q = -q H(q)
        # Q(t) = Integral_t^1 h dt' (d ln q = (hi - lo)/2 dt), zero at q = k_max.
        return cheb.chebint(transform @ values, lbnd=1.0, scl=-0.5 * (hi - lo))

    def q_integral(self, q: np.ndarray) -> np.ndarray:
        """Q(q) [energy / R^2]; q clipped to [q_min, k_max], Q(k_max) = 0."""
        q = np.clip(np.asarray(q, dtype=float), self.q_min, self.k_max)
        lo, hi = self._u_domain
        t = np.clip((2.0 * np.log(q) - lo - hi) / (hi - lo), -1.0, 1.0)
        # Chebyshev series by T_j(cos a) = cos(j a): one vectorised product.
        return np.cos(np.multiply.outer(np.arccos(t), np.arange(self._coef.size))) @ self._coef

    def __call__(self, free_length: np.ndarray) -> np.ndarray:
        """p(l) = Q(2 pi / l) / pi^2 [energy / R^2] for free lengths ``l`` [R]."""
        q = 2.0 * np.pi / np.asarray(free_length, dtype=float)
        return self.q_integral(q) / np.pi**2


@lru_cache(maxsize=8)
def _chebyshev_nodes(degree: int) -> tuple[np.ndarray, np.ndarray]:
    """Chebyshev points of the first kind and the matrix from values to coefficients."""
    N = degree + 1
    angles = np.pi * (np.arange(N) + 0.5) / N
    transform = (2.0 / N) * np.cos(np.multiply.outer(np.arange(N), angles))
    transform[0] *= 0.5
    return np.cos(angles), transform


def _other_axis(axis: Axis) -> Axis:
    return "y" if axis == "x" else "x"


def _centre(body: Intruder, axis: Axis) -> float:
    return body.x if axis == "x" else body.y


def facing_images(
    intruders: Sequence[Intruder], index: int, axis: Axis, box: Box
) -> list[tuple[int, float]]:
    """The other intruders' periodic images that share lines along ``axis`` with ``index``.

    Returns (j, shift) pairs: image j sits at its centre plus ``shift`` [R]
    across ``axis``, and its range across ``axis`` overlaps intruder
    ``index``'s.  Only these can shorten a free length.
    """
    perp = _other_axis(axis)
    L_perp = box.length(perp)
    body = intruders[index]
    centre, half = _centre(body, perp), body.half_extent(perp)
    images = []
    for j, other in enumerate(intruders):
        if j == index:
            continue
        d = (_centre(other, perp) - centre + 0.5 * L_perp) % L_perp - 0.5 * L_perp
        reach = half + other.half_extent(perp)
        for m in (-1, 0, 1):
            if abs(d + m * L_perp) < reach:
                images.append((j, centre + d + m * L_perp - _centre(other, perp)))
    return images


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
    L = box.length(axis)
    lo, hi = intruders[index].chord(coordinate, axis)
    own = L - (hi - lo)
    before, after = own, own
    if images is None:
        images = facing_images(intruders, index, axis, box)
    for j, shift in images:
        o_lo, o_hi = intruders[j].chord(coordinate - shift, axis)
        present = ~np.isnan(o_lo)
        before = np.minimum(before, np.where(present, np.mod(lo - o_hi, L), np.inf))
        after = np.minimum(after, np.where(present, np.mod(o_lo - hi, L), np.inf))
    return before, after


@lru_cache(maxsize=8)
def _surface_rule(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Nested Gauss-Legendre rules with n and 2n nodes in theta of y = c + h sin theta.

    Returns sin theta, the weights times dy/dtheta / h for both rules
    (concatenated: first n, then 2n), and the order that sorts the nodes.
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
    refined by a root search).  Each piece is integrated by Gauss-Legendre in
    theta of y = c + h sin theta, which removes the square-root behaviour of
    chords at the ends of a range, with n and 2n nodes at once; pieces whose
    two results differ by more than ``options.rtol`` times the integral of |p|
    are halved, all pieces of a level in one vectorised evaluation.
    """
    opts = pressure.options
    n = opts.surface_nodes
    images = facing_images(intruders, index, axis, box)
    if not images:
        return 0.0  # free lengths equal on both sides at every line
    perp = _other_axis(axis)
    body = intruders[index]
    centre, half = _centre(body, perp), body.half_extent(perp)
    ends = [centre - half, centre + half]
    for j, shift in images:
        c_j, h_j = _centre(intruders[j], perp) + shift, intruders[j].half_extent(perp)
        ends.extend(e for e in (c_j - h_j, c_j + h_j) if centre - half < e < centre + half)
    edges = np.unique(ends)
    # Ends that coincide to round-off (mirror-image shapes) make no piece.
    edges = edges[np.concatenate(([True], np.diff(edges) > 1e-12 * (2.0 * half)))]
    edges[-1] = centre + half
    pieces = np.column_stack((edges[:-1], edges[1:]))
    sin_t, w1, w2, order = _surface_rule(n)

    def evaluate(pieces: np.ndarray) -> tuple[np.ndarray, ...]:
        """Half-widths, nodes and free lengths on both sides at the nodes of each piece."""
        h = 0.5 * (pieces[:, 1] - pieces[:, 0])
        s = 0.5 * (pieces[:, 0] + pieces[:, 1])[:, None] + h[:, None] * sin_t[None, :]
        return (h, s, *free_lengths(intruders, index, s, axis, box, images))

    h, s, before, after = evaluate(pieces)
    kinks = _cutoff_crossings(
        intruders, index, axis, box, images,
        s[:, order], before[:, order], after[:, order], 2.0 * np.pi / pressure.k_max,
    )  # fmt: skip
    if kinks:
        edges = np.unique(np.concatenate((pieces.ravel(), kinks)))
        pieces = np.column_stack((edges[:-1], edges[1:]))
        h, s, before, after = evaluate(pieces)
    total = 0.0
    for depth in range(opts.max_depth + 1):
        p = pressure(np.stack((before, after)))
        diff = (p[0] - p[1]) * h[:, None]
        coarse, fine = diff[:, :n] @ w1, diff[:, n:] @ w2
        size = (np.abs(p[0, :, n:]) + np.abs(p[1, :, n:])) * h[:, None] @ w2
        done = (np.abs(fine - coarse) <= opts.rtol * size) | (depth == opts.max_depth)
        total += float(fine[done].sum())
        if done.all():
            break
        left = pieces[~done]
        mid = 0.5 * (left[:, 0] + left[:, 1])
        pieces = np.concatenate(
            (np.column_stack((left[:, 0], mid)), np.column_stack((mid, left[:, 1])))
        )
        h, s, before, after = evaluate(pieces)
    return total


def _cutoff_crossings(
    intruders: Sequence[Intruder],
    index: int,
    axis: Axis,
    box: Box,
    images: list[tuple[int, float]],
    s: np.ndarray,
    before: np.ndarray,
    after: np.ndarray,
    cutoff: float,
) -> list[float]:
    """Where a free length crosses ``cutoff`` between sorted nodes ``s`` of each piece."""
    from scipy.optimize import brentq

    crossings: list[float] = []
    for side, values in enumerate((before - cutoff, after - cutoff)):
        changes = np.argwhere(np.sign(values[:, :-1]) * np.sign(values[:, 1:]) < 0)
        for piece, i in changes:

            def excess(t: float, side: int = side) -> float:
                lengths = free_lengths(intruders, index, np.array([t]), axis, box, images)
                return float(lengths[side][0] - cutoff)

            lo, hi = s[piece, i], s[piece, i + 1]
            crossings.append(brentq(excess, lo, hi, xtol=1e-13 * (1.0 + abs(hi))))
    return crossings


class ForceCalculator:
    """Fluctuation-induced forces at one state point, for any number of layouts.

    Holds the pressure tables p(l) of the state (one per box direction, built
    on first use) so that many layouts, such as the orientation map of the
    paper's Fig. 7, share them.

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
        self.options = options or QuadratureOptions()
        self.integrand = integrand
        self._tables: dict[str, FluctuationPressure] = {}

    def pressure(self, axis: Axis) -> FluctuationPressure:
        """The table p(l) for forces along ``axis``."""
        if axis not in self._tables:
            if self.box.lx == self.box.ly and self._tables:
                self._tables[axis] = next(iter(self._tables.values()))
            else:
                along, across = (
                    self.box.length(axis),
                    self.box.length(_other_axis(axis)),
                )
                self._tables[axis] = FluctuationPressure(
                    self.coeffs, self.structure, along, across, self.options, self.integrand
                )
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
        forces = np.full((len(intruders), 2), np.nan)
        for i in range(len(intruders)) if indices is None else indices:
            for axis in axes:
                col = 0 if axis == "x" else 1
                forces[i, col] = axis_force(intruders, i, axis, self.box, self.pressure(axis))
        return forces


def intruder_forces(
    intruders: Sequence[Intruder],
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
        Row i is (F_x, F_y) on intruder i, in the box frame.
    """
    calculator = ForceCalculator(coeffs, box, structure, options, integrand)
    return calculator.forces(intruders, validate, indices, axes)


# --- the paper's configurations -------------------------------------------------

REFERENCE_N_PARTICLES = 3000
REFERENCE_BOX = 200.0
REFERENCE_PHI = REFERENCE_N_PARTICLES * np.pi / REFERENCE_BOX**2
REFERENCE_ALPHA = 0.8
REFERENCE_INTRUDER_RADIUS = 10.0
REFERENCE_DISTANCE = 30.0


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
