"""The jit wrapper of the theory's kernels: :func:`jit`.

The options are the engine's (``drivengas.md._kernels._jit``), so that a
kernel behaves the same wherever it lives:

- ``cache=True``: compile once per machine (the cache lives beside the sources);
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

from typing import Any

import numba


def jit(func: Any) -> Any:
    """``numba.njit`` with drivengas's fixed options; use as ``@jit``."""
    return numba.njit(cache=True, error_model="numpy", fastmath=False, nogil=True)(func)
