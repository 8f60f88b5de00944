"""The paper reproduced end to end: simulations and theory side by side, and a report.

``drivengas reproduce [--out DIR] [--budget MINUTES]`` plans the simulations
of the paper's Figs. 2 and 3 (plus ellipse pairs and the bath step) to fit
the budget (:mod:`.plan`), runs them as one sweep store on Dask, compares
them state point by state point with the theory (:mod:`.analysis`) and
writes the figures and a Markdown report (:mod:`.report`, :mod:`.run`).
``--study three_dimensions`` and ``--study finite_size`` run the suites of
:class:`SphereSetup` and :class:`FiniteSizeSetup` through the same plan and
store, reported by :mod:`.outlook`.
"""

from drivengas.reproduce.plan import (
    SUITES,
    FiniteSizeSetup,
    Plan,
    Setup,
    SphereSetup,
    plan_reproduction,
)
from drivengas.reproduce.run import ReproduceError, reproduce

__all__ = [
    "SUITES",
    "FiniteSizeSetup",
    "Plan",
    "ReproduceError",
    "Setup",
    "SphereSetup",
    "plan_reproduction",
    "reproduce",
]
