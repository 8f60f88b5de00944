"""Parameter grids times replicas, run as checkpointed chunks on Dask, merged into one Dataset.

Contract: :func:`load_sweep` reads a sweep file and validates every grid
point before anything runs (errors name the key); :func:`run_sweep` runs, on
a Dask client, every replica not yet finished in the output store, one chunk
of ``chunk_collisions_per_particle`` per task; :func:`merge_sweep` gathers the
finished replicas into one xarray Dataset over the grid and writes
``OUT/sweep.nc``.

A sweep file (TOML)::

    replicas = 4                          # R replicas per state point
    chunk_collisions_per_particle = 5000  # one task's length (default 10000)
    base = "reference.toml"               # a config file (relative to this file) ...

    [base.system]                         # ... or the config itself, in [base.*] tables
    n_particles = 3000

    [grid]                                # config keys as in --set; every combination runs
                                          # (none: the base alone)
    "system.phi" = [0.2, 0.3]
    "system.alpha" = [0.7, 0.8, 0.9]
    "intruders" = [[{shape = "disk", x = 85.0, y = 100.0, radius = 10.0},
                    {shape = "disk", x = 115.0, y = 100.0, radius = 10.0}], [...]]

A state point is its configuration but for the run's length: its identity
(:func:`point_identity`) is the configuration TOML without the keys a run
may change when it resumes (``run.collisions_per_particle`` and
``run.checkpoint_minutes``, :data:`~drivengas.md.runner.RESUMABLE_KEYS`).
The seed of replica r of a state point is drawn from
``SeedSequence(entropy=run.seed of the base, spawn_key=(h, r))`` with h the
first 64 bits of the SHA-256 of that identity: the same state point gets the
same seeds on any machine, in any grid and at any length, and every run is a
pure function of (config, seed).

The output store, content-addressed by the same hash::

    OUT/points/<hash>/config.toml            the state point (base seed, this length)
    OUT/points/<hash>/replica-<r>/           checkpoint.npz, then also result.nc
                                             (atomic: the replica is done)
    OUT/sweep.nc                             the merged grid (atomic)

A replica whose checkpoint is at the end of the sweep's run, with a
``result.nc``, is done; one with a checkpoint short of it continues from
it, bit for bit, so that a killed sweep, rerun, gives exactly the results
of an uninterrupted one, and a sweep rerun with a larger
``run.collisions_per_particle`` extends every replica, as ``drivengas
simulate --resume`` extends a run.  Any other config key changed makes a new
state point.
"""

from __future__ import annotations

import hashlib
import itertools
import math
import os
import signal
import time
import tomllib
import uuid
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import tomli_w
import xarray as xr

from drivengas import io
from drivengas.analysis.statistics import combine_replicas
from drivengas.config import (
    KEY_BY_PATH,
    Config,
    ConfigError,
    config_from_mapping,
    read_toml,
    set_key,
)
from drivengas.md.observables import describe, merged_quantities
from drivengas.md.runner import (
    CHECKPOINT_NAME,
    RESULT_NAME,
    RESUMABLE_KEYS,
    Unfinished,
    result_is_of_length,
    result_length,
    run_simulation,
    run_steps,
    summary_is_of_length,
)

DEFAULT_CHUNK = 10000.0
"""Default length of one task [collisions per particle]."""
WORKER_ENV = {
    "OPENBLAS_NUM_THREADS": "1",
    "OMP_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
    "NUMBA_NUM_THREADS": "1",
}
"""Environment of every worker: BLAS spin threads would steal the engine's core."""
WORKER_DASK_CONFIG = {
    "distributed.worker.profile.enabled": False,
    "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None,
}
"""Dask settings of the workers we start.  The statistical profiler samples the
task thread's stack every 10 ms, taking the GIL from the engine's Python steps;
Dask's MALLOC_TRIM_THRESHOLD_ also fixes glibc's mmap threshold at 128 KiB, so
that every large temporary array of a measurement step is mmapped and
page-faulted afresh (unset: glibc's default, adaptive thresholds)."""
SWEEP_KEYS = ("base", "grid", "replicas", "chunk_collisions_per_particle")
MERGED_NAME = "sweep.nc"

OBSERVABLES = describe(*merged_quantities())
"""Summary quantities merged with errors: name -> (units, long_name); errors are ``name_err``.

The quantities the built-in observables declare with ``merge``
(:func:`drivengas.md.observables.merged_quantities`), with their units and
meanings (:func:`drivengas.md.observables.describe`)."""
REPLICA_SCALARS = describe("collision_frequency", "measured_collisions_per_particle", "intervals")
"""Summary quantities kept per replica, not merged."""
POINT_SCALARS = describe("n_particles", "phi_gas", "t_mf", "noise", "z_enskog")
"""Summary quantities of the state point (the same in every replica)."""
REPLICA_ERROR = "larger"
"""The error of a merged observable (:func:`drivengas.analysis.statistics.combine_replicas`):
the larger of the replicas' scatter over sqrt(R) and their propagated block errors.  A
sweep's replicas may be short, with block errors that are lower bounds, and few, with a
scatter that two replicas which happen to agree make arbitrarily small."""


