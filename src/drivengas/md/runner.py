"""A measured simulation run of one configuration: steps, samples, checkpoints, results.

Contract: :func:`run_simulation` takes a :class:`~drivengas.config.Config`
and returns a :class:`RunOutput` (an xarray Dataset and a JSON-ready
summary); it is a pure function of (config, seed): resumed from any of its
checkpoints it gives the same bits as uninterrupted.

Order of operations (all counts in collisions per particle, cpp = 2 x
disk-disk collisions / N)::

    build the simulation from the config, or load the checkpoint (whose
        config may differ in run.collisions_per_particle and
        run.checkpoint_minutes only; a checkpoint past the run's end is refused)
    if the checkpoint is of a finished run with nothing to add and result.nc
        exists: return its results; nothing is compiled, run or written
    compile (or load from numba's cache) the engine, outside the timings
    for each step of run.sample_every cpp:          # equilibration, then measurement
        advance the engine by exactly round(sample_every N / 2) collisions
        add the step's impulse on each intruder to the current interval
        sample T (both phases); in the measurement phase also the
            velocities (a2, histogram), and S(k), the local a2 and the density
            and temperature maps every run.structure_every steps
        when an interval of run.interval cpp is complete: force = impulse / duration
        checkpoint: first at the end of equilibration or after
            first_checkpoint_seconds (30 s) of this invocation's stepping,
            whichever comes first, then every run.checkpoint_minutes of wall
            time, and on Ctrl-C
    write the results (netCDF, atomically), then the final checkpoint

The measurement of a step depends only on the steps before it, never on
where the run will end: the run length is the number of intervals,
run.collisions_per_particle // run.interval, and the number of steps
follows from it.  A checkpoint (of a finished run, too) therefore resumes
with a larger run.collisions_per_particle and gives the same bits as a run
made that long from the start; a smaller one is accepted while the
checkpoint has not passed the new end (the run stops there, as if made that
short), and refused once it has, since measured steps cannot be undone.

A measurement sees the state after the step's last collision.  The
temperature is that of the peculiar velocities (relative to the mean
velocity of the gas, which the independent kicks make random-walk).  Forces are
averages over each interval of simulated time, converted to T_MF / R with
T_MF = T_MF(phi_gas, alpha, Gamma) of the gas's own area fraction
phi_gas = N pi R^2 / (box area - intruder area).
"""

from __future__ import annotations

import dataclasses
import math
import pickle
import signal
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, overload

import numpy as np
import xarray as xr

from drivengas import io
from drivengas.analysis.maps import FieldMaps
from drivengas.analysis.statistics import block_average, gaussian_fit, ratio_error
from drivengas.analysis.structure import StructureFactorAccumulator
from drivengas.analysis.velocity import (
    cells_per_side,
    kinetic_temperature,
    local_sonine_moments,
    peculiar,
)
from drivengas.config import Config
from drivengas.theory import enskog

