"""A measured simulation run of one configuration: steps, observables, checkpoints, results.

Contract: :func:`run_simulation` takes a :class:`~drivengas.config.Config`
(and optionally observables of the user's own) and returns a
:class:`RunOutput` (an xarray Dataset and a JSON-ready summary); it is a pure
function of (config, seed): resumed from any of its checkpoints it gives the
same bits as uninterrupted.

Order of operations (all counts in collisions per particle, cpp = 2 x
disk-disk collisions / N)::

    build the simulation from the config, or load the checkpoint (whose
        config may differ in run.collisions_per_particle and
        run.checkpoint_minutes only; a checkpoint past the run's end is refused)
    prepare every observable (the built-in ones, then the user's), and give
        each its state from the checkpoint
    if the checkpoint is of a finished run with nothing to add and result.nc
        exists: return its results; nothing is compiled, run or written
    compile (or load from numba's cache) the engine, outside the timings
    for each step of run.sample_every cpp:          # equilibration, then measurement
        advance the engine by exactly round(sample_every N / 2) collisions
        step = the step's RunResult, index, phase and time
        for each observable in order, if due (its phase, every its steps):
            observable.sample(sim, step)            # sees the state after the
                                                    # step's last collision
        checkpoint: first at the end of equilibration or after
            first_checkpoint_seconds (30 s) of this invocation's stepping,
            whichever comes first, then every run.checkpoint_minutes of wall
            time, and on Ctrl-C
    write the final checkpoint, then the results: the summary from every
        observable's summary(), result.nc (atomically) from their to_dataset()

The observables of every run, in their order (:mod:`drivengas.md.observables`):
the peculiar temperature (every step, both phases), the intruder forces (the
impulse of each measured step, closed into a force every run.interval cpp),
the velocity histogram and a2, S(k), the local a2, the density and
temperature maps, and, with intruders, the profiles around them and the
gas's pair correlation (every run.structure_every measured steps), the
collision statistics (virial Z, collision frequency, T_coll, counts, energy
balance), and, with run.snapshot_every > 0, the trajectory writer (frames
to OUT/trajectory.gsd).  Why this order: nothing a sample does changes the simulation, so
the order is that of the result's variables; positions and velocities are
read once per step and shared.

The measurement of a step depends only on the steps before it, never on
where the run will end: the run length is the number of intervals,
run.collisions_per_particle // run.interval, and the number of steps
follows from it.  A checkpoint (of a finished run, too) therefore resumes
with a larger run.collisions_per_particle and gives the same bits as a run
made that long from the start; a smaller one is accepted while the
checkpoint has not passed the new end (the run stops there, as if made that
short), and refused once it has, since measured steps cannot be undone.

The temperature is that of the peculiar velocities (relative to the mean
velocity of the gas, which the independent kicks make random-walk), where
:meth:`Simulation.temperature` includes the drift.  Forces are averages over
each interval of simulated time, converted to T_MF / R with T_MF =
T_MF(phi_gas, alpha, Gamma) of the gas's own area fraction phi_gas = N pi R^2
/ (box area - intruder area).

Checkpoints are the versioned array format of :mod:`drivengas.md.checkpoint`;
a pickled checkpoint of an earlier drivengas (``checkpoint.pkl``) is read only
with ``trust_legacy_checkpoint`` and converted.
"""

from __future__ import annotations

import dataclasses
import math
import signal
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast, overload

import xarray as xr

from drivengas import geometry, io
from drivengas.analysis.velocity import peculiar_temperature
from drivengas.config import Config
from drivengas.md import checkpoint as ckpt
from drivengas.md.checkpoint import CHECKPOINT_NAME, LEGACY_CHECKPOINT_NAME, CheckpointError
from drivengas.md.observables import (
    Observable,
    Quantity,
    RunContext,
    Step,
    default_observables,
    state_point_summary,
)
from drivengas.theory import enskog

