"""What a run measures: one class per observable behind one small protocol.

Contract: an observable is an :class:`Observable`; the run loop
(:func:`drivengas.md.runner.run_simulation`) prepares every observable with
the run's :class:`RunContext`, calls ``sample(sim, step)`` after each step
it is due at, saves ``state()`` in every checkpoint, and builds ``result.nc``
from the ``to_dataset()`` and the summary from the ``summary()`` of all of
them.

The protocol (learned from HOOMD's operations and MDAnalysis's ``AnalysisBase``)::

    name        class attribute: unique in a run, namespaces its checkpoint arrays
    quantities  class attribute: the summary keys with units (Quantity)
    every       sampling period [steps]: due after steps whose index is a
                multiple of it (0: never)
    phase       "measurement" (after measured steps) or "all" (equilibration too)
    values_per_step   class attribute: numbers kept per sampled step (memory estimate)
    history_optional  class attribute: a checkpoint without its state may resume
    prepare(context)     allocate; called once per invocation, before from_state
    sample(sim, step)    add the state after the step (a Step: its RunResult, index,
                         phase, time; positions, velocities and the peculiar
                         temperature read once and shared); never change sim
    state() -> dict      everything accumulated, as numpy arrays and plain numbers
    from_state(state)    take that over (a resumed run); ValueError on a bad shape
    to_dataset()         xr.Dataset: variables with ``units`` and ``long_name``
    summary() -> dict    scalar results, errors as ``name_err``

The observables of every run, in the order they sample (:func:`default_observables`):

- :class:`PeculiarTemperature` (``temperature``): T in time, T_s with its error;
- :class:`IntruderForces` (``forces``): per interval and intruder, box frame
  and pair frame, and the torque;
- :class:`SurfacePressure` (``surface_pressure``): the pressure on each
  intruder's surface against the contact angle (runs with intruders);
- :class:`VelocityDistribution` (``velocity``): the velocity histogram and a2;
- :class:`StructureFactors` (``structure``): S(k);
- :class:`LocalSonine` (``local_a2``): a2 about each cell's own mean;
- :class:`DensityTemperatureMaps` (``maps``): n(r) and T(r);
- :class:`IntruderProfiles` (``profiles``): n and T against the distance from
  each intruder's surface and along a pair's axis (runs with intruders);
- :class:`PairCorrelation` (``pair_correlation``): g(r) and its contact value
  (runs with intruders);
- :class:`CollisionStatistics` (``collisions``): Z, the collision frequency,
  T_coll, the counts and the energy balance.

Adding one: subclass :class:`Observable` (``name``, ``quantities``,
``sample``, ``state``, ``from_state``, and ``to_dataset`` and/or
``summary``), then pass an instance: ``run_simulation(config,
observables=[MyObservable()])`` (docs: *How to add an observable*).
"""

from __future__ import annotations

from drivengas.md.observables.base import (
    ENERGY_UNIT,
    PHASES,
    Observable,
    Quantity,
    RunContext,
    Step,
    component_coordinate,
    intruder_coordinate,
)
from drivengas.md.observables.collisions import CollisionStatistics
from drivengas.md.observables.forces import IntruderForces, pair_axes
from drivengas.md.observables.local_a2 import LocalSonine
from drivengas.md.observables.pair_correlation import PairCorrelation
from drivengas.md.observables.profiles import IntruderProfiles
from drivengas.md.observables.state_point import STATE_POINT_QUANTITIES, state_point_summary
from drivengas.md.observables.structure import DensityTemperatureMaps, StructureFactors
from drivengas.md.observables.surface import SurfacePressure
from drivengas.md.observables.temperature import PeculiarTemperature
from drivengas.md.observables.velocity import VelocityDistribution

__all__ = [
    "ENERGY_UNIT",
    "PHASES",
    "STATE_POINT_QUANTITIES",
    "CollisionStatistics",
    "DensityTemperatureMaps",
    "IntruderForces",
    "IntruderProfiles",
    "LocalSonine",
    "Observable",
    "PairCorrelation",
    "PeculiarTemperature",
    "Quantity",
    "RunContext",
    "Step",
    "StructureFactors",
    "SurfacePressure",
    "VelocityDistribution",
    "default_observables",
    "component_coordinate",
    "describe",
    "intruder_coordinate",
    "merged_quantities",
    "pair_axes",
    "state_point_summary",
]

BUILTIN: tuple[type[Observable], ...] = (
    PeculiarTemperature,
    IntruderForces,
    SurfacePressure,
    VelocityDistribution,
    StructureFactors,
    LocalSonine,
    DensityTemperatureMaps,
    IntruderProfiles,
    PairCorrelation,
    CollisionStatistics,
)
"""The classes of :func:`default_observables`."""


def default_observables() -> list[Observable]:
    """Fresh instances of the observables every run measures, in sampling order."""
    temperature = PeculiarTemperature()
    return [
        temperature,
        IntruderForces(),
        SurfacePressure(),
        VelocityDistribution(),
        StructureFactors(),
        LocalSonine(),
        DensityTemperatureMaps(),
        IntruderProfiles(),
        PairCorrelation(),
        CollisionStatistics(temperature),
    ]


def merged_quantities() -> tuple[str, ...]:
    """The summary keys ``drivengas sweep`` merges over replicas: those declared with ``merge``.

    In the order of :data:`BUILTIN` and of each observable's ``quantities``.
    """
    return tuple(q.name for cls in BUILTIN for q in cls.quantities if q.merge)


def describe(*names: str) -> dict[str, tuple[str, str]]:
    """(units, long_name) of summary keys, from the observables' declarations.

    Parameters
    ----------
    *names : str
        Summary keys declared by a built-in observable's ``quantities`` or
        by :data:`STATE_POINT_QUANTITIES`.

    Returns
    -------
    dict of str to (str, str)
        In the order given.
    """
    declared = {q.name: q for q in STATE_POINT_QUANTITIES}
    for cls in BUILTIN:
        declared.update({q.name: q for q in cls.quantities})
    missing = [name for name in names if name not in declared]
    if missing:
        raise KeyError(f"no observable declares {', '.join(missing)}")
    return {name: (declared[name].units, declared[name].long_name) for name in names}
