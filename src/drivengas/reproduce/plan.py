"""What ``drivengas reproduce`` simulates, and how long, for a given budget.

Contract: :class:`Setup` names the state points (the paper's reference state
and the variations of its Figs. 2, 3, 6 plus the bath step); :func:`studies`
turns a setup and a run length into the sweeps that share one store;
:func:`plan_reproduction` chooses that run length from the budget and a
measured throughput (:func:`calibrate`), capped at the paper's statistics.

Suites.  ``--study`` chooses the setup (:data:`SUITES`): :class:`Setup`
(``paper``), :class:`SphereSetup` (``three_dimensions``: two spheres in a
cube) or :class:`FiniteSizeSetup` (``finite_size``: the force in boxes of
several sizes, 2D and 3D).  Each gives the planner what it needs and
nothing else: its studies as (base configuration, grid, replicas)
(``sweep_specs``), ``interval``, ``equilibration``, ``reference_replicas``,
the configuration the calibration times (``calibration_base``), the cost
of a replica's collision relative to that one (``cost_weight``: undriven
or 2D collisions are cheaper) and the cap on the reference state's
intervals (``max_reference_intervals``: the paper's 10^4, or none).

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

(each replica weighted by the setup's ``cost_weight``: the paper's undriven
replicas at :data:`UNDRIVEN_COST`, their collisions being cheaper)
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
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from drivengas import reference
from drivengas.config import KEY_BY_PATH, config_from_mapping
from drivengas.sweep import Sweep, sweep_from_mapping

PAPER_INTERVALS = 10_000
"""Intervals tau behind the paper's F_0 (its Sec. IV B: "more than 10^4")."""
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


def _check_replicas(replicas: int, reference_replicas: int) -> None:
    """Raise ValueError unless 1 <= replicas <= reference_replicas."""
    if replicas < 1 or reference_replicas < replicas:
        raise ValueError(
            f"replicas = {replicas} must be >= 1 and reference_replicas = "
            f"{reference_replicas} >= replicas (the reference state is one of each study)"
        )


def _json_form(setup: Any) -> dict[str, Any]:
    """A setup's fields for ``plan.json``: tuples (nested ones too) as lists, ``extra`` a dict."""

    def plain(value: Any) -> Any:
        return [plain(v) for v in value] if isinstance(value, tuple) else value

    data = {f.name: plain(getattr(setup, f.name)) for f in fields(setup)}
    data["extra"] = dict(setup.extra)
    return data