__all__ = [
    "CHECKPOINT_NAME",
    "FIRST_CHECKPOINT_SECONDS",
    "LEGACY_CHECKPOINT_NAME",
    "RESULT_NAME",
    "RESUMABLE_KEYS",
    "RUN_QUANTITIES",
    "CheckpointError",
    "Progress",
    "RunInterrupted",
    "RunOutput",
    "Unfinished",
    "build_simulation",
    "checkpoint_status",
    "peculiar_temperature",
    "noise_of",
    "phi_gas",
    "result_is_of_length",
    "result_length",
    "run_context",
    "run_simulation",
    "run_steps",
    "summary_is_of_length",
    "t_mf_of",
]

RESULT_NAME = "result.nc"
FIRST_CHECKPOINT_SECONDS = 30.0
"""Wall time [s] of stepping before an invocation's first checkpoint (or equilibration's end)."""
_clock = time.monotonic  # the checkpoints' wall clock (a fake one in tests)

RUN_QUANTITIES: tuple[Quantity, ...] = (
    Quantity("collisions", "1", "disk-disk collisions, equilibration included"),
    Quantity("collisions_per_particle", "1", "2 collisions / N, equilibration included"),
    Quantity("memory_bytes", "B", "estimated peak memory of the run's arrays"),
    Quantity("wall_seconds", "s", "wall time of the steps, all invocations"),
    Quantity("cpu_seconds", "s", "CPU time of the engine, all invocations"),
    Quantity("compile_seconds", "s", "compiling or loading the engine, this invocation"),
    Quantity("collisions_per_second", "1/s", "collisions per wall-clock second of the steps"),
)
"""The summary keys of the run loop itself (the observables declare theirs)."""


class RunInterrupted(RuntimeError):
    """The run was stopped (Ctrl-C) after writing a checkpoint; ``--resume`` continues it."""


@dataclass
class Progress:
    """What a progress display needs after each step."""

    phase: str
    step: int
    total_steps: int
    time: float
    collisions_per_particle: float
    collisions_per_second: float
    wall_seconds: float


@dataclass
class _RunState:
    """The run loop's counters and its observables (what a checkpoint holds besides the engine)."""

    context: RunContext
    observables: list[Observable]
    step: int = 0
    collisions: int = 0  # disk-disk, since the start, equilibration included
    cpu_seconds: float = 0.0
    wall_seconds: float = 0.0  # of the steps: compilation not included
    compile_seconds: float = 0.0  # compiling or loading the engine in the latest invocation

    def counters(self) -> dict[str, Any]:
        """The counters by :data:`~drivengas.md.checkpoint.RUN_COUNTERS` name."""
        return {name: getattr(self, name) for name in ckpt.RUN_COUNTERS}


@dataclass(frozen=True)
class RunOutput:
    """Results of :func:`run_simulation`."""

    dataset: xr.Dataset
    summary: dict[str, Any]
    unchanged: bool = False
    """True when a resumed run was finished and had nothing to add: nothing was run or written."""


@dataclass(frozen=True)
class Unfinished:
    """What :func:`run_simulation` returns when it stops at ``until_step`` before the end.

    The checkpoint in ``out_dir`` holds the state; resuming continues the run bit for bit.
    """

    step: int
    total_steps: int
    collisions: int
    wall_seconds: float
    cpu_seconds: float


def phi_gas(config: Config) -> float:
    """phi_gas of a configuration: :func:`drivengas.geometry.phi_gas` of its N, box, intruders."""
    box, shapes = config.geometry()
    return geometry.phi_gas(config.n_particles, box, shapes)


def noise_of(config: Config) -> float:
    """Gamma of the run: ``bath.noise``, or the one whose T_MF is ``system.temperature``.

    (T_MF of disks, or of spheres in three dimensions:
    :func:`drivengas.theory.enskog.for_dimensions`.)
    """
    if config.noise is not None:
        return config.noise
    if config.alpha == 1.0:
        return 0.0
    theory = enskog.for_dimensions(config.dimensions)
    return float(theory.noise_for_temperature(phi_gas(config), config.alpha, config.temperature))


def t_mf_of(config: Config) -> float:
    """T_MF [E] of the run (the initial temperature for an undriven or elastic gas)."""
    noise = noise_of(config)
    if noise == 0.0 or config.alpha == 1.0:
        return config.temperature
    theory = enskog.for_dimensions(config.dimensions)
    return float(theory.t_mf(phi_gas(config), config.alpha, noise))


