"""Analysis: block averaging, S(k) of configurations, velocity statistics."""

import numpy as np
import pytest

from drivengas.analysis import (
    StructureFactorAccumulator,
    block_average,
    box_wave_vectors,
    sonine_a2_estimate,
    velocity_histogram,
)
from drivengas.analysis.statistics import gaussian_fit
from drivengas.analysis.velocity import kinetic_temperature

# Error-of-the-error of a blocked estimate with >= 16 blocks is ~ 1/sqrt(2*16) = 18 %.
ERROR_TOLERANCE = 0.35


def test_block_average_uncorrelated():
    rng = np.random.default_rng(1)
    x = rng.normal(3.0, 2.0, 2**14)
    res = block_average(x)
    assert res.mean == pytest.approx(x.mean())
    assert res.error == pytest.approx(2.0 / np.sqrt(x.size), rel=ERROR_TOLERANCE)


def test_block_average_correlated_ar1():
    rng = np.random.default_rng(2)
    rho, n = 0.95, 2**16
    noise = rng.normal(size=n)
    x = np.empty(n)
    x[0] = noise[0]
    for t in range(1, n):
        x[t] = rho * x[t - 1] + np.sqrt(1 - rho**2) * noise[t]
    exact = np.sqrt((1 + rho) / (1 - rho) / n)  # unit variance AR(1)
    res = block_average(x)
    assert res.converged
    assert res.error == pytest.approx(exact, rel=ERROR_TOLERANCE)
    assert res.error > 4 * res.naive_error  # the naive error is badly wrong here


def test_block_average_bad_input():
    with pytest.raises(ValueError):
        block_average([1.0])
    with pytest.raises(ValueError):
        block_average([1.0, np.nan, 2.0])


def test_gaussian_fit():
    x = np.random.default_rng(3).normal(0.015, 0.612, 10000)
    mu, sd = gaussian_fit(x)
    assert mu == pytest.approx(0.015, abs=4 * 0.612 / 100)
    assert sd == pytest.approx(0.612, rel=0.05)


def test_wave_vectors_half_plane():
    i, j = box_wave_vectors(20.0, 30.0, 1.0)
    pairs = set(zip(i.tolist(), j.tolist(), strict=True))
    assert (0, 0) not in pairs
    for a, b in pairs:
        assert (-a, -b) not in pairs
        assert 2 * np.pi * np.hypot(a / 20.0, b / 30.0) <= 1.0


def naive_modes(r, v, lx, ly, kvecs, m=1.0):
    """Direct sums over particles, one wave vector at a time."""
    n = len(r) / (lx * ly)
    c = v - v.mean(axis=0)
    e = 0.5 * m * (c**2).sum(axis=1)
    T = e.mean()
    out = {"n": [], "T": [], "l": [], "t": []}
    for k in kvecs:
        phase = np.exp(-1j * (r @ k))
        khat = k / np.linalg.norm(k)
        out["n"].append(phase.sum())
        out["T"].append(((e - T) * phase).sum() / n)
        out["l"].append(((c @ khat) * phase).sum() / n)
        out["t"].append(((c @ np.array([-khat[1], khat[0]])) * phase).sum() / n)
    return {key: np.array(val) for key, val in out.items()}


def test_modes_match_direct_sums():
    rng = np.random.default_rng(4)
    lx, ly = 17.0, 23.0
    r = rng.uniform(0, 1, (50, 2)) * [lx, ly]
    v = rng.normal(size=(50, 2))
    acc = StructureFactorAccumulator(lx, ly, k_max=2.0)
    fast = acc.modes(r, v)
    slow = naive_modes(r, v, lx, ly, acc.k_vectors)
    for key in fast:
        np.testing.assert_allclose(fast[key], slow[key], rtol=1e-10, atol=1e-10)


def test_ideal_gas_limits():
    rng = np.random.default_rng(5)
    lx = ly = 40.0
    N, T = 800, 1.7
    n = N / (lx * ly)
    acc = StructureFactorAccumulator(lx, ly, k_max=1.5)
    for _ in range(60):
        acc.add(rng.uniform(0, lx, (N, 2)), rng.normal(0, np.sqrt(T), (N, 2)))
    ds = acc.to_dataset()
    w = ds["n_modes"].values
    expected = {"nn": n, "TT": T**2 / n, "ll": T / n, "tt": T / n}
    for name, value in expected.items():
        mean = float(np.average(ds[f"S_{name}"].values, weights=w))
        assert mean == pytest.approx(value, rel=0.05), name
    assert abs(float(np.average(ds["S_nT"].values, weights=w))) < 0.05 * T
    assert np.all(np.isfinite(ds["S_nn_err"].values))


def test_sonine_a2_and_histogram():
    rng = np.random.default_rng(6)
    v = rng.normal(0.0, 1.3, (200000, 2)) + [0.5, -0.2]  # drift must not matter
    assert kinetic_temperature(v) == pytest.approx(1.3**2, rel=0.01)
    assert abs(sonine_a2_estimate(v)) < 0.01
    # A 50/50 mixture of 2D Maxwellians at T = 1 and 3: <c^2> = 4, <c^4> = 40, so a2 = 1/4.
    mix = np.concatenate((rng.normal(0, 1, (200000, 2)), rng.normal(0, np.sqrt(3), (200000, 2))))
    assert sonine_a2_estimate(mix) == pytest.approx(0.25, abs=0.01)
    centres, density = velocity_histogram(v[:20000])
    maxwell = np.exp(-(centres**2) / 2) / np.sqrt(2 * np.pi)
    assert np.max(np.abs(density - maxwell)) < 0.03