def _from_json_form(cls: Any, data: Mapping[str, Any]) -> Any:
    """Inverse of :func:`_json_form`: the lists of the tuple fields back to tuples.

    A field that ``data`` lacks (a setup stored before it existed) takes its default.
    """
    tuples = {f.name for f in fields(cls) if isinstance(f.default, tuple)}

    def frozen(value: Any) -> Any:
        return tuple(frozen(v) for v in value) if isinstance(value, list) else value

    return cls(**{k: frozen(v) if k in tuples else v for k, v in data.items()})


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

    study: ClassVar[str] = "paper"
    """The ``--study`` this setup plans (:data:`SUITES`)."""
    max_reference_intervals: ClassVar[int | None] = PAPER_INTERVALS
    """The run length stops at the paper's statistics at the reference state."""

    def __post_init__(self) -> None:
        _check_replicas(self.replicas, self.reference_replicas)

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

    def sweep_specs(self, collisions_per_particle: float) -> dict[str, SweepSpec]:
        """Study -> (base configuration mapping, grid, replicas) (:func:`studies`)."""
        out = {}
        for name, (grid, replicas, overrides) in _grids(self).items():
            base = base_config(self, collisions_per_particle)
            for key, value in overrides.items():
                _set(base, key, value)
            out[name] = (base, grid, replicas)
        return out

    def calibration_base(self, collisions_per_particle: float) -> dict[str, Any]:
        """The configuration :func:`calibrate` times: the reference state."""
        return base_config(self, collisions_per_particle)

    def cost_weight(self, config: Any) -> float:
        """Cost of a collision of ``config`` relative to the calibrated one (undriven: cheaper)."""
        return 1.0 if config.noise != 0.0 else UNDRIVEN_COST

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form (stored in ``plan.json``)."""
        return _json_form(self)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Setup:
        """Inverse of :meth:`to_dict` (a setup stored before a study existed takes its default)."""
        return _from_json_form(cls, data)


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


def _set(data: dict[str, Any], key: str, value: Any) -> None:
    from drivengas.config import set_key

    set_key(data, key, value)


def studies(
    setup: AnySetup, collisions_per_particle: float, chunk_collisions_per_particle: float
) -> dict[str, Sweep]:
    """The sweeps of a reproduction, by study name (:data:`STUDIES` for the paper's setup).

    Every suite's setup gives its studies as (base, grid, replicas)
    (``setup.sweep_specs``); one store holds them all.
    """
    out = {}
    for name, (base, grid, replicas) in setup.sweep_specs(collisions_per_particle).items():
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


def run_costs(setup: AnySetup, sweeps: Sequence[Sweep]) -> list[float]:
    """N x ``setup.cost_weight`` of every replica the sweeps run, each shared replica once."""
    seen: dict[tuple[str, int], float] = {}
    for sweep in sweeps:
        for point in sweep.unique_points():
            cost = point.config.n_particles * setup.cost_weight(point.config)
            for r in range(sweep.replicas):
                seen.setdefault((point.digest, r), cost)
    return list(seen.values())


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

    def describe(self, setup: AnySetup) -> str:
        """One paragraph: the run lengths and what they are worth."""
        text = (
            f"{self.runs} replicas of {self.collisions_per_particle:.0f} collisions per particle "
            f"(+ {setup.equilibration:.0f} of equilibration) each, {self.collisions:.3g} "
            f"collisions, about {self.minutes:.1f} min on {self.workers} worker(s) at "
            f"{self.rate:.3g} collisions/s each (calibrated); "
            + ("each box" if setup.study == "finite_size" else "the reference state")
            + f" gets {self.reference_intervals} intervals of {setup.interval:g} cpp"
        )
        if setup.study == "paper":
            text += f", {100 * self.paper_fraction:.3g} % of the paper's 10^4"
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

    def refusal(self, setup: AnySetup) -> str:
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
    setup: AnySetup,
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
    runs = run_costs(setup, list(studies(setup, setup.interval, setup.interval).values()))
    # collisions of the calibrated kind per cpp, all replicas
    per_cpp = sum(runs) / 2.0
    throughput = rate * workers * EFFICIENCY
    fixed = spent_seconds + RESERVE_SECONDS
    # at most CHUNKS_PER_REPLICA tasks per replica (the chunks are rounded up)
    overhead = CHUNKS_PER_REPLICA * len(runs) * task_seconds / workers
    fit = (budget_minutes * 60.0 - fixed - overhead) * throughput / per_cpp - setup.equilibration
    shortest = MIN_INTERVALS * setup.interval
    cpp = max(math.floor(fit / setup.interval), 0) if math.isfinite(fit) else 0
    if setup.max_reference_intervals is not None:
        cap = setup.max_reference_intervals * setup.interval / setup.reference_replicas
        cpp = min(cpp, math.ceil(cap / setup.interval))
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


def calibration_configs(setup: AnySetup, collisions_per_particle: float) -> tuple[dict, dict]:
    """(warm-up, timed) configuration mappings of :func:`calibrate`."""
    timed = setup.calibration_base(collisions_per_particle)
    timed["run"]["equilibration"] = 0.0
    warm = setup.calibration_base(setup.interval)
    warm["run"]["equilibration"] = 0.0
    warm["system"]["n_particles"] = min(int(warm["system"]["n_particles"]), 200)
    warm["intruders"] = []
    return warm, timed


def calibrate(
    setup: AnySetup, client: Any = None, workers: int | None = None,
    collisions_per_particle: float = 1000.0,
) -> Calibration:  # fmt: skip
    """The engine's rate and a task's overhead at the reference state (:class:`Calibration`).

    (The reference state is ``setup.calibration_base``: a suite's own.)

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


# --------------------------------------------------------------------------- 3D suites

# a study of a suite: (base configuration mapping, grid of config keys, replicas)
SweepSpec = tuple[dict[str, Any], dict[str, list[Any]], int]
SPHERE_VOLUME = 4.0 / 3.0 * math.pi
"""Volume of a gas sphere [R^3]."""


def _gas_particles(fraction: float, free: float, volume: float) -> int:
    """N that puts the gas at ``fraction`` of the ``free`` measure, ``volume`` per particle."""
    return max(1, round(fraction * free / volume))


def _run_keys(setup: Any, collisions_per_particle: float) -> dict[str, Any]:
    return {
        "collisions_per_particle": collisions_per_particle,
        "equilibration": setup.equilibration,
        "interval": setup.interval,
        "seed": setup.seed,
        "structure_every": 0,
    }


def sphere_pair_intruders(box: float, distance: float, radius: float) -> list[dict[str, Any]]:
    """Sphere intruders A and B centred in a cube of side ``box``, ``distance`` apart along x."""
    c = 0.5 * box
    return [
        {"shape": "sphere", "x": c + sign * 0.5 * distance, "y": c, "z": c, "radius": radius}
        for sign in (-1.0, 1.0)
    ]


@dataclass(frozen=True)
class SphereSetup:
    """The 3D reproduction (``--study three_dimensions``): F(D_AB) and F(phi) of two spheres.

    The reference state (:mod:`drivengas.reference`, 3D block) is two
    spheres of radius ``intruder_radius`` [R], ``distance`` [R] apart along
    x through the centre of a periodic cube of side ``box`` [R], in a gas at
    volume fraction ``eta`` outside the intruders (N rounded) with
    restitution ``alpha``.  The distance study adds ``distances``, the
    density study ``etas`` (the reference's own values are added to each).
    Every state point is driven at the Gamma whose T_MF is 1 there
    (``system.temperature = 1``, no ``bath.noise``) and starts at T_MF, so
    forces are in T_MF / R at every point.  Only F, T, a2 and Z are
    measured (``run.structure_every = 0``).  ``extra``: further keys for
    every state point (as for ``--set``).

    With ``equilibrium`` (default), every point also runs as its
    equilibrium partner (:data:`EQUILIBRIUM`: elastic, undriven, T = 1), as
    in the paper's suite: within a few gas diameters of each other the
    spheres feel the hard-sphere fluid's structural (depletion) force,
    which at the reference state is several times the theory's
    ``leading`` and ``nonequilibrium`` forces, and which those readings
    leave out by construction.
    """

    box: float = reference.BOX_3D
    eta: float = reference.ETA_3D
    alpha: float = reference.ALPHA_3D
    intruder_radius: float = reference.INTRUDER_RADIUS_3D
    distance: float = reference.DISTANCE_3D
    distances: tuple[float, ...] = (7.0, 11.0, 13.0)
    etas: tuple[float, ...] = (0.1, 0.3)
    replicas: int = 2
    reference_replicas: int = 4
    equilibration: float = 200.0
    interval: float = 50.0
    seed: int = 0
    theory_points: int = 40
    equilibrium: bool = True
    extra: Mapping[str, Any] = field(default_factory=dict)

    study: ClassVar[str] = "three_dimensions"
    max_reference_intervals: ClassVar[int | None] = None

    def __post_init__(self) -> None:
        _check_replicas(self.replicas, self.reference_replicas)

    @property
    def free_volume(self) -> float:
        """Volume of the cube outside the two intruders [R^3]."""
        return self.box**3 - 2.0 * SPHERE_VOLUME * self.intruder_radius**3

    @property
    def n_particles(self) -> int:
        """N of the reference state."""
        return _gas_particles(self.eta, self.free_volume, SPHERE_VOLUME)

    def particle_numbers(self) -> list[int]:
        """N of the density study, the reference's included, ascending."""
        free = self.free_volume
        return sorted({_gas_particles(e, free, SPHERE_VOLUME) for e in (self.eta, *self.etas)})

    def distance_values(self) -> list[float]:
        """D_AB of the distance study, the reference's included, ascending."""
        return sorted({self.distance, *self.distances})

    def intruders(self, distance: float | None = None) -> list[dict[str, Any]]:
        """The two spheres at ``distance`` (default the reference's) as config tables."""
        d = self.distance if distance is None else distance
        return sphere_pair_intruders(self.box, d, self.intruder_radius)

    def base(self, collisions_per_particle: float) -> dict[str, Any]:
        """The reference state's configuration mapping with the plan's run length."""
        data: dict[str, Any] = {
            "system": {"dimensions": 3, "n_particles": self.n_particles, "box": self.box,
                       "alpha": self.alpha, "temperature": 1.0},
            "intruders": self.intruders(),
            "run": _run_keys(self, collisions_per_particle),
        }  # fmt: skip
        for key, value in self.extra.items():
            _set(data, key, value)
        return data

    def sweep_specs(self, collisions_per_particle: float) -> dict[str, SweepSpec]:
        """Study -> (base, grid, replicas): ``reference``, ``distance``, ``phi``."""
        base = self.base(collisions_per_particle)
        distance: dict[str, list[Any]] = {
            "intruders": [self.intruders(d) for d in self.distance_values()]
        }
        phi: dict[str, list[Any]] = {"system.n_particles": list(self.particle_numbers())}
        specs: dict[str, SweepSpec] = {
            "reference": (base, {}, self.reference_replicas),
            "distance": (base, distance, self.replicas),
            "phi": (base, phi, self.replicas),
        }
        if self.equilibrium:
            partner = self.base(collisions_per_particle)
            for key, value in EQUILIBRIUM.items():
                _set(partner, key, value)
            specs["equilibrium_distance"] = (partner, distance, self.replicas)
            specs["equilibrium_phi"] = (partner, phi, self.replicas)
        return specs

    def calibration_base(self, collisions_per_particle: float) -> dict[str, Any]:
        """The configuration :func:`calibrate` times: the reference state."""
        return self.base(collisions_per_particle)

    def cost_weight(self, config: Any) -> float:
        """A driven 3D gas is the calibrated kind; an undriven one costs :data:`UNDRIVEN_COST`."""
        return 1.0 if config.noise != 0.0 else UNDRIVEN_COST

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form (stored in ``plan.json``)."""
        return _json_form(self)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> SphereSetup:
        """Inverse of :meth:`to_dict`."""
        return _from_json_form(cls, data)


TWO_D_COST = 0.6
"""Cost of a 2D collision relative to a 3D one in the finite-size plan (measured at its
states, two processes on a shared 2-core machine: 3D 3.7e5 /s at N = 1278, 2D 9.5e5 /s
at N = 506 and 5.7e5 /s at N = 119, whose kicks weigh more per collision)."""


@dataclass(frozen=True)
class FiniteSizeSetup:
    """The force against the box size (``--study finite_size``), in 2D and in 3D.

    Two intruders at fixed packing fraction ``phi`` (the gas's, outside the
    intruders: area fraction in 2D, volume fraction in 3D), restitution
    ``alpha`` and distance, in periodic boxes of side ``multiples`` x the
    base box: disks of radius ``radius_2d`` at ``distance_2d`` in squares of
    side ``box_2d`` x m, spheres of radius ``radius_3d`` at ``distance_3d``
    in cubes of side ``box_3d`` x m [R].  One study per box,
    ``{2d,3d}_x{m}``, each ``replicas`` replicas, driven at T_MF = 1 and
    started there; the 3D box x 2 is the calibrated reference.
    """

    phi: float = 0.2
    alpha: float = 0.5
    box_2d: float = 45.0
    radius_2d: float = 5.0
    distance_2d: float = 15.0
    box_3d: float = 15.0
    radius_3d: float = 2.0
    distance_3d: float = 5.0
    multiples: tuple[int, ...] = (1, 2, 4)
    replicas: int = 2
    equilibration: float = 200.0
    interval: float = 50.0
    seed: int = 0
    theory_points: int = 25
    extra: Mapping[str, Any] = field(default_factory=dict)

    study: ClassVar[str] = "finite_size"
    max_reference_intervals: ClassVar[int | None] = None

    def __post_init__(self) -> None:
        if self.replicas < 1:
            raise ValueError(f"replicas = {self.replicas} must be >= 1")
        if len(self.multiples) < 2 or min(self.multiples) < 1:
            raise ValueError(f"multiples = {self.multiples} must be two or more integers >= 1")

    @property
    def reference_replicas(self) -> int:
        """Replicas of the calibrated reference box (as of every box)."""
        return self.replicas

    def geometry(self, dimensions: int) -> tuple[float, float, float]:
        """(base box side, intruder radius, D_AB) [R] in ``dimensions``."""
        if dimensions == 2:
            return self.box_2d, self.radius_2d, self.distance_2d
        return self.box_3d, self.radius_3d, self.distance_3d

    @staticmethod
    def name(dimensions: int, multiple: int) -> str:
        """The study of the box ``multiple`` x the base box in ``dimensions``."""
        return f"{dimensions}d_x{multiple}"

    def box_config(
        self, dimensions: int, multiple: int, collisions_per_particle: float
    ) -> dict[str, Any]:
        """The configuration mapping of one box."""
        base, radius, distance = self.geometry(dimensions)
        side = base * multiple
        if dimensions == 2:
            c = 0.5 * side
            intruders = [{"shape": "disk", "x": c + s * 0.5 * distance, "y": c, "radius": radius}
                         for s in (-1.0, 1.0)]  # fmt: skip
            free, volume = side**2 - 2.0 * math.pi * radius**2, math.pi
        else:
            intruders = sphere_pair_intruders(side, distance, radius)
            free, volume = side**3 - 2.0 * SPHERE_VOLUME * radius**3, SPHERE_VOLUME
        n = _gas_particles(self.phi, free, volume)
        data: dict[str, Any] = {
            "system": {"dimensions": dimensions, "n_particles": n, "box": side,
                       "alpha": self.alpha, "temperature": 1.0},
            "intruders": intruders,
            "run": _run_keys(self, collisions_per_particle),
        }  # fmt: skip
        for key, value in self.extra.items():
            _set(data, key, value)
        return data

    def sweep_specs(self, collisions_per_particle: float) -> dict[str, SweepSpec]:
        """Study -> (base, no grid, replicas), one per dimension and box."""
        return {
            self.name(d, m): (self.box_config(d, m, collisions_per_particle), {}, self.replicas)
            for d in (2, 3)
            for m in self.multiples
        }

    def calibration_base(self, collisions_per_particle: float) -> dict[str, Any]:
        """The configuration :func:`calibrate` times: the 3D box of the middle multiple."""
        middle = sorted(self.multiples)[len(self.multiples) // 2]
        return self.box_config(3, middle, collisions_per_particle)

    def cost_weight(self, config: Any) -> float:
        """A 2D collision costs :data:`TWO_D_COST` of a 3D one."""
        return 1.0 if config.dimensions == 3 else TWO_D_COST

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form (stored in ``plan.json``)."""
        return _json_form(self)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> FiniteSizeSetup:
        """Inverse of :meth:`to_dict`."""
        return _from_json_form(cls, data)


AnySetup = Setup | SphereSetup | FiniteSizeSetup
"""The setup of any suite."""
SUITES: dict[str, type[Setup] | type[SphereSetup] | type[FiniteSizeSetup]] = {
    "paper": Setup,
    "three_dimensions": SphereSetup,
    "finite_size": FiniteSizeSetup,
}
"""``--study`` -> the setup of its suite."""
