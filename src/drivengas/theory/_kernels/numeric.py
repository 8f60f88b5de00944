"""Small numerical helpers that the surface integrals in two and three dimensions share.

Contract: :func:`floor_mod` and :func:`sign` are NumPy's ``%`` and
``np.sign`` for one float; :func:`shorter_gaps` shortens a chord's free
lengths to another chord on a periodic line; :func:`sort_unique` is
``np.unique`` for a few values in place; :func:`halve_unconverged` splits the pieces of
an adaptive quadrature that have not converged; :func:`brent_advance` is one step of SciPy's
``brentq`` on a state the caller keeps, so that every caller roots its
own function with the same iteration, step for step::

    f_a, f_b = f(x_a), f(x_b)
    if f_a == 0.0: return x_a
    if f_b == 0.0: return x_b
    state = brent_state(x_a, x_b, f_a, f_b)
    for _ in range(BRENT_MAXITER):
        done, x = brent_advance(state)
        if done: return x
        state[F_CUR] = f(x)
    return state[X_CUR]

(numba compiles a kernel that takes another as an argument for each
function it is given, and cannot cache it; the caller's loop keeps every
kernel plain.)
"""

from __future__ import annotations

import math

import numpy as np

from drivengas.theory._kernels._jit import jit

# Brent's method as SciPy's brentq: its default relative tolerance and iterations.
BRENT_RTOL = 4.0 * np.finfo(float).eps
BRENT_MAXITER = 100

# the state of one root search (brentq.c's names)
X_PRE, X_CUR, X_BLK, F_PRE, F_CUR, F_BLK, S_PRE, S_CUR, X_TOL = range(9)
BRENT_STATE = 9


@jit
def floor_mod(d: float, length: float) -> float:
    """d % length (Python's and NumPy's floor modulo) for length > 0, fast for |d| < length."""
    if 0.0 < d < length:
        return d  # fmod(d, length) = d
    if -length < d < 0.0:
        return d + length  # fmod(d, length) = d, then the floor's correction
    if d == 0.0:
        return 0.0  # the sign of the divisor
    return d % length


@jit
def sign(v: float) -> float:
    """np.sign: -1, 0, 1, NaN for NaN."""
    if v > 0.0:
        return 1.0
    if v < 0.0:
        return -1.0
    return v  # 0.0 or NaN


@jit
def brent_state(xa: float, xb: float, fa: float, fb: float) -> np.ndarray:
    """A root search on [xa, xb] with f(xa) = fa, f(xb) = fb, both nonzero, of opposite signs.

    The absolute tolerance is 1e-13 (1 + |xb|), the callers' choice.
    """
    state = np.zeros(BRENT_STATE)
    state[X_PRE], state[X_CUR] = xa, xb
    state[F_PRE], state[F_CUR] = fa, fb
    state[X_TOL] = 1e-13 * (1.0 + abs(xb))
    return state


@jit
def brent_advance(state: np.ndarray) -> tuple[bool, float]:
    """One step of Brent's method (``scipy/optimize/Zeros/brentq.c``): (converged, x).

    ``state[F_CUR]`` must hold f at the current point; returns (True, the
    root) once converged, else (False, the next point), at which the caller
    evaluates f into ``state[F_CUR]``.
    """
    xpre, xcur, xblk = state[X_PRE], state[X_CUR], state[X_BLK]
    fpre, fcur, fblk = state[F_PRE], state[F_CUR], state[F_BLK]
    spre, scur, xtol = state[S_PRE], state[S_CUR], state[X_TOL]
    if fpre != 0.0 and fcur != 0.0 and (math.copysign(1.0, fpre) != math.copysign(1.0, fcur)):
        xblk = xpre
        fblk = fpre
        spre = scur = xcur - xpre
    if abs(fblk) < abs(fcur):
        xpre, xcur, xblk = xcur, xblk, xcur
        fpre, fcur, fblk = fcur, fblk, fcur
    delta = (xtol + BRENT_RTOL * abs(xcur)) / 2.0
    sbis = (xblk - xcur) / 2.0
    if fcur == 0.0 or abs(sbis) < delta:
        return True, xcur
    if abs(spre) > delta and abs(fcur) < abs(fpre):
        if xpre == xblk:
            stry = -fcur * (xcur - xpre) / (fcur - fpre)  # interpolate
        else:  # extrapolate
            dpre = (fpre - fcur) / (xpre - xcur)
            dblk = (fblk - fcur) / (xblk - xcur)
            stry = -fcur * (fblk * dblk - fpre * dpre) / (dblk * dpre * (fblk - fpre))
        if 2.0 * abs(stry) < min(abs(spre), 3.0 * abs(sbis) - delta):
            spre = scur
            scur = stry
        else:
            spre = sbis
            scur = sbis
    else:
        spre = sbis
        scur = sbis
    xpre = xcur
    fpre = fcur
    if abs(scur) > delta:
        xcur += scur
    else:
        xcur += delta if sbis > 0.0 else -delta
    state[X_PRE], state[X_CUR], state[X_BLK] = xpre, xcur, xblk
    state[F_PRE], state[F_BLK] = fpre, fblk
    state[S_PRE], state[S_CUR] = spre, scur
    return False, xcur


@jit
def halve_unconverged(
    pieces: np.ndarray, done: np.ndarray, n_pieces: int, n_left: int
) -> np.ndarray:
    """The halves of the ``n_left`` pieces of ``pieces[:n_pieces]`` (rows [a, b]) not ``done``.

    Row m is the first half of the m-th unconverged piece, row n_left + m its
    second half.
    """
    halves = np.empty((2 * n_left, 2))
    m = 0
    for p in range(n_pieces):
        if not done[p]:
            a, b = pieces[p, 0], pieces[p, 1]
            mid = 0.5 * (a + b)
            halves[m, 0], halves[m, 1] = a, mid
            halves[n_left + m, 0], halves[n_left + m, 1] = mid, b
            m += 1
    return halves


@jit
def shorter_gaps(
    before: float, after: float, lo: float, hi: float, other_lo: float, other_hi: float,
    length: float,
) -> tuple[float, float]:  # fmt: skip
    """(before, after) shortened to the gaps from the chord [lo, hi] to [other_lo, other_hi] [R].

    On a periodic line of ``length``: the gap back from ``lo`` to the other
    chord's exit and on from ``hi`` to its entry, each the shorter of the
    two.  An other chord of NaN ends (a line that misses) leaves both.
    """
    if not math.isnan(other_lo):
        gap = floor_mod(lo - other_hi, length)
        if gap < before:
            before = gap
        gap = floor_mod(other_lo - hi, length)
        if gap < after:
            after = gap
    return before, after


@jit
def sort_unique(values: np.ndarray, n: int, tolerance: float) -> int:
    """Sort values[:n] in place, keep values more than ``tolerance`` apart at the front; count.

    np.unique for the few ends and kinks of one surface (insertion sort);
    with ``tolerance`` 0 exactly the distinct values.
    """
    for i in range(1, n):
        x = values[i]
        j = i - 1
        while j >= 0 and values[j] > x:
            values[j + 1] = values[j]
            j -= 1
        values[j + 1] = x
    count = min(n, 1)
    for i in range(1, n):
        if values[i] - values[count - 1] > tolerance:
            values[count] = values[i]
            count += 1
    return count
