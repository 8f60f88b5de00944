"""The observable protocol, the step an observable samples, and the run's context.

Contract: an :class:`Observable` is prepared once with the run's
:class:`RunContext`, samples the simulation after the steps it is due at
(:meth:`Observable.due`), saves and restores its accumulated sums as plain
arrays and numbers (:meth:`Observable.state`, :meth:`Observable.from_state`),
and turns them into result variables with units (:meth:`Observable.to_dataset`)
and scalar results with errors (:meth:`Observable.summary`).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
import xarray as xr

from drivengas.analysis.velocity import peculiar_temperature
from drivengas.config import Config
from drivengas.geometry import label

if TYPE_CHECKING:
    from drivengas.md.simulation import RunResult, Simulation

PHASES = ("measurement", "all")
"""When an observable samples: after measured steps only, or after every step."""

ENERGY_UNIT = "E, the energy unit set by system.temperature"
"""What ``E`` means wherever a result is in it (time in R sqrt(m/E), S(k), T_MF)."""

StateValue = np.ndarray | int | float | str | bool
"""What an observable's :meth:`~Observable.state` maps its names to."""


@dataclass(frozen=True)
class Quantity:
    """A scalar result of the summary: its key, units and meaning.

    Attributes
    ----------
    name : str
        The summary key (and the ``result.nc`` attribute).
    units : str
        Its units ("1": a pure number).
    long_name : str
        What it is, in a few words.
    error : bool
        Whether the summary carries its standard error as ``name_err``.
    merge : bool
        Whether ``drivengas sweep`` merges it over a state point's replicas
        into ``sweep.nc`` (:data:`drivengas.sweep.OBSERVABLES`); needs
        ``error``.
    """

    name: str
    units: str
    long_name: str
    error: bool = False
    merge: bool = False

    def __post_init__(self) -> None:
        if self.merge and not self.error:
            raise ValueError(f"quantity {self.name!r}: merge needs error (name_err)")


@dataclass(frozen=True)
class RunContext:
    """What every observable of a run may need to know, fixed for the whole run.

    Attributes
    ----------
    config : Config
        The run's configuration.
    t_mf : float
        T_MF [E], the temperature unit of the results.
    noise : float
        Gamma of the bath [m^(1/2) E^(3/2) / R] (0: undriven).
    phi_gas : float
        Area fraction of the gas in the free area, N pi R^2 / (box area -
        intruder area).
    equilibration_steps : int
        Steps before the measurement starts.
    steps_per_interval : int
        Measured steps per force interval.
    """

    config: Config
    t_mf: float
    noise: float
    phi_gas: float
    equilibration_steps: int
    steps_per_interval: int

    @property
    def n_particles(self) -> int:
        """Number of gas disks N."""
        return self.config.n_particles

    def energy_note(self) -> str:
        """The meaning of E and the run's T_MF in it, for a ``long_name``."""
        return f"{ENERGY_UNIT}; T_MF = {self.t_mf:.6g} E"

    def with_energy_unit(self, attrs: Mapping[str, Any]) -> dict[str, Any]:
        """``attrs`` with :meth:`energy_note` added to its long_name when its units use E."""
        if "E" not in str(attrs.get("units", "")):  # no other unit symbol has a capital E
            return dict(attrs)
        name = attrs.get("long_name")
        note = self.energy_note()
        return {**attrs, "long_name": f"{name}; {note}" if name else note}


class Step:
    """One step of the run as the observables see it: after its last collision.

    Positions, velocities and the peculiar temperature are read from the
    simulation once, on first use, and shared by every observable of the
    step; nothing may modify them.

    Parameters
    ----------
    sim : Simulation
        The simulation, after the step.
    index : int
        Steps done, this one included (1 after the first step).
    measuring : bool
        Whether the step belongs to the measurement (else to equilibration).
    result : RunResult
        What the engine did during the step (collisions, duration [R
        sqrt(m/E)], impulse on the intruders, virial, energies).
    """

    def __init__(self, sim: Simulation, index: int, measuring: bool, result: RunResult) -> None:
        self._sim = sim
        self.index = index
        self.measuring = measuring
        self.result = result
        self.time = float(sim.time)
        """Simulated time at the end of the step [R sqrt(m/E)]."""

    @cached_property
    def velocities(self) -> np.ndarray:
        """(N, D) velocities [sqrt(E/m)], particles in their original order (D = 2 or 3)."""
        return self._sim.velocities()

    @cached_property
    def positions(self) -> np.ndarray:
        """(N, D) positions [R], wrapped into the box (D = 2 or 3)."""
        return self._sim.positions()

    @cached_property
    def peculiar_temperature(self) -> float:
        """Kinetic temperature of the velocities relative to their mean [E].

        The independent kicks random-walk the gas's total momentum (fixed
        intruders absorb it only in part), and a drifting gas is not hotter;
        :meth:`Simulation.temperature` includes the drift.
        """
        return peculiar_temperature(self.velocities)


