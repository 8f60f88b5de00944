"""The kernels' inlined PCG64 and ziggurat against numpy's Generator, bit for bit."""

import numba
import numpy as np
import pytest

from drivengas.md import Simulation, State
from drivengas.md._kernels import pcg64
from drivengas.md._kernels._jit import mul_high
from drivengas.md._kernels.pcg64 import ziggurat_nor_r


@numba.njit
def _normals(words, out):
    for i in range(out.shape[0]):
        out[i] = pcg64.standard_normal(words)


@numba.njit
def _doubles(words, out):
    for i in range(out.shape[0]):
        out[i] = pcg64.next_double(words)


@numba.njit
def _high(a, b):
    return mul_high(a, b)


@pytest.mark.parametrize("seed", [0, 1, 20261218])
def test_normals_and_final_state_are_numpys(seed):
    ref = np.random.default_rng(seed)
    mine = np.random.default_rng(seed)
    words = pcg64.words_of(mine.bit_generator)
    out = np.empty(300_000)
    _normals(words, out)
    expected = ref.standard_normal(out.size)
    np.testing.assert_array_equal(out, expected)
    # the rare branches were taken: the tail beyond r (idx 0) and the wedges
    assert np.sum(np.abs(out) > ziggurat_nor_r) > 10
    pcg64.set_words(mine.bit_generator, words)
    assert mine.bit_generator.state == ref.bit_generator.state
    # and the streams go on together, in numpy's own draws too
    np.testing.assert_array_equal(mine.random(5), ref.random(5))


def test_doubles_are_numpys():
    ref = np.random.default_rng(3)
    words = pcg64.words_of(np.random.default_rng(3).bit_generator)
    out = np.empty(1000)
    _doubles(words, out)
    np.testing.assert_array_equal(out, ref.random(1000))


def test_set_words_keeps_the_32_bit_buffer():
    g = np.random.default_rng(4)
    g.integers(0, 2**31, dtype=np.uint32)  # leaves half a 64-bit word buffered
    before = g.bit_generator.state
    assert before["has_uint32"] == 1
    pcg64.set_words(g.bit_generator, pcg64.words_of(g.bit_generator))
    assert g.bit_generator.state == before


def test_mul_high_is_the_upper_half_of_the_product():
    rng = np.random.default_rng(5)
    for a, b in rng.integers(0, 2**64, size=(50, 2), dtype=np.uint64, endpoint=False):
        assert int(_high(a, b)) == (int(a) * int(b)) >> 64
    top = np.uint64(2**64 - 1)
    assert int(_high(top, top)) == 2**64 - 2


def test_other_bit_generators_are_refused():
    with pytest.raises(TypeError, match="PCG64"):
        pcg64.words_of(np.random.Philox(1))


def test_a_state_with_another_generator_is_refused():
    arrays = Simulation(40.0, phi=0.2, seed=1).state.to_arrays()
    arrays["rng_state"] = np.random.Philox(1).state
    with pytest.raises(ValueError, match="PCG64"):
        State.from_arrays(arrays)
