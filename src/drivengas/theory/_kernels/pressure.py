"""The table of the fluctuation pressure p(l): built once per state and box side, read per point.

Contract: a table is one float64 array, ``[ln q_min, ln k_max, q_min, k_max,
c_0, ..., c_deg+1]``: the Chebyshev coefficients of Q (in t, ln q = mid +
half t; :class:`drivengas.theory.force.FluctuationPressure`) behind a header
of its bounds.  :func:`build_table` fills one in a single call;
:func:`pressures` reads p(l) = Q(2 pi / l) / pi^2 from it.
"""

from __future__ import annotations

import math

import numpy as np

from drivengas.theory._kernels._jit import jit
from drivengas.theory._kernels.structure import integrand_grid

LOG_Q_MIN, LOG_K_MAX, Q_MIN, K_MAX = 0, 1, 2, 3
HEADER = 4  # coefficients start here

# How :func:`build_table` gets H(q) = Integral_k_perp^k_max dk_y G(sqrt(q^2 + k_y^2)).
LEADING = 0  # G = A / k^2: H in closed form
CLOSED_FORM = 1  # G from the closed-form S(k) (structure.integrand_grid), Gauss-Legendre in ln k_y
GRID = 2  # G given on the grid of (q_i, ky_j) (chebyshev_q), Gauss-Legendre in ln k_y

# The constants of the integrand, one float64 array.
AMPLITUDE = 0  # A of G = A / k^2 [energy / R^2]
G_PRIME = 1  # g' (dimensionless)
HALF_T_G_SECOND = 2  # T g'' / 2 [energy R^2]
G_SUBTRACTED = 3  # subtracted from G [energy]: G_inf for "nonequilibrium", else 0
CONSTANTS = 4


@jit
def chebyshev_q(nodes: np.ndarray, q_min: float, k_max: float, out: np.ndarray) -> None:
    """out = q at the Chebyshev ``nodes`` (in t of ln q) on [q_min, k_max] [1/R]."""
    lo, hi = math.log(q_min), math.log(k_max)
    for i in range(nodes.size):
        out[i] = math.exp(lo + 0.5 * (hi - lo) * (nodes[i] + 1.0))


@jit
def build_table(
    kind: int,
    nodes: np.ndarray,
    transform_t: np.ndarray,
    ky: np.ndarray,
    weights: np.ndarray,
    G: np.ndarray,
    constants: np.ndarray,
    state: np.ndarray,
    q_min: float,
    k_perp: float,
    k_max: float,
    out: np.ndarray,
) -> None:
    """Fill the table ``out`` of Q on [q_min, k_max] [1/R]: H at the Chebyshev points, then chebint.

    ``nodes``, ``transform_t``: Chebyshev points and the transpose of the
    matrix from values at them to coefficients; ``ky``, ``weights``: Gauss-Legendre nodes in
    ln k_y on [k_perp, k_max] and their weights times d ln k_y (unused for
    ``LEADING``); ``G``: the integrand on the grid for ``GRID``;
    ``constants``: indexed by ``AMPLITUDE`` ...; ``state``: the state vector
    of :mod:`.structure` for ``CLOSED_FORM``.
    """
    q = np.empty(nodes.size)
    chebyshev_q(nodes, q_min, k_max, q)
    if kind == CLOSED_FORM:
        G = np.empty((q.size, ky.size))
        integrand_grid(
            q, ky, state, constants[G_PRIME], constants[HALF_T_G_SECOND],
            constants[G_SUBTRACTED], G,
        )  # fmt: skip
    values = np.empty(q.size)
    amplitude = constants[AMPLITUDE]
    for i in range(q.size):
        if kind == LEADING:
            # arctan(k_max / q) - arctan(k_perp / q) as one arctan: no cancellation at small q
            spread = math.atan((k_max - k_perp) * q[i] / (q[i] * q[i] + k_max * k_perp))
            h = (amplitude / q[i]) * spread
        else:
            h = 0.0
            for j in range(ky.size):
                h += G[i, j] * ky[j] * weights[j]
        values[i] = q[i] * h  # dQ/d ln q = -q H(q)
    lo, hi = math.log(q_min), math.log(k_max)
    out[LOG_Q_MIN], out[LOG_K_MAX], out[Q_MIN], out[K_MAX] = lo, hi, q_min, k_max
    # Q(t) = Integral_t^1 h dt' with d ln q = (hi - lo) / 2 dt, zero at q = k_max
    _antiderivative(values, transform_t, -0.5 * (hi - lo), out)


