"""Collision statistics: the virial Z, the collision frequency, T_coll, counts, energy balance."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np

from drivengas.analysis.statistics import ratio_error
from drivengas.md.observables.base import Observable, Quantity, RunContext, Step, as_list
from drivengas.md.observables.temperature import PeculiarTemperature
from drivengas.theory import enskog

COLLISION_FREQUENCY_UNITS = "1/(R sqrt(m/T_MF))"

_SUMS = (
    "measured_collisions",
    "measured_wall_collisions",
    "measured_duration",
    "virial",
    "energy_injected",
    "energy_lost",
    "energy_change",
)
_COUNTS = ("measured_collisions", "measured_wall_collisions")
_SERIES = ("step_virial", "step_duration", "step_approach", "step_approach_collisions")


class CollisionStatistics(Observable):
    """What the collisions of the measured steps say about the gas.

    - Z = p / (n T) from the collision virial of the disk-disk collisions,
      Z = 1 + W / (D N T_s t) over the measurement (n = N / free area, or
      free volume: p V = N T + W / (D t) in D dimensions); its error that of
      the ratio of the per-step sums (both fluctuate: the energy balance pins
      the virial rate while T wanders).
    - The collision frequency per particle 2 N_coll / (N t), in units of
      1 / (R sqrt(m/T_MF)).
    - T_coll, the mean m v_n^2 / 4 per disk-disk collision
      (:attr:`~drivengas.md.simulation.RunResult.collision_temperature`).
    - The energy balance: change - (injected - lost) [E], zero up to round-off.

    Parameters
    ----------
    temperature : PeculiarTemperature
        The run's temperature observable: Z and the Enskog frequency are at
        its steady temperature, and Z's error uses its per-step values.
    """

    name: ClassVar[str] = "collisions"
    values_per_step: ClassVar[int] = 4  # virial, duration, approach energy and collisions
    quantities: ClassVar[tuple[Quantity, ...]] = (
        Quantity("z", "1", "compressibility factor Z = p / (n T)", error=True, merge=True),
        Quantity("z_enskog", "1", "Enskog Z at phi_gas"),
        Quantity(
            "collision_frequency",
            COLLISION_FREQUENCY_UNITS,
            "collision frequency per particle",
            error=True,
        ),
        Quantity(
            "collision_frequency_enskog",
            COLLISION_FREQUENCY_UNITS,
            "Enskog collision frequency at phi_gas and T_s",
        ),
        Quantity(
            "collision_temperature",
            "T_MF",
            "mean m v_n^2 / 4 per disk-disk collision (T_s under molecular chaos)",
            error=True,
            merge=True,
        ),
        Quantity("measured_collisions_per_particle", "1", "measured run length"),
        Quantity("measured_steps", "1", "measured steps"),
        Quantity("energy_balance", "E", "energy change - (injected - lost), zero up to round-off"),
    )

    def __init__(self, temperature: PeculiarTemperature) -> None:
        self.temperature = temperature

    def prepare(self, context: RunContext) -> None:
        """Zero sums, empty series."""
        self.context = context
        self.measured_collisions = 0
        self.measured_wall_collisions = 0
        self.measured_duration = 0.0
        self.virial = 0.0
        self.energy_injected = 0.0
        self.energy_lost = 0.0
        self.energy_change = 0.0
        self.step_virial: list[float] = []
        self.step_duration: list[float] = []
        # per step, sum of m v_n^2 / 4 over its disk-disk collisions, and their number
        self.step_approach: list[float] = []
        self.step_approach_collisions: list[int] = []

    def sample(self, sim: Any, step: Step) -> None:
        """Add the step's collisions, virial, duration and energies."""
        result = step.result
        self.measured_collisions += result.collisions
        self.measured_wall_collisions += result.wall_collisions
        self.measured_duration += result.duration
        self.virial += result.virial
        self.step_virial.append(result.virial)
        self.step_duration.append(result.duration)
        self.step_approach.append(result.approach_energy)
        self.step_approach_collisions.append(result.collisions)
        self.energy_injected += result.energy_injected
        self.energy_lost += result.energy_lost_pp + result.energy_lost_wall
        self.energy_change += result.energy_end - result.energy_start

    def state(self) -> dict[str, Any]:
        """The sums and the per-step series."""
        out: dict[str, Any] = {name: getattr(self, name) for name in _SUMS}
        for name in _SERIES:
            dtype = np.int64 if name == "step_approach_collisions" else float
            out[name] = np.array(getattr(self, name), dtype=dtype)
        return out

    def from_state(self, state: Mapping[str, Any]) -> CollisionStatistics:
        """Continue from :meth:`state`."""
        for name in _SUMS:
            kind = int if name in _COUNTS else float
            setattr(self, name, kind(state[name]))
        for name in _SERIES:
            dtype = int if name == "step_approach_collisions" else float
            setattr(self, name, as_list(state[name], name, self.name, dtype))
        if len(self.step_virial) != len(self.step_duration):
            raise ValueError(f"{self.name}: step_virial and step_duration differ in length")
        if len(self.step_approach) != len(self.step_approach_collisions):
            raise ValueError(f"{self.name}: step_approach and its collision counts differ")
        return self

    def summary(self) -> dict[str, Any]:
        """Z, the collision frequency, T_coll with errors; their Enskog values; the balance."""
        n = self.context.n_particles
        t_mf = self.context.t_mf
        phi_gas = self.context.phi_gas
        d = self.context.config.dimensions
        theory = enskog.for_dimensions(d)
        duration = self.measured_duration
        steady_t = self.temperature.steady()
        z = 1.0 + self.virial / (d * n * steady_t * duration) if duration > 0 else math.nan
        frequency = 2.0 * self.measured_collisions / (n * duration) if duration > 0 else math.nan
        z_err = frequency_err = math.nan
        steps = len(self.step_duration)
        if steps >= 2:
            step_temperature = self.temperature.measured_series()
            z_err = ratio_error(
                self.step_virial, d * n * step_temperature * np.array(self.step_duration)
            )
            # every step is the same number of collisions: the rate fluctuates through
            # the steps' durations
            frequency_err = ratio_error(
                np.full(steps, 2.0 * self.measured_collisions / (n * steps)), self.step_duration
            )
        # Mean m v_n^2 / 4 per collision; series of their own, since a checkpoint of
        # an older drivengas resumes without them.
        approach_count = float(np.sum(self.step_approach_collisions))
        t_coll = float(np.sum(self.step_approach)) / approach_count if approach_count else math.nan
        t_coll_err = math.nan
        if len(self.step_approach) >= 2:
            t_coll_err = ratio_error(self.step_approach, self.step_approach_collisions)
        return {
            "z": z,
            "z_err": z_err,
            "z_enskog": float(
                theory.collisional_compressibility_factor(phi_gas, self.context.config.alpha)
            ),
            "collision_frequency": frequency / math.sqrt(t_mf),
            "collision_frequency_err": frequency_err / math.sqrt(t_mf),
            "collision_frequency_units": COLLISION_FREQUENCY_UNITS,
            "collision_frequency_enskog": float(theory.collision_frequency(phi_gas, steady_t))
            / math.sqrt(t_mf),
            "collision_temperature": t_coll / t_mf,
            "collision_temperature_err": t_coll_err / t_mf,
            "measured_collisions_per_particle": 2.0 * self.measured_collisions / n,
            "measured_steps": steps,
            "energy_balance": self.energy_change - (self.energy_injected - self.energy_lost),
            "energy_balance_units": "E",
        }
