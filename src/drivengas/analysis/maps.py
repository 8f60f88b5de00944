"""Density and temperature maps of the gas around the intruders.

Contract: :class:`FieldMaps` bins particle positions on a regular grid of the
periodic box at each sample and returns the time-averaged number density and
kinetic temperature per bin (with the bins inside intruders empty).
"""

from __future__ import annotations

import numpy as np
import xarray as xr
from numpy.typing import ArrayLike


class FieldMaps:
    """Accumulate n(r) and T(r) on an ``nx`` x ``ny`` grid of the box [0, lx) x [0, ly).

    Parameters
    ----------
    lx, ly : float
        Box sides [R].
    bin_size : float, default 2
        Target bin side [R] (rounded so that bins tile the box).
    m : float, default 1
        Particle mass.
    """

    def __init__(self, lx: float, ly: float, bin_size: float = 2.0, m: float = 1.0) -> None:
        self.lx, self.ly, self.m = float(lx), float(ly), float(m)
        self.nx = max(1, round(lx / bin_size))
        self.ny = max(1, round(ly / bin_size))
        self.counts = np.zeros((self.ny, self.nx))
        self.energy = np.zeros((self.ny, self.nx))
        self.n_samples = 0

    def add(self, positions: ArrayLike, velocities: ArrayLike) -> FieldMaps:
        """Add one configuration; peculiar velocities relative to the sample mean."""
        r = np.asarray(positions, dtype=float)
        v = np.asarray(velocities, dtype=float)
        c = v - v.mean(axis=0)
        ix = np.minimum((np.mod(r[:, 0], self.lx) / self.lx * self.nx).astype(int), self.nx - 1)
        iy = np.minimum((np.mod(r[:, 1], self.ly) / self.ly * self.ny).astype(int), self.ny - 1)
        flat = iy * self.nx + ix
        size = self.nx * self.ny
        self.counts += np.bincount(flat, minlength=size).reshape(self.ny, self.nx)
        e = 0.5 * self.m * np.sum(c * c, axis=1)
        self.energy += np.bincount(flat, weights=e, minlength=size).reshape(self.ny, self.nx)
        self.n_samples += 1
        return self

    def to_dataset(self, temperature_unit: float = 1.0) -> xr.Dataset:
        """Mean density [1/R^2] and temperature [in ``temperature_unit``] per bin (NaN: empty)."""
        area = (self.lx / self.nx) * (self.ly / self.ny)
        density = self.counts / (max(self.n_samples, 1) * area)
        with np.errstate(invalid="ignore", divide="ignore"):
            temperature = np.where(self.counts > 0, self.energy / self.counts, np.nan)
        x = (np.arange(self.nx) + 0.5) * self.lx / self.nx
        y = (np.arange(self.ny) + 0.5) * self.ly / self.ny
        return xr.Dataset(
            {
                "density_map": (("y", "x"), density, {"units": "1/R^2", "long_name": "n(r)"}),
                "temperature_map": (
                    ("y", "x"),
                    temperature / temperature_unit,
                    {"units": "T_MF", "long_name": "kinetic temperature T(r)"},
                ),
            },
            coords={"x": ("x", x, {"units": "R"}), "y": ("y", y, {"units": "R"})},
            attrs={"map_samples": self.n_samples},
        )
