"""The one jit wrapper: every compiled function of drivengas.md uses :func:`jit`.

Options (the same for every kernel, so that they can call each other):

- cached: compile once per machine (the cache lives beside the sources;
  see "Caching" below);
- ``error_model="numpy"``: division by zero gives inf/nan, never a Python
  exception (event times use 1/0 = inf on purpose, and an exception would
  need the GIL);
- ``fastmath=False``: no reassociation, so event times, and hence the whole
  trajectory, are bit-reproducible;
- ``nogil=True``: kernels can run in threads (Dask workers);
- numba's reference counting (NRT) *off*, unless ``allocates=True``.  The
  engine's kernels only read and write arrays sized by Python; with NRT on,
  numba wraps every use of an array inside inlined helpers in atomic
  incref / decref pairs, measured at ~20 % of the event loop's time (perf:
  ``lock incq`` / ``lock decq`` in NRT_incref / NRT_decref).  A kernel that
  creates an array (``np.empty`` ...) must say ``allocates=True``.

Numba treats globals as compile-time constants: pass options as arguments.

Caching: numba keys a kernel's cache on its own source file alone (its
modification time and size, and the function's bytecode), so a change to a
helper it inlines from another module, or to a constant of :mod:`.layout`,
would go unseen and the stale machine code would run (numba's documentation,
"Cache invalidation"; numba issue #1833).  Every kernel made here
therefore carries :class:`KernelCache` (:mod:`drivengas._numba_cache`),
which adds a digest of all the sources of this package
(:func:`sources_digest`) to that stamp: an edit to
any of them recompiles every kernel once (about 20 s for the event loop).
Kernels defined elsewhere with this wrapper (tests, benchmarks) get the same
guard.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numba
from llvmlite import ir
from numba.core import cgutils, types
from numba.core.caching import FunctionCache
from numba.core.extending import intrinsic
from numba.np.arrayobj import populate_array

from drivengas import _numba_cache

from . import DIMENSIONS

CACHE_LINE = 64  # bytes: the rows' alignment (md/state.py) and the hints' unit (prefetch)

KERNEL_SOURCES = Path(__file__).resolve().parent
"""The folder whose Python sources every kernel's cache depends on."""


def sources_digest(folder: Path = KERNEL_SOURCES) -> str:
    """SHA-256 of the ``*.py`` files of ``folder`` (default: this package), hex."""
    return _numba_cache.sources_digest(folder)


class KernelCache(_numba_cache.SourcesCache):
    """numba's on-disk cache of one engine kernel, fresh while this package's sources are.

    The spheres' kernels (:mod:`drivengas.md._kernels_3d`, the same source
    files) are cached under names of their own, tagged ``3d``: numba names a
    cache entry by the source file and the function, which the two packages
    share, and would otherwise give one package the other's machine code.
    """

    sources = KERNEL_SOURCES
    tag = "" if DIMENSIONS == 2 else "3d"


def cached(dispatcher, cache_class: type[FunctionCache] = KernelCache):
    """Give a numba dispatcher ``cache_class`` (default :class:`KernelCache`) as its cache."""
    return _numba_cache.cached(dispatcher, cache_class)


def jit(func=None, *, allocates: bool = False, inline: str = "never"):
    """``numba.njit`` with drivengas's fixed options; use as ``@jit`` or ``@jit(...)``.

    Parameters
    ----------
    allocates : bool
        The kernel creates arrays, so it needs numba's reference counting.
    inline : {"never", "always"}
        ``"always"``: the helper is compiled once and LLVM inlines it into
        every caller (numba's ``forceinline``, LLVM's ``alwaysinline``).
        Not numba's own ``inline="always"``, which splices the helper's
        numba IR into each call site before typing: with the event loop's
        ~350 nested call sites its first compilation took 75 s (median of
        three; SSA reconstruction, typing and IR copies of one huge
        function), with LLVM's inlining 34 s, for a loop 1.3 % slower
        (``tools/perf/ab.py``, five processes: 0.978-0.990;
        ``docs/developer/engine.md``).
    """
    # cache=True's work done by cached(): numba's cache with the sources' digest
    options: dict[str, Any] = dict(error_model="numpy", fastmath=False, nogil=True)
    if inline == "always":
        options["forceinline"] = True
    if not allocates:
        options["_nrt"] = False
    if func is None:
        return lambda f: cached(numba.njit(**options)(f))  # type: ignore[call-overload]
    return cached(numba.njit(**options)(func))  # type: ignore[call-overload]


