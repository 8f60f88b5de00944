"""A measured simulation run of one configuration: steps, samples, checkpoints, results.

Contract: :func:`run_simulation` takes a :class:`~drivengas.config.Config`
and returns a :class:`RunOutput` (an xarray Dataset and a JSON-ready
summary); it is a pure function of (config, seed): resumed from any of its
checkpoints it gives the same bits as uninterrupted.

Order of operations (all counts in collisions per particle, cpp = 2 x
disk-disk collisions / N)::

    build the simulation from the config (or load the checkpoint)
    for each step of run.sample_every cpp:          # equilibration, then measurement
        advance the engine by exactly round(sample_every N / 2) collisions
        add the step's impulse on each intruder to the current interval
        sample T (both phases); in the measurement phase also the
            velocities (a2, histogram), and S(k), the local a2 and the density
            and temperature maps every run.structure_every steps
        when an interval of run.interval cpp is complete: force = impulse / duration
        every run.checkpoint_minutes of wall time, and on Ctrl-C: checkpoint
    write the results (netCDF, atomically)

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
    compile_seconds: float = 0.0  # compiling or loading the engine, summed over resumes
    total_collisions: int = 0


@dataclass(frozen=True)
class RunOutput:
    """Results of :func:`run_simulation`."""

    dataset: xr.Dataset
    summary: dict[str, Any]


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


def _load_checkpoint(path: Path, config: Config) -> tuple[Any, _Accumulators]:
    from drivengas.md.simulation import Simulation
    from drivengas.md.state import State

    payload = pickle.loads(path.read_bytes())
    if payload.get("version") != CHECKPOINT_VERSION:
        raise ValueError(f"{path}: checkpoint version {payload.get('version')} is not supported")
    if payload["config_toml"] != config.to_toml():
        raise ValueError(
            f"{path} was written by a different configuration; "
            "resume with the same CONFIG and --set options, or use another --out"
        )
    acc = payload["accumulators"]
    # Checkpoints of an older drivengas lack the newer measurements: those start empty
    # (so they cover the resumed part only) and everything else continues bit for bit.
    for spec in dataclasses.fields(_Accumulators):
        if spec.name not in vars(acc):
            factory = spec.default_factory
            value = spec.default if factory is dataclasses.MISSING else factory()  # type: ignore[operator]
            setattr(acc, spec.name, value)
    return Simulation.from_state(State.from_arrays(payload["state"])), acc


@overload
def run_simulation(
    config: Config,
    out_dir: Path | None = None,
    resume: bool = False,
    progress: Callable[[Progress], None] | None = None,
    checkpoint_seconds: float | None = None,
    until_step: None = None,
) -> RunOutput: ...


@overload
def run_simulation(
    config: Config,
    out_dir: Path | None = None,
    resume: bool = False,
    progress: Callable[[Progress], None] | None = None,
    checkpoint_seconds: float | None = None,
    until_step: int | None = None,
) -> RunOutput | Unfinished: ...


def run_simulation(
    config: Config,
    out_dir: Path | None = None,
    resume: bool = False,
    progress: Callable[[Progress], None] | None = None,
    checkpoint_seconds: float | None = None,
    until_step: int | None = None,
) -> RunOutput | Unfinished:
    """Run ``config`` to the end, measuring as the module docstring says.

    Parameters
    ----------
    config : Config
        The validated configuration.
    out_dir : Path, optional
        Where the checkpoint and ``result.nc`` go; without it nothing is written.
    resume : bool
        Continue from ``out_dir/checkpoint.pkl`` (same config required).
    progress : callable, optional
        Called with a :class:`Progress` after every step.
    checkpoint_seconds : float, optional
        Wall time between checkpoints (default ``run.checkpoint_minutes``).
    until_step : int, optional
        Stop once the run has done this many steps (equilibration and
        measurement together, ``run.sample_every`` collisions per particle
        each): write the checkpoint (``out_dir`` required) and return
        :class:`Unfinished` instead of the results.  A run already at or past
        it returns at once; at or past the last step the run finishes as
        usual.  Stopping and resuming do not change a bit of the results.

    Raises
    ------
    RunInterrupted
        On Ctrl-C, after the checkpoint is written.
    """
    checkpoint = None if out_dir is None else Path(out_dir) / CHECKPOINT_NAME
    if until_step is not None and checkpoint is None:
        raise ValueError("until_step needs out_dir: the checkpoint is where the run goes on")
    if resume:
        if checkpoint is None or not checkpoint.exists():
            raise ValueError(f"--resume: no checkpoint at {checkpoint}")
        sim, acc = _load_checkpoint(checkpoint, config)
    else:
        sim, acc = build_simulation(config), _Accumulators()
    if checkpoint_seconds is None:
        checkpoint_seconds = 60.0 * config.checkpoint_minutes
    per_step, n_equil, per_interval, n_measure = _steps(config)
    total = n_equil + n_measure
    n_intruders = len(config.intruders)
    if acc.interval_impulse is None:
        acc.interval_impulse = np.zeros((n_intruders, 2))
    box = config.box
    if acc.structure is None and config.structure_every > 0:
        acc.structure = StructureFactorAccumulator(box[0], box[1], config.structure_k_max)
        acc.maps = FieldMaps(box[0], box[1])
    # the one-time compilation (or cache load) of the engine, outside the timings
    acc.compile_seconds += sim.compile()
    stop = {"requested": False}

    def request_stop(signum: int, frame: Any) -> None:
        stop["requested"] = True

    # Ctrl-C checkpoints; signal handlers exist only in the main thread (not in a
    # Dask worker's task thread, where the run is stopped by its chunk's end instead).
    in_main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGINT, request_stop) if in_main else None
    stop_step = total if until_step is None else min(total, until_step)
    last_checkpoint = time.monotonic()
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
            due = time.monotonic() - last_checkpoint > checkpoint_seconds
            if checkpoint is not None and (due or stop["requested"]):
                _save_checkpoint(checkpoint, config, sim, acc)
                last_checkpoint = time.monotonic()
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
    quoted = _quoted_cell(config, a2_local.size)
    data: dict[str, Any] = {
        "temperature": (
            "sample",
            np.array(acc.sample_temperature) / t_mf,
            {"units": "T_MF", "long_name": "kinetic temperature T / T_MF"},
        ),
        "force": (
            ("interval", "intruder", "component"),
            forces,
            {"units": "T_MF/R", "long_name": "mean force on each intruder over one interval"},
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
    coords: dict[str, Any] = {
        "sample_time": ("sample", np.array(acc.sample_time), {"units": "R sqrt(m/E)"}),
        "interval_end": ("interval", np.array(acc.interval_end_time), {"units": "R sqrt(m/E)"}),
        "intruder": ("intruder", [chr(ord("A") + i) for i in range(len(config.intruders))]),
        "component": ("component", ["x", "y"]),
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
        "noise": noise,
        "phi": config.phi,
        "phi_gas": phi_gas,
        "n_particles": n,
        "alpha": config.alpha,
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
        "energy_balance": acc.energy_change - (acc.energy_injected - acc.energy_lost),
        "wall_seconds": acc.wall_seconds,
        "cpu_seconds": acc.cpu_seconds,
        "compile_seconds": acc.compile_seconds,
        "collisions_per_second": acc.total_collisions / acc.wall_seconds
        if acc.wall_seconds > 0
        else math.nan,
        "seed": config.seed,
        "free_area": free_area,
        "box_area": area,
    }
    axes = _pair_axes(config)
    for key in ("force_x", "force_x_err", "force_y", "force_y_err"):
        summary[key] = None
    if forces.shape[0] >= 2 and len(config.intruders) >= 1:
        b = 1 if len(config.intruders) >= 2 else 0
        along, across = (np.array([1.0, 0.0]), np.array([0.0, 1.0])) if axes is None else axes
        for key, unit in (("x", along), ("y", across)):
            series = forces[:, b, :] @ unit
            stats = block_average(series, min_blocks=4)
            summary[f"force_{key}"] = stats.mean
            summary[f"force_{key}_err"] = stats.error
        mean, sd = gaussian_fit(forces[:, b, :] @ along)
        summary["force_x_gaussian_sd"] = sd
        if axes is not None:
            anti = 0.5 * (forces[:, 1, :] - forces[:, 0, :]) @ along
            stats = block_average(anti, min_blocks=4)
            summary["force_antisymmetric"] = stats.mean
            summary["force_antisymmetric_err"] = stats.error
    if acc.structure is not None and acc.structure.n_samples:
        sk = acc.structure.to_dataset()
        for name in sk.data_vars:
            data[str(name)] = (("k",), sk[name].values, dict(sk[name].attrs))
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
        "force_convention": "force on B along A->B (x) and across it (y); positive x: repulsive",
    }
    return RunOutput(xr.Dataset(data, coords=coords, attrs=attrs), summary)
