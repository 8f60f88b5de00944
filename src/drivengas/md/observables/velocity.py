"""The velocity distribution of the measured steps and its Sonine coefficient a2."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np
import xarray as xr

from drivengas.analysis.statistics import block_average
from drivengas.analysis.velocity import peculiar
from drivengas.md.observables.base import Observable, Quantity, RunContext, Step, as_array, as_list
from drivengas.theory import enskog

VELOCITY_BINS = np.linspace(-5.0, 5.0, 101)
"""Bin edges of the velocity-component histogram, in units of sqrt(T/m)."""


class VelocityDistribution(Observable):
    """Histogram of the peculiar velocity components and a2 of every measured step.

    Each step's components c_x, c_y (c_z) (relative to the mean velocity)
    are scaled by that step's thermal speed sqrt(T/m) and binned in
    :data:`VELOCITY_BINS`; a2 = <c^4> / (2 <c^2>^2) - 1 per step (in D
    dimensions D <c^4> / ((D + 2) <c^2>^2) - 1), averaged over the steps,
    with a block-averaged error, against van Noije & Ernst's
    :func:`~drivengas.theory.enskog.sonine_a2` for a driven gas (the hard
    spheres' in 3D).
    """

    name: ClassVar[str] = "velocity"
    values_per_step: ClassVar[int] = 1  # a2
    quantities: ClassVar[tuple[Quantity, ...]] = (
        Quantity(
            "a2", "1", "Sonine coefficient a2 of the velocity distribution", error=True, merge=True
        ),
        Quantity("a2_theory", "1", "a2 of van Noije & Ernst at alpha (NaN: undriven)"),
    )

    def prepare(self, context: RunContext) -> None:
        """An empty histogram."""
        self.context = context
        self.velocity_counts = np.zeros(VELOCITY_BINS.size - 1)
        self.sample_a2: list[float] = []

    def sample(self, sim: Any, step: Step) -> None:
        """Bin the step's scaled components; add its a2."""
        c = peculiar(step.velocities)
        d = c.shape[1]
        c2 = np.sum(c * c, axis=1)
        scale = math.sqrt(float(c2.mean()) / d)  # sqrt(T/m) with m = 1
        self.velocity_counts += np.histogram(c.ravel() / scale, VELOCITY_BINS)[0]
        self.sample_a2.append(float(np.mean(c2 * c2) / ((1.0 + 2.0 / d) * np.mean(c2) ** 2) - 1.0))

    def state(self) -> dict[str, Any]:
        """The counts and the per-step a2."""
        return {
            "velocity_counts": self.velocity_counts.copy(),
            "sample_a2": np.array(self.sample_a2, dtype=float),
        }

    def from_state(self, state: Mapping[str, Any]) -> VelocityDistribution:
        """Continue from :meth:`state`."""
        counts = state["velocity_counts"]
        self.velocity_counts = as_array(
            counts, "velocity_counts", self.name, (VELOCITY_BINS.size - 1,)
        )
        self.sample_a2 = as_list(state["sample_a2"], "sample_a2", self.name)
        return self

    def to_dataset(self) -> xr.Dataset:
        """``velocity_pdf`` over ``velocity`` (bin centres in sqrt(T/m))."""
        counts = self.velocity_counts
        widths = np.diff(VELOCITY_BINS)
        density = counts / (counts.sum() * widths) if counts.sum() else counts
        return xr.Dataset(
            {
                "velocity_pdf": (
                    "velocity",
                    density,
                    {
                        "units": "1",
                        "long_name": "distribution of c_x, c_y (and c_z in 3D) in units of "
                        "sqrt(T/m)",
                    },
                ),
                "velocity_counts": (
                    "velocity",
                    counts,
                    {
                        "units": "1",
                        "long_name": "components counted in each bin of velocity_pdf (its "
                        "error is velocity_pdf / sqrt(counts))",
                    },
                ),
            },
            coords={
                "velocity": (
                    "velocity",
                    0.5 * (VELOCITY_BINS[:-1] + VELOCITY_BINS[1:]),
                    {"units": "sqrt(T/m)"},
                )
            },
        )

    def summary(self) -> dict[str, Any]:
        """a2 with its error, and the theory's."""
        a2 = float(np.mean(self.sample_a2)) if self.sample_a2 else math.nan
        a2_err = block_average(self.sample_a2).error if len(self.sample_a2) >= 2 else math.nan
        driven = self.context.noise > 0
        theory = enskog.for_dimensions(self.context.config.dimensions)
        return {
            "a2": a2,
            "a2_err": a2_err,
            "a2_theory": float(theory.sonine_a2(self.context.config.alpha)) if driven else math.nan,
        }
