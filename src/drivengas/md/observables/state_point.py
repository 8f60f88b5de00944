"""The state point of a run, as the summary states it: N, the area fractions, alpha, Gamma, T_MF."""

from __future__ import annotations

import math
from typing import Any

from drivengas.md.observables.base import ENERGY_UNIT, Quantity, RunContext

NOISE_UNITS = "m^(1/2) E^(3/2) / R"

STATE_POINT_QUANTITIES: tuple[Quantity, ...] = (
    Quantity("t_mf", "E", "mean-field temperature T_MF"),
    Quantity("noise", NOISE_UNITS, "noise strength Gamma"),
    Quantity("phi", "1", "area fraction of the disks in the whole box"),
    Quantity("phi_gas", "1", "area fraction of the gas in the free area"),
    Quantity("n_particles", "1", "number of gas disks N"),
    Quantity("alpha", "1", "normal restitution between disks"),
    Quantity("alpha_wall", "1", "normal restitution between disks and intruders"),
    Quantity("seed", "1", "run.seed"),
    Quantity("free_area", "R^2", "box area less the intruders' area"),
    Quantity("box_area", "R^2", "area of the box"),
)
"""The summary keys that describe the run's state point rather than measure it."""


def state_point_summary(context: RunContext) -> dict[str, Any]:
    """The summary's state-point keys (:data:`STATE_POINT_QUANTITIES`) and their units."""
    config = context.config
    n = config.n_particles
    return {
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
        # Z = p / (n T) with n = N / free area
        "free_area": n * math.pi / context.phi_gas,
        "box_area": config.box[0] * config.box[1],
    }
