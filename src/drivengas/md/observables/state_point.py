"""The state point of a run, as the summary states it: N, the packing fractions, alpha, Gamma, T_MF.

In three dimensions the packing fractions are volume fractions and the
box's and the free region's measures are volumes (``box_volume``,
``free_volume``); the area keys are then NaN, and the volume keys NaN in
two dimensions.
"""

from __future__ import annotations

import math
from typing import Any

from drivengas.md.observables.base import ENERGY_UNIT, Quantity, RunContext

NOISE_UNITS = "m^(1/2) E^(3/2) / R"

STATE_POINT_QUANTITIES: tuple[Quantity, ...] = (
    Quantity("t_mf", "E", "mean-field temperature T_MF"),
    Quantity("noise", NOISE_UNITS, "noise strength Gamma"),
    Quantity("dimensions", "1", "dimension of the gas: 2 (disks) or 3 (spheres)"),
    Quantity("phi", "1", "area (3D: volume) fraction of the particles in the whole box"),
    Quantity("phi_gas", "1", "area (3D: volume) fraction of the gas in the free area (volume)"),
    Quantity("n_particles", "1", "number of gas disks (spheres) N"),
    Quantity("alpha", "1", "normal restitution between disks"),
    Quantity("alpha_wall", "1", "normal restitution between disks and intruders"),
    Quantity("seed", "1", "run.seed"),
    Quantity("free_area", "R^2", "box area less the intruders' area (NaN in 3D)"),
    Quantity("box_area", "R^2", "area of the box (NaN in 3D)"),
    Quantity("free_volume", "R^3", "box volume less the intruders' volume (NaN in 2D)"),
    Quantity("box_volume", "R^3", "volume of the box (NaN in 2D)"),
)
"""The summary keys that describe the run's state point rather than measure it."""


def state_point_summary(context: RunContext) -> dict[str, Any]:
    """The summary's state-point keys (:data:`STATE_POINT_QUANTITIES`) and their units."""
    config = context.config
    n = config.n_particles
    d = config.dimensions
    # Z = p / (n T) with n = N / free area (volume)
    free = n * (math.pi if d == 2 else 4.0 / 3.0 * math.pi) / context.phi_gas
    box = math.prod(config.box)
    return {
        "dimensions": d,
        "t_mf": context.t_mf,
        "t_mf_units": "E",
        "energy_unit": ENERGY_UNIT,
        "noise": context.noise,
        "noise_units": NOISE_UNITS,
        "phi": config.phi,
        "phi_gas": context.phi_gas,
        "n_particles": n,
        "alpha": config.alpha,
        "alpha_wall": config.alpha_wall,
        "seed": config.seed,
        "free_area": free if d == 2 else math.nan,
        "box_area": config.box[0] * config.box[1] if d == 2 else math.nan,
        "free_volume": free if d == 3 else math.nan,
        "box_volume": box if d == 3 else math.nan,
    }
