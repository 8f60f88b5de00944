"""Throughput of the event-driven engine: one JSON line per case.

    PYTHONPATH=src python benchmarks/engine.py [--cases elastic_n3000,reference_driven]
        [--seconds 3] [--dt DT] [--large]
    PYTHONPATH=src python benchmarks/engine.py --cases elastic_3d_n4000,reference_driven_3d
    PYTHONPATH=src python benchmarks/engine.py --size-ratio [CASE, default elastic_n1e6]
        [--slices 12] [--slice-seconds 1.5] [--processes 1]

Each case is built, warmed up (compilation and the first rebuild excluded),
then run for about ``--seconds`` of CPU time; ``collisions_per_cpu_second``
uses time.process_time.  ``--large`` adds elastic_n1e6 (N = 10^6, ~240 MB,
a minute of set-up).  Any ``elastic_n<N>`` is a case (N an integer or
``1e6``-style), e.g. the size scan
``--cases elastic_n3000,elastic_n30000,elastic_n100000,elastic_n300000 --large``;
an elastic case measured after elastic_n3000 in the same run also prints
``ratio_to_n3000``.

Hard spheres: ``elastic_3d_n<N>`` (N elastic spheres at volume fraction 0.3
in a cube; ``elastic_3d_n4000`` is the case the 3D engine's speed is quoted
at, beside the public C event-driven code's 0.6 M collisions per CPU-second
there) and ``reference_driven_3d``, the driven spheres of the 3D reference
state (:mod:`drivengas.reference`, N = 1278); a 3D elastic case after elastic_3d_n4000 prints
``ratio_to_n4000``.  ``bytes_per_particle`` counts the arrays that grow with
N (rows, queue, cells, work space).

The cases are measured one after the other, and a shared machine's speed
can move by 20 % between them, so ``ratio_to_n3000`` moves with it.
``--size-ratio CASE`` (default elastic_n1e6) measures that ratio side by
side instead: elastic_n3000 (for a 3D CASE, ``elastic_3d_n<N>`` or
``reference_driven_3d``, elastic_3d_n4000) and CASE are built, warmed up, and run in
``--slices`` alternating slices of about ``--slice-seconds`` CPU-seconds
each, the order swapped every slice, so that the machine's load falls on
both alike.  It prints one line (``case`` = ``size_ratio``): the median
rate of each [collisions / CPU-s] and the median and quartiles of the
per-slice ratios CASE / base.  ``--processes K`` runs that in K
fresh processes, one after the other, and ends with a line
(``size_ratio_summary``) with the median of their ratios: processes
differ by more than the slices within one, so quote that line.
"""

from __future__ import annotations

import argparse
import importlib
import json
import math
import re
import statistics
import subprocess
import sys
import time

from drivengas.config import KEY_BY_PATH
from drivengas.md import Simulation
from drivengas.reproduce.plan import SphereSetup


def _bytes_per_particle(sim: Simulation) -> float:
    s = sim.state
    # the event and calendar columns are part of pf / pint
    arrays = [
        s.pf,
        s.pint,
        s.heap,
        s.hkey,
        s.hpos,
        s.qhead,
        s.cell_head,
        s.scratch,
        s.pid,
        s.work_f,
        s.work_i,
        s.work_pid,
    ]
    return sum(a.nbytes for a in arrays) / s.n_particles


def elastic(n: int, package: str = "drivengas") -> Simulation:
    phi = 0.24
    side = math.sqrt(n * math.pi / phi)
    return importlib.import_module(f"{package}.md").Simulation(side, n, seed=1)


DEFAULT_DT = float(KEY_BY_PATH["bath.dt"].default)  # the default bath step [t_mf]

ETA_3D = 0.3
"""Volume fraction of the elastic sphere cases."""


def elastic_3d(n: int, package: str = "drivengas") -> Simulation:
    """N elastic spheres at volume fraction :data:`ETA_3D` in a periodic cube."""
    geometry = importlib.import_module(f"{package}.geometry")
    side = (n * 4.0 / 3.0 * math.pi / ETA_3D) ** (1.0 / 3.0)
    simulation = importlib.import_module(f"{package}.md").Simulation
    return simulation(geometry.Box.cube(side), n, seed=1)