def build_simulation(config: Config) -> Any:
    """The :class:`~drivengas.md.simulation.Simulation` of a configuration."""
    from drivengas.md.simulation import Simulation

    box, shapes = config.geometry()
    return Simulation(
        box,
        config.n_particles,
        alpha=config.alpha,
        alpha_wall=config.alpha_wall,
        temperature=config.temperature,
        noise=noise_of(config),
        dt=config.dt,
        intruders=shapes,
        seed=config.seed,
        remove_mean_kick=config.remove_mean_kick,
    )


def run_steps(config: Config) -> tuple[int, int, int, int]:
    """(collisions per step, equilibration steps, steps per interval, measured steps)."""
    per_step = max(1, round(config.sample_every * config.n_particles / 2))
    equilibration = round(config.equilibration / config.sample_every)
    per_interval = max(1, round(config.interval / config.sample_every))
    return per_step, equilibration, per_interval, config.intervals * per_interval


def run_context(config: Config) -> RunContext:
    """The :class:`~drivengas.md.observables.RunContext` of a run of ``config``."""
    _, n_equil, per_interval, _ = run_steps(config)
    return RunContext(
        config=config,
        t_mf=t_mf_of(config),
        noise=noise_of(config),
        phi_gas=phi_gas(config),
        equilibration_steps=n_equil,
        steps_per_interval=per_interval,
    )


def _prepared(config: Config, extra: Sequence[Observable]) -> _RunState:
    """The run state of a fresh run: the built-in observables and ``extra``, prepared."""
    observables = [*default_observables(), *extra]
    names: dict[str, Observable] = {}
    for obs in observables:
        if not isinstance(obs, Observable):
            raise TypeError(f"{obs!r} is not an Observable (drivengas.md.observables)")
        name = obs.name
        if not name or not name.replace("_", "a").isalnum():
            raise ValueError(
                f"observable {type(obs).__name__}.name = {name!r} must be a non-empty name "
                "of letters, digits and underscores"
            )
        if name in names:
            raise ValueError(
                f"two observables are named {name!r} ({type(names[name]).__name__} and "
                f"{type(obs).__name__}): names must be unique in a run"
            )
        names[name] = obs
    context = run_context(config)
    for obs in observables:
        obs.prepare(context)
    return _RunState(context, observables)


def _save_checkpoint(path: Path, config: Config, sim: Any, run: _RunState) -> None:
    checkpoint = ckpt.Checkpoint(
        config.to_toml(),
        sim.state.to_arrays(),
        run.counters(),
        {obs.name: obs.state() for obs in run.observables},
        dimensions=sim.state.dimensions,
    )
    ckpt.write_checkpoint(path, checkpoint)
    if path.name == CHECKPOINT_NAME:
        # a pickle of an earlier drivengas beside it is of this run (converted) or of
        # the run this one replaces: the new checkpoint supersedes it
        path.with_name(LEGACY_CHECKPOINT_NAME).unlink(missing_ok=True)


RESUMABLE_KEYS = ("run.collisions_per_particle", "run.checkpoint_minutes")
"""The keys in which a resumed run may differ from its checkpoint (module docstring)."""


def result_length(path: Path) -> float | None:
    """The ``run.collisions_per_particle`` of the run whose ``result.nc`` is ``path``.

    None if the result does not say (no readable ``config_toml`` attribute).
    """
    return _stored_length(io.read_attributes(path))


def _stored_length(attributes: dict[str, Any]) -> float | None:
    """:func:`result_length` from a result's attributes, already read."""
    import tomllib

    try:
        stored = tomllib.loads(str(attributes.get("config_toml", "")))
        return float(stored["run"]["collisions_per_particle"])
    except (tomllib.TOMLDecodeError, KeyError, TypeError, ValueError):
        return None


def result_is_of_length(path: Path, config: Config) -> bool:
    """Whether the ``result.nc`` at ``path`` is of a run as long as ``config``'s."""
    return summary_is_of_length(io.read_attributes(path), config)


