"""The force recipe of ``drivengas.theory.force`` in vectorised NumPy: the kernels' reference.

The same recipe and resolution as the package (module docstring of
``drivengas.theory.force``), computed along another route: NumPy arrays
over all nodes at once, ``numpy.polynomial.chebyshev`` for the table and
its antiderivative, cos(j arccos t) for the series, SciPy's ``brentq`` for
the kinks and ``geometry``'s own ``chord``.  Agreement with the kernels to
round-off (1e-12 relative) checks every step of the compiled path; the
naive references of ``naive.py`` check the recipe itself, to 1e-6.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
from numpy.polynomial import chebyshev as cheb
from scipy.optimize import brentq

from drivengas.geometry import Box, Intruder
from drivengas.theory import force, hydro


class Pressure:
    """p(l) of one state point and box direction (``force.FluctuationPressure``)."""

    def __init__(
        self,
        coeffs: hydro.HydroCoefficients,
        structure: str,
        length_along: float,
        length_across: float,
        options: force.QuadratureOptions | None = None,
        integrand: Callable[[np.ndarray], np.ndarray] | None = None,
    ) -> None:
        self.coeffs, self.structure, self.integrand = coeffs, structure, integrand
        self.options = options or force.QuadratureOptions()
        self.k_max = force.k_max(coeffs.phi_gas, coeffs.R)
        self.k_perp = 2.0 * np.pi / length_across
        self.q_min = 2.0 * np.pi / length_along
        self.domain = (np.log(self.q_min), np.log(self.k_max))
        deg = self.options.chebyshev_degree
        N = deg + 1
        angles = np.pi * (np.arange(N) + 0.5) / N
        transform = (2.0 / N) * np.cos(np.multiply.outer(np.arange(N), angles))
        transform[0] *= 0.5
        lo, hi = self.domain
        q = np.exp(lo + 0.5 * (hi - lo) * (np.cos(angles) + 1.0))
        values = q * self.inner_integral(q)  # dQ/d ln q = -q H(q)
        self.coef = cheb.chebint(transform @ values, lbnd=1.0, scl=-0.5 * (hi - lo))

    def inner_integral(self, q: np.ndarray) -> np.ndarray:
        """H(q) = Integral_k_perp^k_max dk_y G(sqrt(q^2 + k_y^2))."""
        if self.structure == "leading" and self.integrand is None:
            A = force.leading_amplitude(self.coeffs)
            return (A / q) * (np.arctan(self.k_max / q) - np.arctan(self.k_perp / q))
        x, w = np.polynomial.legendre.leggauss(self.options.ky_nodes)
        lo, hi = np.log(self.k_perp), np.log(self.k_max)
        half = 0.5 * (hi - lo)
        ky = np.exp(lo + half * (x + 1.0))
        k = np.sqrt(q[:, None] ** 2 + ky[None, :] ** 2)
        if self.integrand is None:
            G = force.pressure_integrand(k, self.coeffs, self.structure)  # type: ignore[arg-type]
        else:
            G = np.asarray(self.integrand(k.ravel()), dtype=float).reshape(k.shape)
        return (G * ky[None, :]) @ (w * half)

    def q_integral(self, q: np.ndarray) -> np.ndarray:
        q = np.clip(np.asarray(q, dtype=float), self.q_min, self.k_max)
        lo, hi = self.domain
        t = np.clip((2.0 * np.log(q) - lo - hi) / (hi - lo), -1.0, 1.0)
        return np.cos(np.multiply.outer(np.arccos(t), np.arange(self.coef.size))) @ self.coef

    def __call__(self, free_length: np.ndarray) -> np.ndarray:
        return self.q_integral(2.0 * np.pi / np.asarray(free_length, dtype=float)) / np.pi**2


def _other(axis: str) -> str:
    return "y" if axis == "x" else "x"


def _centre(body: Intruder, axis: str) -> float:
    return body.x if axis == "x" else body.y


def facing_images(
    intruders: Sequence[Intruder], index: int, axis: str, box: Box
) -> list[tuple[int, float]]:
    perp = _other(axis)
    L_perp = box.length(perp)  # type: ignore[arg-type]
    body = intruders[index]
    centre, half = _centre(body, perp), body.half_extent(perp)  # type: ignore[arg-type]
    images = []
    for j, other in enumerate(intruders):
        if j == index:
            continue
        d = (_centre(other, perp) - centre + 0.5 * L_perp) % L_perp - 0.5 * L_perp
        reach = half + other.half_extent(perp)  # type: ignore[arg-type]
        for m in (-1, 0, 1):
            if abs(d + m * L_perp) < reach:
                images.append((j, centre + d + m * L_perp - _centre(other, perp)))
    return images


def free_lengths(
    intruders: Sequence[Intruder],
    index: int,
    coordinate: np.ndarray,
    axis: str,
    box: Box,
    images: list[tuple[int, float]],
) -> tuple[np.ndarray, np.ndarray]:
    L = box.length(axis)  # type: ignore[arg-type]
    lo, hi = intruders[index].chord(coordinate, axis)  # type: ignore[arg-type]
    own = L - (hi - lo)
    before, after = own, own
    for j, shift in images:
        o_lo, o_hi = intruders[j].chord(coordinate - shift, axis)  # type: ignore[arg-type]
        present = ~np.isnan(o_lo)
        before = np.minimum(before, np.where(present, np.mod(lo - o_hi, L), np.inf))
        after = np.minimum(after, np.where(present, np.mod(o_lo - hi, L), np.inf))
    return before, after


def axis_force(
    intruders: Sequence[Intruder], index: int, axis: str, box: Box, pressure: Pressure
) -> float:
    """Force along ``axis`` on intruder ``index`` (``force.axis_force``), level by level."""
    opts = pressure.options
    n = opts.surface_nodes
    images = facing_images(intruders, index, axis, box)
    if not images:
        return 0.0
    perp = _other(axis)
    body = intruders[index]
    centre, half = _centre(body, perp), body.half_extent(perp)  # type: ignore[arg-type]
    ends = [centre - half, centre + half]
    for j, shift in images:
        c_j = _centre(intruders[j], perp) + shift
        h_j = intruders[j].half_extent(perp)  # type: ignore[arg-type]
        ends.extend(e for e in (c_j - h_j, c_j + h_j) if centre - half < e < centre + half)
    edges = np.unique(ends)
    edges = edges[np.concatenate(([True], np.diff(edges) > 1e-12 * (2.0 * half)))]
    edges[-1] = centre + half
    pieces = np.column_stack((edges[:-1], edges[1:]))
    x1, w1 = np.polynomial.legendre.leggauss(n)
    x2, w2 = np.polynomial.legendre.leggauss(2 * n)
    theta = 0.5 * np.pi * np.concatenate((x1, x2))
    jacobian = 0.5 * np.pi * np.cos(theta)
    sin_t, w1, w2 = np.sin(theta), w1 * jacobian[:n], w2 * jacobian[n:]
    order = np.argsort(sin_t)

    def evaluate(pieces: np.ndarray) -> tuple[np.ndarray, ...]:
        h = 0.5 * (pieces[:, 1] - pieces[:, 0])
        s = 0.5 * (pieces[:, 0] + pieces[:, 1])[:, None] + h[:, None] * sin_t[None, :]
        return (h, s, *free_lengths(intruders, index, s, axis, box, images))

    h, s, before, after = evaluate(pieces)
    cutoff = 2.0 * np.pi / pressure.k_max
    kinks = []
    s_sorted = s[:, order]
    for side, values in enumerate((before[:, order] - cutoff, after[:, order] - cutoff)):
        changes = np.argwhere(np.sign(values[:, :-1]) * np.sign(values[:, 1:]) < 0)
        for piece, i in changes:

            def excess(t: float, side: int = side) -> float:
                lengths = free_lengths(intruders, index, np.array([t]), axis, box, images)
                return float(lengths[side][0] - cutoff)

            lo, hi = s_sorted[piece, i], s_sorted[piece, i + 1]
            kinks.append(brentq(excess, lo, hi, xtol=1e-13 * (1.0 + abs(hi))))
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


def intruder_forces(
    intruders: Sequence[Intruder],
    box: Box,
    coeffs: hydro.HydroCoefficients,
    structure: str,
    options: force.QuadratureOptions | None = None,
    integrand: Callable[[np.ndarray], np.ndarray] | None = None,
) -> np.ndarray:
    """Forces (n, 2) on every intruder, both axes (``force.intruder_forces``)."""
    tables = {
        axis: Pressure(
            coeffs,
            structure,
            box.length(axis),  # type: ignore[arg-type]
            box.length(_other(axis)),  # type: ignore[arg-type]
            options,
            integrand,
        )
        for axis in ("x", "y")
    }
    return np.array(
        [
            [axis_force(intruders, i, axis, box, tables[axis]) for axis in ("x", "y")]
            for i in range(len(intruders))
        ]
    )