def reference_driven_3d(dt: float = DEFAULT_DT, package: str = "drivengas") -> Simulation:
    """The 3D reference state (:mod:`drivengas.reference`, that of ``reproduce``), bath step ``dt``.

    Two sphere intruders of radius ``INTRUDER_RADIUS_3D`` [R], ``DISTANCE_3D``
    [R] apart along x through the centre of a periodic cube of side
    ``BOX_3D`` [R], the gas at volume fraction ``ETA_3D`` outside them (N =
    1278, rounded as the reproduction rounds it), restitution ``ALPHA_3D``,
    driven at the noise whose T_MF is 1.  The state is the working tree's
    (``tools/perf/ab.py`` builds it with an older ``package`` alike).
    """
    geometry = importlib.import_module(f"{package}.geometry")
    spheres = importlib.import_module(f"{package}.theory.hard_spheres")
    plan = SphereSetup()
    box = geometry.Box.cube(plan.box)
    intruders = [
        geometry.Sphere(body["x"], body["y"], body["z"], body["radius"])
        for body in plan.intruders()
    ]
    n = plan.n_particles
    eta_gas = geometry.phi_gas(n, box, intruders)  # as md.runner.phi_gas
    noise = float(spheres.noise_for_temperature(eta_gas, plan.alpha, 1.0))  # T_MF = 1
    simulation = importlib.import_module(f"{package}.md").Simulation
    return simulation(box, n, alpha=plan.alpha, noise=noise, dt=dt, intruders=intruders, seed=1)


def reference_driven(dt: float = DEFAULT_DT, package: str = "drivengas") -> Simulation:
    """The paper's reference: N = 3000, L = 200R, alpha = 0.8, R_I = 10R at 30R.

    ``package``: the name the package is imported under (``tools/perf/ab.py``
    imports an older version as ``drivengas_old``).
    """
    geometry = importlib.import_module(f"{package}.geometry")
    enskog_ = importlib.import_module(f"{package}.theory.enskog")
    box = geometry.Box.square(200.0)
    intruders = [geometry.Disk(85.0, 100.0, 10.0), geometry.Disk(115.0, 100.0, 10.0)]
    phi = 3000 * math.pi / (box.area - sum(b.area for b in intruders))
    noise = float(enskog_.noise_for_temperature(phi, 0.8, 1.0))  # T_MF = 1
    simulation = importlib.import_module(f"{package}.md").Simulation
    return simulation(box, 3000, alpha=0.8, noise=noise, dt=dt, intruders=intruders, seed=1)


def build(case: str, dt: float = DEFAULT_DT, package: str = "drivengas") -> Simulation:
    """The simulation of a case: ``elastic_n<N>``, ``elastic_3d_n<N>`` (N an integer or 1e6),
    ``reference_driven`` or ``reference_driven_3d``."""
    size = re.fullmatch(r"elastic_n(\d+|\de\d+)", case)
    if size:
        return elastic(int(float(size.group(1))), package)
    size = re.fullmatch(r"elastic_3d_n(\d+|\de\d+)", case)
    if size:
        return elastic_3d(int(float(size.group(1))), package)
    if case == "reference_driven":
        return reference_driven(dt, package)
    if case == "reference_driven_3d":
        return reference_driven_3d(dt, package)
    sys.exit(
        f"unknown case {case!r} (elastic_n<N>, elastic_3d_n<N>, reference_driven or "
        "reference_driven_3d)"
    )


def alternate(
    sims: dict[str, Simulation], collisions: dict[str, int], slices: int
) -> dict[str, list[float]]:
    """Run the simulations in turn for ``slices`` slices, the order reversed every slice.

    So that the shared machine's load falls on all alike
    (``tools/perf/ab.py``, ``--size-ratio``).  Returns each
    one's rate per slice [collisions / CPU-s of the kernel].
    """
    rates: dict[str, list[float]] = {name: [] for name in sims}
    for k in range(slices):
        for name in list(sims) if k % 2 == 0 else list(sims)[::-1]:
            r = sims[name].run(collisions=collisions[name])
            rates[name].append(r.collisions / r.cpu_seconds)
    return rates


def ratio_quartiles(ratios: list[float]) -> tuple[float, float, float]:
    """Median, first and third quartile of per-slice ratios, rounded to 3 decimals."""
    q1, _, q3 = statistics.quantiles(ratios, n=4)
    return round(statistics.median(ratios), 3), round(q1, 3), round(q3, 3)