def summary_is_of_length(attributes: dict[str, Any], config: Config) -> bool:
    """Whether a result, given by its attributes, is of a run as long as ``config``'s.

    As long: of as many steps (``run.collisions_per_particle`` of 60 and 65
    at an interval of 10 are the same run).  True if the result does not say
    (:func:`result_length`).
    """
    length = _stored_length(attributes)
    if length is None:
        return True
    _, n_equil, _, n_measure = run_steps(config)
    _, m_equil, _, m_measure = run_steps(
        dataclasses.replace(config, collisions_per_particle=length)
    )
    return n_equil + n_measure == m_equil + m_measure


def _flat_config(config: Config) -> dict[str, Any]:
    """``section.key`` -> value of every key :meth:`Config.to_dict` writes (``intruders`` whole)."""
    flat: dict[str, Any] = {}
    for section, content in config.to_dict().items():
        if isinstance(content, dict):
            flat.update({f"{section}.{name}": value for name, value in content.items()})
        else:
            flat[section] = content
    return flat


def _differences(stored_toml: str, config: Config) -> tuple[Config | None, list[str]]:
    """The checkpoint's config and the keys, other than :data:`RESUMABLE_KEYS`, where it differs.

    The comparison is of values, not of the TOML text, so that a checkpoint of
    an older drivengas (which may write the same config differently) resumes.
    """
    import tomllib

    from drivengas.config import ConfigError, config_from_mapping

    if stored_toml == config.to_toml():
        return config, []
    try:
        stored = config_from_mapping(tomllib.loads(stored_toml))
    except (ConfigError, tomllib.TOMLDecodeError):
        return None, ["the checkpoint's configuration, which this drivengas cannot read"]
    old, new = _flat_config(stored), _flat_config(config)
    missing = object()
    differing = []
    for name in sorted(old.keys() | new.keys()):
        if name in RESUMABLE_KEYS or old.get(name, missing) == new.get(name, missing):
            continue
        if name == "intruders" or name not in old or name not in new:
            differing.append(name)
        else:
            differing.append(f"{name} ({old[name]!r} in the checkpoint, {new[name]!r} now)")
    return stored, differing


def _legacy_refusal(path: Path) -> CheckpointError:
    return CheckpointError(
        f"{path.parent} holds {LEGACY_CHECKPOINT_NAME}, a checkpoint of an earlier drivengas: "
        "a pickle, and loading a pickle can execute code; if you made it yourself, pass "
        f"--trust-legacy-checkpoint (trust_legacy_checkpoint=True) to convert it to "
        f"{CHECKPOINT_NAME} and continue, or start afresh with --overwrite"
    )


def _read_checkpoint(
    path: Path, config: Config, trust_legacy: bool = False
) -> tuple[ckpt.Checkpoint, Config]:
    """The checkpoint at ``path`` (or the legacy pickle beside it) and its config.

    Raises
    ------
    ValueError
        If there is none; :class:`CheckpointError` if it is unreadable (or a
        legacy pickle that is not trusted); ValueError if its configuration
        differs from ``config`` in other keys than :data:`RESUMABLE_KEYS`
        (the message names them).
    """
    legacy = path.with_name(LEGACY_CHECKPOINT_NAME)
    if path.exists():
        checkpoint = ckpt.read_checkpoint(path)
    elif legacy.exists():
        if not trust_legacy:
            raise _legacy_refusal(legacy)
        checkpoint = ckpt.convert_legacy(ckpt.read_legacy_checkpoint(legacy), config)
        path = legacy
    else:
        raise ValueError(f"--resume: no checkpoint at {path}")
    if checkpoint.dimensions != config.dimensions:
        raise ValueError(
            f"{path} is the checkpoint of a run of system.dimensions = {checkpoint.dimensions}, "
            f"the configuration has system.dimensions = {config.dimensions}: a run keeps its "
            "dimension; resume with the configuration it was started with, or use another --out"
        )
    stored, differing = _differences(checkpoint.config_toml, config)
    if differing:
        raise ValueError(
            f"{path} was written by a different configuration: {'; '.join(differing)} "
            f"{'differs' if len(differing) == 1 else 'differ'}; resume with the same CONFIG "
            f"and --set options (only {' and '.join(RESUMABLE_KEYS)} may change), "
            "or use another --out"
        )
    assert stored is not None
    _check_not_past_end(path, config, checkpoint)
    return checkpoint, stored


