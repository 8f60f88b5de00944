"""Means of correlated time series with standard errors from block averaging.

Contract: :func:`block_average` returns the mean of a series and a standard
error that accounts for correlation between successive samples, by the
blocking method of Flyvbjerg & Petersen (J. Chem. Phys. 91, 461, 1989):
samples are averaged in pairs repeatedly; the naive error of the blocked
series grows with the block size until blocks are longer than the
correlation time, then stays flat.  The error quoted is that of the first
block size at which the estimate stops growing beyond its own uncertainty
(a plateau), or of the largest block size with at least ``min_blocks``
blocks when no plateau is reached (then ``converged`` is False and the error
is a lower bound).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike


@dataclass(frozen=True)
class BlockAverage:
    """Result of :func:`block_average`.

    Attributes
    ----------
    mean : float
        Sample mean.
    error : float
        Standard error of the mean, correlations included.
    naive_error : float
        std / sqrt(n), correct only for uncorrelated samples.
    block_size : int
        Samples per block at which ``error`` was read.
    n_samples : int
        Length of the series.
    converged : bool
        Whether the blocked error reached a plateau.
    errors : numpy.ndarray
        Error estimate at block sizes 1, 2, 4, ... (for plotting).
    """

    mean: float
    error: float
    naive_error: float
    block_size: int
    n_samples: int
    converged: bool
    errors: np.ndarray

    @property
    def correlation_factor(self) -> float:
        """(error / naive_error)^2: the statistical inefficiency, ~ 2 tau_int / sampling step."""
        return (self.error / self.naive_error) ** 2 if self.naive_error > 0 else float("nan")


def block_average(series: ArrayLike, min_blocks: int = 16) -> BlockAverage:
    """Mean and correlation-aware standard error of a 1D series (module docstring).

    Parameters
    ----------
    series : array_like
        Samples in time order (NaN not allowed).
    min_blocks : int, default 16
        Fewest blocks an error estimate may rest on.

    Returns
    -------
    BlockAverage
    """
    x = np.asarray(series, dtype=float).ravel()
    if x.size < 2:
        raise ValueError(f"block averaging needs at least 2 samples, got {x.size}")
    if not np.all(np.isfinite(x)):
        raise ValueError("the series contains NaN or infinite values")
    mean = float(x.mean())
    errors, uncertainties, sizes = [], [], []
    blocks, size = x.copy(), 1
    while blocks.size >= max(2, min_blocks):
        n = blocks.size
        var = blocks.var(ddof=1)
        err = np.sqrt(var / n)
        errors.append(err)
        uncertainties.append(err / np.sqrt(2.0 * (n - 1)))
        sizes.append(size)
        if n % 2:
            blocks = blocks[:-1]
        blocks = 0.5 * (blocks[0::2] + blocks[1::2])
        size *= 2
    if not errors:  # too short to block at all: the naive error is all there is
        err = float(np.sqrt(x.var(ddof=1) / x.size))
        return BlockAverage(mean, err, err, 1, x.size, False, np.array([err]))
    errors_a = np.array(errors)
    chosen, converged = len(errors) - 1, False
    for i in range(len(errors) - 1):
        # Plateau: no later estimate exceeds this one by more than its uncertainty.
        if np.all(errors_a[i + 1 :] <= errors_a[i] + 2.0 * uncertainties[i]) and i > 0:
            chosen, converged = i, True
            break
    return BlockAverage(
        mean=mean,
        error=float(errors_a[chosen]),
        naive_error=float(errors_a[0]),
        block_size=int(sizes[chosen]),
        n_samples=int(x.size),
        converged=converged,
        errors=errors_a,
    )


def ratio_error(numerator: ArrayLike, denominator: ArrayLike, min_blocks: int = 16) -> float:
    """Standard error of the ratio of sums ``sum(numerator) / sum(denominator)``.

    A ratio of two correlated time series' sums (a pressure from the virial
    over the time integral of the temperature, say) fluctuates through both.
    To first order (the delta method),
    delta(A / B) / (A / B) = delta A / A - delta B / B, so the ratio's error
    is that of the mean of the linearized series
    ``(a_i / mean(a) - b_i / mean(b)) * A / B``, taken by :func:`block_average`
    (correlations in time included).  Holding the denominator at its run
    mean instead leaves out its fluctuations, and where the two series
    are correlated (a driven gas: the energy balance pins the virial rate
    while the temperature wanders) that is wrong in either direction.

    Parameters
    ----------
    numerator, denominator : array_like
        Per-sample contributions a_i and b_i, in time order, same length.
    min_blocks : int, default 16
        As for :func:`block_average`.

    Returns
    -------
    float
        Standard error of sum(a) / sum(b), in the ratio's units.
    """
    a = np.asarray(numerator, dtype=float).ravel()
    b = np.asarray(denominator, dtype=float).ravel()
    if a.shape != b.shape:
        raise ValueError(f"numerator ({a.size}) and denominator ({b.size}) differ in length")
    mean_a, mean_b = a.mean(), b.mean()
    if mean_a == 0.0 or mean_b == 0.0:
        raise ValueError("the ratio's error needs nonzero means of both series")
    linear = (a / mean_a - b / mean_b) * (mean_a / mean_b)
    return block_average(linear, min_blocks=min_blocks).error


def gaussian_fit(samples: ArrayLike) -> tuple[float, float]:
    """Maximum-likelihood Gaussian (mean, standard deviation) of ``samples`` (paper Fig. 2c)."""
    x = np.asarray(samples, dtype=float).ravel()
    if x.size < 2:
        raise ValueError("a Gaussian fit needs at least 2 samples")
    return float(x.mean()), float(x.std(ddof=0))


MIN_INTERVALS_FOR_ERRORS = 20
"""Intervals below which a block-averaged error is itself too uncertain to trust.

With n intervals the blocking analysis has at most log2(n / min_blocks) + 1
block sizes, and the error of an error estimated from n_b blocks is about
1 / sqrt(2 (n_b - 1)): below ~20 intervals a quoted error is uncertain by
more than ~20 % and its plateau cannot be seen.  Every printed error of a run
with fewer intervals carries :func:`few_intervals_note`.
"""

MIN_INTERVALS_FOR_FIT = 10
"""Intervals below which a histogram of the force series gets no Gaussian fit."""


def few_intervals_note(n_intervals: int) -> str:
    """A short warning to print beside an error bar of a run with too few intervals.

    Empty when ``n_intervals >= MIN_INTERVALS_FOR_ERRORS``.
    """
    if n_intervals >= MIN_INTERVALS_FOR_ERRORS:
        return ""
    return f"(only {n_intervals} intervals: error unreliable below {MIN_INTERVALS_FOR_ERRORS})"
