"""drivengas: fluctuation-induced forces in randomly driven granular gases.

Two routes to the same numbers: mode-coupling theory (:mod:`drivengas.theory`)
and event-driven molecular dynamics (:mod:`drivengas.md`), sharing one
geometry (:mod:`drivengas.geometry`) and one set of reduced units
(:mod:`drivengas.units`).
"""

from importlib.metadata import PackageNotFoundError, version

from drivengas.geometry import Box, Disk, Ellipse

try:  # one source of the version: pyproject.toml, through the installed metadata
    __version__ = version("drivengas")
except PackageNotFoundError:  # a source tree on sys.path, not installed
    __version__ = "0+unknown"

__all__ = ["Box", "Disk", "Ellipse", "__version__"]