def in_fresh_processes(script: str, argv: list[str], processes: int, ratio_key: str) -> list[float]:
    """Run ``script argv --processes 1`` in fresh processes, one after the other.

    Prints each process's JSON line as it comes and returns their
    ``ratio_key`` values.  Fresh processes differ by more than the slices
    within one (``docs/developer/engine.md``, "Measuring a change"): a ratio
    is quoted as the median over processes.  Exits with the child's error if one fails.
    """
    command = [sys.executable, script, *argv, "--processes", "1"]
    ratios = []
    for _ in range(processes):
        run = subprocess.run(command, capture_output=True, text=True, check=False)
        if run.returncode != 0:
            sys.exit(run.stderr.strip() or f"{script} exited with {run.returncode}")
        line = json.loads(run.stdout.strip().splitlines()[-1])
        ratios.append(line[ratio_key])
        print(json.dumps(line), flush=True)
    return ratios


def warm_up(sim: Simulation) -> float:
    """Compile, then relax: min(20 N, 2 x 10^6) collisions; returns their rate [collisions / CPU-s].

    The same warm-up for every script here, so that their rates compare.
    The compilation (``Simulation.compile``, 20-25 s on a fresh numba cache)
    is kept out of the rate, which ``--size-ratio`` sizes its slices from.
    """
    sim.compile()
    collisions = min(20 * sim.n_particles, 2_000_000)
    cpu = time.process_time()
    sim.run(collisions=collisions)
    return collisions / (time.process_time() - cpu)


def measure(case: str, sim: Simulation, seconds: float) -> dict:
    n = sim.n_particles
    warm_up(sim)
    chunk = max(n, 100_000)
    totals = dict(
        collisions=0,
        crossings=0,
        wall_collisions=0,
        kicks=0,
        bath_steps=0,
        invalid_events=0,
        cpu=0.0,
    )
    wall0 = time.perf_counter()
    while totals["cpu"] < seconds:
        r = sim.run(collisions=chunk)
        for key in (
            "collisions",
            "crossings",
            "wall_collisions",
            "kicks",
            "bath_steps",
            "invalid_events",
        ):
            totals[key] += getattr(r, key)
        totals["cpu"] += r.cpu_seconds
    wall = time.perf_counter() - wall0
    out = {
        "case": case,
        "n_particles": n,
        "collisions_per_cpu_second": totals["collisions"] / totals["cpu"],
        "collisions": totals["collisions"],
        "cell_crossings": totals["crossings"],
        "intruder_collisions": totals["wall_collisions"],
        "kicks": totals["kicks"],
        "bath_steps": totals["bath_steps"],
        "invalid_events": totals["invalid_events"],
        "cpu_seconds": round(totals["cpu"], 3),
        "wall_seconds": round(wall, 3),
        "bytes_per_particle": round(_bytes_per_particle(sim), 1),
        "dimensions": sim.state.dimensions,
    }
    if sim.noise > 0:
        out["dt_mean_free_times"] = sim.dt / sim.mean_free_time
        out["temperature_over_t_ref"] = sim.temperature_with_drift() / sim.t_ref
    return out


SMALL = "elastic_n3000"  # the case --size-ratio compares a 2D case with
SMALL_3D = "elastic_3d_n4000"  # and a 3D case with


def small_case(case: str) -> str:
    """The case ``--size-ratio`` measures ``case`` against: the elastic base of its dimension."""
    return SMALL_3D if "_3d" in case else SMALL


def size_ratio(large_case: str, slices: int, slice_seconds: float) -> dict:
    """:func:`small_case` and ``large_case`` side by side in alternating slices: rates and ratio.

    Each slice runs about ``slice_seconds`` CPU-seconds of each, sized from
    its warm-up rate.  Returns the JSON line of ``--size-ratio``: the
    median rates [collisions / CPU-s] and the median and quartiles of the
    per-slice ratios large / small.
    """
    small = small_case(large_case)
    sims = {name: build(name) for name in (small, large_case)}
    chunk = {name: max(int(slice_seconds * warm_up(sim)), 1000) for name, sim in sims.items()}
    rates = alternate(sims, chunk, slices)
    ratios = [b / a for a, b in zip(rates[small], rates[large_case], strict=True)]
    median, q1, q3 = ratio_quartiles(ratios)
    return {
        "case": "size_ratio",
        "small_case": small,
        "large_case": large_case,
        "collisions_per_cpu_second_small": round(statistics.median(rates[small])),
        "collisions_per_cpu_second_large": round(statistics.median(rates[large_case])),
        "ratio_large_over_small": median,
        "ratio_q1": q1,
        "ratio_q3": q3,
        "slices": slices,
        "slice_cpu_seconds": slice_seconds,
    }