def _check_not_past_end(path: Path, config: Config, checkpoint: ckpt.Checkpoint) -> int:
    """Raise ValueError if the checkpoint is past the run's last step; return that step."""
    _, n_equil, _, n_measure = run_steps(config)
    total = n_equil + n_measure
    step = int(checkpoint.run["step"])
    if step > total:
        measured = checkpoint.observables.get("collisions", {}).get("measured_collisions", 0)
        done = 2.0 * int(measured) / config.n_particles
        raise ValueError(
            f"run.collisions_per_particle = {config.collisions_per_particle:g} ends the "
            f"run at step {total}, but {path} is at step {step} with {done:.6g} "
            "collisions per particle measured: a run cannot be shortened past its "
            "checkpoint; resume with a run.collisions_per_particle that ends at or "
            "after it, or start afresh with --overwrite"
        )
    return total


def _restore(
    path: Path, checkpoint: ckpt.Checkpoint, config: Config, extra: Sequence[Observable]
) -> tuple[Any, _RunState]:
    """The simulation and the run state of a checkpoint already read and checked."""
    from drivengas.md.simulation import Simulation
    from drivengas.md.state import State

    ckpt.check_engine_shapes(path, checkpoint.engine, config)
    try:
        state = State.from_arrays(checkpoint.engine)
    except (KeyError, ValueError, TypeError) as err:
        raise CheckpointError(f"{path}: the engine's state does not fit ({err})") from None
    run = _prepared(config, extra)
    for obs in run.observables:
        saved = checkpoint.observables.get(obs.name)
        if saved is None and getattr(obs, "history_optional", False):
            continue  # prepared and empty: it measures the resumed part of the run
        if saved is None:
            raise CheckpointError(
                f"{path} holds no state of the observable {obs.name!r} "
                f"({type(obs).__name__}): the run was started without it; resume with the "
                "observables it was started with"
            )
        try:
            obs.from_state(saved)
        except (KeyError, ValueError, TypeError) as err:
            raise CheckpointError(
                f"{path}: the state of the observable {obs.name!r} does not fit the run "
                f"({type(err).__name__}: {err})"
            ) from None
    for name in ckpt.RUN_COUNTERS:
        setattr(run, name, type(getattr(run, name))(checkpoint.run[name]))
    return Simulation.from_state(state), run


def checkpoint_status(
    config: Config, out_dir: Path, trust_legacy_checkpoint: bool = False
) -> tuple[int, int]:
    """(steps done, steps of ``config``'s run) of the checkpoint in ``out_dir``.

    Checks, without running anything, what resuming ``config`` from it would
    check (a legacy pickle only with ``trust_legacy_checkpoint``), the
    built-in observables' states included.

    Raises
    ------
    ValueError
        If there is no checkpoint, it cannot be read
        (:class:`~drivengas.md.checkpoint.CheckpointError`), it is of another
        configuration (other than in :data:`RESUMABLE_KEYS`), or past the
        end of ``config``'s run.
    """
    path = Path(out_dir) / CHECKPOINT_NAME
    checkpoint, _ = _read_checkpoint(path, config, trust_legacy_checkpoint)
    total = _check_not_past_end(path, config, checkpoint)
    _restore(path, checkpoint, config, ())  # the engine's and the observables' arrays fit
    return int(checkpoint.run["step"]), total


@overload
def run_simulation(
    config: Config,
    out_dir: Path | None = None,
    resume: bool = False,
    progress: Callable[[Progress], None] | None = None,
    checkpoint_seconds: float | None = None,
    until_step: None = None,
    first_checkpoint_seconds: float = FIRST_CHECKPOINT_SECONDS,
    observables: Sequence[Observable] = (),
    trust_legacy_checkpoint: bool = False,
) -> RunOutput: ...


@overload
def run_simulation(
    config: Config,
    out_dir: Path | None = None,
    resume: bool = False,
    progress: Callable[[Progress], None] | None = None,
    checkpoint_seconds: float | None = None,
    until_step: int | None = None,
    first_checkpoint_seconds: float = FIRST_CHECKPOINT_SECONDS,
    observables: Sequence[Observable] = (),
    trust_legacy_checkpoint: bool = False,
) -> RunOutput | Unfinished: ...


