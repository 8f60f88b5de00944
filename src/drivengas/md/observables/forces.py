"""The force on every intruder per interval, in the box frame and projected on the pair.

Two frames, two sets of names: the result variable ``force`` and the summary's
``intruder_forces`` are in the box frame (``component`` x and y along the box's
axes); the pair keys ``force_x`` and ``force_y`` are the force on B along A -> B
and across it (the pair frame, whose x-axis is :func:`pair_axes`' first vector),
and ``force_antisymmetric`` is (F_B - F_A) / 2 along A -> B.  In code the pair
projections are called ``along`` and ``across``, the box components ``box``.

The torque on each intruder (``torque``, ``intruder_forces[].torque``) is the
moment of the gas's impulses about the intruder's centre per unit time, z
component, positive counter-clockwise, in T_MF (an energy: lengths in R).  A
disk's is zero up to round-off (every impulse is along a radius); an
ellipse's vanishes on average when a symmetry axis of the arrangement lies
along the ellipse's axes.

Three dimensions: forces have three components (``component`` x, y, z); the
pair frame is A -> B (``force_x``) and two directions across it
(``force_y``, ``force_z``: :func:`pair_axes`); ``force_antisymmetric`` is
(F_B - F_A) / 2 along A -> B as in 2D.  A sphere's torque is zero up to
round-off: the ``torque`` variable holds the moment's three components per
interval, and the summary reports none (``intruder_forces[].torque`` None).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np
import xarray as xr

from drivengas.analysis.statistics import block_average, gaussian_fit
from drivengas.config import Config
from drivengas.md.observables.base import (
    Observable,
    Quantity,
    RunContext,
    Step,
    as_array,
    as_list,
    component_coordinate,
    intruder_coordinate,
)
from drivengas.md.observables.temperature import TIME_UNITS

FORCE_UNITS = "T_MF/R"
TORQUE_UNITS = "T_MF"
FORCE_MIN_BLOCKS = 4
"""Fewest blocks a force error rests on: a run has tens of intervals, not thousands."""
PAIR_KEYS = (
    "force_x",
    "force_x_err",
    "force_y",
    "force_y_err",
    "force_x_gaussian_sd",
    "force_antisymmetric",
    "force_antisymmetric_err",
    "force_z",
    "force_z_err",
)
"""The summary keys of the pair frame (None unless there are exactly two intruders;
``force_z`` None in 2D)."""


def pair_axes(config: Config) -> tuple[np.ndarray, ...] | None:
    """Unit vectors along A -> B (minimum image) and across it; None for < 2 intruders.

    In three dimensions a third: (e_x, e_y, e_z) is a right-handed frame
    with e_x along A -> B and e_y = z x e_x normalised (x x e_x if A -> B
    is along z).
    """
    if len(config.intruders) < 2:
        return None
    a, b = config.intruders[0], config.intruders[1]
    if config.dimensions == 3:
        d = np.array([b.x - a.x, b.y - a.y, (b.z or 0.0) - (a.z or 0.0)])
    else:
        d = np.array([b.x - a.x, b.y - a.y])
    d -= np.round(d / np.array(config.box)) * np.array(config.box)
    e = d / np.linalg.norm(d)
    if config.dimensions == 2:
        return e, np.array([-e[1], e[0]])
    reference = np.array([0.0, 0.0, 1.0]) if abs(e[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    across = np.cross(reference, e)
    across /= np.linalg.norm(across)
    return e, across, np.cross(e, across)


def mean_and_error(series: np.ndarray) -> tuple[float | None, float | None]:
    """Mean and block-averaged error of a force series; None where there are too few intervals."""
    if series.size == 0:
        return None, None
    if series.size < 2:
        return float(series[0]), None
    stats = block_average(series, min_blocks=FORCE_MIN_BLOCKS)
    return stats.mean, stats.error


def force_convention(n_intruders: int, dimensions: int = 2) -> str:
    """The ``force_convention`` attribute of a result with ``n_intruders`` intruders."""
    frame = (
        "variable force and summary intruder_forces: the force on each intruder, "
        f"components along the box's {'x and y' if dimensions == 2 else 'x, y and z'} axes, "
        "in T_MF/R"
    )
    if n_intruders == 0:
        return "no intruders: no forces"
    if n_intruders == 2:
        across = (
            "force_y: across it (the y-axis of the pair)"
            if dimensions == 2
            else "force_y, force_z: across it (the pair's y-axis, z x (A->B) normalised, or "
            "x x (A->B) if A->B lies along z, and z-axis, completing a right-handed frame)"
        )
        return (
            "force_x: force on B along A->B (minimum image; the x-axis of the pair), "
            f"positive: repulsive; {across}; force_antisymmetric: (F_B - F_A)/2 along A->B; "
            + frame
        )
    names = "force_x, force_y" + ("" if dimensions == 2 else ", force_z")
    return f"{frame} ({names}, force_antisymmetric need exactly two intruders)"


class IntruderForces(Observable):
    """Mean force on each intruder over every interval of ``run.interval`` collisions per particle.

    The impulse the intruders receive in the measured steps is summed per
    interval and divided by the interval's duration; forces in T_MF / R.
    Means and errors (block averages over the intervals) in the box frame
    for every intruder, and for a pair in the pair frame (module docstring).
    """

    name: ClassVar[str] = "forces"
    quantities: ClassVar[tuple[Quantity, ...]] = (
        Quantity(
            "force_x",
            FORCE_UNITS,
            "force on intruder B along A->B (+: repulsive)",
            error=True,
            merge=True,
        ),
        Quantity("force_y", FORCE_UNITS, "force on intruder B across A->B", error=True, merge=True),
        Quantity(
            "force_antisymmetric",
            FORCE_UNITS,
            "(F_B - F_A) / 2 along A->B (cancels the drift drag)",
            error=True,
            merge=True,
        ),
        Quantity("force_x_gaussian_sd", FORCE_UNITS, "standard deviation of the force_x series"),
        Quantity(
            "force_z",
            FORCE_UNITS,
            "force on intruder B across A->B and force_y (3D)",
            error=True,
            merge=True,
        ),
        Quantity("intervals", "1", "force intervals measured"),
    )

    def prepare(self, context: RunContext) -> None:
        """An empty first interval."""
        self.context = context
        self.n_intruders = len(context.config.intruders)
        self.dims = context.config.dimensions
        # the torque: its z component (2D) or its vector (3D)
        self.torque_shape = (self.n_intruders,) if self.dims == 2 else (self.n_intruders, 3)
        self.steps_per_interval = context.steps_per_interval
        self.interval_impulse = np.zeros((self.n_intruders, self.dims))
        self.interval_angular = np.zeros(self.torque_shape)
        self.angular_complete = True  # False: the open interval lacks part of its moment
        self.interval_duration = 0.0
        self.interval_steps = 0
        self.forces: list[np.ndarray] = []  # per interval, (intruders, 2) in the box frame
        self.torques: list[np.ndarray] = []  # per interval, (intruders,); NaN: not measured
        self.interval_end_time: list[float] = []

    def sample(self, sim: Any, step: Step) -> None:
        """Add the step's impulse; close the interval when it is complete."""
        result = step.result
        self.interval_impulse += result.impulse
        self.interval_angular += result.angular_impulse
        self.interval_duration += result.duration
        self.interval_steps += 1
        if self.interval_steps == self.steps_per_interval:
            self.forces.append(self.interval_impulse / self.interval_duration)
            torque = self.interval_angular / self.interval_duration
            self.torques.append(torque if self.angular_complete else np.full_like(torque, np.nan))
            self.interval_end_time.append(step.time)
            self.interval_impulse = np.zeros_like(self.interval_impulse)
            self.interval_angular = np.zeros_like(self.interval_angular)
            self.angular_complete = True
            self.interval_duration, self.interval_steps = 0.0, 0

    def state(self) -> dict[str, Any]:
        """The open interval, the closed ones' forces [m R / time^2], torques [E], end times."""
        return {
            "interval_impulse": self.interval_impulse.copy(),
            "interval_angular_impulse": self.interval_angular.copy(),
            "angular_complete": self.angular_complete,
            "interval_duration": self.interval_duration,
            "interval_steps": self.interval_steps,
            "forces": np.array(self.forces, dtype=float).reshape(
                len(self.forces), self.n_intruders, self.dims
            ),
            "interval_end_time": np.array(self.interval_end_time, dtype=float),
            "torques": np.array(self.torques, dtype=float).reshape(
                len(self.torques), *self.torque_shape
            ),
        }

    def from_state(self, state: Mapping[str, Any]) -> IntruderForces:
        """Continue from :meth:`state`.

        A state saved without the torques (an older drivengas) continues with
        them NaN for the intervals it closed and for its open one: the torque
        then covers the resumed part of the run only.
        """
        k = self.n_intruders
        self.interval_impulse = as_array(
            state["interval_impulse"], "interval_impulse", self.name, (k, self.dims)
        )
        self.interval_duration = float(state["interval_duration"])
        self.interval_steps = int(state["interval_steps"])
        forces = as_array(state["forces"], "forces", self.name, (None, k, self.dims))
        self.forces = list(forces)
        self.interval_end_time = as_list(state["interval_end_time"], "interval_end_time", self.name)
        if "torques" in state:
            torques = as_array(state["torques"], "torques", self.name, (None, *self.torque_shape))
            self.interval_angular = as_array(
                state["interval_angular_impulse"],
                "interval_angular_impulse",
                self.name,
                self.torque_shape,
            )
            self.angular_complete = bool(state["angular_complete"])
        else:
            torques = np.full((len(self.forces), *self.torque_shape), np.nan)
            self.interval_angular = np.zeros(self.torque_shape)
            self.angular_complete = self.interval_steps == 0
        self.torques = list(torques)
        if len(self.torques) != len(self.forces):
            raise ValueError(
                f"{self.name}: {len(self.forces)} intervals but {len(self.torques)} torques"
            )
        if len(self.interval_end_time) != len(self.forces):
            raise ValueError(
                f"{self.name}: {len(self.forces)} intervals but "
                f"{len(self.interval_end_time)} end times"
            )
        return self

    def box_forces(self) -> np.ndarray:
        """(intervals, intruders, D) forces in the box frame [T_MF/R]."""
        forces = np.array(self.forces, dtype=float).reshape(
            len(self.forces), self.n_intruders, self.dims
        )
        return forces / self.context.t_mf  # T_MF / R with R = 1

    def box_torques(self) -> np.ndarray:
        """(intervals, intruders) torques [T_MF], NaN where not measured; (..., 3) in 3D."""
        torques = np.array(self.torques, dtype=float).reshape(len(self.torques), *self.torque_shape)
        return torques / self.context.t_mf  # T_MF with R = 1

    def to_dataset(self) -> xr.Dataset:
        """``force`` over (interval, intruder, component), the intruders' coordinates."""
        config = self.context.config
        interval_end = np.array(self.interval_end_time, dtype=float)
        interval_attrs = {
            "units": TIME_UNITS,
            "long_name": "end time of the interval; " + self.context.energy_note(),
        }
        coords: dict[str, Any] = {
            # as for sample and sample_time: interval_end for readers of older results
            "interval": ("interval", interval_end, interval_attrs),
            "interval_end": ("interval", interval_end, interval_attrs),
            "intruder": intruder_coordinate(self.n_intruders),
            "intruder_shape": (
                "intruder",
                [spec.shape for spec in config.intruders],
                {"long_name": "the intruder's shape"},
            ),
            "intruder_x": (
                "intruder",
                np.array([spec.x for spec in config.intruders], dtype=float),
                {"units": "R", "long_name": "x of the intruder's centre"},
            ),
            "intruder_y": (
                "intruder",
                np.array([spec.y for spec in config.intruders], dtype=float),
                {"units": "R", "long_name": "y of the intruder's centre"},
            ),
            "component": component_coordinate(self.dims),
        }
        if self.dims == 3:
            coords["intruder_z"] = (
                "intruder",
                np.array([spec.z for spec in config.intruders], dtype=float),
                {"units": "R", "long_name": "z of the intruder's centre"},
            )
        force = (
            ("interval", "intruder", "component"),
            self.box_forces(),
            {
                "units": FORCE_UNITS,
                "long_name": "mean force on each intruder over one interval, "
                + ("components along the box's x and y axes" if self.dims == 2 else "")
                + ("components along the box's x, y and z axes" if self.dims == 3 else ""),
                "frame": "box",
            },
        )
        torque: tuple[Any, ...]
        if self.dims == 2:
            torque = (
                ("interval", "intruder"),
                self.box_torques(),
                {
                    "units": TORQUE_UNITS,
                    "long_name": "mean torque on each intruder about its centre over one "
                    "interval, positive counter-clockwise (NaN: not measured)",
                },
            )
        else:
            torque = (
                ("interval", "intruder", "component"),
                self.box_torques(),
                {
                    "units": TORQUE_UNITS,
                    "long_name": "mean torque on each intruder about its centre over one "
                    "interval, components along the box's axes (a sphere's: zero up to "
                    "round-off)",
                },
            )
        attrs: dict[str, Any] = {
            "force_convention": force_convention(self.n_intruders, config.dimensions)
        }
        axes = pair_axes(config) if self.n_intruders == 2 else None
        if axes is not None:
            attrs["pair_axis"] = axes[0]  # the unit vector A -> B that force_x is along
        return xr.Dataset({"force": force, "torque": torque}, coords=coords, attrs=attrs)

    def _intruder_forces(self, forces: np.ndarray, torques: np.ndarray) -> list[dict[str, Any]]:
        """The summary's ``intruder_forces``: per intruder, its mean force (box frame) and torque.

        The torque's mean and error rest on the intervals it was measured in
        (``torque_intervals``: fewer than ``intervals`` only in a run resumed
        from a checkpoint without it).
        """
        entries = []
        for i, spec in enumerate(self.context.config.intruders):
            fx, fx_err = mean_and_error(forces[:, i, 0])
            fy, fy_err = mean_and_error(forces[:, i, 1])
            if self.dims == 2:
                measured = torques[:, i][np.isfinite(torques[:, i])]
                torque, torque_err = mean_and_error(measured)
            else:  # a sphere's torque is zero up to round-off: not reported
                measured = torques[:, i, 0][np.isfinite(torques[:, i, 0])]
                torque = torque_err = None
            entries.append(
                {"index": i, "shape": spec.shape, "x": spec.x, "y": spec.y,
                 "fx": fx, "fx_err": fx_err, "fy": fy, "fy_err": fy_err,
                 "torque": torque, "torque_err": torque_err,
                 "torque_intervals": int(measured.size)}
            )  # fmt: skip
            if self.dims == 3:
                fz, fz_err = mean_and_error(forces[:, i, 2])
                entries[-1].update(z=spec.z, fz=fz, fz_err=fz_err)
        return entries

    def _pair_forces(self, forces: np.ndarray) -> dict[str, Any]:
        """The pair frame's keys; None unless two intruders and two or more intervals."""
        out: dict[str, Any] = dict.fromkeys(PAIR_KEYS)
        axes = pair_axes(self.context.config)
        if self.n_intruders != 2 or forces.shape[0] < 2 or axes is None:
            return out
        along, across = axes[0], axes[1]
        force_b_along = forces[:, 1, :] @ along
        out["force_x"], out["force_x_err"] = mean_and_error(force_b_along)
        out["force_y"], out["force_y_err"] = mean_and_error(forces[:, 1, :] @ across)
        out["force_x_gaussian_sd"] = gaussian_fit(forces[:, 1, :] @ along)[1]
        antisymmetric_along = 0.5 * (forces[:, 1, :] - forces[:, 0, :]) @ along
        out["force_antisymmetric"], out["force_antisymmetric_err"] = mean_and_error(
            antisymmetric_along
        )
        if self.dims == 3:
            out["force_z"], out["force_z_err"] = mean_and_error(forces[:, 1, :] @ axes[2])
        return out

    def summary(self) -> dict[str, Any]:
        """``intervals``, the units, the pair frame's keys, ``pair_axis``, per intruder."""
        forces = self.box_forces()
        axes = pair_axes(self.context.config) if self.n_intruders == 2 else None
        return {
            "intervals": int(forces.shape[0]),
            "force_units": FORCE_UNITS,
            "torque_units": TORQUE_UNITS,
            **self._pair_forces(forces),
            "pair_axis": None if axes is None else [float(v) for v in axes[0]],
            "intruder_forces": self._intruder_forces(forces, self.box_torques()),
        }