class SweepError(ValueError):
    """A bad sweep file; the message names the key, the value and what is allowed."""


# --------------------------------------------------------------------------- the sweep


@dataclass(frozen=True)
class Axis:
    """One grid key: its values, and the dimension and coordinate it becomes."""

    key: str
    dim: str
    values: tuple[Any, ...]

    @property
    def scalar(self) -> bool:
        """Whether the values are plain numbers (else: an index and a description)."""
        return all(isinstance(v, int | float | str) for v in self.values)

    def label(self, i: int) -> str:
        """Readable text of value ``i``."""
        return describe_value(self.key, self.values[i])


def point_identity(config: Config) -> str:
    """What names a state point: ``config``'s TOML without the keys a resumed run may change.

    Those keys (:data:`~drivengas.md.runner.RESUMABLE_KEYS`: the run's
    length and the checkpoint interval) change neither the gas nor its
    trajectory, so that a point's digest and its replicas' seeds
    (:func:`replica_seed`) are those of every length of the same run.
    """
    data = config.to_dict()
    for key in RESUMABLE_KEYS:
        section, name = key.split(".")
        data[section].pop(name, None)
    return tomli_w.dumps(data)


@dataclass(frozen=True)
class StatePoint:
    """One grid cell: its index on every axis and its configuration (seed: the base's).

    ``toml``: the configuration's TOML; ``identity``: :func:`point_identity`,
    whose SHA-256 is ``digest``.
    """

    index: tuple[int, ...]
    config: Config
    toml: str
    identity: str
    digest: str

    def replica_config(self, replica: int) -> Config:
        """The configuration of replica ``replica`` (its own seed, see the module docstring)."""
        return replace(self.config, seed=replica_seed(self.identity, replica, self.config.seed))


@dataclass(frozen=True)
class Sweep:
    """A validated sweep: grid axes, every state point, replicas and chunk length."""

    axes: tuple[Axis, ...]
    points: tuple[StatePoint, ...]
    replicas: int
    chunk_collisions_per_particle: float
    base_seed: int
    explicit_keys: frozenset[str] = frozenset()  # config keys the sweep file sets (base, grid)

    def describe(self, point: StatePoint) -> dict[str, str]:
        """{key: readable value} of a state point."""
        return {axis.key: axis.label(i) for axis, i in zip(self.axes, point.index, strict=True)}

    def unique_points(self) -> list[StatePoint]:
        """State points with distinct configurations (two grid cells may coincide)."""
        seen: dict[str, StatePoint] = {}
        for point in self.points:
            seen.setdefault(point.digest, point)
        return list(seen.values())


def describe_value(key: str, value: Any) -> str:
    """Short readable text of a grid value (an intruder layout: shapes and positions)."""
    if key == "intruders":
        parts = []
        for spec in value:
            t = dict(spec)
            where = f"({t.get('x', 0):g}, {t.get('y', 0):g})"
            if t.get("shape", "disk") == "disk":
                parts.append(f"disk {where} r={t.get('radius', 0):g}")
            elif t.get("shape") == "sphere":
                where = f"({t.get('x', 0):g}, {t.get('y', 0):g}, {t.get('z', 0):g})"
                parts.append(f"sphere {where} r={t.get('radius', 0):g}")
            else:
                parts.append(
                    f"ellipse {where} a={t.get('a', 0):g} b={t.get('b', 0):g} "
                    f"theta={t.get('theta', 0):g}"
                )
        return "; ".join(parts) if parts else "none"
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


def pair_distances(layouts: Sequence[Any]) -> np.ndarray | None:
    """D_AB [R] of each intruder layout of a grid, if every layout is a pair; else None."""
    distances = []
    for layout in layouts:
        if not isinstance(layout, Sequence) or len(layout) != 2:
            return None
        a, b = (dict(spec) for spec in layout)
        distances.append(
            math.sqrt(sum((float(b.get(k, 0.0)) - float(a.get(k, 0.0))) ** 2 for k in "xyz"))
        )
    return np.array(distances)


def replica_seed(identity: str, replica: int, base_seed: int = 0) -> int:
    """Seed of replica ``replica`` of the state point whose :func:`point_identity` is ``identity``.

    ``SeedSequence(entropy=base_seed, spawn_key=(h, replica))``, h the first 64
    bits of SHA-256(identity): stable across runs, machines and Python
    versions (``hash()`` is salted per process); a value in [0, 2^63).
    """
    h = int.from_bytes(hashlib.sha256(identity.encode()).digest()[:8], "big")
    sequence = np.random.SeedSequence(entropy=base_seed, spawn_key=(h, replica))
    return int(sequence.generate_state(1, dtype=np.uint64)[0] >> np.uint64(1))