def run_simulation(
    config: Config,
    out_dir: Path | None = None,
    resume: bool = False,
    progress: Callable[[Progress], None] | None = None,
    checkpoint_seconds: float | None = None,
    until_step: int | None = None,
    first_checkpoint_seconds: float = FIRST_CHECKPOINT_SECONDS,
    observables: Sequence[Observable] = (),
    trust_legacy_checkpoint: bool = False,
) -> RunOutput | Unfinished:
    """Run ``config`` to the end, measuring as the module docstring says.

    Parameters
    ----------
    config : Config
        The validated configuration.
    out_dir : Path, optional
        Where the checkpoint and ``result.nc`` go; without it nothing is written.
    resume : bool
        Continue from ``out_dir/checkpoint.npz``.  Its configuration must be
        ``config`` but for :data:`RESUMABLE_KEYS`: a longer
        ``run.collisions_per_particle`` extends the run (a finished one too),
        a shorter one ends it early unless the checkpoint is already past
        the new end.  A finished run with nothing to add returns its results
        with ``unchanged`` set, and nothing is run or written.
    progress : callable, optional
        Called with a :class:`Progress` after every step.
    checkpoint_seconds : float, optional
        Wall time between checkpoints [s] (default ``run.checkpoint_minutes``).
    until_step : int, optional
        Stop once the run has done this many steps (equilibration and
        measurement together, ``run.sample_every`` collisions per particle
        each): write the checkpoint (``out_dir`` required) and return
        :class:`Unfinished` instead of the results.  A run already at or past
        it returns at once; at or past the last step the run finishes as
        usual.  Stopping and resuming do not change a bit of the results.
    first_checkpoint_seconds : float, default :data:`FIRST_CHECKPOINT_SECONDS`
        Wall time of stepping after which this invocation writes its first
        checkpoint [s], unless the end of equilibration comes first (or
        ``checkpoint_seconds`` is shorter); later ones follow every
        ``checkpoint_seconds``.
    observables : sequence of Observable
        Observables of the user's own, measured after the built-in ones
        (:mod:`drivengas.md.observables`).  Their variables go into the
        Dataset (and ``result.nc``) and their summary keys into the summary,
        under the names they give (a name that another observable already
        uses is an error); their states go into the checkpoints, so a
        resumed run must be given the same observables.
    trust_legacy_checkpoint : bool
        With ``resume``: when ``out_dir`` holds only the pickled
        ``checkpoint.pkl`` of an earlier drivengas, unpickle it (which can
        execute code: only for a file you made) and continue from it; the
        next checkpoint replaces it with ``checkpoint.npz``.  Without it
        such a file is refused.

    Raises
    ------
    RunInterrupted
        On Ctrl-C, after the checkpoint is written.
    ValueError
        If the checkpoint is missing, unreadable
        (:class:`~drivengas.md.checkpoint.CheckpointError`: the directory is
        left as it was), of another configuration, or past the end of a
        shortened run; if two observables share a name or a result name.

    Examples
    --------
    An observable of one's own: the mean x velocity of the gas per measured
    step (its drift), in the summary as ``drift_x`` with its error::

        import numpy as np
        from drivengas.analysis.statistics import block_average
        from drivengas.config import load_config
        from drivengas.md.observables import Observable, Quantity
        from drivengas.md.runner import run_simulation

        class Drift(Observable):
            name = "drift"
            quantities = (Quantity("drift_x", "sqrt(E/m)", "mean v_x of the gas", error=True),)

            def prepare(self, context):
                self.context, self.values = context, []

            def sample(self, sim, step):
                self.values.append(float(step.velocities[:, 0].mean()))

            def state(self):
                return {"values": np.array(self.values)}

            def from_state(self, state):
                self.values = state["values"].tolist()
                return self

            def summary(self):
                stats = block_average(self.values)
                return {"drift_x": stats.mean, "drift_x_err": stats.error}

        output = run_simulation(load_config(), observables=[Drift()])
        print(output.summary["drift_x"], output.summary["drift_x_err"])
    """
    checkpoint = None if out_dir is None else Path(out_dir) / CHECKPOINT_NAME
    if until_step is not None and checkpoint is None:
        raise ValueError("until_step needs out_dir: the checkpoint is where the run goes on")
    extra = list(observables)
    if config.snapshot_every > 0:
        if out_dir is None:
            raise ValueError(
                "run.snapshot_every > 0 needs out_dir: the frames go to OUT/trajectory.gsd"
            )
        from drivengas.trajectory import TrajectoryWriter

        # an Observable by registration (trajectory.py), which mypy does not follow
        extra.append(cast(Observable, TrajectoryWriter.for_config(config, Path(out_dir))))
    per_step, n_equil, _, n_measure = run_steps(config)
    total = n_equil + n_measure
    if resume:
        if checkpoint is None:
            raise ValueError("--resume: no checkpoint without an output directory")
        saved, stored = _read_checkpoint(checkpoint, config, trust_legacy_checkpoint)
        result = checkpoint.with_name(RESULT_NAME)
        if saved.run["step"] == total and result.exists() and result_is_of_length(result, config):
            # A finished run, and the results on disk are those of this length (not of
            # the shorter run it extends, if it was stopped between its last checkpoint
            # and its results).
            _, finished = _restore(checkpoint, saved, stored, extra)
            return dataclasses.replace(_results(stored, finished), unchanged=True)
        sim, run = _restore(checkpoint, saved, config, extra)
        if not checkpoint.exists():
            _save_checkpoint(checkpoint, config, sim, run)  # the legacy pickle, converted
    else:
        run = _prepared(config, extra)
        sim = build_simulation(config)
    if checkpoint_seconds is None:
        checkpoint_seconds = 60.0 * config.checkpoint_minutes
    # the one-time compilation (or cache load) of the engine, outside the timings;
    # the summary reports this invocation's, the one a user waited for
    run.compile_seconds = sim.compile()
    stop = {"requested": False}

    def request_stop(signum: int, frame: Any) -> None:
        stop["requested"] = True

    # Ctrl-C checkpoints; signal handlers exist only in the main thread (not in a
    # Dask worker's task thread, where the run is stopped by its chunk's end instead).
    in_main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGINT, request_stop) if in_main else None
    stop_step = total if until_step is None else min(total, until_step)
    # A run killed early keeps its work: the first checkpoint comes soon (or at
    # the end of equilibration), the later ones every checkpoint_seconds.
    next_checkpoint = _clock() + min(first_checkpoint_seconds, checkpoint_seconds)
    written = False
    wall_start, wall_before = time.perf_counter(), run.wall_seconds
    try:
        while run.step < stop_step:
            measuring = run.step >= n_equil
            try:
                result = sim.run(collisions=per_step)
            except RuntimeError:
                # Inelastic collapse or an engine failure: keep the state for inspection.
                if checkpoint is not None:
                    failed = checkpoint.with_name("failed-" + CHECKPOINT_NAME)
                    _save_checkpoint(failed, config, sim, run)
                raise
            run.collisions += result.collisions
            run.cpu_seconds += result.cpu_seconds
            run.step += 1
            _measure_step(run, sim, Step(sim, run.step, measuring, result))
            run.wall_seconds = wall_before + time.perf_counter() - wall_start
            if progress is not None:
                progress(
                    Progress(
                        "measuring" if measuring else "equilibrating",
                        run.step,
                        total,
                        sim.time,
                        2.0 * run.collisions / config.n_particles,
                        run.collisions / max(run.wall_seconds, 1e-9),
                        run.wall_seconds,
                    )
                )
            due = _clock() >= next_checkpoint or (not written and run.step == n_equil)
            if checkpoint is not None and (due or stop["requested"]):
                _save_checkpoint(checkpoint, config, sim, run)
                written = True
                next_checkpoint = _clock() + checkpoint_seconds
            if stop["requested"]:
                raise RunInterrupted(
                    f"stopped at step {run.step} of {total}; checkpoint: {checkpoint}"
                    if checkpoint is not None
                    else f"stopped at step {run.step} of {total} (no --out: nothing saved)"
                )
    finally:
        if in_main:
            signal.signal(signal.SIGINT, previous)
    if checkpoint is not None:
        # before the results: a run whose results cannot be built resumes from its end
        _save_checkpoint(checkpoint, config, sim, run)
    for obs in run.observables:  # a writer's file (the trajectory) is complete from here
        close = getattr(obs, "close", None)
        if callable(close):
            close()
    if run.step < total:
        return Unfinished(run.step, total, run.collisions, run.wall_seconds, run.cpu_seconds)
    output = _results(config, run)
    if out_dir is not None:
        io.write_dataset(output.dataset, Path(out_dir) / RESULT_NAME, config=config.to_dict())
    return output