CHECKPOINT_NAME = "checkpoint.pkl"
RESULT_NAME = "result.nc"
CHECKPOINT_VERSION = 1
FIRST_CHECKPOINT_SECONDS = 30.0
"""Wall time [s] of stepping before an invocation's first checkpoint (or equilibration's end)."""
_clock = time.monotonic  # the checkpoints' wall clock (a fake one in tests)
VELOCITY_BINS = np.linspace(-5.0, 5.0, 101)
"""Bin edges of the velocity-component histogram, in units of sqrt(T/m)."""
LOCAL_A2_CELL_SIZES = (10.0, 20.0, 40.0)
"""Nominal cell sides [R] of the local a2 (:func:`~drivengas.analysis.local_sonine_moments`).

At the reference density a cell of 10 R holds ~7.5 disks and is ~7 mean free
paths across; sizes above half the shorter box side are skipped."""
LOCAL_A2_MIN_OCCUPANCY = 10
"""Mean disks per cell of the local a2 that the summary quotes (``a2_local``)."""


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
class _Accumulators:
    """Everything measured so far: plain lists and arrays (pickled in checkpoints)."""

    step: int = 0
    sample_time: list[float] = field(default_factory=list)
    sample_temperature: list[float] = field(default_factory=list)
    sample_a2: list[float] = field(default_factory=list)
    step_virial: list[float] = field(default_factory=list)
    step_duration: list[float] = field(default_factory=list)
    step_temperature: list[float] = field(default_factory=list)
    # per step, sum of m v_n^2 / 4 over its disk-disk collisions, and their number
    step_approach: list[float] = field(default_factory=list)
    step_approach_collisions: list[int] = field(default_factory=list)
    interval_impulse: np.ndarray | None = None
    interval_duration: float = 0.0
    interval_steps: int = 0
    forces: list[np.ndarray] = field(default_factory=list)
    interval_end_time: list[float] = field(default_factory=list)
    measured_collisions: int = 0
    measured_wall_collisions: int = 0
    measured_duration: float = 0.0
    virial: float = 0.0
    temperature_time_integral: float = 0.0
    energy_injected: float = 0.0
    energy_lost: float = 0.0
    energy_change: float = 0.0
    velocity_counts: np.ndarray = field(default_factory=lambda: np.zeros(VELOCITY_BINS.size - 1))
    structure: StructureFactorAccumulator | None = None
    maps: FieldMaps | None = None
    # Per structure sample, per LOCAL_A2_CELL_SIZES entry: the sums of local_sonine_moments.
    local_m4: list[list[float]] = field(default_factory=list)
    local_m2sq: list[list[float]] = field(default_factory=list)
    cpu_seconds: float = 0.0
    wall_seconds: float = 0.0  # of the steps: compilation not included
    compile_seconds: float = 0.0  # compiling or loading the engine in the latest invocation
    total_collisions: int = 0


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


def _gas_phi(config: Config) -> float:
    box, shapes = config.geometry()
    free = box.area - sum(s.area for s in shapes)
    return config.n_particles * math.pi / free


def noise_of(config: Config) -> float:
    """Gamma of the run: ``bath.noise``, or the one whose T_MF is ``system.temperature``."""
    if config.noise is not None:
        return config.noise
    if config.alpha == 1.0:
        return 0.0
    return float(enskog.noise_for_temperature(_gas_phi(config), config.alpha, config.temperature))


def t_mf_of(config: Config) -> float:
    """T_MF [E] of the run (the initial temperature for an undriven or elastic gas)."""
    noise = noise_of(config)
    if noise == 0.0 or config.alpha == 1.0:
        return config.temperature
    return float(enskog.t_mf(_gas_phi(config), config.alpha, noise))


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


