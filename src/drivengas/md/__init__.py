"""Event-driven MD of the driven inelastic hard-disk gas with fixed intruders.

Contract: :class:`Simulation` builds a state from physical parameters and
runs it by collisions or time in compiled code; :class:`State` is the
complete, plain-array state (checkpointable bit for bit).
"""

from drivengas.md.simulation import InelasticCollapseError, RunResult, Simulation
from drivengas.md.state import State

__all__ = ["InelasticCollapseError", "RunResult", "Simulation", "State"]
