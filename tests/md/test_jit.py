import numba
import numpy as np
import pytest

from drivengas.md._kernels._jit import fixed_rows, jit
from drivengas.md._kernels.engine import PF_COLS


@jit
def _write_through(a, i, j, value):
    rows = fixed_rows(a, PF_COLS)
    rows[i, j] = value
    return rows.shape[0], rows.shape[1], rows[i, j]


@jit
def _row_sums(a):
    rows = fixed_rows(a, PF_COLS)
    out = 0.0
    for i in range(rows.shape[0]):
        for j in range(PF_COLS):
            out += rows[i, j] * (j + 1)
    return out


def test_fixed_rows_is_a_view_of_the_same_rows():
    a = np.zeros((5, PF_COLS))
    assert _write_through(a, 3, 6, 2.5) == (5, PF_COLS, 2.5)
    expected = np.zeros((5, PF_COLS))
    expected[3, 6] = 2.5
    np.testing.assert_array_equal(a, expected)  # written through, nowhere else
    b = np.random.default_rng(0).random((7, PF_COLS))
    assert _row_sums(b) == pytest.approx(float((b * np.arange(1, PF_COLS + 1)).sum()), rel=1e-14)


def test_fixed_rows_needs_a_literal_width_and_a_contiguous_2d_array():
    @jit
    def width_from_a_variable(a, w):
        return fixed_rows(a, w)[0, 0]

    with pytest.raises(numba.core.errors.TypingError):
        width_from_a_variable(np.zeros((2, 3)), 3)

    @jit
    def strided(a):
        return fixed_rows(a[:, 1:], 2)[0, 0]

    with pytest.raises(numba.core.errors.TypingError):
        strided(np.zeros((2, 3)))