@intrinsic(prefer_literal=True)
def fixed_rows(typingctx, a, width):
    """The C-contiguous 2D array ``a`` seen with the row width ``width``, a literal.

    numba addresses ``a[i, j]`` of a C-contiguous array as ``data + i *
    a.shape[1] + j``, with ``a.shape[1]`` read at run time (and, in the
    event loop's register pressure, reloaded from the stack).  The view
    returned here carries ``width`` as a constant, which LLVM folds into
    every index of the kernel and of the helpers inlined into it.  The
    caller guarantees ``a.shape[1] == width`` (``State`` allocates the rows).
    (``a.reshape`` does not do this: its shape passes through an opaque
    helper call.)
    """
    if not (
        isinstance(a, types.Array)
        and a.ndim == 2
        and a.layout == "C"
        and isinstance(width, types.IntegerLiteral)
    ):
        return None
    w = width.literal_value

    def codegen(context, builder, signature, args):
        ary = context.make_array(a)(context, builder, args[0])
        out = context.make_array(a)(context, builder)
        intp = context.get_value_type(types.intp)
        itemsize = context.get_abi_sizeof(context.get_data_type(a.dtype))
        populate_array(
            out,
            data=ary.data,
            shape=[builder.extract_value(ary.shape, 0), intp(w)],
            strides=[intp(w * itemsize), intp(itemsize)],
            itemsize=ary.itemsize,
            meminfo=ary.meminfo,
            parent=ary.parent,
        )
        return out._getvalue()

    return a(a, width), codegen


@intrinsic
def mul_high(typingctx, a, b):
    """The high 64 bits of the 128-bit product of two uint64 (x86-64: one ``mul``).

    numba has no 128-bit integers; LLVM multiplies as i128 and keeps the
    upper half.  The low half is numba's own (wrapping) ``a * b``.
    """
    if not (a == types.uint64 and b == types.uint64):
        return None

    def codegen(context, builder, signature, args):
        i128 = ir.IntType(128)
        product = builder.mul(builder.zext(args[0], i128), builder.zext(args[1], i128))
        return builder.trunc(builder.lshr(product, i128(64)), ir.IntType(64))

    return types.uint64(types.uint64, types.uint64), codegen


@intrinsic
def both_negative(typingctx, a, b):
    """Whether the sign bits of two float64 are both set: a test of a < 0 and b < 0 in one compare.

    The bits are ANDed as int64 and compared with 0, so LLVM keeps one
    compare and one branch.  Written as ``(a < 0) & (b < 0)`` it splits
    the condition into two branches (x86's cheap jumps, CodeGenPrepare),
    and the first, the sign of r . v in a pair test, is a coin flip that
    the branch predictor cannot learn.  Not the same as ``a < 0 and b <
    0`` for -0.0 and for NaNs whose sign bit is set: callers use it as a
    filter in front of the exact test.
    """
    if not (a == types.float64 and b == types.float64):
        return None

    def codegen(context, builder, signature, args):
        i64 = ir.IntType(64)
        bits = builder.and_(builder.bitcast(args[0], i64), builder.bitcast(args[1], i64))
        return builder.icmp_signed("<", bits, i64(0))

    return types.boolean(types.float64, types.float64), codegen


@intrinsic
def prefetch(typingctx, a, i):
    """Hint the caches to fetch ``a[i]`` (1D) or the row ``a[i, :]`` (2D); returns nothing.

    ``llvm.prefetch`` (read, keep in all levels, ``prefetcht0``): a hint
    only, which never faults and changes no result, whatever ``i`` is (an
    index of -1 or past the end is harmless).  A row is hinted at its first
    byte and, unless its stride is a whole number of cache lines, at its
    last: a 48-byte row of ``pint`` spans two lines every other row, while
    the 64-byte rows of ``pf`` are aligned to lines (``md/state.py``), and
    the second hint to the same line was a wasted slot in the core's full
    miss buffers (1.02x at N = 10^6, ``docs/developer/engine.md``).
    """
    if not (
        isinstance(a, types.Array)
        and a.ndim in (1, 2)
        and a.layout == "C"
        and isinstance(i, types.Integer)
    ):
        return None

    def codegen(context, builder, signature, args):
        ary = context.make_array(a)(context, builder, args[0])
        intp = context.get_value_type(types.intp)
        index = context.cast(builder, args[1], signature.args[1], types.intp)
        stride = builder.extract_value(ary.strides, 0)
        addr = builder.add(builder.ptrtoint(ary.data, intp), builder.mul(index, stride))
        i8p = ir.IntType(8).as_pointer()
        i32 = ir.IntType(32)
        fnty = ir.FunctionType(ir.VoidType(), [i8p, i32, i32, i32])
        fn = cgutils.get_or_insert_function(builder.module, fnty, "llvm.prefetch.p0")
        rw, locality, data_cache = i32(0), i32(3), i32(1)
        builder.call(fn, [builder.inttoptr(addr, i8p), rw, locality, data_cache])
        if a.ndim == 2:
            # the last byte only when a row is not whole cache lines (pint's
            # 48 bytes); for pf's 64-byte rows the stride is a constant under
            # fixed_rows and LLVM drops the test and the hint
            last = builder.add(addr, builder.sub(stride, intp(1)))
            partial = builder.icmp_unsigned(
                "!=", builder.and_(stride, intp(CACHE_LINE - 1)), intp(0)
            )
            with builder.if_then(partial):
                builder.call(fn, [builder.inttoptr(last, i8p), rw, locality, data_cache])
        return context.get_dummy_value()

    return types.void(a, i), codegen
