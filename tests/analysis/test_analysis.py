"""Analysis: block averaging, S(k) of configurations, velocity statistics."""

import numpy as np
import pytest
from scipy.signal import lfilter

from drivengas.analysis import (
    StructureFactorAccumulator,
    block_average,
    box_wave_vectors,
    local_sonine_moments,
    ratio_error,
    sonine_a2_estimate,
    velocity_histogram,
)
from drivengas.analysis.statistics import gaussian_fit
from drivengas.analysis.velocity import peculiar_temperature
from tests.theory.naive import local_sonine_loop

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


def test_ratio_error_with_a_wandering_denominator():
    """The error of sum(a) / sum(b) matches the scatter of that ratio over replicas.

    A driven gas in miniature: the temperature T_i wanders slowly (AR(1)),
    step durations d_i are white, and the virial a_i ~ d_i is pinned by the
    energy balance, so Z - 1 ~ sum(a) / sum(T_i d_i) fluctuates through T
    alone, which an error taken at fixed T misses.
    """
    rng = np.random.default_rng(11)
    replicas, n, rho = 300, 2**12, 0.95
    noise = rng.normal(size=(replicas, n)) * np.sqrt(1 - rho**2)
    temperature = 1.0 + 0.01 * lfilter([1.0], [1.0, -rho], noise, axis=1)
    duration = 1.0 + 0.05 * rng.normal(size=(replicas, n))
    virial = duration * (1.0 + 0.01 * rng.normal(size=(replicas, n)))
    denominator = temperature * duration
    ratios = virial.sum(axis=1) / denominator.sum(axis=1)
    errors = [ratio_error(a, b) for a, b in zip(virial, denominator, strict=True)]
    assert np.median(errors) == pytest.approx(ratios.std(ddof=1), rel=0.15)
    # holding T at its mean sees only the virial's small white noise
    fixed = [
        block_average(a / (t.mean() * d)).error
        for a, t, d in zip(virial, temperature, duration, strict=True)
    ]
    assert np.median(fixed) < 0.5 * ratios.std(ddof=1)


def test_ratio_error_limits():
    rng = np.random.default_rng(12)
    a = rng.normal(2.0, 0.3, 4096)
    constant = np.full(a.size, 4.0)
    # a constant denominator: the numerator's error over the denominator's sum
    assert ratio_error(a, constant) == pytest.approx(block_average(a).error / 4.0, rel=1e-12)
    assert ratio_error(a, 3.0 * a) == pytest.approx(0.0, abs=1e-15)  # the ratio is exact
    with pytest.raises(ValueError, match="differ in length"):
        ratio_error(a, a[:-1])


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


@pytest.mark.parametrize(("lowest", "highest"), [(0, 0), (0, 40), (-3, 5), (-40, 2), (-7, 0)])
def test_phase_table_is_the_powers(lowest, highest):
    from drivengas.analysis.structure import _phase_table

    x = np.random.default_rng(1).uniform(0.0, 200.0, 300)
    table = _phase_table(np.exp(-2j * np.pi * x / 200.0), lowest, highest)
    exact = np.exp(-2j * np.pi * np.outer(x, np.arange(lowest, highest + 1)) / 200.0)
    np.testing.assert_allclose(table, exact, rtol=0, atol=1e-13)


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
    assert peculiar_temperature(v) == pytest.approx(1.3**2, rel=0.01)
    assert abs(sonine_a2_estimate(v)) < 0.01
    # A 50/50 mixture of 2D Maxwellians at T = 1 and 3: <c^2> = 4, <c^4> = 40, so a2 = 1/4.
    mix = np.concatenate((rng.normal(0, 1, (200000, 2)), rng.normal(0, np.sqrt(3), (200000, 2))))
    assert sonine_a2_estimate(mix) == pytest.approx(0.25, abs=0.01)
    centres, density = velocity_histogram(v[:20000])
    maxwell = np.exp(-(centres**2) / 2) / np.sqrt(2 * np.pi)
    assert np.max(np.abs(density - maxwell)) < 0.03


def _isotropic(rng, n, shape, temperature):
    """2D velocities with |c|^2 ~ Gamma(shape) of mean 2 T: a2 = (1 - shape) / (2 shape)."""
    speed2 = rng.gamma(shape, 2.0 * temperature / shape, n)
    angle = rng.uniform(0.0, 2.0 * np.pi, n)
    return np.sqrt(speed2)[:, None] * np.stack([np.cos(angle), np.sin(angle)], axis=1)


