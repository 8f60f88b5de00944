"""What ``drivengas reproduce`` simulates, and how long, for a given budget.

Contract: :class:`Setup` names the state points (the paper's reference state
and the variations of its Figs. 2, 3, 6 plus the bath step); :func:`studies`
turns a setup and a run length into the sweeps that share one store;
:func:`plan_reproduction` chooses that run length from the budget and a
measured throughput (:func:`calibrate`), capped at the paper's statistics.

Run length.  Every replica of every state point measures the same number of
collisions per particle (cpp), ``Plan.collisions_per_particle``, after
``Setup.equilibration`` cpp from a random start, so that a state point
shared by two studies (the reference state is the D_AB = 30 R point of Fig. 3a,
a point of Fig. 3b, the default-dt point of the bath-step study and the
alpha_wall = alpha point of the boundary study) is the same configuration,
hence the same replicas, in all of them.  The reference
state runs ``Setup.reference_replicas`` replicas, the others
``Setup.replicas``.  The cost of the plan is

    collisions = sum over (state point, replica) of N_p / 2 x (cpp + equilibration)

(an undriven replica counted at :data:`UNDRIVEN_COST` of that, its collisions
being cheaper)
and cpp is the largest multiple of the interval tau for which that cost fits
into the budget at the calibrated rate (collisions per second per worker,
measured with all workers running at once, measurement included) times the
workers times :data:`EFFICIENCY`, after the fixed costs: the time already
spent (starting the workers, loading or compiling the engine, the
calibration itself), every task's overhead outside the event loop (reading
and writing its checkpoint, writing a finished replica's results: measured
by the calibration, :class:`Calibration`) and :data:`RESERVE_SECONDS` for
theory and report.  It is never more than the paper's statistics at the
reference state (10^4 intervals of tau = 250 cpp over all its replicas),
nor less than :data:`MIN_INTERVALS` intervals per replica.

The shortest budget.  A budget below the shortest plan (``Plan.short``) is
refused by :func:`drivengas.reproduce.reproduce` before any study runs,
naming ``Plan.shortest_budget_minutes``: the fixed costs plus the shortest
plan's simulations at the calibrated rate, times :data:`BUDGET_MARGIN`
(the next calibration measures another rate), rounded up to 0.1 min.  It
can be known only after the calibration, which is therefore the one thing a
refused reproduction spends time on.
"""

from __future__ import annotations

import math
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from drivengas import reference
from drivengas.config import KEY_BY_PATH, config_from_mapping
from drivengas.sweep import Sweep, sweep_from_mapping

PAPER_INTERVALS = 10_000
"""Intervals tau behind the paper's F_0 (its Sec. V B: "more than 10^4")."""
EFFICIENCY = 0.9
"""Fraction of the calibrated rate (workers running side by side) a sweep is planned to reach.

What is lost: Dask's own threads, chunk checkpoints, and workers idle at the
end while the last replicas finish (benchmarks/sweep.py measures the first
two at 0.90-0.91 of plain processes)."""
RESERVE_SECONDS = 45.0
"""Wall time kept for the theory curves, figures and report after the simulations.

Measured: about 25 s at the default setup on a 2-core machine (merging the
studies ~15 s, figures ~5 s, theory ~3 s)."""
BUDGET_MARGIN = 1.1
"""Factor on the shortest plan's cost in the budget a refusal names: the calibrated
rate of two invocations differs by several per cent on an idle machine (by far more
when other work shares it)."""
MIN_INTERVALS = 4
"""Fewest force intervals per replica (block averaging needs four blocks)."""
CHUNKS_PER_REPLICA = 4
"""Tasks per replica: a lost worker costs at most a quarter of a replica."""

STUDIES = (
    "reference", "distance", "phi", "ellipse", "dt", "alpha_wall", "equilibrium_distance",
    "equilibrium_phi",
)  # fmt: skip
EQUILIBRIUM: dict[str, Any] = {"system.alpha": 1.0, "bath.noise": 0.0, "system.temperature": 1.0}
"""Keys that turn a state point into its equilibrium partner: elastic, undriven, at T = 1."""
UNDRIVEN_COST = 0.5
"""Cost of an undriven collision relative to a driven one in the plan (no bath steps: the
engine benchmark measures about 3x the driven rate, so this is conservative)."""


