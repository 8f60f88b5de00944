"""The engine's kernels for hard spheres: the sources of :mod:`drivengas.md._kernels`, in 3D.

Contract: ``drivengas.md._kernels_3d.<module>`` is the module of the same
name in ``drivengas/md/_kernels/``, loaded from the same file as a module of
this package, whose :data:`DIMENSIONS` is 3.  Nothing is copied: this
package's ``__path__`` is the two-dimensional package's folder, its modules
import each other relatively, and :mod:`.layout` reads the dimension from
the package it is loaded in (``docs/developer/engine.md``, "Two and three
dimensions").  numba's on-disk cache keeps the two apart
(:class:`~drivengas.md._kernels._jit.KernelCache` tags the spheres' entries).
"""

from pathlib import Path

DIMENSIONS = 3
"""The dimension of this package's kernels (read by :mod:`.layout`)."""

# the modules are the two-dimensional package's files
__path__ = [str(Path(__file__).resolve().parent.parent / "_kernels")]
