"""The one jit wrapper: every compiled function of drivengas.md goes through :func:`jit`.

Options (the same for every kernel, so that they can call each other):

- ``cache=True``: compile once per machine (4-5 s from an empty cache, 0.3 s after);
- ``error_model="numpy"``: division by zero gives inf/nan, never a Python
  exception (event times use 1/0 = inf on purpose, and an exception would
  need the GIL);
- ``fastmath=False``: no reassociation, so event times, and hence the whole
  trajectory, are bit-reproducible;
- ``nogil=True``: kernels can run in threads (Dask workers).

Numba treats globals as compile-time constants: pass options as arguments.
"""

from __future__ import annotations

import functools

import numba

jit = functools.partial(
    numba.njit, cache=True, error_model="numpy", fastmath=False, nogil=True
)
"""``numba.njit`` with drivengas's fixed options (use as ``@jit``)."""