@dataclass(frozen=True)
class Setup:
    """The state points of a reproduction: the paper's reference state and its variations.

    Lengths in R, angles in degrees, ``phis`` are ``system.phi`` values
    (N pi R^2 / L^2, the paper's), rounded to whole particles; the reference
    state's own values are added to each list.  ``extra`` holds further
    configuration keys (as for ``--set``) for every state point.

    Every run starts from random positions at ``initial_temperature`` (in
    units of the reference state's T_MF; the noise Gamma is the one that
    gives T_MF = 1 at the reference), so that Fig. 2a shows the gas cooling
    into its steady state; equilibration (500 cpp) is ~50 times longer than
    that relaxation.  At the other densities of the phi study the same Gamma
    gives another T_MF, in whose units their results are.

    ``alpha_walls`` are ``system.alpha_wall`` values, the restitution of
    gas-intruder collisions, of the boundary study at the reference state
    (the theory has no such parameter; the reference's own value, alpha
    unless ``extra`` sets it, is added).

    With ``equilibrium`` (default), every point of the distance and phi
    studies also runs as its equilibrium partner (:data:`EQUILIBRIUM`:
    elastic, undriven, T = 1): the force a gas of that density exerts
    without driving, the structural (depletion) force that the theory's
    ``nonequilibrium`` reading leaves out by construction.
    """

    box: float = reference.BOX
    n_particles: int = reference.N_PARTICLES
    alpha: float = reference.ALPHA
    intruder_radius: float = reference.INTRUDER_RADIUS
    distance: float = reference.DISTANCE
    distances: tuple[float, ...] = (24.0, 40.0, 55.0, 75.0)
    phis: tuple[float, ...] = (0.10, 0.35, 0.45, 0.55, 0.65)
    ellipse_a: float = 10.0
    ellipse_b: float = 5.0
    orientations: tuple[tuple[float, float], ...] = ((0.0, 0.0), (45.0, 45.0), (90.0, 90.0),
                                                     (45.0, 135.0))  # fmt: skip
    dts: tuple[float, ...] = (0.05, 0.2, 0.4)
    alpha_walls: tuple[float, ...] = (0.6, 0.8, 0.9, 1.0)
    replicas: int = 2
    reference_replicas: int = 8
    initial_temperature: float = 4.0
    equilibration: float = 500.0
    interval: float = 250.0
    seed: int = 0
    theory_points: int = 60
    equilibrium: bool = True
    extra: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.replicas < 1 or self.reference_replicas < self.replicas:
            raise ValueError(
                f"replicas = {self.replicas} must be >= 1 and reference_replicas = "
                f"{self.reference_replicas} >= replicas (the reference state is one of each study)"
            )

    @property
    def dt(self) -> float:
        """The bath step of every study but the dt study [mean free times]."""
        return float(self.extra.get("bath.dt", KEY_BY_PATH["bath.dt"].default))

    @property
    def phi(self) -> float:
        """system.phi of the reference state."""
        return self.n_particles * math.pi / self.box**2

    def particle_numbers(self) -> list[int]:
        """N of the phi study, the reference's included, ascending."""
        return sorted({self.n_particles} | {round(p * self.box**2 / math.pi) for p in self.phis})

    def distance_values(self) -> list[float]:
        """D_AB of the distance study, the reference's included, ascending."""
        return sorted({self.distance, *self.distances})

    def dt_values(self) -> list[float]:
        """Bath steps of the dt study, the default included, ascending."""
        return sorted({self.dt, *self.dts})

    @property
    def alpha_wall(self) -> float:
        """system.alpha_wall of the reference state (``alpha`` unless ``extra`` sets it)."""
        value = self.extra.get("system.alpha_wall")
        return float(self.alpha if value is None else value)

    def alpha_wall_values(self) -> list[float]:
        """system.alpha_wall of the boundary study, the reference's included, ascending."""
        return sorted({self.alpha_wall, *(float(a) for a in self.alpha_walls)})

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form (stored in ``plan.json``)."""
        data = asdict(self)
        data["extra"] = dict(self.extra)
        data["orientations"] = [list(o) for o in self.orientations]
        for key in ("distances", "phis", "dts", "alpha_walls"):
            data[key] = list(data[key])
        return data

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Setup:
        """Inverse of :meth:`to_dict`."""
        values = dict(data)
        values["orientations"] = tuple(tuple(o) for o in values["orientations"])
        for key in ("distances", "phis", "dts", "alpha_walls"):
            if key in values:  # a setup stored before a study existed takes its default
                values[key] = tuple(values[key])
        return cls(**values)


def pair_intruders(
    setup: Setup,
    distance: float | None = None,
    shape: str = "disk",
    theta_a: float = 0.0,
    theta_b: float = 0.0,
) -> list[dict[str, Any]]:
    """Intruders A and B centred in the box on a line along x, ``distance`` apart.

    Disks of radius ``setup.intruder_radius``, or ellipses of semi-axes
    ``setup.ellipse_a`` and ``ellipse_b`` at angles ``theta_a``,
    ``theta_b`` [degrees] from x (config tables, as in a TOML file).
    """
    d = setup.distance if distance is None else distance
    centre = 0.5 * setup.box
    out = []
    for x, theta in ((centre - 0.5 * d, theta_a), (centre + 0.5 * d, theta_b)):
        body: dict[str, Any] = {"shape": shape, "x": x, "y": centre}
        if shape == "disk":
            body["radius"] = setup.intruder_radius
        else:
            body.update(a=setup.ellipse_a, b=setup.ellipse_b, theta=theta)
        out.append(body)
    return out


def base_config(setup: Setup, collisions_per_particle: float) -> dict[str, Any]:
    """The reference state's configuration mapping with the plan's run length."""
    from drivengas.config import set_key
    from drivengas.md.runner import noise_of

    system = {"n_particles": setup.n_particles, "box": setup.box, "alpha": setup.alpha}
    # Gamma by the runner's own rule for T_MF = 1 at the reference state (phi_gas)
    noise = noise_of(config_from_mapping({"system": {**system, "temperature": 1.0},
                                          "intruders": pair_intruders(setup)}))  # fmt: skip
    data: dict[str, Any] = {
        "system": {**system, "temperature": setup.initial_temperature},
        "bath": {"noise": noise},
        "intruders": pair_intruders(setup),
        "run": {
            "collisions_per_particle": collisions_per_particle,
            "equilibration": setup.equilibration,
            "interval": setup.interval,
            "seed": setup.seed,
        },
    }
    for key, value in setup.extra.items():
        set_key(data, key, value)
    return data


def _grids(setup: Setup) -> dict[str, tuple[dict[str, list[Any]], int, dict[str, Any]]]:
    """Study -> (grid of config keys, replicas, keys set on the base)."""
    ellipses = [
        pair_intruders(setup, shape="ellipse", theta_a=ta, theta_b=tb)
        for ta, tb in setup.orientations
    ]
    distance = {"intruders": [pair_intruders(setup, d) for d in setup.distance_values()]}
    phi = {"system.n_particles": setup.particle_numbers()}
    grids: dict[str, tuple[dict[str, list[Any]], int, dict[str, Any]]] = {
        "reference": ({}, setup.reference_replicas, {}),
        "distance": (distance, setup.replicas, {}),
        "phi": (phi, setup.replicas, {}),
        "ellipse": ({"intruders": ellipses}, setup.replicas, {}),
        "dt": ({"bath.dt": setup.dt_values()}, setup.replicas, {}),
        "alpha_wall": ({"system.alpha_wall": setup.alpha_wall_values()}, setup.replicas, {}),
    }
    if setup.equilibrium:
        grids["equilibrium_distance"] = (distance, setup.replicas, EQUILIBRIUM)
        grids["equilibrium_phi"] = (phi, setup.replicas, EQUILIBRIUM)
    return grids


def studies(
    setup: Setup, collisions_per_particle: float, chunk_collisions_per_particle: float
) -> dict[str, Sweep]:
    """The sweeps of a reproduction, by study name (:data:`STUDIES`); one store holds them all."""
    from drivengas.config import set_key

    out = {}
    for name, (grid, replicas, overrides) in _grids(setup).items():
        base = base_config(setup, collisions_per_particle)
        for key, value in overrides.items():
            set_key(base, key, value)
        out[name] = sweep_from_mapping(
            {
                "base": base,
                "grid": grid,
                "replicas": replicas,
                "chunk_collisions_per_particle": chunk_collisions_per_particle,
            }
        )
    return out


def unique_runs(sweeps: Sequence[Sweep]) -> list[tuple[int, int, bool]]:
    """(N, replica, driven) of every replica the sweeps run, each shared replica once."""
    seen: dict[tuple[str, int], tuple[int, bool]] = {}
    for sweep in sweeps:
        for point in sweep.unique_points():
            driven = point.config.noise != 0.0
            for r in range(sweep.replicas):
                seen.setdefault((point.digest, r), (point.config.n_particles, driven))
    return [(n, r, driven) for (_, r), (n, driven) in seen.items()]


@dataclass(frozen=True)
class Plan:
    """The run length chosen for a budget (module docstring), with what it rests on.

    Attributes
    ----------
    budget_minutes : float
        The wall-time budget asked for [min].
    workers : int
        Dask workers the plan counts on.
    rate : float
        Calibrated collisions per wall second of one process [1/s].
    collisions_per_particle : float
        Measured cpp of every replica, after ``equilibration``.
    chunk_collisions_per_particle : float
        cpp per Dask task.
    runs : int
        Replicas over all state points (shared ones once).
    collisions : float
        Planned disk-disk collisions in all (undriven ones weighted by
        :data:`UNDRIVEN_COST`).
    minutes : float
        Planned simulation wall time [min].
    reference_intervals : int
        Force intervals at the reference state over its replicas.
    paper_fraction : float
        reference_intervals / the paper's 10^4.
    short : bool
        The budget is smaller than the shortest plan (which runs only when
        asked for: ``reproduce(..., allow_short=True)``).
    task_seconds : float
        Calibrated wall time of one task outside the event loop [s].
    tasks : int
        Tasks of the plan over all replicas.
    fixed_seconds : float
        Wall time counted before the simulations: already spent at planning,
        plus :data:`RESERVE_SECONDS` [s] (the tasks' overhead is in ``minutes``).
    shortest_budget_minutes : float
        The smallest budget that gives a plan that is not short, with
        :data:`BUDGET_MARGIN`, rounded up to 0.1 min [min] (module docstring).
    """

    budget_minutes: float
    workers: int
    rate: float
    collisions_per_particle: float
    chunk_collisions_per_particle: float
    runs: int
    collisions: float
    minutes: float
    reference_intervals: int
    paper_fraction: float
    short: bool
    # defaults: plans stored before these were recorded
    task_seconds: float = 0.0
    tasks: int = 0
    fixed_seconds: float = 0.0
    shortest_budget_minutes: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return asdict(self)

    def describe(self, setup: Setup) -> str:
        """One paragraph: the run lengths and what they are worth."""
        text = (
            f"{self.runs} replicas of {self.collisions_per_particle:.0f} collisions per particle "
            f"(+ {setup.equilibration:.0f} of equilibration) each, {self.collisions:.3g} "
            f"collisions, about {self.minutes:.1f} min on {self.workers} worker(s) at "
            f"{self.rate:.3g} collisions/s each (calibrated); the reference state gets "
            f"{self.reference_intervals} intervals of {setup.interval:g} cpp, "
            f"{100 * self.paper_fraction:.3g} % of the paper's 10^4"
        )
        if self.short:
            shortest = (
                f", --budget {self.shortest_budget_minutes:g} here"
                if self.shortest_budget_minutes > 0
                else ""
            )
            text += (
                f"; the budget of {self.budget_minutes:g} min is below the shortest plan "
                f"({MIN_INTERVALS} intervals per replica{shortest}), which runs instead"
            )
        return text + "."

    def refusal(self, setup: Setup) -> str:
        """Why the budget is too small and which one works (meant for a ``short`` plan)."""
        return (
            f"--budget = {self.budget_minutes:g} min is below the shortest plan at the "
            f"engine speed measured now ({MIN_INTERVALS} intervals of {setup.interval:g} "
            f"collisions per particle per replica, {self.runs} replicas): "
            f"{self.fixed_seconds - RESERVE_SECONDS:.0f} s "
            f"to start {self.workers} worker(s) and calibrate, {60.0 * self.minutes:.0f} s of "
            f"simulation ({self.tasks} tasks at the calibrated {self.rate:.3g} collisions/s "
            f"per worker), {RESERVE_SECONDS:.0f} s for theory, figures and report; give "
            f"--budget {self.shortest_budget_minutes:g} or more"
        )


def plan_reproduction(
    setup: Setup,
    budget_minutes: float,
    rate: float,
    workers: int,
    spent_seconds: float = 0.0,
    task_seconds: float = 0.0,
) -> Plan:
    """The run length that fits ``budget_minutes`` (module docstring).

    ``rate`` [collisions / s of one worker] and ``task_seconds`` [s per
    task] as :func:`calibrate` measures them; ``spent_seconds`` [s]: wall
    time already spent by this invocation.
    """
    if not (budget_minutes > 0 and math.isfinite(budget_minutes)):
        raise ValueError(f"budget = {budget_minutes!r} minutes must be positive")
    if not (rate > 0 and math.isfinite(rate)) or workers < 1:
        raise ValueError(f"rate = {rate!r} and workers = {workers!r} must be positive")
    if not (task_seconds >= 0 and math.isfinite(task_seconds)):
        raise ValueError(f"task_seconds = {task_seconds!r} must be >= 0")
    # The cost per cpp does not depend on the run length: count it on a probe plan.
    runs = unique_runs(list(studies(setup, setup.interval, setup.interval).values()))
    # driven-collision equivalents per cpp, all replicas
    per_cpp = sum(n * (1.0 if driven else UNDRIVEN_COST) for n, _, driven in runs) / 2.0
    throughput = rate * workers * EFFICIENCY
    fixed = spent_seconds + RESERVE_SECONDS
    # at most CHUNKS_PER_REPLICA tasks per replica (the chunks are rounded up)
    overhead = CHUNKS_PER_REPLICA * len(runs) * task_seconds / workers
    fit = (budget_minutes * 60.0 - fixed - overhead) * throughput / per_cpp - setup.equilibration
    cap = PAPER_INTERVALS * setup.interval / setup.reference_replicas
    shortest = MIN_INTERVALS * setup.interval
    cpp = max(min(math.floor(fit / setup.interval), math.ceil(cap / setup.interval)), 0)
    cpp_value = max(cpp * setup.interval, shortest)
    total = cpp_value + setup.equilibration
    chunk = setup.interval * max(1, math.ceil(total / CHUNKS_PER_REPLICA / setup.interval))
    tasks = len(runs) * math.ceil(total / chunk)
    intervals = int(cpp_value // setup.interval) * setup.reference_replicas
    collisions = per_cpp * total
    least = fixed + overhead + per_cpp * (shortest + setup.equilibration) / throughput
    return Plan(
        budget_minutes=float(budget_minutes),
        workers=int(workers),
        rate=float(rate),
        collisions_per_particle=float(cpp_value),
        chunk_collisions_per_particle=float(chunk),
        runs=len(runs),
        collisions=float(collisions),
        minutes=(collisions / throughput + tasks * task_seconds / workers) / 60.0,
        reference_intervals=intervals,
        paper_fraction=intervals / PAPER_INTERVALS,
        short=fit < shortest,
        task_seconds=float(task_seconds),
        tasks=int(tasks),
        fixed_seconds=float(fixed),
        shortest_budget_minutes=math.ceil(round(BUDGET_MARGIN * least / 6.0, 6)) / 10.0,
    )


@dataclass(frozen=True)
class Calibration:
    """What :func:`calibrate` measures: the engine's speed and a task's overhead.

    Attributes
    ----------
    rate : float
        Collisions per wall second of one worker's event loop, measurement
        included, all workers running at once (the mean over them) [1/s].
    task_seconds : float
        Wall time a task spends outside the event loop: building or reading
        the state, writing its checkpoint, writing a finished replica's
        results (the mean over the calibration's tasks) [s].
    """

    rate: float
    task_seconds: float


CALIBRATION_TASKS = 2
"""Tasks the timed calibration run is split into, as a sweep splits a replica."""


def _calibration_run(data: Mapping[str, Any], tasks: int) -> tuple[int, float, float]:
    """(collisions, loop seconds, task seconds) of one run of ``data`` in a scratch dir.

    The run is ``tasks`` tasks of :func:`drivengas.sweep.run_chunk`, as a sweep runs
    a replica; task seconds are those of the tasks outside the event loop.
    """
    from drivengas import io
    from drivengas.md.runner import RESULT_NAME, run_steps
    from drivengas.sweep import run_chunk

    config = config_from_mapping(data)
    _, n_equil, _, n_measure = run_steps(config)
    total = n_equil + n_measure
    walls = 0.0  # of the tasks, loop included
    with tempfile.TemporaryDirectory(prefix="drivengas-calibrate-") as tmp:
        for i in range(1, tasks + 1):
            until = total if i == tasks else max(1, round(i * total / tasks))
            walls += run_chunk(config, tmp, until).wall_seconds
        summary = io.read_dataset(Path(tmp) / RESULT_NAME).attrs
        collisions, loop = int(summary["collisions"]), float(summary["wall_seconds"])
    return collisions, loop, max(0.0, walls - loop) / tasks


def calibration_configs(setup: Setup, collisions_per_particle: float) -> tuple[dict, dict]:
    """(warm-up, timed) configuration mappings of :func:`calibrate`."""
    timed = base_config(setup, collisions_per_particle)
    timed["run"]["equilibration"] = 0.0
    warm = base_config(setup, setup.interval)
    warm["run"]["equilibration"] = 0.0
    warm["system"]["n_particles"] = min(setup.n_particles, 200)
    warm["intruders"] = []
    return warm, timed


def calibrate(
    setup: Setup, client: Any = None, workers: int | None = None,
    collisions_per_particle: float = 1000.0,
) -> Calibration:  # fmt: skip
    """The engine's rate and a task's overhead at the reference state (:class:`Calibration`).

    With a Dask ``client``, the reference configuration runs on ``workers``
    of its workers (default all) at the same time, each after a tiny warm-up
    run that loads or compiles numba's kernels, so the rate is that of
    workers sharing the machine as the sweep's will (the mean over them);
    without one, in this process.  Each timed run is
    :data:`CALIBRATION_TASKS` tasks, as a sweep's replica is.
    """
    warm, timed = calibration_configs(setup, collisions_per_particle)
    if client is None:
        _calibration_run(warm, 1)
        runs = [_calibration_run(timed, CALIBRATION_TASKS)]
    else:
        addresses = sorted(client.scheduler_info()["workers"])[: workers or None]

        def on_each(data: Mapping[str, Any], tasks: int) -> list[tuple[int, float, float]]:
            futures = [
                client.submit(_calibration_run, data, tasks, workers=[address],
                              allow_other_workers=False, pure=False)
                for address in addresses
            ]  # fmt: skip
            return list(client.gather(futures))

        on_each(warm, 1)
        runs = on_each(timed, CALIBRATION_TASKS)
    return Calibration(
        rate=float(np.mean([collisions / loop for collisions, loop, _ in runs])),
        task_seconds=float(np.mean([task for _, _, task in runs])),
    )