def _error(message: str) -> None:
    """Bad input: one line on stderr, exit code 2, nothing measured."""
    print(f"Error: {message}", file=sys.stderr)
    sys.exit(2)


def _main_size_ratio(args: argparse.Namespace, default_cases: str) -> None:
    """``--size-ratio``: check its options, then one process or K fresh ones."""
    slices = 12 if args.slices is None else args.slices
    slice_seconds = 1.5 if args.slice_seconds is None else args.slice_seconds
    processes = 1 if args.processes is None else args.processes
    if not re.fullmatch(
        r"elastic_(3d_)?n(\d+|\de\d+)|reference_driven_3d", args.size_ratio
    ) or args.size_ratio in (SMALL, SMALL_3D):
        _error(
            f"--size-ratio {args.size_ratio!r}: the case must be elastic_n<N>, "
            f"elastic_3d_n<N> or reference_driven_3d, other than {SMALL} and {SMALL_3D}"
        )
    if args.cases != default_cases or args.large:
        _error("--size-ratio measures its case against an elastic base: drop --cases and --large")
    if slices < 2:
        _error(f"--slices {slices}: must be at least 2")
    if not slice_seconds > 0:
        _error(f"--slice-seconds {slice_seconds:g}: must be positive")
    if processes < 1:
        _error(f"--processes {processes}: must be at least 1")
    if processes == 1:
        print(json.dumps(size_ratio(args.size_ratio, slices, slice_seconds)), flush=True)
        return
    child = ["--size-ratio", args.size_ratio, "--slices", str(slices)]
    child += ["--slice-seconds", repr(slice_seconds)]
    ratios = in_fresh_processes(__file__, child, processes, "ratio_large_over_small")
    summary = {
        "case": "size_ratio_summary",
        "small_case": small_case(args.size_ratio),
        "large_case": args.size_ratio,
        "processes": processes,
        "ratios_large_over_small": ratios,
        "ratio_median_over_processes": round(statistics.median(ratios), 3),
    }
    print(json.dumps(summary), flush=True)


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--cases", default="elastic_n3000,reference_driven")
    p.add_argument("--seconds", type=float, default=3.0)
    p.add_argument(
        "--dt",
        type=float,
        default=DEFAULT_DT,
        help=f"bath step of reference_driven [t_mf] (default: bath.dt's, {DEFAULT_DT:g})",
    )
    p.add_argument("--large", action="store_true", help="also elastic_n1e6")
    p.add_argument(
        "--size-ratio",
        nargs="?",
        const="elastic_n1e6",
        default=None,
        metavar="CASE",
        help="instead: CASE's rate over elastic_n3000's (elastic_3d_n4000's for a 3D CASE), "
        "side by side (default CASE elastic_n1e6)",
    )
    p.add_argument("--slices", type=int, default=None, help="--size-ratio: slices of each (12)")
    p.add_argument(
        "--slice-seconds", type=float, default=None, help="--size-ratio: CPU-s per slice (1.5)"
    )
    p.add_argument(
        "--processes", type=int, default=None, help="--size-ratio: fresh processes in turn (1)"
    )
    args = p.parse_args(argv)
    if args.size_ratio is not None:
        _main_size_ratio(args, p.get_default("cases"))
        return
    for name in ("slices", "slice_seconds", "processes"):
        if getattr(args, name) is not None:
            _error(f"--{name.replace('_', '-')} belongs to --size-ratio")
    cases = args.cases.split(",") + (["elastic_n1e6"] if args.large else [])
    rate_n3000 = rate_3d_n4000 = None
    for case in cases:
        sim = build(case, args.dt)
        line = measure(case, sim, args.seconds)
        elastic_case = case.startswith("elastic_n")
        if elastic_case and sim.n_particles == 3000:
            rate_n3000 = line["collisions_per_cpu_second"]
        elif elastic_case and rate_n3000 is not None:
            line["ratio_to_n3000"] = round(line["collisions_per_cpu_second"] / rate_n3000, 3)
        if case == "elastic_3d_n4000":
            rate_3d_n4000 = line["collisions_per_cpu_second"]
        elif case.startswith("elastic_3d_n") and rate_3d_n4000 is not None:
            line["ratio_to_n4000"] = round(line["collisions_per_cpu_second"] / rate_3d_n4000, 3)
        print(json.dumps(line), flush=True)
        del sim


if __name__ == "__main__":
    main()
