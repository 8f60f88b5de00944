"""The jit wrapper of the theory's kernels: :func:`jit`.

The options are the engine's (``drivengas.md._kernels._jit``), so that a
kernel behaves the same wherever it lives:

- cached on disk: compile once per machine (the cache lives beside the
  sources), and again after any change to a source of this package
  (:mod:`drivengas._numba_cache`: numba's own ``cache=True`` would miss a
  change to a helper in another of its modules);
- ``error_model="numpy"``: division by zero gives inf/nan, never a Python
  exception;
- ``fastmath=False``: no reassociation or contraction, so a force is the
  same to the last bit on every run;
- ``nogil=True``: kernels can run in threads.

The theory's kernels allocate their small work arrays themselves, so
numba's reference counting stays on (the engine turns it off for its event
loop, where it cost 20 %; here a force is a few thousand evaluations).
Numba treats globals as compile-time constants: pass options as arguments.
The engine's wrapper is not imported here: importing it would import the
whole simulation package with it.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numba

from drivengas._numba_cache import SourcesCache, cached


class TheoryKernelCache(SourcesCache):
    """numba's on-disk cache of one theory kernel, fresh while this package's sources are."""

    sources = Path(__file__).resolve().parent


_cache_dirs: set[str] = set()
"""Where numba keeps the kernels' cache (beside the sources, or NUMBA_CACHE_DIR's mirror)."""


def jit(func: Any) -> Any:
    """``numba.njit`` with drivengas's fixed options; use as ``@jit``."""
    kernel = numba.njit(error_model="numpy", fastmath=False, nogil=True)(func)
    kernel = cached(kernel, TheoryKernelCache)
    cache = getattr(kernel, "_cache", None)  # (none under NUMBA_DISABLE_JIT)
    if cache is not None:
        _cache_dirs.add(cache._cache_path)
    return kernel


def compiled_before(*modules: str) -> bool:
    """Whether the kernels of ``modules`` (``"surface_3d"``) were compiled on this machine.

    True when numba's cache holds an index of some kernel of each, so that
    the commands can say, before a first call compiles for half a minute,
    why it takes that long.  (An index whose sources have changed since
    counts too: that recompilation is a developer's.)
    """
    return (
        all(any(any(Path(d).glob(f"{module}.*.nbi")) for d in _cache_dirs) for module in modules)
        or not _cache_dirs
    )