def _steps(config: Config) -> tuple[int, int, int, int]:
    """(collisions per step, equilibration steps, steps per interval, measured steps)."""
    per_step = max(1, round(config.sample_every * config.n_particles / 2))
    equilibration = round(config.equilibration / config.sample_every)
    per_interval = max(1, round(config.interval / config.sample_every))
    intervals = int(config.collisions_per_particle // config.interval)
    return per_step, equilibration, per_interval, intervals * per_interval


def _save_checkpoint(path: Path, config: Config, sim: Any, acc: _Accumulators) -> None:
    payload = {
        "version": CHECKPOINT_VERSION,
        "config_toml": config.to_toml(),
        "state": sim.state.to_arrays(),
        "accumulators": acc,
    }
    io.atomic_write_bytes(path, pickle.dumps(payload, protocol=pickle.HIGHEST_PROTOCOL))


RESUMABLE_KEYS = ("run.collisions_per_particle", "run.checkpoint_minutes")
"""The keys in which a resumed run may differ from its checkpoint (module docstring)."""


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


def _read_checkpoint(path: Path, config: Config) -> tuple[dict[str, Any], _Accumulators, Config]:
    """The payload, the accumulators and the config of the checkpoint at ``path``.

    Raises
    ------
    ValueError
        If the checkpoint's configuration differs from ``config`` in other
        keys than :data:`RESUMABLE_KEYS` (the message names them).
    """
    payload = pickle.loads(path.read_bytes())
    if payload.get("version") != CHECKPOINT_VERSION:
        raise ValueError(f"{path}: checkpoint version {payload.get('version')} is not supported")
    stored, differing = _differences(payload["config_toml"], config)
    if differing:
        raise ValueError(
            f"{path} was written by a different configuration: {'; '.join(differing)} "
            f"{'differs' if len(differing) == 1 else 'differ'}; resume with the same CONFIG "
            f"and --set options (only {' and '.join(RESUMABLE_KEYS)} may change), "
            "or use another --out"
        )
    assert stored is not None
    acc = payload["accumulators"]
    # Checkpoints of an older drivengas lack the newer measurements: those start empty
    # (so they cover the resumed part only) and everything else continues bit for bit.
    for spec in dataclasses.fields(_Accumulators):
        if spec.name not in vars(acc):
            factory = spec.default_factory
            value = spec.default if factory is dataclasses.MISSING else factory()  # type: ignore[operator]
            setattr(acc, spec.name, value)
    return payload, acc, stored


def _check_not_past_end(path: Path, config: Config, acc: _Accumulators) -> int:
    """Raise ValueError if the checkpoint is past the run's last step; return that step."""
    _, n_equil, _, n_measure = _steps(config)
    total = n_equil + n_measure
    if acc.step > total:
        done = 2.0 * acc.measured_collisions / config.n_particles
        raise ValueError(
            f"run.collisions_per_particle = {config.collisions_per_particle:g} ends the "
            f"run at step {total}, but {path} is at step {acc.step} with {done:.6g} "
            "collisions per particle measured: a run cannot be shortened past its "
            "checkpoint; resume with a run.collisions_per_particle that ends at or "
            "after it, or start afresh with --overwrite"
        )
    return total


def _load_checkpoint(path: Path, config: Config) -> tuple[Any, _Accumulators, Config]:
    """The simulation, the accumulators and the config of the checkpoint at ``path``.

    Raises
    ------
    ValueError
        As :func:`_read_checkpoint`, and if the checkpoint is past the end of ``config``'s run.
    """
    from drivengas.md.simulation import Simulation
    from drivengas.md.state import State

    payload, acc, stored = _read_checkpoint(path, config)
    _check_not_past_end(path, config, acc)
    state = State.from_arrays(payload.pop("state"))
    return Simulation.from_state(state), acc, stored


def checkpoint_status(config: Config, out_dir: Path) -> tuple[int, int]:
    """(steps done, steps of ``config``'s run) of the checkpoint in ``out_dir``.

    Checks, without building the simulation, what resuming ``config`` from it
    would check.

    Raises
    ------
    ValueError
        If there is no checkpoint, it is of another configuration (other than
        in :data:`RESUMABLE_KEYS`), or past the end of ``config``'s run.
    """
    path = Path(out_dir) / CHECKPOINT_NAME
    if not path.exists():
        raise ValueError(f"--resume: no checkpoint at {path}")
    _, acc, _ = _read_checkpoint(path, config)
    return acc.step, _check_not_past_end(path, config, acc)


@overload
def run_simulation(
    config: Config,
    out_dir: Path | None = None,
    resume: bool = False,
    progress: Callable[[Progress], None] | None = None,
    checkpoint_seconds: float | None = None,
    until_step: None = None,
    first_checkpoint_seconds: float = FIRST_CHECKPOINT_SECONDS,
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
) -> RunOutput | Unfinished: ...


def run_simulation(
    config: Config,
    out_dir: Path | None = None,
    resume: bool = False,
    progress: Callable[[Progress], None] | None = None,
    checkpoint_seconds: float | None = None,
    until_step: int | None = None,
    first_checkpoint_seconds: float = FIRST_CHECKPOINT_SECONDS,
) -> RunOutput | Unfinished:
    """Run ``config`` to the end, measuring as the module docstring says.

    Parameters
    ----------
    config : Config
        The validated configuration.
    out_dir : Path, optional
        Where the checkpoint and ``result.nc`` go; without it nothing is written.
    resume : bool
        Continue from ``out_dir/checkpoint.pkl``.  Its configuration must be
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

    Raises
    ------
    RunInterrupted
        On Ctrl-C, after the checkpoint is written.
    ValueError
        If the checkpoint is missing, of another configuration, or past the
        end of a shortened run.
    """
    checkpoint = None if out_dir is None else Path(out_dir) / CHECKPOINT_NAME
    if until_step is not None and checkpoint is None:
        raise ValueError("until_step needs out_dir: the checkpoint is where the run goes on")
    per_step, n_equil, per_interval, n_measure = _steps(config)
    total = n_equil + n_measure
    if resume:
        if checkpoint is None or not checkpoint.exists():
            raise ValueError(f"--resume: no checkpoint at {checkpoint}")
        sim, acc, stored = _load_checkpoint(checkpoint, config)
        if acc.step == total and checkpoint.with_name(RESULT_NAME).exists():
            # A finished run, and the results on disk are those of this length.
            return dataclasses.replace(_results(stored, acc), unchanged=True)
    else:
        sim, acc = build_simulation(config), _Accumulators()
    if checkpoint_seconds is None:
        checkpoint_seconds = 60.0 * config.checkpoint_minutes
    n_intruders = len(config.intruders)
    if acc.interval_impulse is None:
        acc.interval_impulse = np.zeros((n_intruders, 2))
    box = config.box
    if acc.structure is None and config.structure_every > 0:
        acc.structure = StructureFactorAccumulator(box[0], box[1], config.structure_k_max)
        acc.maps = FieldMaps(box[0], box[1])
    # the one-time compilation (or cache load) of the engine, outside the timings;
    # the summary reports this invocation's, the one a user waited for
    acc.compile_seconds = sim.compile()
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
    wall_start, wall_before = time.perf_counter(), acc.wall_seconds
    try:
        while acc.step < stop_step:
            measuring = acc.step >= n_equil
            try:
                result = sim.run(collisions=per_step)
            except RuntimeError:
                # Inelastic collapse or an engine failure: keep the state for inspection.
                if checkpoint is not None:
                    _save_checkpoint(
                        checkpoint.with_name("failed-" + CHECKPOINT_NAME), config, sim, acc
                    )
                raise
            acc.total_collisions += result.collisions
            acc.cpu_seconds += result.cpu_seconds
            acc.step += 1
            # Peculiar temperature: the kicks random-walk the total momentum (fixed
            # intruders only partly absorb it), and a drifting gas is not hotter.
            temperature = kinetic_temperature(sim.velocities())
            acc.sample_time.append(sim.time)
            acc.sample_temperature.append(temperature)
            if measuring:
                _measure_step(config, sim, acc, result, temperature, per_interval)
            acc.wall_seconds = wall_before + time.perf_counter() - wall_start
            if progress is not None:
                progress(
                    Progress(
                        "measuring" if measuring else "equilibrating",
                        acc.step,
                        total,
                        sim.time,
                        2.0 * acc.total_collisions / config.n_particles,
                        acc.total_collisions / max(acc.wall_seconds, 1e-9),
                        acc.wall_seconds,
                    )
                )
            due = _clock() >= next_checkpoint or (not written and acc.step == n_equil)
            if checkpoint is not None and (due or stop["requested"]):
                _save_checkpoint(checkpoint, config, sim, acc)
                written = True
                next_checkpoint = _clock() + checkpoint_seconds
            if stop["requested"]:
                raise RunInterrupted(
                    f"stopped at step {acc.step} of {total}; checkpoint: {checkpoint}"
                    if checkpoint is not None
                    else f"stopped at step {acc.step} of {total} (no --out: nothing saved)"
                )
    finally:
        if in_main:
            signal.signal(signal.SIGINT, previous)
    if acc.step < total:
        assert checkpoint is not None
        _save_checkpoint(checkpoint, config, sim, acc)
        return Unfinished(acc.step, total, acc.total_collisions, acc.wall_seconds, acc.cpu_seconds)
    output = _results(config, acc)
    if out_dir is not None:
        io.write_dataset(output.dataset, Path(out_dir) / RESULT_NAME, config=config.to_dict())
        if checkpoint is not None:
            _save_checkpoint(checkpoint, config, sim, acc)
    return output


def _measure_step(
    config: Config,
    sim: Any,
    acc: _Accumulators,
    result: Any,
    temperature: float,
    per_interval: int,
) -> None:
    acc.measured_collisions += result.collisions
    acc.measured_wall_collisions += result.wall_collisions
    acc.measured_duration += result.duration
    acc.virial += result.virial
    acc.step_virial.append(result.virial)
    acc.step_duration.append(result.duration)
    acc.step_temperature.append(temperature)
    acc.step_approach.append(result.approach_energy)
    acc.step_approach_collisions.append(result.collisions)
    acc.temperature_time_integral += temperature * result.duration
    acc.energy_injected += result.energy_injected
    acc.energy_lost += result.energy_lost_pp + result.energy_lost_wall
    acc.energy_change += result.energy_end - result.energy_start
    assert acc.interval_impulse is not None
    acc.interval_impulse += result.impulse
    acc.interval_duration += result.duration
    acc.interval_steps += 1
    velocities = sim.velocities()
    c = peculiar(velocities)
    c2 = np.sum(c * c, axis=1)
    scale = math.sqrt(0.5 * float(c2.mean()))  # sqrt(T/m) with m = 1
    acc.velocity_counts += np.histogram(c.ravel() / scale, VELOCITY_BINS)[0]
    acc.sample_a2.append(float(np.mean(c2 * c2) / (2.0 * np.mean(c2) ** 2) - 1.0))
    if acc.structure is not None and acc.step % config.structure_every == 0:
        positions = sim.positions()
        acc.structure.add(positions, velocities)
        if acc.maps is not None:
            acc.maps.add(positions, velocities)
        moments = [
            local_sonine_moments(positions, velocities, config.box, size)[:2]
            for size in _local_cell_sizes(config)
        ]
        acc.local_m4.append([m[0] for m in moments])
        acc.local_m2sq.append([m[1] for m in moments])
    if acc.interval_steps == per_interval:
        acc.forces.append(acc.interval_impulse / acc.interval_duration)
        acc.interval_end_time.append(sim.time)
        acc.interval_impulse = np.zeros_like(acc.interval_impulse)
        acc.interval_duration, acc.interval_steps = 0.0, 0


def _local_cell_sizes(config: Config) -> list[float]:
    """The entries of LOCAL_A2_CELL_SIZES that fit twice in the shorter box side."""
    return [size for size in LOCAL_A2_CELL_SIZES if 2 * size <= min(config.box)]


def _quoted_cell(config: Config, available: int) -> int:
    """Index of the cell size the summary quotes: the smallest with LOCAL_A2_MIN_OCCUPANCY disks.

    Sparse cells hold 3 or more disks (the least the estimate needs) mostly where
    the gas is locally dense, which selects what they measure; the largest size
    is quoted when none is full enough.
    """
    sizes = _local_cell_sizes(config)[:available]
    for index, size in enumerate(sizes):
        cx, cy = cells_per_side(config.box, size)
        if config.n_particles / (cx * cy) >= LOCAL_A2_MIN_OCCUPANCY:
            return index
    return len(sizes) - 1


def _local_a2(acc: _Accumulators) -> tuple[np.ndarray, np.ndarray]:
    """Local a2 per cell size (pooled moments) and its block error (per-sample ratios).

    NaN where too few cells hold 3 or more disks for the moments to be estimated.
    """
    m4, m2sq = np.array(acc.local_m4, dtype=float), np.array(acc.local_m2sq, dtype=float)
    if m4.ndim != 2 or m4.shape[0] == 0 or m4.shape[1] == 0:
        return np.empty(0), np.empty(0)
    value = np.full(m4.shape[1], math.nan)
    error = np.full(m4.shape[1], math.nan)
    for j in range(m4.shape[1]):
        good = m2sq[:, j] > 0  # an unbiased estimate of mu2^2 can be <= 0 in a tiny sample
        if good.sum() < 2:
            continue
        value[j] = m4[good, j].sum() / (2.0 * m2sq[good, j].sum()) - 1.0
        error[j] = block_average(m4[good, j] / (2.0 * m2sq[good, j]) - 1.0).error
    return value, error


def _pair_axes(config: Config) -> tuple[np.ndarray, np.ndarray] | None:
    """Unit vectors along A -> B (minimum image) and across it; None for < 2 intruders."""
    if len(config.intruders) < 2:
        return None
    a, b = config.intruders[0], config.intruders[1]
    d = np.array([b.x - a.x, b.y - a.y])
    d -= np.round(d / np.array(config.box)) * np.array(config.box)
    e = d / np.linalg.norm(d)
    return e, np.array([-e[1], e[0]])


ENERGY_UNIT = "E, the energy unit set by system.temperature"
"""What ``E`` means wherever a result is in it (time in R sqrt(m/E), S(k), T_MF)."""
FORCE_MIN_BLOCKS = 4
"""Fewest blocks a force error rests on: a run has tens of intervals, not thousands."""


def _mean_and_error(series: np.ndarray) -> tuple[float | None, float | None]:
    """Mean and block-averaged error of a force series; None where there are too few intervals."""
    if series.size == 0:
        return None, None
    if series.size < 2:
        return float(series[0]), None
    stats = block_average(series, min_blocks=FORCE_MIN_BLOCKS)
    return stats.mean, stats.error


def _intruder_forces(config: Config, forces: np.ndarray) -> list[dict[str, Any]]:
    """The summary's ``intruder_forces``: per intruder, its mean force in the box frame.

    ``forces`` has shape (intervals, intruders, 2) [T_MF/R].
    """
    entries = []
    for i, spec in enumerate(config.intruders):
        fx, fx_err = _mean_and_error(forces[:, i, 0])
        fy, fy_err = _mean_and_error(forces[:, i, 1])
        entries.append(
            {"index": i, "shape": spec.shape, "x": spec.x, "y": spec.y,
             "fx": fx, "fx_err": fx_err, "fy": fy, "fy_err": fy_err}
        )  # fmt: skip
    return entries


def _pair_forces(config: Config, forces: np.ndarray) -> dict[str, Any]:
    """The pair's keys: F_B along A -> B (``force_x``) and across it (``force_y``), (F_B - F_A)/2.

    Every key is None unless there are exactly two intruders and two or more intervals.
    """
    keys = ("force_x", "force_x_err", "force_y", "force_y_err", "force_x_gaussian_sd",
            "force_antisymmetric", "force_antisymmetric_err")  # fmt: skip
    out: dict[str, Any] = dict.fromkeys(keys)
    axes = _pair_axes(config)
    if len(config.intruders) != 2 or forces.shape[0] < 2 or axes is None:
        return out
    along, across = axes
    out["force_x"], out["force_x_err"] = _mean_and_error(forces[:, 1, :] @ along)
    out["force_y"], out["force_y_err"] = _mean_and_error(forces[:, 1, :] @ across)
    out["force_x_gaussian_sd"] = gaussian_fit(forces[:, 1, :] @ along)[1]
    anti = 0.5 * (forces[:, 1, :] - forces[:, 0, :]) @ along
    out["force_antisymmetric"], out["force_antisymmetric_err"] = _mean_and_error(anti)
    return out


def _force_convention(n_intruders: int) -> str:
    """The ``force_convention`` attribute of a result with ``n_intruders`` intruders."""
    frame = (
        "variable force and summary intruder_forces: the force on each intruder, "
        "components along the box's x and y axes, in T_MF/R"
    )
    if n_intruders == 0:
        return "no intruders: no forces"
    if n_intruders == 2:
        return (
            "force_x, force_y: force on B along A->B (minimum image; the x-axis of the "
            "pair) and across it (the y-axis of the pair), positive force_x: repulsive; "
            "force_antisymmetric: (F_B - F_A)/2 along A->B; " + frame
        )
    return f"{frame} (force_x, force_y, force_antisymmetric need exactly two intruders)"


def _with_energy_unit(attrs: dict[str, Any], t_mf: float) -> dict[str, Any]:
    """``attrs`` with the meaning of E added to its long_name when its units use E."""
    if "E" not in str(attrs.get("units", "")):  # no other unit symbol has a capital E
        return attrs
    note = f"{ENERGY_UNIT}; T_MF = {t_mf:.6g} E"
    name = attrs.get("long_name")
    return {**attrs, "long_name": f"{name}; {note}" if name else note}


def _results(config: Config, acc: _Accumulators) -> RunOutput:
    n = config.n_particles
    t_mf = t_mf_of(config)
    noise = noise_of(config)
    phi_gas = _gas_phi(config)
    force_unit = t_mf  # force in T_MF / R with R = 1
    forces = np.array(acc.forces, dtype=float).reshape(len(acc.forces), len(config.intruders), 2)
    forces = forces / force_unit
    duration = acc.measured_duration
    steady_T = acc.temperature_time_integral / duration if duration > 0 else math.nan
    area = config.box[0] * config.box[1]
    # Z = p / (n T) from the collision virial (gas-gas collisions only), n = N / free area.
    free_area = n * math.pi / phi_gas
    z = 1.0 + acc.virial / (2.0 * n * steady_T * duration) if duration > 0 else math.nan
    coll_freq = 2.0 * acc.measured_collisions / (n * duration) if duration > 0 else math.nan
    temperature_err = z_err = coll_freq_err = math.nan
    if len(acc.step_temperature) >= 2:
        temperature_err = block_average(acc.step_temperature).error / t_mf
        # Z - 1 is a ratio of sums, virial over 2 n times the temperature's time
        # integral, and both fluctuate: in a driven gas the energy balance pins the
        # virial rate while T wanders, so holding T at its mean (as a first version
        # did) left out most of Z's error (replica scatter 4x its quoted error).
        z_err = ratio_error(
            acc.step_virial,
            2.0 * n * np.array(acc.step_temperature) * np.array(acc.step_duration),
        )
        # every step is the same number of collisions: the rate fluctuates through
        # the steps' durations
        steps = len(acc.step_duration)
        coll_freq_err = ratio_error(
            np.full(steps, 2.0 * acc.measured_collisions / (n * steps)), acc.step_duration
        )
    # Mean m v_n^2 / 4 per collision (RunResult.collision_temperature); its own
    # lists, since a checkpoint of an older drivengas resumes without them.
    approach_count = float(np.sum(acc.step_approach_collisions))
    t_coll = float(np.sum(acc.step_approach)) / approach_count if approach_count else math.nan
    t_coll_err = math.nan
    if len(acc.step_approach) >= 2:
        t_coll_err = ratio_error(acc.step_approach, acc.step_approach_collisions)
    a2 = float(np.mean(acc.sample_a2)) if acc.sample_a2 else math.nan
    a2_err = block_average(acc.sample_a2).error if len(acc.sample_a2) >= 2 else math.nan
    a2_local, a2_local_err = _local_a2(acc)
    from drivengas.md.memory import estimate_memory_bytes

    quoted = _quoted_cell(config, a2_local.size)
    time_units = "R sqrt(m/E)"
    time_note = f"{ENERGY_UNIT}; T_MF = {t_mf:.6g} E"
    data: dict[str, Any] = {
        "temperature": (
            "sample",
            np.array(acc.sample_temperature) / t_mf,
            {"units": "T_MF", "long_name": "kinetic temperature T / T_MF"},
        ),
        "force": (
            ("interval", "intruder", "component"),
            forces,
            {
                "units": "T_MF/R",
                "long_name": "mean force on each intruder over one interval, "
                "components along the box's x and y axes",
                "frame": "box",
            },
        ),
    }
    counts = acc.velocity_counts
    widths = np.diff(VELOCITY_BINS)
    density = counts / (counts.sum() * widths) if counts.sum() else counts
    data["velocity_pdf"] = (
        "velocity",
        density,
        {"units": "1", "long_name": "distribution of c_x, c_y in units of sqrt(T/m)"},
    )
    sample_time = np.array(acc.sample_time, dtype=float)
    interval_end = np.array(acc.interval_end_time, dtype=float)
    sample_attrs = {
        "units": time_units,
        "long_name": "time of the sample (the end of its step, equilibration included); "
        + time_note,
    }
    interval_attrs = {"units": time_units, "long_name": "end time of the interval; " + time_note}
    coords: dict[str, Any] = {
        # The dimensions' own coordinates are the times; sample_time and interval_end
        # carry the same values under the names that readers of older results use.
        "sample": ("sample", sample_time, sample_attrs),
        "interval": ("interval", interval_end, interval_attrs),
        "sample_time": ("sample", sample_time, sample_attrs),
        "interval_end": ("interval", interval_end, interval_attrs),
        "intruder": ("intruder", [chr(ord("A") + i) for i in range(len(config.intruders))]),
        "intruder_shape": ("intruder", [spec.shape for spec in config.intruders]),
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
        "component": (
            "component",
            ["x", "y"],
            {"long_name": "Cartesian component along the box's axes"},
        ),
        "velocity": (
            "velocity",
            0.5 * (VELOCITY_BINS[:-1] + VELOCITY_BINS[1:]),
            {"units": "sqrt(T/m)"},
        ),
    }
    summary: dict[str, Any] = {
        "temperature": steady_T / t_mf,
        "temperature_err": temperature_err,
        "temperature_units": "T_MF",
        "t_mf": t_mf,
        "t_mf_units": "E",
        "energy_unit": ENERGY_UNIT,
        "noise": noise,
        "noise_units": "m^(1/2) E^(3/2) / R",
        "phi": config.phi,
        "phi_gas": phi_gas,
        "n_particles": n,
        "alpha": config.alpha,
        "alpha_wall": config.alpha_wall,
        "z": z,
        "z_err": z_err,
        "z_enskog": float(enskog.collisional_compressibility_factor(phi_gas, config.alpha)),
        "collision_frequency": coll_freq / math.sqrt(t_mf),
        "collision_frequency_err": coll_freq_err / math.sqrt(t_mf),
        "collision_frequency_units": "1/(R sqrt(m/T_MF))",
        "collision_frequency_enskog": float(enskog.collision_frequency(phi_gas, steady_T))
        / math.sqrt(t_mf),
        "collision_temperature": t_coll / t_mf,
        "collision_temperature_err": t_coll_err / t_mf,
        "a2": a2,
        "a2_err": a2_err,
        "a2_theory": float(enskog.sonine_a2(config.alpha)) if noise > 0 else math.nan,
        "a2_local": float(a2_local[quoted]) if a2_local.size else math.nan,
        "a2_local_err": float(a2_local_err[quoted]) if a2_local.size else math.nan,
        "a2_local_cell": _local_cell_sizes(config)[quoted] if a2_local.size else math.nan,
        "collisions": acc.total_collisions,
        "collisions_per_particle": 2.0 * acc.total_collisions / n,
        "measured_collisions_per_particle": 2.0 * acc.measured_collisions / n,
        "intervals": int(forces.shape[0]),
        "measured_steps": len(acc.step_temperature),
        "structure_samples": acc.structure.n_samples if acc.structure is not None else 0,
        "energy_balance": acc.energy_change - (acc.energy_injected - acc.energy_lost),
        "energy_balance_units": "E",
        "memory_bytes": int(estimate_memory_bytes(config)),
        "wall_seconds": acc.wall_seconds,
        "cpu_seconds": acc.cpu_seconds,
        "compile_seconds": acc.compile_seconds,
        "collisions_per_second": acc.total_collisions / acc.wall_seconds
        if acc.wall_seconds > 0
        else math.nan,
        "seed": config.seed,
        "free_area": free_area,
        "box_area": area,
        "force_units": "T_MF/R",
    }
    summary.update(_pair_forces(config, forces))
    axes = _pair_axes(config) if len(config.intruders) == 2 else None
    summary["pair_axis"] = None if axes is None else [float(v) for v in axes[0]]
    summary["intruder_forces"] = _intruder_forces(config, forces)
    if acc.structure is not None and acc.structure.n_samples:
        sk = acc.structure.to_dataset()
        for name in sk.data_vars:
            attrs = _with_energy_unit(dict(sk[name].attrs), t_mf)
            data[str(name)] = (("k",), sk[name].values, attrs)
        coords["k"] = ("k", sk["k"].values, {"units": "1/R"})
        coords["n_modes"] = ("k", sk["n_modes"].values)
    if a2_local.size:
        sizes = _local_cell_sizes(config)[: a2_local.size]
        coords["cell_size"] = ("cell_size", np.array(sizes), {"units": "R"})
        long_name = "Sonine a2 about each cell's mean velocity and temperature"
        data["a2_local"] = ("cell_size", a2_local, {"units": "1", "long_name": long_name})
        data["a2_local_err"] = ("cell_size", a2_local_err, {"units": "1"})
    if acc.maps is not None and acc.maps.n_samples:
        maps = acc.maps.to_dataset(temperature_unit=t_mf)
        for name in maps.data_vars:
            data[str(name)] = (("y", "x"), maps[name].values, dict(maps[name].attrs))
        coords["x"] = ("x", maps["x"].values, {"units": "R"})
        coords["y"] = ("y", maps["y"].values, {"units": "R"})
    attrs = {
        **{k: v for k, v in summary.items() if isinstance(v, int | float | str) and v is not None},
        "config_toml": config.to_toml(),
        "force_convention": _force_convention(len(config.intruders)),
    }
    if axes is not None:
        attrs["pair_axis"] = axes[0]  # the unit vector A -> B that force_x is along
    return RunOutput(xr.Dataset(data, coords=coords, attrs=attrs), summary)
