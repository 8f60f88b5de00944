"""The analysis of the scripts under validation/, from tests/validation_analysis.py."""

import math

import numpy as np
import pytest

from drivengas.theory import hydro
from tests.validation_analysis import (
    balance_row,
    figure,
    flow_energy,
    flow_term,
    linear_in_dt,
    local_frame_velocities,
    mean_spectrum,
    ratio_fit,
    spectrum_difference,
    spread_by_interval,
    tau_of_sd,
)


def test_force_spread_by_interval():
    rng = np.random.default_rng(3)
    n = 64000
    drag = np.repeat(rng.normal(0, 0.2, n // 16), 16)  # a common, slowly varying part
    force = np.zeros((n, 2, 2))
    force[:, 0, 0] = drag + rng.normal(0, 0.4, n)
    force[:, 1, 0] = drag + rng.normal(0, 0.4, n)
    rows = spread_by_interval(force, [1, 4, 16], interval=25.0)
    assert [r["tau"] for r in rows] == [25.0, 100.0, 400.0]
    # white parts fall as 1 / sqrt(joins); the drag, constant over 16 intervals, does not
    for r, m in zip(rows, (1, 4, 16), strict=True):
        assert r["sd_antisymmetric"] == pytest.approx(0.4 / np.sqrt(2 * m), rel=0.05)
        assert r["sd_force_x"] == pytest.approx(np.sqrt(0.04 + 0.16 / m), rel=0.05)
        assert r["correlation_ab"] == pytest.approx(0.04 / (0.04 + 0.16 / m), rel=0.1)
    tau = tau_of_sd(rows, rows[1]["sd_force_x"])
    assert tau == pytest.approx(100.0, rel=1e-6)
    assert np.isnan(tau_of_sd(rows, 10.0))


def test_spectrum_difference_detects_a_shift_and_only_a_shift():
    rng = np.random.default_rng(5)
    k = np.linspace(0.03, 0.3, 40)
    exact = 0.01 / k**2
    err = 0.02 * exact

    def replicas(shift):
        spectra = exact * (1 + shift) + rng.normal(0, 1, (20, k.size)) * err * np.sqrt(20)
        return mean_spectrum(spectra, np.broadcast_to(err * np.sqrt(20), spectra.shape))

    a = replicas(0.0)
    assert a[1] == pytest.approx(err)  # sqrt(sum sigma_r^2) / R
    same = spectrum_difference(a, replicas(0.0))
    assert same["dof"] == k.size and same["p"] > 1e-3
    shifted = spectrum_difference(a, replicas(0.06))  # 3 sigma per bin
    assert shifted["p"] < 1e-6
    assert shifted["max_relative"] > 0.06


def test_linear_in_dt_fit():
    dt = np.array([0.05, 0.1, 0.2, 0.4])
    err = np.full(dt.size, 0.01)
    line = linear_in_dt(dt, 1.0 + 2.0 * dt, err)
    assert line["v0"] == pytest.approx(1.0) and line["slope"] == pytest.approx(2.0)
    assert line["p_constant"] < 1e-6  # a slope of 0.7 over errors of 0.01
    flat = linear_in_dt(dt, np.full(dt.size, 3.0), err)
    assert flat["slope"] == pytest.approx(0.0, abs=1e-12) and flat["chi2_constant"] == 0.0
    # the slope's error: sqrt(1 / sum w (dt - mean dt)^2) for equal weights
    expected = 0.01 / np.sqrt(((dt - dt.mean()) ** 2).sum())
    assert flat["slope_err"] == pytest.approx(expected)


def test_ratio_fit_recovers_a_scale_factor():
    rng = np.random.default_rng(7)
    theory = -1.0 / np.linspace(0.03, 0.3, 30) ** 2
    error = 0.03 * np.abs(theory)
    fit = ratio_fit(1.6 * theory + rng.normal(0.0, 1.0, 30) * error, error, theory)
    assert fit["r"] == pytest.approx(1.6, abs=4 * fit["r_err"])
    assert fit["r_err"] == pytest.approx(0.03 / np.sqrt(30), rel=0.5)
    assert fit["dof"] == 29 and fit["chi2"] < 60


def test_field_ratios_are_one_for_the_theorys_own_structure_and_see_a_scaled_field():
    import xarray as xr

    from drivengas.config import load_config
    from drivengas.reproduce.analysis import gas_phi
    from drivengas.theory import hydro
    from tests.validation_analysis import BANDS, FIELDS, field_ratios

    config = load_config()  # the reference state, two intruders
    coeffs = hydro.HydroCoefficients.from_state(gas_phi(config), config.alpha)
    k = np.geomspace(0.031, 0.99, 60)
    S = hydro.structure_factors(k, coeffs).real
    rng = np.random.default_rng(2)
    data = {}
    for name, (a, b) in FIELDS.items():
        scale = 1.3 if name == "TT" else 1.0  # one field off by 30 %
        err = 0.01 * np.abs(S[:, a, b])
        data[f"S_{name}"] = ("k", scale * S[:, a, b] + err * rng.standard_normal(k.size))
        data[f"S_{name}_err"] = ("k", err)
    ratios = field_ratios([xr.Dataset(data, coords={"k": k})], config)
    assert set(ratios) == set(FIELDS)
    for name, rows in ratios.items():
        assert len(rows) == len(BANDS) - 1
        for row in rows:
            expected = 1.3 if name == "TT" else 1.0
            assert row["r"] == pytest.approx(expected, abs=4 * row["r_err"])
            assert row["r_err"] < 0.01


def test_temperature_balance_splits_t_s_into_its_two_ratios():
    # a gas at T_s = 1.2 T_MF whose energy balance holds: omega / omega_E(T_s) = 0.97,
    # T_coll / T_s = (T_s^{-3/2}) / 0.97
    r_omega, t_s = 0.97, 1.2
    r_t = t_s ** (-1.5) / r_omega
    summary = {
        "temperature": t_s,
        "temperature_err": 0.0,
        "collision_frequency": 0.5 * r_omega,
        "collision_frequency_err": 0.001,
        "collision_frequency_enskog": 0.5,
        "collision_temperature": r_t * t_s,
        "collision_temperature_err": 0.002 * r_t * t_s,
        "z": 1.5,
        "z_err": 0.001,
        "z_enskog": 1.6,
    }
    row = balance_row(summary)
    assert row["r_omega"] == pytest.approx(r_omega)
    assert row["r_omega_err"] == pytest.approx(0.002)
    assert row["r_t"] == pytest.approx(r_t)
    assert row["r_t_err"] == pytest.approx(0.002 * r_t)
    assert row["balance"] == pytest.approx(1.0)
    assert row["z_ratio"] == pytest.approx(0.5 / 0.6)
    assert row["z_ratio_err"] == pytest.approx(0.001 / 0.6)
    assert row["z_ratio_at_t_coll"] == pytest.approx(r_omega * r_t**0.5)
    summary["collision_temperature"] *= 1.03  # a balance that fails shows
    assert balance_row(summary)["balance"] == pytest.approx(1.03 ** (-2 / 3))


def test_flow_energy_grows_as_ln_l_with_the_theorys_1_over_k2_amplitude():
    phi, alpha = 0.2356, 0.8
    coeffs = hydro.HydroCoefficients.from_state(phi, alpha)
    k = 1e-4
    s = hydro.structure_factors([k], coeffs).real[0] * k**2
    # (1/2) int d^2k / (2 pi)^2 (a_ll + a_tt) / k^2 over a shell from 2 pi / 2L to 2 pi / L
    per_doubling = 0.5 * (s[2, 2] + s[3, 3]) * math.log(2) / (2 * math.pi)
    change = flow_energy(phi, alpha, 800.0) - flow_energy(phi, alpha, 400.0)
    assert change == pytest.approx(per_doubling, rel=0.1)
    assert flow_energy(phi, alpha, 200.0) < flow_energy(phi, alpha, 400.0)


def test_temperature_balance_figure_draws_every_run(tmp_path):
    rows = [
        {"phi": 0.2356, "box": box, "temperature": t, "r_t": r, "r_t_err": 0.002, "r_omega": 0.98}
        for box, t, r in ((50.0, 1.04, 0.94), (100.0, 1.07, 0.91), (200.0, 1.09, 0.89))
    ] + [{"phi": 0.02, "box": 400.0, "temperature": 1.005, "r_t": 0.99, "r_t_err": 0.001,
          "r_omega": 1.0}]  # fmt: skip
    fig = figure(rows)
    left, right = fig.axes
    assert len(left.lines) == 3 * 2 + 1  # T_s, T_coll, omega ratio per phi; the line at 1
    assert len(right.lines) >= 1  # the theory through the three boxes of one phi
    fig.savefig(tmp_path / "balance.png")
    assert (tmp_path / "balance.png").stat().st_size > 0


def test_flow_term_against_a_gaussian_random_flow():
    """flow_term's Wick sum against |FFT of u^2 / 2|^2 of sampled Gaussian flows."""
    box, grid, q_max = 32.0, 64, 2.0
    spectra = (lambda q: 1.0 / (q**2 + 0.2), lambda q: 3.0 / (q**2 + 0.2))  # l, t
    q1 = 2 * np.pi * np.fft.fftfreq(grid, d=box / grid)
    qx, qy = np.meshgrid(q1, q1, indexing="ij")
    q = np.hypot(qx, qy)
    inside = (q > 0) & (q < q_max)
    safe = np.where(q > 0, q, 1.0)
    hat = np.stack([qx / safe, qy / safe])  # unit vectors
    root_l = np.where(inside, np.sqrt(spectra[0](q)), 0.0)
    root_t = np.where(inside, np.sqrt(spectra[1](q)), 0.0)
    volume, points = box**2, grid**2
    rng = np.random.default_rng(11)
    k_index = np.array([1, 2, 3, 5])
    power = np.zeros(k_index.size)
    samples = 300
    for _ in range(samples):
        noise = np.fft.fft2(rng.normal(size=(2, grid, grid)))  # <|noise_q|^2> = points
        along = np.sum(hat * noise, axis=0)
        # sqrt of S_l qhat qhat + S_t (1 - qhat qhat), scaled to <u_q u_q*> = V S(q)
        u_hat = (root_l * along * hat + root_t * (noise - along * hat)) * np.sqrt(volume / points)
        u = np.real(np.fft.ifft2(u_hat)) * points / volume  # u(r) = (1/V) sum_q u_q e^{iqr}
        w_hat = np.fft.fft2(0.5 * np.sum(u * u, axis=0)) * volume / points
        power += (np.abs(w_hat[k_index, 0]) ** 2 + np.abs(w_hat[0, k_index]) ** 2) / 2
    sampled = power / samples / volume
    modes = np.stack([2 * np.pi * k_index / box, 0.0 * k_index], -1)
    exact = flow_term(modes, *spectra, box, box, q_max)
    np.testing.assert_allclose(sampled, exact, rtol=0.12)
    # and the term is the flow's: none without it
    zero = flow_term(modes, *(lambda q: 0.0 * q,) * 2, box, box, q_max)
    assert np.all(zero == 0.0)


def test_local_frame_removes_each_cells_flow_and_keeps_its_temperature():
    rng = np.random.default_rng(8)
    box, cell, n = 40.0, 10.0, 4000
    r = rng.uniform(0, box, (n, 2))
    thermal = rng.normal(0, 1.0, (n, 2))  # T = m <c_x^2> = 1
    cells = (np.floor(r[:, 0] / cell) * 4 + np.floor(r[:, 1] / cell)).astype(int)
    flow = rng.normal(0, 1.0, (16, 2))[cells]  # a flow that is uniform within each cell
    local = local_frame_velocities(r, 3.0 * flow + thermal, box, cell)
    for c in range(16):  # no flow left in any cell
        assert np.abs(local[cells == c].mean(axis=0)).max() < 1e-12
    # unbiased: the mean energy is T (250 disks per cell: the factor is 1.004)
    assert 0.5 * np.mean(np.sum(local**2, axis=1)) == pytest.approx(1.0, abs=0.04)
    # a uniform drift changes nothing; a disk alone in its cell gets no energy
    drift = local_frame_velocities(r, 3.0 * flow + thermal + [5.0, -2.0], box, cell)
    np.testing.assert_allclose(drift, local, atol=1e-12)
    alone = local_frame_velocities(np.array([[1.0, 1.0], [15.0, 15.0], [16.0, 16.0]]),
                                   np.ones((3, 2)), box, cell)  # fmt: skip
    assert np.all(alone[0] == 0.0)


def test_the_suite_imports_nothing_from_validation_or_benchmarks():
    import ast
    from pathlib import Path

    tests = Path(__file__).resolve().parent
    imports = []
    for path in sorted(tests.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            else:
                continue
            imports += [
                f"{path.relative_to(tests)}: {name}"
                for name in names
                if name.split(".")[0] in ("validation", "benchmarks")
            ]
    assert imports == []
