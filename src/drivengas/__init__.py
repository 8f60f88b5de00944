"""drivengas: fluctuation-induced forces in randomly driven granular gases.

Two routes to the same numbers: mode-coupling theory (:mod:`drivengas.theory`)
and event-driven molecular dynamics (:mod:`drivengas.md`), sharing one
geometry (:mod:`drivengas.geometry`) and one set of reduced units
(:mod:`drivengas.units`).
"""

from drivengas.geometry import Box, Disk, Ellipse

__version__ = "0.1.0"

__all__ = ["Box", "Disk", "Ellipse", "__version__"]
