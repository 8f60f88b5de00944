"""Observables of a simulation: statistics with honest error bars, S(k), velocities, maps.

Every function takes plain arrays (positions [R], velocities [sqrt(E/m)],
box sides [R]) so that it serves a running simulation, a saved trajectory
and the tests alike.
"""

from drivengas.analysis.statistics import BlockAverage, block_average, ratio_error
from drivengas.analysis.structure import StructureFactorAccumulator, box_wave_vectors
from drivengas.analysis.velocity import (
    local_sonine_moments,
    sonine_a2_estimate,
    velocity_histogram,
)

__all__ = [
    "BlockAverage",
    "StructureFactorAccumulator",
    "block_average",
    "box_wave_vectors",
    "local_sonine_moments",
    "ratio_error",
    "sonine_a2_estimate",
    "velocity_histogram",
]