def _measure_step(run: _RunState, sim: Any, step: Step) -> None:
    """Let every observable that is due sample the state after ``step``, in order."""
    for obs in run.observables:
        if obs.due(step):
            obs.sample(sim, step)


def _run_summary(config: Config, run: _RunState) -> dict[str, Any]:
    """The run loop's own summary keys (:data:`RUN_QUANTITIES`)."""
    from drivengas.md.memory import estimate_memory_bytes

    n = config.n_particles
    return {
        "collisions": run.collisions,
        "collisions_per_particle": 2.0 * run.collisions / n,
        "memory_bytes": int(estimate_memory_bytes(config)),
        "wall_seconds": run.wall_seconds,
        "cpu_seconds": run.cpu_seconds,
        "compile_seconds": run.compile_seconds,
        "collisions_per_second": run.collisions / run.wall_seconds
        if run.wall_seconds > 0
        else math.nan,
    }


def _merge(parts: Sequence[tuple[str, xr.Dataset]]) -> tuple[dict, dict, dict]:
    """Data variables, coordinates and attributes of the observables' datasets, checked.

    A coordinate may be shared (when identical); a data variable or attribute
    name belongs to one observable.
    """
    data: dict[str, xr.Variable] = {}
    coords: dict[str, xr.Variable] = {}
    attrs: dict[str, Any] = {}
    owner: dict[str, str] = {}

    def claim(name: str, by: str, what: str) -> None:
        if name in owner:
            raise ValueError(
                f"observable {by!r} returns the {what} {name!r}, which observable "
                f"{owner[name]!r} returns too: rename one"
            )
        owner[name] = by

    for by, ds in parts:
        for name, variable in ds.coords.variables.items():
            name = str(name)
            if name in coords:
                if not coords[name].identical(variable):
                    raise ValueError(
                        f"observable {by!r} returns the coordinate {name!r}, which observable "
                        f"{owner[name]!r} returns with other values"
                    )
                continue
            claim(name, by, "coordinate")
            coords[name] = variable
        for name, variable in ds.data_vars.variables.items():
            claim(str(name), by, "variable")
            data[str(name)] = variable
        for name, value in ds.attrs.items():
            claim(f"attribute {name}", by, "attribute")
            attrs[name] = value
    return data, coords, attrs


