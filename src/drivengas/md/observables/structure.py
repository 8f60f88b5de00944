"""Structure factors S(k) and the density and temperature maps, every run.structure_every steps."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar

import xarray as xr

from drivengas.analysis.maps import FieldMaps
from drivengas.analysis.structure import StructureFactorAccumulator
from drivengas.md.observables.base import Observable, Quantity, RunContext, Step, as_array


class StructureFactors(Observable):
    """The connected S_nn, S_nT, S_TT, S_ll, S_tt on the box's wave vectors, in shells of |k|.

    Samples every ``run.structure_every`` measured steps (0: never) with
    :class:`~drivengas.analysis.structure.StructureFactorAccumulator` up to
    ``run.structure_k_max``; the result variables ``S_*`` (with ``_err`` and
    ``_static``) over ``k``.  In three dimensions on the wave vectors
    2 pi (i/Lx, j/Ly, l/Lz), S_tt per transverse component and the units
    per R^3; the density and temperature maps (:class:`DensityTemperatureMaps`)
    are two-dimensional only, and a 3D run has none.
    """

    name: ClassVar[str] = "structure"
    quantities: ClassVar[tuple[Quantity, ...]] = (
        Quantity("structure_samples", "1", "configurations S(k) and the maps average over"),
    )

    def prepare(self, context: RunContext) -> None:
        """The accumulator on the box's wave vectors (none when run.structure_every = 0)."""
        self.context = context
        config = context.config
        self.every = config.structure_every
        self.accumulator: StructureFactorAccumulator | None = None
        if self.every > 0:
            lx, ly, *lz = config.box
            self.accumulator = StructureFactorAccumulator(
                lx, ly, config.structure_k_max, lz=lz[0] if lz else None
            )

    def sample(self, sim: Any, step: Step) -> None:
        """Add the step's configuration."""
        assert self.accumulator is not None  # every > 0
        self.accumulator.add(step.positions, step.velocities)

    def state(self) -> dict[str, Any]:
        """The accumulator's arrays (:meth:`StructureFactorAccumulator.state`)."""
        return {} if self.accumulator is None else self.accumulator.state()

    def from_state(self, state: Mapping[str, Any]) -> StructureFactors:
        """Continue from :meth:`state`."""
        if self.accumulator is not None:
            try:
                self.accumulator.from_state(dict(state))
            except ValueError as err:
                raise ValueError(f"{self.name}: {err}") from None
        return self

    @property
    def n_samples(self) -> int:
        """Configurations added."""
        return 0 if self.accumulator is None else self.accumulator.n_samples

    def to_dataset(self) -> xr.Dataset:
        """``S_*`` over ``k`` (with ``n_modes``); empty before the first sample."""
        if self.accumulator is None or not self.accumulator.n_samples:
            return xr.Dataset()
        sk = self.accumulator.to_dataset()
        data = {
            str(name): (("k",), sk[name].values, self.context.with_energy_unit(sk[name].attrs))
            for name in sk.data_vars
        }
        coords = {
            "k": ("k", sk["k"].values, dict(sk["k"].attrs)),
            "n_modes": ("k", sk["n_modes"].values, dict(sk["n_modes"].attrs)),
        }
        return xr.Dataset(data, coords=coords)

    def summary(self) -> dict[str, Any]:
        """``structure_samples``."""
        return {"structure_samples": self.n_samples}


class DensityTemperatureMaps(Observable):
    """n(r) and T(r) on bins of about 2R x 2R, every ``run.structure_every`` measured steps.

    :class:`~drivengas.analysis.maps.FieldMaps`: ``density_map`` [1/R^2] and
    ``temperature_map`` [T_MF] over ``(y, x)``.  Two-dimensional runs only:
    a run of ``system.dimensions`` = 3 measures no maps.
    """

    name: ClassVar[str] = "maps"

    def prepare(self, context: RunContext) -> None:
        """Empty maps (none when run.structure_every = 0 or in three dimensions)."""
        self.context = context
        config = context.config
        self.every = config.structure_every if config.dimensions == 2 else 0
        self.maps = FieldMaps(*config.box) if self.every > 0 else None

    def sample(self, sim: Any, step: Step) -> None:
        """Bin the step's configuration."""
        assert self.maps is not None  # every > 0
        self.maps.add(step.positions, step.velocities)

    def state(self) -> dict[str, Any]:
        """Counts, energies per bin and the number of samples."""
        if self.maps is None:
            return {}
        return {
            "counts": self.maps.counts.copy(),
            "energy": self.maps.energy.copy(),
            "n_samples": self.maps.n_samples,
        }

    def from_state(self, state: Mapping[str, Any]) -> DensityTemperatureMaps:
        """Continue from :meth:`state`."""
        if self.maps is not None:
            shape = (self.maps.ny, self.maps.nx)
            self.maps.counts = as_array(state["counts"], "counts", self.name, shape)
            self.maps.energy = as_array(state["energy"], "energy", self.name, shape)
            self.maps.n_samples = int(state["n_samples"])
        return self

    def to_dataset(self) -> xr.Dataset:
        """The two maps over ``(y, x)``; empty before the first sample."""
        if self.maps is None or not self.maps.n_samples:
            return xr.Dataset()
        maps = self.maps.to_dataset(temperature_unit=self.context.t_mf)
        data = {
            str(name): (("y", "x"), maps[name].values, dict(maps[name].attrs))
            for name in maps.data_vars
        }
        coords = {
            "x": ("x", maps["x"].values, {"units": "R"}),
            "y": ("y", maps["y"].values, {"units": "R"}),
        }
        return xr.Dataset(data, coords=coords)
