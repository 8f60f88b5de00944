"""Compiled kernels of the event-driven engine (numba; arrays in, status codes out).

Modules: :mod:`._jit` (the one jit wrapper and its cache), :mod:`.layout`
(every array, index, column and status code the kernels share, declared
once), :mod:`.engine` (the event loop), :mod:`.cells` (cell lists and
crossings), :mod:`.predict` (a particle's next candidate and crossing),
:mod:`.bath` (kicks and the O(N) rebuild), :mod:`.hints` (cache hints at
large N), :mod:`.calendar` and :mod:`.heap` (event queues), :mod:`.links`
(the lists through the particle rows), :mod:`.collision` (scalar
collision-time solvers and collision rules), :mod:`.pcg64` (the bath's
random numbers), :mod:`.initial` (random sequential addition).

Two and three dimensions: this package is the engine for disks
(:data:`DIMENSIONS` = 2).  :mod:`drivengas.md._kernels_3d` loads the same
source files again as a package of its own, with ``DIMENSIONS = 3``: the
engine for spheres.  numba treats module globals as compile-time constants,
so every ``if DIMENSIONS == 3:`` block of a kernel is compiled into the
spheres' engine and dropped from the disks' one, whose machine code stays
that of a two-dimensional engine (``docs/developer/engine.md``, "Two and
three dimensions").  The modules import each other relatively, so that
each package's kernels call their own package's helpers; :func:`for_dimensions`
returns the package of a dimension.
"""

DIMENSIONS = 2
"""The dimension of this package's kernels (read by :mod:`.layout`)."""


def for_dimensions(dimensions: int):
    """The kernel package of ``dimensions``: this one (2) or :mod:`drivengas.md._kernels_3d` (3).

    Its modules :mod:`.layout`, :mod:`.cells`, :mod:`.engine` and
    :mod:`.initial` are imported (attributes of the package).  Raises
    ValueError for any other value.
    """
    import importlib

    if dimensions not in (2, 3):
        raise ValueError(f"dimensions = {dimensions!r} must be 2 or 3")
    name = __name__ if dimensions == 2 else "drivengas.md._kernels_3d"
    package = importlib.import_module(name)
    for module in ("layout", "cells", "engine", "initial"):  # what md/ calls
        importlib.import_module(f"{name}.{module}")
    return package
