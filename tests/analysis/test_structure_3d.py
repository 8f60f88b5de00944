"""S(k) of a three-dimensional box: the modes against a plain sum, and the ideal gas."""

from __future__ import annotations

import numpy as np
import pytest

from drivengas.analysis import structure
from drivengas.analysis.structure import (
    StructureFactorAccumulator,
    box_wave_vectors_3d,
    transverse_basis,
)

BOX = (6.0, 7.0, 8.5)


def _sample(rng, n, box=BOX):
    positions = rng.random((n, 3)) * np.array(box)
    velocities = rng.standard_normal((n, 3)) * 1.3 + np.array([0.2, -0.1, 0.3])
    return positions, velocities


def test_the_3d_wave_vectors_are_one_of_each_pair_within_k_max():
    lx, ly, lz = BOX
    i, j, l = box_wave_vectors_3d(lx, ly, lz, 2.5)
    k = 2 * np.pi * np.column_stack((i / lx, j / ly, l / lz))
    norm = np.linalg.norm(k, axis=1)
    assert norm.min() > 0 and norm.max() <= 2.5
    keys = {tuple(row) for row in np.column_stack((i, j, l))}
    assert len(keys) == i.size
    assert not any((-a, -b, -c) in keys for a, b, c in keys)
    # every mode of the ball, by a plain triple loop, is in the set or its negative is
    count = 0
    for a in range(-5, 6):
        for b in range(-5, 6):
            for c in range(-5, 6):
                q = 2 * np.pi * np.sqrt((a / lx) ** 2 + (b / ly) ** 2 + (c / lz) ** 2)
                if 0 < q <= 2.5:
                    count += 1
                    assert (a, b, c) in keys or (-a, -b, -c) in keys
    assert count == 2 * i.size


def test_the_transverse_basis_is_orthonormal_and_right_handed():
    rng = np.random.default_rng(3)
    khat = rng.standard_normal((50, 3))
    khat = np.vstack([khat, [[0, 0, 1.0], [0, 0, -1.0], [1.0, 0, 0]]])
    khat /= np.linalg.norm(khat, axis=1)[:, None]
    e1, e2 = transverse_basis(khat)
    for a, b in ((khat, e1), (khat, e2), (e1, e2)):
        np.testing.assert_allclose(np.sum(a * b, axis=1), 0.0, atol=1e-14)
    for a in (e1, e2):
        np.testing.assert_allclose(np.linalg.norm(a, axis=1), 1.0, rtol=1e-14)
    np.testing.assert_allclose(np.cross(e1, e2), khat, atol=1e-14)


def test_the_3d_modes_equal_a_plain_sum_over_the_particles():
    rng = np.random.default_rng(7)
    r, v = _sample(rng, 40)
    acc = StructureFactorAccumulator(*BOX[:2], 2.5, m=1.7, lz=BOX[2])
    f = acc.modes(r, v)
    c = v - v.mean(axis=0)
    t_j = 1.7 * np.sum(c * c, axis=1) / 3
    n = 40 / np.prod(BOX)
    for q in range(0, acc.k.size, 7):  # every seventh wave vector
        k = acc.k_vectors[q]
        phase = np.exp(-1j * (r @ k))
        assert f["n"][q] == pytest.approx(np.sum(phase), abs=1e-11)
        assert f["T"][q] == pytest.approx(np.sum((t_j - t_j.mean()) * phase) / n, abs=1e-9)
        dv = np.sum(c * phase[:, None], axis=0) / n
        khat = k / np.linalg.norm(k)
        assert f["l"][q] == pytest.approx(khat @ dv, abs=1e-9)
        transverse = np.sum(np.abs(dv) ** 2) - np.abs(khat @ dv) ** 2
        assert abs(f["t"][q]) ** 2 + abs(f["u"][q]) ** 2 == pytest.approx(transverse, rel=1e-10)


def test_the_3d_modes_summed_in_blocks_are_those_of_one_block(monkeypatch):
    rng = np.random.default_rng(8)
    r, v = _sample(rng, 50)
    acc = StructureFactorAccumulator(*BOX[:2], 2.0, lz=BOX[2])
    whole = acc.modes(r, v)
    monkeypatch.setattr(structure, "MODE_BLOCK", 16)
    parts = acc.modes(r, v)
    for name in "nTltu":
        np.testing.assert_allclose(parts[name], whole[name], rtol=1e-12, atol=1e-11)


def test_an_ideal_gas_in_3d_has_the_ideal_structure_factors():
    rng = np.random.default_rng(11)
    box, N, T, m = (12.0, 12.0, 15.0), 400, 1.5, 2.0
    acc = StructureFactorAccumulator(box[0], box[1], 2.0, m=m, lz=box[2])
    for _ in range(40):
        r = rng.random((N, 3)) * np.array(box)
        v = rng.standard_normal((N, 3)) * np.sqrt(T / m)
        acc.add(r, v)
    ds = acc.to_dataset()
    n = N / np.prod(box)
    weights = ds["n_modes"].values
    pooled = {name: np.average(ds[f"S_{name}"].values, weights=weights) for name in
              ("nn", "nT", "TT", "ll", "tt")}  # fmt: skip
    # modes x samples: each |delta a|^2 scatters by about itself, so 1/sqrt(5000) on a mean
    assert weights.sum() * ds.attrs["n_samples"] > 5000
    assert pooled["nn"] == pytest.approx(n, rel=0.03)
    assert pooled["TT"] == pytest.approx(2 * T**2 / (3 * n), rel=0.05)
    assert pooled["ll"] == pytest.approx(T / (n * m), rel=0.03)
    assert pooled["tt"] == pytest.approx(T / (n * m), rel=0.03)
    assert abs(pooled["nT"]) < 0.05 * np.sqrt(pooled["nn"] * pooled["TT"])
    assert ds["S_nn"].attrs["units"] == "1/R^3" and ds["S_tt"].attrs["units"] == "E R^3/m"
    assert ds.attrs["box_lz"] == 15.0
    finite = np.isfinite(ds["S_nn_err"].values)
    assert finite.all() and (ds["S_nn_err"].values > 0).all()


def test_a_3d_accumulator_resumes_from_its_state_with_the_same_bits():
    rng = np.random.default_rng(5)
    samples = [_sample(rng, 30) for _ in range(6)]
    whole = StructureFactorAccumulator(*BOX[:2], 2.0, lz=BOX[2])
    for r, v in samples:
        whole.add(r, v)
    first = StructureFactorAccumulator(*BOX[:2], 2.0, lz=BOX[2])
    for r, v in samples[:3]:
        first.add(r, v)
    state = first.state()
    assert state["mode_sums"].shape == (5, first.k.size)
    second = StructureFactorAccumulator(*BOX[:2], 2.0, lz=BOX[2]).from_state(state)
    for r, v in samples[3:]:
        second.add(r, v)
    a, b = whole.to_dataset(), second.to_dataset()
    for name in a.data_vars:
        np.testing.assert_array_equal(a[name].values, b[name].values)
    flat = StructureFactorAccumulator(*BOX[:2], 2.0)
    with pytest.raises(ValueError, match="mode_sums"):
        StructureFactorAccumulator(*BOX[:2], 2.0, lz=BOX[2]).from_state(
            {"samples": state["samples"], "mode_sums": state["mode_sums"][:4]}
        )
    with pytest.raises(ValueError, match=r"\(N, 2\)"):
        flat.add(*samples[0])
