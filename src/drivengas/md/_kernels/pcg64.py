"""The bath's random numbers: numpy's PCG64 and its ziggurat normals, inlined.

Contract: :func:`standard_normal` draws from a PCG64 state held in a
uint64 array of four words (``words``: state low, state high, increment
low, increment high) exactly what ``numpy.random.Generator(PCG64)``'s
``standard_normal()`` draws from the same state, and leaves the words in
the state numpy's generator would be in.  :func:`words_of` and
:func:`set_words` move a generator's state into such an array and back, so
the generator (``State.rng``, and the checkpoint's copy of its state)
stays the one record of the stream.

Why not numba's own ``Generator.standard_normal()``: it calls numpy's bit
generator through a function pointer for every draw, which cannot be
inlined.  The 6000 normals of a bath step of 3000 particles took 56 us
that way, 24 us here (the sign of a draw applied as a factor, not a
branch, is half of that); the driven reference runs 1.10x faster
(``docs/developer/engine.md``).

The algorithms are numpy's (``numpy/random/src/pcg64/pcg64.h``,
``distributions.c``): the 128-bit LCG step ``s <- s M + inc`` with
PCG's default multiplier, then the XSL-RR output of the new state; the
ziggurat of 256 layers of ``random_standard_normal``, with its tables as
numba ships them (``numba.np.random._constants``, a copy of numpy's).
The tests check the draws and the final state against numpy bit for bit,
tail and wedge branches included.
"""

from __future__ import annotations

import numpy as np
from numba import int64, uint64
from numba.np.random._constants import (
    fi_double,
    ki_double,
    wi_double,
    ziggurat_nor_inv_r,
    ziggurat_nor_r,
)

from ._jit import jit, mul_high

# the rectangles' bounds as int64 (they are < 2^52): rabs < ki[idx] is then an
# integer compare, where int64 < uint64 made numba convert both to float64
KI_INT64 = ki_double.astype(np.int64)
assert np.array_equal(KI_INT64.astype(np.uint64), ki_double)

# PCG_DEFAULT_MULTIPLIER_128 (pcg64.h), as its high and low words
MULT_HIGH = np.uint64(2549297995355413924)
MULT_LOW = np.uint64(4865540595714422341)
_LOW64 = (1 << 64) - 1


def words_of(bit_generator: np.random.BitGenerator) -> np.ndarray:
    """The state of a PCG64 bit generator as the four uint64 words the kernels use."""
    if not isinstance(bit_generator, np.random.PCG64):
        raise TypeError(f"the bath needs a PCG64 bit generator, not {type(bit_generator).__name__}")
    s = bit_generator.state["state"]
    return np.array(
        [s["state"] & _LOW64, s["state"] >> 64, s["inc"] & _LOW64, s["inc"] >> 64], dtype=np.uint64
    )


def set_words(bit_generator: np.random.BitGenerator, words: np.ndarray) -> None:
    """Put the kernels' four words back into the bit generator (its 32-bit buffer kept)."""
    state = dict(bit_generator.state)
    w = [int(x) for x in words]
    state["state"] = {"state": w[0] | (w[1] << 64), "inc": w[2] | (w[3] << 64)}
    bit_generator.state = state


@jit(inline="always")
def next_uint64(words):
    """Advance the PCG64 state by one step and return its XSL-RR output (``pcg64_next64``)."""
    lo = words[0]
    hi = words[1]
    # s M mod 2^128 from 64-bit halves, then + inc with the carry of the low half
    new_lo = lo * MULT_LOW
    new_hi = mul_high(lo, MULT_LOW) + lo * MULT_HIGH + hi * MULT_LOW
    lo = new_lo + words[2]
    hi = new_hi + words[3] + uint64(lo < new_lo)
    words[0] = lo
    words[1] = hi
    x = hi ^ lo
    rot = hi >> uint64(58)
    return (x >> rot) | (x << ((uint64(64) - rot) & uint64(63)))


@jit(inline="always")
def next_double(words):
    """A uniform double in [0, 1) from the top 53 bits of one output (``pcg64_next_double``)."""
    # through int64: the value fits, and uint64 -> double is no single instruction
    return float(int64(next_uint64(words) >> uint64(11))) * (1.0 / 9007199254740992.0)


@jit(inline="always")
def standard_normal(words):
    """One standard normal deviate, numpy's ziggurat (``random_standard_normal``)."""
    while True:
        r = next_uint64(words)
        idx = int64(r & uint64(0xFF))
        r >>= uint64(8)
        rabs = int64((r >> uint64(1)) & uint64(0x000FFFFFFFFFFFFF))
        # the sign as a factor of +-1 (exact), not a branch: a branch on a
        # random bit is mispredicted half the time (2x slower, measured)
        x = float(rabs) * wi_double[idx] * float(1 - 2 * int64(r & uint64(1)))
        if rabs < KI_INT64[idx]:
            return x  # inside the layer's rectangle: ~99 % of the draws
        if idx == 0:  # the tail beyond r, by Marsaglia's exponential method
            while True:
                xx = -ziggurat_nor_inv_r * np.log1p(-next_double(words))
                yy = -np.log1p(-next_double(words))
                if yy + yy > xx * xx:
                    if (rabs >> 8) & 1:
                        return -(ziggurat_nor_r + xx)
                    return ziggurat_nor_r + xx
        else:  # the wedge between the layer's rectangle and the density
            y = (fi_double[idx - 1] - fi_double[idx]) * next_double(words) + fi_double[idx]
            if y < np.exp(-0.5 * x * x):
                return x