class Observable(ABC):
    """One measured quantity of a run: what it samples, keeps, saves and reports.

    Subclasses set :attr:`name` (unique in a run; it namespaces the
    checkpoint's arrays) and :attr:`quantities`, and implement
    :meth:`sample`, :meth:`state` and :meth:`from_state`; :meth:`to_dataset`
    and :meth:`summary` default to nothing.  :meth:`prepare` is called once
    per run before anything else (also when the run resumes), then
    :meth:`from_state` if it resumes.
    """

    name: ClassVar[str] = ""
    """Unique name of the observable in a run (letters, digits, underscores)."""
    quantities: ClassVar[tuple[Quantity, ...]] = ()
    """The summary keys it returns, with units (the one declaration of them)."""
    every: int = 1
    """Sampling period [steps]: samples after steps whose index is a multiple (0: never)."""
    phase: str = "measurement"
    """``"measurement"``: after measured steps only; ``"all"``: equilibration too."""
    values_per_step: ClassVar[int] = 0
    """Numbers it keeps per step it samples at ``every`` = 1, for the memory estimate.

    :func:`drivengas.md.memory.estimate_memory_bytes` counts these of the
    built-in observables over the steps of their ``phase``; what an
    observable keeps otherwise (per interval, per structure sample) is
    counted there by name.
    """
    history_optional: ClassVar[bool] = False
    """Whether a run may resume from a checkpoint that lacks this observable's state.

    True for observables added to every run after checkpoints were first
    written (a checkpoint of an earlier drivengas has no state of them): the
    resumed run starts them empty, so they cover the resumed part only.  False
    (the default): such a checkpoint is refused.
    """

    def prepare(self, context: RunContext) -> None:
        """Allocate for the run of ``context`` (the default keeps it as ``self.context``)."""
        self.context = context

    def due(self, step: Step) -> bool:
        """Whether the observable samples after ``step``."""
        if self.every <= 0 or not (self.phase == "all" or step.measuring):
            return False
        return step.index % self.every == 0

    @abstractmethod
    def sample(self, sim: Simulation, step: Step) -> None:
        """Add the state after ``step``; must not change the simulation."""

    @abstractmethod
    def state(self) -> dict[str, StateValue]:
        """Everything accumulated so far, as numpy arrays and plain numbers (checkpoints)."""

    @abstractmethod
    def from_state(self, state: Mapping[str, Any]) -> Observable:
        """Take over ``state`` (as :meth:`state` returned it); returns self.

        Raises ValueError when an array does not fit the run (wrong shape).
        """

    def to_dataset(self) -> xr.Dataset:
        """Result variables and their coordinates, each with ``units`` and ``long_name``."""
        return xr.Dataset()

    def summary(self) -> dict[str, Any]:
        """Scalar results (:attr:`quantities`), each with ``name_err`` where it has an error."""
        return {}


def intruder_coordinate(n_intruders: int) -> tuple[str, list[str], dict[str, str]]:
    """The ``intruder`` coordinate (labels A, B, ...), the same in every observable that has it."""
    return (
        "intruder",
        [label(i) for i in range(n_intruders)],
        {"long_name": "intruder label (A, B, ...), in the order of the configuration"},
    )


def component_coordinate(dimensions: int) -> tuple[str, list[str], dict[str, str]]:
    """The ``component`` coordinate (x, y and in 3D z), the same in every observable that has it."""
    return (
        "component",
        ["x", "y", "z"][:dimensions],
        {"long_name": "Cartesian component along the box's axes"},
    )


def as_list(value: Any, name: str, owner: str, dtype: type = float) -> list[Any]:
    """A 1-D state array back as the list it was saved from (checked)."""
    array: np.ndarray = np.asarray(value, dtype=dtype)
    if array.ndim != 1:
        raise ValueError(f"{owner}.{name} has shape {array.shape}, not a 1-D series")
    return array.tolist()


def as_array(value: Any, name: str, owner: str, shape: tuple[int | None, ...]) -> np.ndarray:
    """A float64 copy of a state array of the expected ``shape`` (None: any length)."""
    array = np.array(value, dtype=float)
    fits = array.ndim == len(shape) and all(
        want is None or have == want for have, want in zip(array.shape, shape, strict=False)
    )
    if not fits:
        expected = "(" + ", ".join("n" if s is None else str(s) for s in shape)
        expected += ",)" if len(shape) == 1 else ")"
        raise ValueError(f"{owner}.{name} has shape {array.shape}, expected {expected}")
    return array