def _flatten_grid(grid: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """``{"system": {"phi": [...]}}`` (TOML dotted keys) -> ``{"system.phi": [...]}``."""
    out: dict[str, Any] = {}
    for name, value in grid.items():
        path = f"{prefix}{name}"
        if isinstance(value, Mapping):
            out.update(_flatten_grid(value, path + "."))
        else:
            out[path] = value
    return out


_RESERVED = {
    *OBSERVABLES,
    *(f"{n}_{s}" for n in OBSERVABLES for s in ("err", "replica", "replica_err")),
    *REPLICA_SCALARS,
    *POINT_SCALARS,
    "replica", "seed", "finished", "n_replicas", "point_digest",
}  # fmt: skip


def _dim_name(key: str, taken: set[str]) -> str:
    """The key's last part (``phi``), or the whole key (``system_temperature``) if taken."""
    short = key.split(".")[-1]
    name = short if short not in taken and short not in _RESERVED else key.replace(".", "_")
    taken.add(name)
    return name


def sweep_from_mapping(data: Mapping[str, Any], root: Path | None = None) -> Sweep:
    """Validate a parsed sweep file (module docstring); ``root``: where ``base = "..."`` is."""
    for name in data:
        if name not in SWEEP_KEYS:
            raise SweepError(f"{name} is not a key of a sweep file (keys: {', '.join(SWEEP_KEYS)})")
    replicas = data.get("replicas", 1)
    if isinstance(replicas, bool) or not isinstance(replicas, int) or replicas < 1:
        raise SweepError(f"replicas = {replicas!r} must be an integer >= 1")
    chunk = data.get("chunk_collisions_per_particle", DEFAULT_CHUNK)
    if (
        isinstance(chunk, bool)
        or not isinstance(chunk, int | float)
        or not (math.isfinite(chunk) and chunk > 0)
    ):
        raise SweepError(
            f"chunk_collisions_per_particle = {chunk!r} must be a number in (0, inf) "
            "(collisions per particle)"
        )
    base_raw = data.get("base", {})
    if isinstance(base_raw, str):
        path = Path(base_raw)
        if not path.is_absolute() and root is not None:
            path = root / path
        try:
            base = read_toml(path, "the file")
        except ConfigError as err:
            raise SweepError(f"base = {base_raw!r}: {err}") from None
    elif isinstance(base_raw, Mapping):
        base = dict(base_raw)
    else:
        raise SweepError(f"base = {base_raw!r} must be a config table or a file name")
    grid_raw = data.get("grid", {})
    if not isinstance(grid_raw, Mapping):
        raise SweepError(f"grid = {grid_raw!r} must be a table of config keys -> lists")
    grid = _flatten_grid(grid_raw)
    taken: set[str] = set()
    axes = []
    for key, values in grid.items():
        if key not in KEY_BY_PATH:
            raise SweepError(
                f"grid.{key} is not a configuration key (known: {', '.join(KEY_BY_PATH)})"
            )
        if not isinstance(values, list) or not values:
            raise SweepError(f"grid.{key} = {values!r} must be a non-empty list of values")
        if key == "intruders" and not all(isinstance(v, list) for v in values):
            raise SweepError(
                "grid.intruders must be a list of intruder layouts, each an array of tables"
            )
        if key in RESUMABLE_KEYS:
            raise SweepError(
                f"grid.{key} cannot be a grid key: it is not part of a state point, whose "
                "replicas all run to the sweep's one length; set it in [base] (a longer "
                "length, rerun, extends them), or run one sweep per value in its own --out"
            )
        axes.append(Axis(key, _dim_name(key, taken), tuple(values)))
    if "system.phi" in grid and "system.n_particles" in grid:
        raise SweepError("grid: give system.n_particles or system.phi, not both")
    points = []
    for index in itertools.product(*(range(len(a.values)) for a in axes)):
        mapping = {k: dict(v) if isinstance(v, Mapping) else v for k, v in base.items()}
        for axis, i in zip(axes, index, strict=True):
            set_key(mapping, axis.key, axis.values[i])
        try:
            config = config_from_mapping(mapping)
        except ConfigError as err:
            where = ", ".join(f"{a.key} = {a.label(i)}" for a, i in zip(axes, index, strict=True))
            raise SweepError(f"grid point {{{where}}}: {err}" if axes else f"base: {err}") from None
        identity = point_identity(config)
        digest = hashlib.sha256(identity.encode()).hexdigest()
        points.append(StatePoint(index, config, config.to_toml(), identity, digest))
    # (the base alone need not be valid: the grid may set what it lacks, e.g. intruders
    # that fit a smaller box; with an empty grid, the one point is the base)
    explicit = frozenset(_flatten_grid(base)) | frozenset(grid)
    return Sweep(
        tuple(axes), tuple(points), replicas, float(chunk), points[0].config.seed, explicit
    )


def load_sweep(path: str | Path) -> Sweep:
    """Read and validate a sweep file (raises :class:`SweepError` naming the key)."""
    path = Path(path)
    try:
        data = read_toml(path, "sweep file")
    except ConfigError as err:
        raise SweepError(str(err)) from None
    return sweep_from_mapping(data, path.parent)


def point_dir(out: Path, point: StatePoint) -> Path:
    """Directory of a state point in the output store."""
    return Path(out) / "points" / point.digest[:16]


def replica_dir(out: Path, point: StatePoint, replica: int) -> Path:
    """Directory of one replica (checkpoint.npz, then result.nc)."""
    return point_dir(out, point) / f"replica-{replica}"


def default_drift(sweep: Sweep | Sequence[Sweep], out: str | Path) -> list[dict[str, Any]]:
    """State points in the store that differ from one of ``sweep``'s only in unset keys.

    A point in ``out`` that no sweep holds is foreign: another sweep's, or
    this one's from before a default changed (``bath.dt``'s went from 0.1
    to 0.2 mean free times, which changes the digest of every point that
    does not set it).  It is reported when its nearest point of ``sweep``
    (fewest differing keys) differs only in keys that the sweep file does
    not set: then the file cannot have asked for the difference.  Points of
    other sweeps that differ in a key this file sets (a grid of the store's
    other sweep, say) are not reported.

    Returns
    -------
    list of dict
        One per such point: ``dir`` (the point's directory), ``finished``
        (its replicas with a result), ``point`` (the nearest point's grid
        description), ``keys`` {key: (value in the store, value now)}.
    """
    sweeps = [sweep] if isinstance(sweep, Sweep) else list(sweep)
    points_dir = Path(out) / "points"
    if not points_dir.is_dir():
        return []
    ours = {point.digest[:16]: (one, point) for one in sweeps for point in one.unique_points()}
    flat_ours = {d: _flatten_grid(p.config.to_dict()) for d, (_, p) in ours.items()}
    found = []
    for directory in sorted(points_dir.iterdir()):
        toml_path = directory / "config.toml"
        if directory.name in ours or not toml_path.exists():
            continue
        try:
            theirs = _flatten_grid(
                config_from_mapping(tomllib.loads(toml_path.read_text())).to_dict()
            )
        except (ConfigError, tomllib.TOMLDecodeError):
            continue  # written by another version of the config: nothing to compare
        best: tuple[int, str, dict[str, tuple[Any, Any]]] | None = None
        for digest, flat in flat_ours.items():
            keys = sorted(set(flat) | set(theirs))
            diff = {k: (theirs.get(k), flat.get(k)) for k in keys if theirs.get(k) != flat.get(k)}
            if best is None or len(diff) < best[0]:
                best = (len(diff), digest, diff)
        if best is None or not best[2]:
            continue
        one, point = ours[best[1]]
        if any(key in one.explicit_keys for key in best[2]):
            continue
        finished = sum(1 for r in directory.glob("replica-*") if (r / RESULT_NAME).exists())
        found.append(
            {"dir": str(directory), "finished": finished, "point": one.describe(point),
             "keys": best[2]}
        )  # fmt: skip
    return found


def finished_at_length(directory: Path, config: Config) -> bool:
    """Whether the replica in ``directory`` has the result of ``config``'s run length.

    A ``result.nc`` of another length (a sweep rerun with a larger
    ``run.collisions_per_particle``, its replicas not yet extended) is not
    a result of this sweep.
    """
    path = Path(directory) / RESULT_NAME
    return path.exists() and result_is_of_length(path, config)


def unfinished_replicas(sweep: Sweep | Sequence[Sweep], out: str | Path) -> int:
    """How many replicas of ``sweep`` have no result of the sweep's length in ``out`` yet.

    Several sweeps on one store count a replica they share once.
    """
    sweeps = [sweep] if isinstance(sweep, Sweep) else list(sweep)
    replicas = {
        replica_dir(Path(out), point, r): point.config
        for one in sweeps
        for point in one.unique_points()
        for r in range(one.replicas)
    }
    return sum(not finished_at_length(d, config) for d, config in replicas.items())


# --------------------------------------------------------------------------- one task


@dataclass(frozen=True)
class ChunkResult:
    """What a task reports: where its replica stands, and what this call did."""

    finished: bool
    step: int
    total_steps: int
    collisions: int
    wall_seconds: float
    cpu_seconds: float


def run_chunk(
    config: Config, directory: str, until_step: int, checkpoint_seconds: float | None = None
) -> ChunkResult:
    """One task: resume the replica in ``directory`` (if checkpointed), run to ``until_step``.

    Idempotent: a replica already past ``until_step`` returns at once, one
    with the result of this length (:func:`finished_at_length`) is not
    touched.  The checkpoint stays beside the result, so that a longer
    ``run.collisions_per_particle`` extends the replica.  A replica with
    only the pickled checkpoint of an earlier drivengas starts afresh (the
    pickle is not loaded) and reaches the same bits.

    Raises
    ------
    ValueError
        If the replica has a result of another length and no checkpoint to
        continue from.
    """
    out = Path(directory)
    per_step, n_equil, _, n_measure = run_steps(config)
    total = n_equil + n_measure
    if finished_at_length(out, config):
        return ChunkResult(True, total, total, 0, 0.0, 0.0)
    if (out / RESULT_NAME).exists() and not (out / CHECKPOINT_NAME).exists():
        raise ValueError(_no_checkpoint_message(out, config))
    steps: list[int] = []

    def count(progress: Any) -> None:
        steps.append(progress.step)

    wall0, cpu0 = time.perf_counter(), time.thread_time()
    output = run_simulation(
        config,
        out,
        resume=(out / CHECKPOINT_NAME).exists(),
        progress=count,
        checkpoint_seconds=checkpoint_seconds,
        until_step=until_step,
    )
    wall, cpu = time.perf_counter() - wall0, time.thread_time() - cpu0
    done = (steps[-1] - steps[0] + 1) * per_step if steps else 0
    if isinstance(output, Unfinished):
        return ChunkResult(False, output.step, output.total_steps, done, wall, cpu)
    return ChunkResult(True, total, total, done, wall, cpu)


def _no_checkpoint_message(directory: Path, config: Config) -> str:
    length = result_length(directory / RESULT_NAME)
    return (
        f"{directory} holds the result of a run of run.collisions_per_particle = "
        f"{length:g}, not {config.collisions_per_particle:g}, and no checkpoint to continue "
        "it from (a drivengas before 0.2 removed it when the replica finished): set "
        f"run.collisions_per_particle = {length:g} again, or use another --out"
    )


def replica_status(config: Config, directory: Path, total_steps: int) -> tuple[int, bool]:
    """(steps run, done) of the replica in ``directory``, for ``config``'s run.

    The steps are its checkpoint's: ``total_steps`` (the steps of
    ``config``'s run) for a replica with the result of this length, which
    alone is done; 0 for one not started (or whose checkpoint cannot be
    read: its task reports that).

    Raises
    ------
    SweepError
        If the checkpoint is past the end of ``config``'s run (a sweep
        rerun with a smaller ``run.collisions_per_particle``), or the
        replica has a result of another length and no checkpoint.
    """
    from drivengas.md import checkpoint as ckpt

    if finished_at_length(directory, config):
        return total_steps, True
    path = directory / CHECKPOINT_NAME
    if not path.exists():
        if (directory / RESULT_NAME).exists():
            raise SweepError(_no_checkpoint_message(directory, config))
        return 0, False
    try:
        step = int(ckpt.read_checkpoint(path).run["step"])
    except (ckpt.CheckpointError, KeyError, TypeError, ValueError):
        return 0, False
    if step > total_steps:
        raise SweepError(
            f"run.collisions_per_particle = {config.collisions_per_particle:g} ends the run "
            f"at step {total_steps}, but {path} is at step {step}: a sweep's replicas "
            "cannot be shortened past what they have run; give a length at or beyond "
            "theirs, or use another --out"
        )
    return step, False


# --------------------------------------------------------------------------- the driver


@dataclass
class SweepProgress:
    """What a progress display needs after each task."""

    tasks_done: int
    tasks_total: int
    collisions_per_second: float
    seconds_left: float
    failed: int


@dataclass
class SweepReport:
    """What :func:`run_sweep` did."""

    points: int
    replicas: int
    skipped: int = 0
    finished: int = 0
    tasks: int = 0
    collisions: int = 0
    wall_seconds: float = 0.0
    cpu_seconds: float = 0.0
    failures: list[dict[str, Any]] = field(default_factory=list)

    @property
    def collisions_per_second(self) -> float:
        """Collisions per wall-clock second, summed over the workers."""
        return self.collisions / self.wall_seconds if self.wall_seconds > 0 else math.nan

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {
            "points": self.points,
            "replicas": self.replicas,
            "skipped": self.skipped,
            "finished": self.finished,
            "tasks": self.tasks,
            "collisions": self.collisions,
            "wall_seconds": self.wall_seconds,
            "cpu_seconds": self.cpu_seconds,
            "collisions_per_second": None  # JSON has no NaN
            if math.isnan(self.collisions_per_second)
            else self.collisions_per_second,
            "failed": len(self.failures),
            "failures": self.failures,
        }


@dataclass
class _Job:
    point: StatePoint
    replica: int
    config: Config
    directory: Path
    per_step: int
    total_steps: int
    chunk_steps: int
    description: dict[str, str] = field(default_factory=dict)
    step: int = 0
    done: bool = False  # the result of this length is there (replica_status)

    def chunks_done(self, finished: bool) -> int:
        n = self.step / self.chunk_steps
        return math.ceil(n) if finished else int(n)

    def next_target(self) -> int:
        return (self.step // self.chunk_steps + 1) * self.chunk_steps


def _jobs(sweeps: Sequence[Sweep], out: Path) -> list[_Job]:
    """Every replica of every sweep once (sweeps sharing a store may share state points)."""
    jobs: dict[Path, _Job] = {}
    for sweep in sweeps:
        for point in sweep.unique_points():
            for r in range(sweep.replicas):
                directory = replica_dir(out, point, r)
                config = point.replica_config(r)
                if directory in jobs:
                    length = jobs[directory].config.collisions_per_particle
                    if length != config.collisions_per_particle:
                        raise SweepError(
                            f"two sweeps on {out} share the state point {point.digest[:16]} "
                            f"at run.collisions_per_particle = {length:g} and "
                            f"{config.collisions_per_particle:g}: a replica has one length; "
                            "give the sweeps the same one"
                        )
                    continue
                per_step, n_equil, _, n_measure = run_steps(config)
                chunk = max(1, round(sweep.chunk_collisions_per_particle / config.sample_every))
                jobs[directory] = _Job(
                    point, r, config, directory, per_step, n_equil + n_measure, chunk,
                    sweep.describe(point),
                )  # fmt: skip
    return list(jobs.values())


def run_sweep(
    sweep: Sweep | Sequence[Sweep],
    out: str | Path,
    client: Any,
    progress: Callable[[SweepProgress], None] | None = None,
    retries: int = 2,
    checkpoint_seconds: float | None = None,
) -> SweepReport:
    """Run every unfinished replica of ``sweep`` on the Dask ``client``; results into ``out``.

    Tasks are submitted as chunks complete: each replica is a chain of
    :func:`run_chunk` tasks, the next submitted when the previous returns,
    with a higher priority than replicas not yet started (so that replicas
    finish one after another rather than all at the end).  A
    task that raises is retried ``retries`` times by Dask (a lost worker's
    task is rescheduled by the scheduler and resumes from the last
    checkpoint); a task that still fails is recorded in
    ``SweepReport.failures`` with its state point, replica and error, and the
    other replicas go on.  Does not merge: see :func:`merge_sweep`.

    Several sweeps may share one store (``sweep`` a sequence): a replica
    that two of them hold (the same state point and replica number) runs
    once, and jobs are submitted in the order of the sweeps.
    """
    from distributed import as_completed

    out = Path(out)
    sweeps = [sweep] if isinstance(sweep, Sweep) else list(sweep)
    jobs = _jobs(sweeps, out)
    for job in jobs:  # before anything is written: a shortened sweep is refused
        job.step, job.done = replica_status(job.config, job.directory, job.total_steps)
    for job in jobs:
        target = point_dir(out, job.point) / "config.toml"
        if not target.exists() or target.read_bytes() != job.point.toml.encode():
            io.atomic_write_bytes(target, job.point.toml.encode())
    report = SweepReport(
        sum(len(one.points) for one in sweeps), max(one.replicas for one in sweeps)
    )
    tasks_total = sum(math.ceil(j.total_steps / j.chunk_steps) for j in jobs)
    tasks_done = 0
    remaining: dict[int, int] = {}
    token = uuid.uuid4().hex[:8]
    futures: dict[Any, _Job] = {}

    def submit(job: _Job) -> Any:
        target = job.next_target()
        future = client.submit(
            run_chunk,
            job.config,
            str(job.directory),
            target,
            checkpoint_seconds,
            key=f"drivengas-chunk-{job.point.digest[:12]}-r{job.replica}-s{target}-{token}",
            retries=retries,
            pure=False,
            priority=target,  # a replica's next chunk before fresh starts: depth first
        )
        futures[future] = job
        return future

    start = time.perf_counter()
    pending = []
    for i, job in enumerate(jobs):
        if job.done:
            report.skipped += 1
            tasks_done += job.chunks_done(True)
            continue
        tasks_done += job.chunks_done(False)
        remaining[i] = (job.total_steps - job.step) * job.per_step
        pending.append(submit(job))
    index = {id(job): i for i, job in enumerate(jobs)}
    if progress is not None:
        progress(SweepProgress(tasks_done, tasks_total, 0.0, math.inf, 0))
    queue = as_completed(pending)
    try:
        for future in queue:
            job = futures.pop(future)
            before = job.chunks_done(False)
            try:
                result: ChunkResult = future.result()
            except Exception as err:  # noqa: BLE001 - any task error is reported, the rest go on
                report.failures.append(
                    {
                        "point": job.description,
                        "digest": job.point.digest[:16],
                        "replica": job.replica,
                        "seed": job.config.seed,
                        "error": f"{type(err).__name__}: {err}",
                    }
                )
                remaining.pop(index[id(job)], None)
                continue
            finally:
                future.release()
            job.step = result.step
            report.tasks += 1
            report.collisions += result.collisions
            report.cpu_seconds += result.cpu_seconds
            tasks_done += job.chunks_done(result.finished) - before
            remaining[index[id(job)]] = (job.total_steps - job.step) * job.per_step
            if result.finished:
                report.finished += 1
                remaining.pop(index[id(job)], None)
            else:
                queue.add(submit(job))
            if progress is not None:
                elapsed = time.perf_counter() - start
                rate = report.collisions / elapsed if elapsed > 0 else math.nan
                left = sum(remaining.values()) / rate if rate > 0 else math.inf
                progress(SweepProgress(tasks_done, tasks_total, rate, left, len(report.failures)))
    finally:
        for future in list(futures):
            future.cancel()
    report.wall_seconds = time.perf_counter() - start
    return report


# --------------------------------------------------------------------------- merging


def merge_sweep(sweep: Sweep, out: str | Path, write: bool = True) -> xr.Dataset:
    """One Dataset over the grid from the finished replicas in ``out`` (``OUT/sweep.nc``).

    Per replica: each observable's mean over the run (``name_replica``) and
    its block-averaged standard error (``name_replica_err``, correlation in
    time).  Merged: the mean of the replica means (``name``) and its standard
    error (``name_err``): when R >= 2 replicas finished, the larger of the
    scatter of the replica means over sqrt(R) and the propagated error
    sqrt(sum sigma_r^2) / R (:data:`REPLICA_ERROR`), else the one replica's
    block error.
    Missing replicas are NaN; ``n_replicas`` counts the finished ones.
    """
    out = Path(out)
    shape = tuple(len(a.values) for a in sweep.axes)
    R = sweep.replicas
    nan = np.full((*shape, R), np.nan)
    per_replica = {name: nan.copy() for name in OBSERVABLES}
    per_replica_err = {name: nan.copy() for name in OBSERVABLES}
    scalars = {name: nan.copy() for name in REPLICA_SCALARS}
    point_values = {name: np.full(shape, np.nan) for name in POINT_SCALARS}
    seeds = np.zeros((*shape, R), dtype=np.int64)
    done = np.zeros((*shape, R), dtype=bool)
    for point in sweep.points:
        for r in range(R):
            seeds[(*point.index, r)] = point.replica_config(r).seed
            path = replica_dir(out, point, r) / RESULT_NAME
            if not path.exists():
                continue
            attrs = io.read_attributes(path)
            if not summary_is_of_length(attrs, point.config):  # not this sweep's result
                continue
            where = (*point.index, r)
            done[where] = True
            for name in OBSERVABLES:
                per_replica[name][where] = attrs.get(name, np.nan)
                per_replica_err[name][where] = attrs.get(f"{name}_err", np.nan)
            for name in REPLICA_SCALARS:
                scalars[name][where] = attrs.get(name, np.nan)
            for name in POINT_SCALARS:
                point_values[name][point.index] = attrs.get(name, np.nan)
    dims = tuple(a.dim for a in sweep.axes)
    rdims = (*dims, "replica")
    n_done = done.sum(axis=-1)
    data: dict[str, Any] = {}
    for name, (units, long_name) in OBSERVABLES.items():
        values, errors = per_replica[name], per_replica_err[name]
        merged = combine_replicas(values, errors, error=REPLICA_ERROR)
        mean, err = merged.mean, merged.error
        data[name] = (dims, mean, {"units": units, "long_name": long_name + ", replicas merged"})
        data[f"{name}_err"] = (
            dims,
            err,
            {
                "units": units,
                "long_name": f"standard error of {name}: the larger of replica scatter / "
                "sqrt(R) and sqrt(sum of the replicas' squared errors) / R (R >= 2), else "
                "the block-averaged error of the one replica",
            },
        )
        data[f"{name}_replica"] = (rdims, values, {"units": units, "long_name": long_name})
        data[f"{name}_replica_err"] = (
            rdims,
            errors,
            {"units": units, "long_name": f"block-averaged standard error of {name}_replica"},
        )
    for name, (units, long_name) in REPLICA_SCALARS.items():
        data[name] = (rdims, scalars[name], {"units": units, "long_name": long_name})
    for name, (units, long_name) in POINT_SCALARS.items():
        data[name] = (dims, point_values[name], {"units": units, "long_name": long_name})
    data["n_replicas"] = (dims, n_done.astype(np.int64), {"long_name": "finished replicas"})
    data["seed"] = (rdims, seeds, {"long_name": "run.seed of each replica"})
    data["finished"] = (rdims, done.astype(np.int8), {"long_name": "replica finished (1)"})
    data["point_digest"] = (
        dims,
        np.array([p.digest[:16] for p in sweep.points], dtype=object).reshape(shape)
        if shape
        else np.array(sweep.points[0].digest[:16], dtype=object),
        {"long_name": "directory of the state point under OUT/points"},
    )
    coords: dict[str, Any] = {"replica": ("replica", np.arange(R))}
    for axis in sweep.axes:
        attrs = {"config_key": axis.key, "units": KEY_BY_PATH[axis.key].unit}
        if axis.scalar:
            coords[axis.dim] = (axis.dim, list(axis.values), attrs)
        else:
            coords[axis.dim] = (axis.dim, np.arange(len(axis.values)), attrs)
            coords[f"{axis.dim}_description"] = (
                axis.dim,
                np.array([axis.label(i) for i in range(len(axis.values))], dtype=object),
            )
            distances = pair_distances(axis.values) if axis.key == "intruders" else None
            if distances is not None:
                coords[f"{axis.dim}_distance"] = (
                    axis.dim,
                    distances,
                    {"units": "R", "long_name": "D_AB, the distance between the centres of "
                     "the layout's two intruders (as given, not the periodic image)"},
                )  # fmt: skip
    ds = xr.Dataset(
        data,
        coords=coords,
        attrs={
            "replicas": R,
            "chunk_collisions_per_particle": sweep.chunk_collisions_per_particle,
            "base_seed": sweep.base_seed,
            "grid_keys": ", ".join(a.key for a in sweep.axes),
            "seed_rule": "SeedSequence(entropy=base_seed, spawn_key=(sha256(point TOML "
            "without the run's length)[:8], r))",
        },
    )
    if write:
        io.write_dataset(ds, out / MERGED_NAME, config={"grid": [a.key for a in sweep.axes]})
    return ds


# --------------------------------------------------------------------------- clusters


@contextmanager
def _workers_ignore_interrupts() -> Iterator[None]:
    """Start processes that ignore SIGINT: Ctrl-C is the parent's to handle.

    A terminal sends Ctrl-C's SIGINT to every process of the foreground group,
    the local cluster's workers too, and each would die printing a traceback while
    the parent checkpoints and closes the cluster.  A signal ignored when a
    process is spawned stays ignored in it (Python installs its own SIGINT
    handler only where SIGINT is not ignored), so the workers are started with
    SIGINT ignored and the parent's handler is put back at once.  Outside the
    main thread, where no handler can be set, nothing changes.
    """
    try:
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    except ValueError:  # not the main thread
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


@contextmanager
def dask_client(
    scheduler: str | None = None,
    workers: int | None = None,
    slurm: Mapping[str, Any] | None = None,
    dashboard_address: str | None = ":0",
) -> Iterator[Any]:
    """A Dask client: a running ``scheduler`` address, a Slurm cluster, or a LocalCluster.

    The LocalCluster has ``workers`` worker processes (default: one per core
    available), one thread each, with :data:`WORKER_ENV`.  ``slurm`` is
    passed to ``dask_jobqueue.SLURMCluster`` (defaults: one core, one
    process, 2 GB per job, the dashboard on ``dashboard_address``) and
    ``workers`` jobs are started, their scripts exporting :data:`WORKER_ENV`.
    """
    import dask
    from distributed import Client, LocalCluster

    if scheduler is not None:
        try:
            client = Client(scheduler)
        except (OSError, TimeoutError) as err:  # no scheduler there, or none answering
            raise SweepError(
                f"--scheduler = {scheduler!r}: no Dask scheduler answers ({err})"
            ) from None
        try:
            yield client
        finally:
            client.close()
        return
    if slurm is not None:
        try:
            from dask_jobqueue import SLURMCluster
        except ImportError:
            raise SweepError(
                "--slurm needs dask-jobqueue: pip install 'drivengas[slurm]'"
            ) from None
        options = {"cores": 1, "processes": 1, "memory": "2GB", **slurm}
        # a free port for the dashboard (8787 is taken by any other Dask on the machine)
        options["scheduler_options"] = {
            "dashboard_address": dashboard_address,
            **options.get("scheduler_options", {}),
        }
        prologue = [f"export {k}={v}" for k, v in WORKER_ENV.items()]
        options["job_script_prologue"] = [*prologue, *options.get("job_script_prologue", [])]
        cluster: Any = SLURMCluster(**options)
        cluster.scale(jobs=workers or 1)
    else:
        n = workers or len(os.sched_getaffinity(0))
        with dask.config.set(WORKER_DASK_CONFIG), _workers_ignore_interrupts():
            cluster = LocalCluster(
                n_workers=n,
                threads_per_worker=1,
                processes=True,
                env=dict(WORKER_ENV),
                dashboard_address=dashboard_address,
            )
    client = Client(cluster)
    try:
        yield client
    finally:
        client.close()
        cluster.close()


def parse_slurm_options(items: Sequence[str]) -> dict[str, Any]:
    """``key=value`` items (values read as TOML, else kept as text) for SLURMCluster."""
    options: dict[str, Any] = {}
    for item in items:
        if "=" not in item:
            raise SweepError(f"--slurm-option {item!r} must look like key=value")
        key, raw = (part.strip() for part in item.split("=", 1))
        try:
            options[key] = tomllib.loads(f"v = {raw}")["v"]
        except tomllib.TOMLDecodeError:
            options[key] = raw
    return options