@jit
def _antiderivative(
    values: np.ndarray, transform_t: np.ndarray, scale: float, out: np.ndarray
) -> None:
    """Coefficients of Q(t) = Integral_t^1 h dt' from h at the Chebyshev points, into out[HEADER:].

    ``transform_t`` is the transpose of the matrix that maps values at the
    points to Chebyshev coefficients;
    ``scale`` is d ln q / dt with the sign of the integral's direction.  The
    antiderivative is NumPy's ``chebint`` with lower bound t = 1, so that
    Q(k_max) = 0; deg + 2 coefficients.
    """
    n = values.size
    c = np.zeros(n)
    # c = transform @ values, each sum in the order of b, the rows' sums side by side
    for b in range(n):
        v = values[b]
        for a in range(n):
            c[a] += transform_t[b, a] * v
    for a in range(n):
        c[a] *= scale
    coef = out[HEADER:]
    coef[0] = 0.0
    coef[1] = c[0]
    if n > 1:
        coef[2] = c[1] / 4
    for j in range(2, n):
        coef[j + 1] = c[j] / (2 * (j + 1))
        coef[j - 1] -= c[j] / (2 * (j - 1))
    coef[0] -= _clenshaw(coef, 1.0)


@jit
def _clenshaw(coef: np.ndarray, t: float) -> float:
    """Sum_j coef_j T_j(t) (Clenshaw's recurrence, as NumPy's ``chebval``)."""
    m = coef.size
    if m == 1:
        return coef[0]
    if m == 2:
        return coef[0] + coef[1] * t
    t2 = 2.0 * t
    c0 = coef[m - 2]
    c1 = coef[m - 1]
    for i in range(3, m + 1):
        tmp = c0
        c0 = coef[m - i] - c1
        c1 = tmp + c1 * t2
    return c0 + c1 * t


@jit
def _clenshaw_many(coef: np.ndarray, t: np.ndarray, out: np.ndarray) -> None:
    """out[k] = Sum_j coef_j T_j(t[k]): :func:`_clenshaw` for many points at once.

    The recurrence runs over the coefficients outside and the points inside,
    so that the points' independent chains fill the vector units (the same
    operations per point, hence the same bits, as the scalar recurrence).
    """
    m = coef.size
    n = t.size
    c0 = np.empty(n)
    c1 = np.empty(n)
    t2 = np.empty(n)
    for k in range(n):
        c0[k] = coef[m - 2]
        c1[k] = coef[m - 1]
        t2[k] = 2.0 * t[k]
    for i in range(3, m + 1):
        ci = coef[m - i]
        for k in range(n):
            tmp = c0[k]
            c0[k] = ci - c1[k]
            c1[k] = tmp + c1[k] * t2[k]
    for k in range(n):
        out[k] = c0[k] + c1[k] * t[k]


@jit
def _chebyshev_argument(table: np.ndarray, q: float) -> float:
    """t in [-1, 1] of ln q, q clipped to [q_min, k_max]."""
    q = min(max(q, table[Q_MIN]), table[K_MAX])
    lo, hi = table[LOG_Q_MIN], table[LOG_K_MAX]
    return min(max((2.0 * math.log(q) - lo - hi) / (hi - lo), -1.0), 1.0)


@jit
def q_integrals(table: np.ndarray, q: np.ndarray, out: np.ndarray) -> None:
    """out = Q(q) [energy / R^2] elementwise, for 1D ``q`` [1/R]; q clipped to [q_min, k_max]."""
    t = np.empty(q.size)
    for k in range(q.size):
        t[k] = _chebyshev_argument(table, q[k])
    _clenshaw_many(table[HEADER:], t, out)


@jit
def pressures(table: np.ndarray, free_length: np.ndarray, out: np.ndarray) -> None:
    """out = p(l) = Q(2 pi / l) / pi^2 [energy / R^2] elementwise, for 1D ``free_length`` [R]."""
    t = np.empty(free_length.size)
    for k in range(free_length.size):
        t[k] = _chebyshev_argument(table, 2.0 * math.pi / free_length[k])
    _clenshaw_many(table[HEADER:], t, out)
    for k in range(out.size):
        out[k] = out[k] / (math.pi * math.pi)
