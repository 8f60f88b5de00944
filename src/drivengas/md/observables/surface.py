"""The gas's pressure on each intruder's surface against the angle, from the collision impulses.

Contract: :class:`SurfacePressure` sums, per force interval (``run.interval``
collisions per particle), the normal impulse each intruder receives, binned
by the polar angle of the contact point (the engine's ``surface_impulse``),
and turns it into ``surface_pressure`` over ``(intruder, surface_angle)``
with its ``surface_pressure_err`` twin: the simulated counterpart of the
theory's surface integrand.

Conventions (lengths in R, the gas-disk radius):

- ``surface_angle`` is the polar angle of the contact point about the
  intruder's centre, counter-clockwise: for an ellipse from its major axis
  (in its own frame: add its orientation theta for the box frame), for a
  disk from the box's x-axis; :data:`~drivengas.md._kernels.layout.N_SURFACE_BINS`
  bins of 2 pi / N_SURFACE_BINS (5 degrees) from 0; the coordinate is the
  bin's centre [degrees].
- p(bin) = (sum of |J| in the bin) / (duration x arc length of the bin), in
  T_MF/R^2 (2D pressure: a force per length); the arc length of an
  ellipse's bin by Gauss-Legendre quadrature of its parametric arc element
  (:func:`bin_arc_lengths`), a disk's a dtheta exactly.  A gas at rest at
  pressure p gives p in every bin; the force on the intruder is minus the
  integral of p n ds (n the outward normal), up to the bins' width.
- Errors: block averages over the intervals
  (:func:`~drivengas.analysis.statistics.block_average`).

Three dimensions (sphere intruders): ``surface_angle`` is the polar angle
of the contact point from the box's x-axis, in 36 bins of 5 degrees from 0
to 180; p(bin) = (sum of |J|) / (duration x area of the band), the band's
area on the sphere 2 pi R_I^2 (cos theta_1 - cos theta_2)
(``surface_band_area``, :func:`band_areas`), in T_MF/R^3.  The force's
x component is minus the integral of p cos(theta) dA.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np
import xarray as xr

from drivengas.analysis.statistics import block_average
from drivengas.config import IntruderSpec
from drivengas.md._kernels.layout import N_SURFACE_BINS
from drivengas.md.observables.base import (
    Observable,
    RunContext,
    Step,
    as_array,
    intruder_coordinate,
)
from drivengas.md.state import layout_of

PRESSURE_UNITS = "T_MF/R^2"
PRESSURE_UNITS_3D = "T_MF/R^3"
_GAUSS_NODES = 32  # Gauss-Legendre nodes per bin: double precision for a/b up to ~10
MIN_BLOCKS = 4
"""Fewest blocks an error rests on (as the forces': tens of intervals)."""


def bin_edges() -> np.ndarray:
    """The N_SURFACE_BINS + 1 edges of the surface-angle bins [radians], 0 to 2 pi."""
    return np.linspace(0.0, 2.0 * math.pi, N_SURFACE_BINS + 1)


def polar_bin_edges() -> np.ndarray:
    """The edges of the 3D surface-angle bins [radians], 0 to pi (the 3D engine's bins)."""
    return np.linspace(0.0, math.pi, layout_of(3).N_SURFACE_BINS + 1)


def band_areas(radius: float) -> np.ndarray:
    """Area [R^2] of each polar-angle band of a sphere: 2 pi R_I^2 (cos theta_1 - cos theta_2)."""
    return 2.0 * math.pi * radius**2 * -np.diff(np.cos(polar_bin_edges()))


def bin_arc_lengths(a: float, b: float) -> np.ndarray:
    """Arc length [R] of each surface-angle bin of an ellipse of semi-axes a >= b (a = b: a disk).

    The point at polar angle theta has the parameter t = atan2(a sin theta,
    b cos theta) on (a cos t, b sin t), and ds = sqrt(a^2 sin^2 t + b^2
    cos^2 t) dt; each bin's integral is a Gauss-Legendre quadrature in t.
    """
    edges = bin_edges()
    if a == b:
        return a * np.diff(edges)
    t = np.unwrap(np.arctan2(a * np.sin(edges), b * np.cos(edges)))
    x, w = np.polynomial.legendre.leggauss(_GAUSS_NODES)
    lo, hi = t[:-1, None], t[1:, None]
    nodes = 0.5 * (hi - lo) * x + 0.5 * (hi + lo)
    speed = np.sqrt((a * np.sin(nodes)) ** 2 + (b * np.cos(nodes)) ** 2)
    return 0.5 * (hi - lo)[:, 0] * (speed @ w)


def semi_axes(spec: IntruderSpec) -> tuple[float, float]:
    """(a, b) of an intruder [R]: a disk's radius twice."""
    if spec.shape == "disk":
        return float(spec.radius), float(spec.radius)  # type: ignore[arg-type]
    return float(spec.a), float(spec.b)  # type: ignore[arg-type]


class SurfacePressure(Observable):
    """Pressure on each intruder's surface against the angle of the contact point, per interval.

    Measured in runs with intruders (a run without any measures and writes
    nothing of it), of disks and ellipses by the contact angle, of spheres
    by the polar angle from x (module docstring).  The intervals are the
    force intervals: they close after
    every ``run.interval`` collisions per particle of the measurement, as
    :class:`~drivengas.md.observables.forces.IntruderForces`' do.
    """

    name: ClassVar[str] = "surface_pressure"
    history_optional: ClassVar[bool] = True  # checkpoints written before it lack its state

    def prepare(self, context: RunContext) -> None:
        """The bins' arc lengths (band areas in 3D) and an empty first interval."""
        self.context = context
        intruders = context.config.intruders
        self.three = context.config.dimensions == 3
        self.n_bins = layout_of(3).N_SURFACE_BINS if self.three else N_SURFACE_BINS
        self.n_intruders = len(intruders)
        self.every = 1 if self.n_intruders else 0
        if self.three:
            self.arc = np.array([band_areas(float(spec.radius)) for spec in intruders])  # type: ignore[arg-type]
        else:
            self.arc = np.array([bin_arc_lengths(*semi_axes(spec)) for spec in intruders])
        self.arc = self.arc.reshape(self.n_intruders, self.n_bins)
        self.interval_impulse = np.zeros((self.n_intruders, self.n_bins))
        self.interval_duration = 0.0
        self.pressures: list[np.ndarray] = []  # per interval, (intruders, bins) [E / R^2]
        self.start_step = context.equilibration_steps  # steps done when the sums began

    def sample(self, sim: Any, step: Step) -> None:
        """Add the step's binned normal impulse; close the interval when it is complete."""
        if self.interval_duration == 0.0 and not self.pressures:
            self.start_step = step.index - 1
        self.interval_impulse += step.result.surface_impulse
        self.interval_duration += step.result.duration
        measured = step.index - self.context.equilibration_steps
        if measured % self.context.steps_per_interval == 0 and self.interval_duration > 0:
            self.pressures.append(self.interval_impulse / (self.interval_duration * self.arc))
            self.interval_impulse = np.zeros_like(self.interval_impulse)
            self.interval_duration = 0.0

    def state(self) -> dict[str, Any]:
        """The open interval's sums and the closed intervals' pressures [E / R^2]."""
        return {
            "interval_impulse": self.interval_impulse.copy(),
            "interval_duration": self.interval_duration,
            "pressures": np.array(self.pressures, dtype=float).reshape(
                len(self.pressures), self.n_intruders, self.n_bins
            ),
            "start_step": self.start_step,
        }

    def from_state(self, state: Mapping[str, Any]) -> SurfacePressure:
        """Continue from :meth:`state`."""
        k = self.n_intruders
        self.interval_impulse = as_array(
            state["interval_impulse"], "interval_impulse", self.name, (k, self.n_bins)
        )
        self.interval_duration = float(state["interval_duration"])
        pressures = as_array(state["pressures"], "pressures", self.name, (None, k, self.n_bins))
        self.pressures = list(pressures)
        self.start_step = int(state["start_step"])
        return self

    def mean_and_error(self) -> tuple[np.ndarray, np.ndarray]:
        """(intruders, bins) mean pressure and block error [T_MF/R^2, in 3D /R^3]; NaN: too few."""
        shape = (self.n_intruders, self.n_bins)
        series = np.array(self.pressures, dtype=float).reshape(-1, *shape) / self.context.t_mf
        mean = np.full(shape, np.nan)
        err = np.full(shape, np.nan)
        if series.shape[0] == 0:
            return mean, err
        mean = series.mean(axis=0)
        if series.shape[0] >= 2:
            for i in range(shape[0]):
                for m in range(shape[1]):
                    stats = block_average(series[:, i, m], min_blocks=MIN_BLOCKS)
                    mean[i, m], err[i, m] = stats.mean, stats.error
        return mean, err

    def to_dataset(self) -> xr.Dataset:
        """``surface_pressure`` and ``surface_pressure_err`` over (intruder, surface_angle)."""
        if self.n_intruders == 0:
            return xr.Dataset()
        mean, err = self.mean_and_error()
        edges = polar_bin_edges() if self.three else bin_edges()
        centres = np.degrees(0.5 * (edges[1:] + edges[:-1]))
        covers = "the measurement"
        if self.start_step > self.context.equilibration_steps:
            covers = f"the measured steps after step {self.start_step} (a resumed run)"
        per = "area" if self.three else "arc length"
        long_name = (
            f"pressure of the gas on the intruder's surface (normal impulse per time and {per}) "
            f"at the contact angle; over {len(self.pressures)} intervals of {covers}"
        )
        angle = (
            "polar angle of the contact point from the box's x-axis, about the sphere's centre; "
            "bin centre"
            if self.three
            else "polar angle of the contact point about the intruder's centre, "
            "counter-clockwise from an ellipse's major axis (a disk's: the box's x-axis); "
            "bin centre"
        )
        coords = {
            "intruder": intruder_coordinate(self.n_intruders),
            "surface_angle": (
                "surface_angle",
                centres,
                {
                    "units": "degree",
                    "long_name": angle,
                    "bin_width": (180.0 if self.three else 360.0) / self.n_bins,
                },
            ),
        }
        units = PRESSURE_UNITS_3D if self.three else PRESSURE_UNITS
        arc_name = "surface_band_area" if self.three else "surface_arc_length"
        arc = (
            ("intruder", "surface_angle"),
            self.arc,
            {"units": "R^2", "long_name": "area of the sphere's surface in the band"}
            if self.three
            else {"units": "R", "long_name": "arc length of the intruder's surface in the bin"},
        )
        return xr.Dataset(
            {
                "surface_pressure": (
                    ("intruder", "surface_angle"),
                    mean,
                    {"units": units, "long_name": long_name},
                ),
                "surface_pressure_err": (
                    ("intruder", "surface_angle"),
                    err,
                    {
                        "units": units,
                        "long_name": "standard error of surface_pressure (block averages "
                        "over the intervals)",
                    },
                ),
                arc_name: arc,
            },
            coords=coords,
        )