def test_local_sonine_matches_loop():
    rng = np.random.default_rng(11)
    box = (60.0, 40.0)
    x = rng.uniform(0, 1, (400, 2)) * box
    v = rng.normal(0, 1, (400, 2))
    got = local_sonine_moments(x, v, box, cell_size=10.0)
    m4, m2sq = local_sonine_loop(x, v, box, 6, 4)
    assert got[0] == pytest.approx(m4, rel=1e-10)
    assert got[1] == pytest.approx(m2sq, rel=1e-10)


@pytest.mark.parametrize("shape", [1.0, 0.7])
def test_local_sonine_unbiased_in_small_cells(shape):
    """The cell estimates of mu4 and mu2^2 are unbiased at n = 3 and 4 (the exact formulas)."""
    rng = np.random.default_rng(12)
    trials, temperature = 40000, 1.7
    for n in (3, 4):
        # trials cells of n disks each, side by side in a strip of unit cells
        x = np.stack([np.repeat(np.arange(trials) + 0.5, n), np.full(trials * n, 0.5)], axis=1)
        v = _isotropic(rng, trials * n, shape, temperature)
        m4, m2sq, used = local_sonine_moments(x, v, (float(trials), 1.0), cell_size=1.0)
        assert used == trials * n
        mu2 = 2.0 * temperature
        mu4 = mu2**2 * (shape + 1.0) / shape
        # the per-cell estimates of mu4 scatter by ~ 10 mu4 at n = 3: 40000 cells give ~5 %
        assert m4 / (n * trials) == pytest.approx(mu4, rel=0.15)
        assert m2sq / (n * trials) == pytest.approx(mu2**2, rel=0.15)


def test_local_sonine_removes_temperature_and_flow_fields():
    """A Maxwellian gas with a temperature and a flow field: global a2 > 0, local a2 = 0."""
    rng = np.random.default_rng(13)
    L, n = 200.0, 3000
    sums = {1.0: [0.0, 0.0], 0.7: [0.0, 0.0]}
    global_a2 = []
    for _ in range(60):
        x = rng.uniform(0, L, (n, 2))
        temperature = 1.0 + 0.4 * np.sin(2 * np.pi * x[:, 0] / L)
        flow = 0.3 * np.sin(2 * np.pi * x[:, 1:] / L) * np.array([1.0, 0.0])
        for shape in sums:
            v = _isotropic(rng, n, shape, 1.0) * np.sqrt(temperature)[:, None] + flow
            m4, m2sq, _ = local_sonine_moments(x, v, (L, L), cell_size=10.0)
            sums[shape][0] += m4
            sums[shape][1] += m2sq
            if shape == 1.0:
                global_a2.append(sonine_a2_estimate(v))
    # <T^2>/<T>^2 - 1 = 0.08 from the temperature field alone (the flow dilutes it to ~0.075)
    assert np.mean(global_a2) > 0.06
    for shape, (m4, m2sq) in sums.items():
        # within-cell gradients leave ~ (0.4 * 2 pi * 10 / 200)^2 / 12 ~ 2e-3
        assert m4 / (2 * m2sq) - 1 == pytest.approx((1 - shape) / (2 * shape), abs=0.01)


def test_structure_modes_summed_over_particle_blocks_match_one_block(monkeypatch):
    """Blocking the Fourier sums bounds a sample's memory and changes only round-off."""
    from drivengas.analysis import structure

    rng = np.random.default_rng(7)
    n = 1000
    positions = rng.uniform(0.0, 60.0, (n, 2))
    velocities = rng.normal(size=(n, 2))
    acc = structure.StructureFactorAccumulator(60.0, 60.0, 1.0)
    whole = acc.modes(positions, velocities)
    monkeypatch.setattr(structure, "MODE_BLOCK", 97)  # uneven blocks, a short last one
    blocked = acc.modes(positions, velocities)
    for name, value in whole.items():
        scale = np.abs(value).max()
        np.testing.assert_allclose(blocked[name], value, rtol=0, atol=1e-12 * scale)


@pytest.mark.parametrize("dimensions", [2, 3])
def test_fourier_sums_do_not_depend_on_the_blas_threads(dimensions):
    """The modes' bits are the same whatever OPENBLAS_NUM_THREADS: resumes stay bit for bit."""
    from threadpoolctl import threadpool_limits

    from drivengas.analysis.structure import StructureFactorAccumulator

    rng = np.random.default_rng(7)
    side, n = (200.0, 3000) if dimensions == 2 else (40.0, 3000)
    acc = StructureFactorAccumulator(side, side, 1.0, lz=side if dimensions == 3 else None)
    r = rng.uniform(0.0, side, (n, dimensions))
    v = rng.normal(size=(n, dimensions))
    modes = []
    for threads in (1, 2):
        with threadpool_limits(threads, "blas"):
            modes.append(acc.modes(r, v))
    for key in modes[0]:
        np.testing.assert_array_equal(modes[0][key], modes[1][key])
