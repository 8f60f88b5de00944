import numba
import numpy as np
import pytest

from drivengas.md._kernels._jit import CACHE_LINE, both_negative, fixed_rows, jit, prefetch
from drivengas.md._kernels.layout import PF_COLS, PINT_COLS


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


@jit
def _hint_everywhere(rows, flat):
    total = 0.0
    for i in range(-2, rows.shape[0] + 3):  # out of range too: a hint never faults
        prefetch(rows, i)
        prefetch(flat, i * 1000)
        total += rows[min(max(i, 0), rows.shape[0] - 1), 0]
    return total


def test_prefetch_is_only_a_hint():
    rows = np.random.default_rng(1).random((6, PF_COLS))
    flat = np.arange(10, dtype=np.int32)
    before = rows.copy(), flat.copy()
    expected = rows[:, 0].sum() + 2 * rows[0, 0] + 3 * rows[-1, 0]  # i clamped
    assert _hint_everywhere(rows, flat) == pytest.approx(expected, rel=1e-14)
    np.testing.assert_array_equal(rows, before[0])
    np.testing.assert_array_equal(flat, before[1])

    @jit
    def on_a_scalar(x):
        prefetch(x, 0)

    with pytest.raises(numba.core.errors.TypingError):
        on_a_scalar(1.0)


# numba.njit, not jit: numba cannot show the machine code of cached
# functions (no reference counting, as jit: fixed_rows views are not counted)
@numba.njit(_nrt=False)
def _hint_float_row(rows, i):
    prefetch(fixed_rows(rows, PF_COLS), i)


@numba.njit(_nrt=False)
def _hint_int_row(rows, i):
    prefetch(fixed_rows(rows, PINT_COLS), i)


def _prefetches(dispatcher, rows) -> int:
    # the prefetch instructions in the machine code compiled for these rows
    dispatcher(rows, 1)
    (asm,) = dispatcher.inspect_asm().values()
    return asm.count("prefetch")


def test_a_row_of_whole_cache_lines_is_hinted_once():
    # pf's 64-byte rows are aligned to lines: a second hint at the last byte
    # would hint the same line; pint's 48-byte rows span two lines every
    # other row, so both ends are hinted
    assert PF_COLS * 8 == CACHE_LINE and (PINT_COLS * 4) % CACHE_LINE != 0
    assert _prefetches(_hint_float_row, np.zeros((4, PF_COLS))) == 1
    assert _prefetches(_hint_int_row, np.zeros((4, PINT_COLS), dtype=np.int32)) == 2


@jit
def _both_negative(a, b):
    return both_negative(a, b)


def test_both_negative_is_the_and_of_the_two_sign_bits():
    specials = [0.0, -0.0, 1.0, -1.0, 5e-324, -5e-324, 1e308, -1e308, np.inf, -np.inf]
    specials += [np.nan, -np.nan]
    for a in specials:
        for b in specials:
            assert _both_negative(a, b) == bool(np.signbit(a) and np.signbit(b)), (a, b)