def _results(config: Config, run: _RunState) -> RunOutput:
    """The Dataset and the summary of ``run``: built from its observables."""
    summary = state_point_summary(run.context)
    owner = dict.fromkeys(summary, "the state point")
    for obs in run.observables:
        part = obs.summary()
        for key in part:
            if key in owner:
                raise ValueError(
                    f"observable {obs.name!r} returns the summary key {key!r}, which "
                    f"{owner[key]} returns too: rename one (the run's checkpoint is "
                    "written: resume with the observable renamed)"
                )
            owner[key] = f"observable {obs.name!r}"
        summary.update(part)
    for key, value in _run_summary(config, run).items():
        if key in owner:
            raise ValueError(f"{owner[key]} returns the summary key {key!r} of the run loop")
        summary[key] = value
    data, coords, observable_attrs = _merge(
        [(obs.name, obs.to_dataset()) for obs in run.observables]
    )
    attrs = {
        **{k: v for k, v in summary.items() if isinstance(v, int | float | str) and v is not None},
        "config_toml": config.to_toml(),
    }
    for name, value in observable_attrs.items():
        if name in attrs:
            raise ValueError(f"an observable's dataset attribute {name!r} is a summary key")
        attrs[name] = value
    return RunOutput(xr.Dataset(data, coords=coords, attrs=attrs), summary)
