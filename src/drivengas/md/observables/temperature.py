"""The peculiar temperature in time and its steady value over the measurement."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np
import xarray as xr

from drivengas.analysis.statistics import block_average
from drivengas.md.observables.base import Observable, Quantity, RunContext, Step, as_list

TEMPERATURE = Quantity(
    "temperature", "T_MF", "steady kinetic temperature T_s / T_MF", error=True, merge=True
)

TIME_UNITS = "R sqrt(m/E)"
"""Units of the simulated times stored in results."""


class PeculiarTemperature(Observable):
    """Kinetic temperature of the peculiar velocities after every step, both phases.

    The steady temperature T_s is its time average over the measurement,
    sum_s T_s dt_s / sum_s dt_s over the measured steps s; its error is the
    block-averaged error of the per-step values.  Results in T_MF.
    """

    name: ClassVar[str] = "temperature"
    quantities: ClassVar[tuple[Quantity, ...]] = (TEMPERATURE,)
    phase = "all"
    values_per_step: ClassVar[int] = 2  # time and temperature

    def prepare(self, context: RunContext) -> None:
        """Empty series."""
        self.context = context
        self.sample_time: list[float] = []
        self.sample_temperature: list[float] = []
        self.time_integral = 0.0  # sum of T dt over the measured steps [E R sqrt(m/E)]
        self.measured_duration = 0.0  # [R sqrt(m/E)]

    def sample(self, sim: Any, step: Step) -> None:
        """Record the time and the peculiar temperature; integrate it while measuring."""
        temperature = step.peculiar_temperature
        self.sample_time.append(step.time)
        self.sample_temperature.append(temperature)
        if step.measuring:
            self.measured_duration += step.result.duration
            self.time_integral += temperature * step.result.duration

    def state(self) -> dict[str, Any]:
        """The series and the sums."""
        return {
            "sample_time": np.array(self.sample_time, dtype=float),
            "sample_temperature": np.array(self.sample_temperature, dtype=float),
            "time_integral": self.time_integral,
            "measured_duration": self.measured_duration,
        }

    def from_state(self, state: Mapping[str, Any]) -> PeculiarTemperature:
        """Continue from :meth:`state`."""
        self.sample_time = as_list(state["sample_time"], "sample_time", self.name)
        self.sample_temperature = as_list(
            state["sample_temperature"], "sample_temperature", self.name
        )
        if len(self.sample_time) != len(self.sample_temperature):
            raise ValueError(
                f"{self.name}: {len(self.sample_time)} sample times but "
                f"{len(self.sample_temperature)} temperatures"
            )
        self.time_integral = float(state["time_integral"])
        self.measured_duration = float(state["measured_duration"])
        return self

    def steady(self) -> float:
        """The steady peculiar temperature T_s [E] (NaN before the measurement)."""
        if self.measured_duration > 0:
            return self.time_integral / self.measured_duration
        return math.nan

    def measured_series(self) -> np.ndarray:
        """Per measured step, the peculiar temperature [E]."""
        return np.array(self.sample_temperature[self.context.equilibration_steps :])

    def to_dataset(self) -> xr.Dataset:
        """``temperature`` over ``sample`` (whose coordinate is the sample's time)."""
        t_mf = self.context.t_mf
        sample_time = np.array(self.sample_time, dtype=float)
        time_attrs = {
            "units": TIME_UNITS,
            "long_name": "time of the sample (the end of its step, equilibration included); "
            + self.context.energy_note(),
        }
        return xr.Dataset(
            {
                "temperature": (
                    "sample",
                    np.array(self.sample_temperature) / t_mf,
                    {"units": "T_MF", "long_name": "kinetic temperature T / T_MF"},
                )
            },
            coords={
                # the dimension's own coordinate is the time; sample_time carries the
                # same values under the name that readers of older results use
                "sample": ("sample", sample_time, time_attrs),
                "sample_time": ("sample", sample_time, time_attrs),
            },
        )

    def summary(self) -> dict[str, Any]:
        """``temperature`` = T_s / T_MF and its error."""
        t_mf = self.context.t_mf
        measured = self.measured_series()
        error = block_average(measured).error / t_mf if measured.size >= 2 else math.nan
        return {
            "temperature": self.steady() / t_mf,
            "temperature_err": error,
            "temperature_units": TEMPERATURE.units,
        }
