"""The Sonine coefficient a2 about each cell's own mean velocity and temperature (2D and 3D)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np
import xarray as xr

from drivengas.analysis.statistics import block_average
from drivengas.analysis.velocity import cells_per_side, local_sonine_moments
from drivengas.config import Config
from drivengas.md.observables.base import Observable, Quantity, RunContext, Step, as_array

LOCAL_A2_CELL_SIZES = (10.0, 20.0, 40.0)
"""Nominal cell sides [R] of the local a2 (:func:`~drivengas.analysis.local_sonine_moments`).

At the reference density a cell of 10 R holds ~7.5 disks and is ~7 mean free
paths across; sizes above half the shorter box side are skipped."""
LOCAL_A2_MIN_OCCUPANCY = 10
"""Mean disks per cell of the local a2 that the summary quotes (``a2_local``)."""


def local_cell_sizes(config: Config) -> list[float]:
    """The entries of LOCAL_A2_CELL_SIZES that fit twice in the shorter box side [R]."""
    return [size for size in LOCAL_A2_CELL_SIZES if 2 * size <= min(config.box)]


def quoted_cell(config: Config, available: int) -> int:
    """Index of the cell size the summary quotes: the smallest with LOCAL_A2_MIN_OCCUPANCY disks.

    Sparse cells hold 3 or more disks (the least the estimate needs) mostly where
    the gas is locally dense, which selects what they measure; the largest size
    is quoted when none is full enough.
    """
    sizes = local_cell_sizes(config)[:available]
    for index, size in enumerate(sizes):
        cells = math.prod(cells_per_side(config.box, size))
        if config.n_particles / cells >= LOCAL_A2_MIN_OCCUPANCY:
            return index
    return len(sizes) - 1


class LocalSonine(Observable):
    """Local a2 at each of :func:`local_cell_sizes`, every ``run.structure_every`` steps.

    Per sample and cell size, the sums of
    :func:`~drivengas.analysis.velocity.local_sonine_moments`; the result
    pools them, a2 = D sum m4 / ((D + 2) sum m2sq) - 1 (D = 2: disks, 3:
    spheres), with the block-averaged error of the per-sample ratios.
    """

    name: ClassVar[str] = "local_a2"
    quantities: ClassVar[tuple[Quantity, ...]] = (
        Quantity(
            "a2_local",
            "1",
            "a2 about each cell's own mean velocity and temperature (a2_local_cell)",
            error=True,
            merge=True,
        ),
        Quantity("a2_local_cell", "R", "side of the cells of a2_local"),
    )

    def prepare(self, context: RunContext) -> None:
        """Empty sums; samples every run.structure_every steps (0: never)."""
        self.context = context
        self.every = context.config.structure_every
        # a2 = mu4 / ((1 + 2/D) mu2^2) - 1
        self.ratio = 2.0 if context.config.dimensions == 2 else 5.0 / 3.0
        self.sizes = local_cell_sizes(context.config)
        # per sample, per cell size: the sums of local_sonine_moments
        self.local_m4: list[list[float]] = []
        self.local_m2sq: list[list[float]] = []

    def sample(self, sim: Any, step: Step) -> None:
        """Add the moments at every cell size."""
        box = self.context.config.box
        moments = [
            local_sonine_moments(step.positions, step.velocities, box, size)[:2]
            for size in self.sizes
        ]
        self.local_m4.append([m[0] for m in moments])
        self.local_m2sq.append([m[1] for m in moments])

    def state(self) -> dict[str, Any]:
        """(samples, cell sizes) arrays of the two sums."""
        shape = (len(self.local_m4), len(self.sizes))
        return {
            "local_m4": np.array(self.local_m4, dtype=float).reshape(shape),
            "local_m2sq": np.array(self.local_m2sq, dtype=float).reshape(shape),
        }

    def from_state(self, state: Mapping[str, Any]) -> LocalSonine:
        """Continue from :meth:`state`."""
        shape = (None, len(self.sizes))
        m4 = as_array(state["local_m4"], "local_m4", self.name, shape)
        m2sq = as_array(state["local_m2sq"], "local_m2sq", self.name, shape)
        if m4.shape != m2sq.shape:
            raise ValueError(f"{self.name}: local_m4 {m4.shape} and local_m2sq {m2sq.shape}")
        self.local_m4, self.local_m2sq = m4.tolist(), m2sq.tolist()
        return self

    def values(self) -> tuple[np.ndarray, np.ndarray]:
        """Local a2 per cell size (pooled moments) and its block error (per-sample ratios).

        NaN where too few cells hold 3 or more disks for the moments to be estimated.
        """
        m4, m2sq = np.array(self.local_m4, dtype=float), np.array(self.local_m2sq, dtype=float)
        if m4.ndim != 2 or m4.shape[0] == 0 or m4.shape[1] == 0:
            return np.empty(0), np.empty(0)
        value = np.full(m4.shape[1], math.nan)
        error = np.full(m4.shape[1], math.nan)
        for j in range(m4.shape[1]):
            good = m2sq[:, j] > 0  # an unbiased estimate of mu2^2 can be <= 0 in a tiny sample
            if good.sum() < 2:
                continue
            value[j] = m4[good, j].sum() / (self.ratio * m2sq[good, j].sum()) - 1.0
            error[j] = block_average(m4[good, j] / (self.ratio * m2sq[good, j]) - 1.0).error
        return value, error

    def to_dataset(self) -> xr.Dataset:
        """``a2_local`` and ``a2_local_err`` over ``cell_size`` (empty before a sample)."""
        value, error = self.values()
        if not value.size:
            return xr.Dataset()
        sizes = self.sizes[: value.size]
        long_name = "Sonine a2 about each cell's mean velocity and temperature"
        return xr.Dataset(
            {
                "a2_local": ("cell_size", value, {"units": "1", "long_name": long_name}),
                "a2_local_err": (
                    "cell_size",
                    error,
                    {"units": "1", "long_name": "standard error of a2_local"},
                ),
            },
            coords={"cell_size": ("cell_size", np.array(sizes), {"units": "R"})},
        )

    def summary(self) -> dict[str, Any]:
        """The local a2 at the quoted cell size (:func:`quoted_cell`), its error and the size."""
        value, error = self.values()
        if not value.size:
            return {"a2_local": math.nan, "a2_local_err": math.nan, "a2_local_cell": math.nan}
        quoted = quoted_cell(self.context.config, value.size)
        return {
            "a2_local": float(value[quoted]),
            "a2_local_err": float(error[quoted]),
            "a2_local_cell": self.sizes[quoted],
        }
