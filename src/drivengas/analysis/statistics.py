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
is a lower bound).  :func:`combine_replicas` is the one rule for the mean of
independent replicas and its error, used by ``sweep`` and ``reproduce``.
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


def column_means(series: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Per column of a (samples, ...) series: the mean and its :func:`block_average` error.

    The error is NaN for a column with fewer than two samples or a
    non-finite sample.  Used for binned profiles, one column per bin.
    """
    series = np.asarray(series, dtype=float)
    mean = series.mean(axis=0) if series.shape[0] else np.full(series.shape[1:], np.nan)
    error = np.full(series.shape[1:], np.nan)
    if series.shape[0] >= 2:
        flat = series.reshape(series.shape[0], -1)
        out = error.reshape(-1)
        for j in range(flat.shape[1]):
            if np.all(np.isfinite(flat[:, j])):
                out[j] = block_average(flat[:, j]).error
    return mean, error


def column_ratios(numerator: ArrayLike, denominator: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Per column of (samples, ...) series: sum(numerator) / sum(denominator) and its error.

    The error of each column is :func:`ratio_error`'s (the delta method,
    correlations in time included).  The ratio is NaN where the
    denominator sums to zero, and its error NaN where fewer than two samples
    have a nonzero denominator (one such sample gives a linearised series of
    zeros, not an error).
    """
    a = np.asarray(numerator, dtype=float)
    b = np.asarray(denominator, dtype=float)
    total = b.sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = np.where(total > 0, a.sum(axis=0) / total, np.nan)
    error = np.full(total.shape, np.nan)
    occupied = (b > 0).sum(axis=0).reshape(-1)
    flat_a, flat_b = a.reshape(a.shape[0], -1), b.reshape(b.shape[0], -1)
    out = error.reshape(-1)
    for j in np.flatnonzero(occupied >= 2):
        if flat_a[:, j].mean() != 0.0:
            out[j] = ratio_error(flat_a[:, j], flat_b[:, j])
    return ratio, error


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


def few_intervals_note(n_intervals: int, what: str = "intervals") -> str:
    """A short warning to print beside an error bar of a run with too few intervals.

    Empty when ``n_intervals >= MIN_INTERVALS_FOR_ERRORS``.  ``what`` names
    the samples the error rests on (``"samples"`` for a per-step series).
    """
    if n_intervals >= MIN_INTERVALS_FOR_ERRORS:
        return ""
    return f"(only {n_intervals} {what}: error unreliable below {MIN_INTERVALS_FOR_ERRORS})"


REPLICA_ERRORS = ("propagated", "scatter", "larger")
"""The errors :func:`combine_replicas` can quote for a mean over replicas."""


@dataclass(frozen=True)
class ReplicaCombination:
    """Result of :func:`combine_replicas`, arrays over the leading axes of its input.

    Attributes
    ----------
    mean : numpy.ndarray
        Plain mean of the replicas' means (NaN where no replica enters), in
        the replicas' units.
    error : numpy.ndarray
        Its standard error by the rule asked for, same units.
    chi2 : numpy.ndarray
        sum_r ((x_r - mean) / sigma_r)^2 over the replicas with a finite
        value and error (R - 1 degrees of freedom; NaN below two replicas):
        a check of the per-replica errors.
    n_replicas : numpy.ndarray
        Replicas that entered ``mean`` and ``error``.
    """

    mean: np.ndarray
    error: np.ndarray
    chi2: np.ndarray
    n_replicas: np.ndarray


def combine_replicas(
    values: ArrayLike, errors: ArrayLike, error: str = "propagated"
) -> ReplicaCombination:
    """Mean over independent replicas (the last axis) and its standard error.

    The mean is the plain mean of the replica means x_r: replicas of one
    state point run equally long, so none deserves more weight.  Its error
    is one of two estimates, and which one applies depends on what is known
    about the replicas:

    ``"propagated"``: sqrt(sum_r sigma_r^2) / R, from each replica's own
    block-averaged error sigma_r (:func:`block_average`).  For independent
    replicas whose errors are trustworthy (each rests on enough intervals,
    :data:`MIN_INTERVALS_FOR_ERRORS`, for the blocking analysis to reach its
    plateau) and few replicas: the scatter of R = 2 or 3 means is itself
    uncertain by 1 / sqrt(2 (R - 1)), 71 % at R = 2, so it would make a poor
    error bar.  ``chi2`` then checks the sigma_r against the observed
    scatter.  Replicas enter when both their value and their error are finite.

    ``"scatter"``: s / sqrt(R), s the sample standard deviation of the x_r
    (R >= 2; a single replica quotes its own sigma_r).  It needs the values
    alone, so it is the one to use when the per-replica errors are not to
    be trusted (short replicas whose blocking has no plateau, correlations
    the block errors miss, replicas that are not equally long), and it
    becomes the better estimate as R grows (R of about 10 or more).
    Replicas enter when their value is finite.

    ``"larger"``: the larger of the two, for replicas whose errors may be
    too small and whose number may be too small for their scatter: two
    replicas that happen to agree have a scatter far below either one's
    error, and block errors that miss a correlation are too small however
    many replicas there are.  For replicas with equal errors this is the
    propagated error scaled by the Birge ratio sqrt(chi2 / (R - 1)) when
    that exceeds 1, the rule of the Particle Data Group's averages
    (Review of Particle Physics, "Introduction: Procedures").  Replicas
    enter when their value is finite; the propagated part uses those with
    an error too (the scatter alone where none has one).

    Parameters
    ----------
    values : array_like
        Replica means, replicas along the last axis; NaN: no value (a
        replica not finished, or without that observable).
    errors : array_like
        Their standard errors, same shape and units.
    error : {"propagated", "scatter", "larger"}
        Which error to quote (see above).

    Returns
    -------
    ReplicaCombination
    """
    if error not in REPLICA_ERRORS:
        raise ValueError(f"error = {error!r} must be one of {', '.join(REPLICA_ERRORS)}")
    x = np.asarray(values, dtype=float)
    sigma = np.asarray(errors, dtype=float)
    if x.shape != sigma.shape:
        raise ValueError(f"values {x.shape} and errors {sigma.shape} differ in shape")
    with_error = np.isfinite(x) & np.isfinite(sigma)
    ok = with_error if error == "propagated" else np.isfinite(x)
    n = ok.sum(axis=-1)
    checked = with_error.sum(axis=-1)  # the replicas with an error
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.where(n > 0, np.where(ok, x, 0.0).sum(axis=-1) / np.maximum(n, 1), np.nan)
        propagated = np.where(
            checked > 0, np.sqrt(np.where(with_error, sigma**2, 0.0).sum(axis=-1)) / checked, np.nan
        )
        if error == "propagated":
            err = propagated
        else:
            dev = np.where(ok, x - mean[..., None], 0.0)
            scatter = np.sqrt((dev**2).sum(axis=-1) / np.maximum(n - 1, 1) / n)
            single = np.where(ok, sigma, 0.0).sum(axis=-1)
            err = np.where(n >= 2, scatter, np.where(n == 1, single, np.nan))
            if error == "larger":  # (fmax: the scatter alone where no replica has an error)
                err = np.fmax(err, propagated)
        checked_mean = np.where(with_error, x, 0.0).sum(axis=-1) / checked
        pulls = np.where(with_error, (x - checked_mean[..., None]) / sigma, 0.0)
        chi2 = np.where(checked >= 2, (pulls**2).sum(axis=-1), np.nan)
    return ReplicaCombination(mean, err, chi2, n)
