"""Throughput of a sweep on a LocalCluster against workers x the single-process rate.

    PYTHONPATH=src python benchmarks/sweep.py [--workers 2] [--seconds 5] [--replicas-per-worker 2]

Prints JSON lines: ``single`` (one replica run by one fresh process, no Dask),
``plain`` (the sweep's replicas run whole by --workers plain processes, no
Dask: what the cores give when other jobs share them), ``sweep``
(workers x replicas-per-worker replicas of the same state point, each about
--seconds long, in two chunks, on a LocalCluster of --workers processes), with

- ``ratio``: sweep collisions per wall second over (workers x the single
  rate): the figure of merit, 1 for a sweep that loses nothing to Dask or
  the chunks.  Wall time from the first
  submission to the last result; cluster start-up and the workers' first
  import and numba load excluded (a warm-up task on every worker).  On a
  machine whose cores other jobs also use, workers x the single rate is more
  than the cores can give, and this ratio says so rather than measuring Dask;
- ``ratio_vs_plain``: sweep rate over the ``plain`` rate (same load, same
  work, no Dask, no chunks, no checkpoints): the cost of the sweep machinery;
- ``cpu_ratio``: collisions per CPU second of the worker processes (all
  their threads: Dask's included) over the single run's: less sensitive to
  sharing (``plain`` has its own, for the same load); ``task_cpu_ratio``
  counts the task threads only, so the difference is Dask's own threads;
  ``worker_cpu_share``: the fraction of a core each worker got (the rest
  went to other jobs, and ``driver_scheduler_cpu_seconds`` to this process,
  which holds the client and the LocalCluster's scheduler).

This process and the plain processes get the workers' environment
(``OPENBLAS_NUM_THREADS=1`` ...), so that all three cases do the same work.

The state point is the paper's reference (N = 3000, L = 200 R, two disk
intruders R_I = 10 R, 30 R apart, alpha = 0.8, T_MF = 1), with the
measurement of the default config (T, forces, a2, S(k) every 10 steps).
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import shutil
import tempfile
import time
from pathlib import Path

from drivengas.sweep import WORKER_ENV

os.environ.update(WORKER_ENV)  # before numpy is imported: the workers' conditions

from drivengas.config import load_config  # noqa: E402
from drivengas.md.runner import run_simulation  # noqa: E402
from drivengas.sweep import dask_client, run_sweep, sweep_from_mapping  # noqa: E402


def _warm_up() -> int:
    """Import the engine and load (or compile) its kernels in this process."""
    config = load_config(
        assignments=[
            "system.n_particles=100",
            "system.box=30.0",
            "intruders=[]",
            "run.equilibration=0",
            "run.collisions_per_particle=20",
            "run.interval=10",
        ]
    )
    run_simulation(config)
    return os.getpid()


def _pause(_: int) -> int:
    time.sleep(0.2)
    return os.getpid()


def _run_timed(config) -> tuple[int, float, float]:
    wall0, cpu0 = time.perf_counter(), time.process_time()
    collisions = run_simulation(config).summary["collisions"]
    return collisions, time.perf_counter() - wall0, time.process_time() - cpu0


def _run_whole(config) -> tuple[int, float]:
    cpu0 = time.process_time()
    return run_simulation(config).summary["collisions"], time.process_time() - cpu0


def _base(cpp: float) -> dict:
    return {
        "run": {
            "equilibration": 0.0,
            "collisions_per_particle": cpp,
            "interval": min(250.0, cpp),
        }
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=len(os.sched_getaffinity(0)))
    parser.add_argument("--seconds", type=float, default=5.0, help="wall time of one replica")
    parser.add_argument("--replicas-per-worker", type=int, default=2)
    args = parser.parse_args()

    _warm_up()
    # single-process rate: calibrate the run length, then measure
    base = _base(250.0)
    sweep = sweep_from_mapping({"base": base})
    config = sweep.points[0].replica_config(0)
    t0 = time.perf_counter()
    probe_out = run_simulation(config)
    probe_rate = probe_out.summary["collisions"] / (time.perf_counter() - t0)
    cpp = max(250.0, round(args.seconds * probe_rate * 2 / config.n_particles / 250.0) * 250.0)
    sweep_single = sweep_from_mapping({"base": _base(cpp)})
    config = sweep_single.points[0].replica_config(0)
    # the single-process rate: a fresh process like a worker, alone
    with multiprocessing.get_context("spawn").Pool(1, initializer=_warm_up) as pool:
        collisions, wall, cpu = pool.apply(_run_timed, (config,))
    rate = collisions / wall
    cpu_rate = collisions / cpu
    print(
        json.dumps(
            {
                "case": "single",
                "n_particles": config.n_particles,
                "collisions_per_particle": cpp,
                "collisions": collisions,
                "wall_seconds": round(wall, 3),
                "collisions_per_second": round(rate),
                "collisions_per_cpu_second": round(cpu_rate),
                "loadavg": os.getloadavg()[0],
            }
        ),
        flush=True,
    )

    replicas = args.workers * args.replicas_per_worker
    sweep = sweep_from_mapping(
        {"base": _base(cpp), "replicas": replicas, "chunk_collisions_per_particle": cpp / 2}
    )
    configs = [sweep.points[0].replica_config(r) for r in range(replicas)]
    with multiprocessing.get_context("spawn").Pool(args.workers, initializer=_warm_up) as pool:
        pool.map(_pause, range(2 * args.workers), chunksize=1)  # every warm-up done
        wall0 = time.perf_counter()
        runs = pool.map(_run_whole, configs, chunksize=1)
        plain_wall = time.perf_counter() - wall0
    collisions = sum(c for c, _ in runs)
    plain_cpu = sum(t for _, t in runs)
    plain_rate = collisions / plain_wall
    print(
        json.dumps(
            {
                "case": "plain",
                "workers": args.workers,
                "replicas": replicas,
                "collisions": collisions,
                "wall_seconds": round(plain_wall, 3),
                "collisions_per_second": round(plain_rate),
                "ratio_to_single_x_workers": round(plain_rate / (args.workers * rate), 3),
                "cpu_ratio": round(collisions / plain_cpu / cpu_rate, 3),
                "loadavg": os.getloadavg()[0],
            }
        ),
        flush=True,
    )

    out = Path(tempfile.mkdtemp(prefix="drivengas-bench-sweep-"))
    try:
        with dask_client(workers=args.workers, dashboard_address=None) as client:
            client.run(_warm_up)
            cpu_before = client.run(time.process_time)
            driver_cpu0 = time.process_time()
            report = run_sweep(sweep, out, client)
            driver_cpu = time.process_time() - driver_cpu0
            cpu_after = client.run(time.process_time)
    finally:
        shutil.rmtree(out, ignore_errors=True)
    worker_cpu = sum(cpu_after[w] - cpu_before[w] for w in cpu_after)
    sweep_rate = report.collisions_per_second
    print(
        json.dumps(
            {
                "case": "sweep",
                "workers": args.workers,
                "replicas": replicas,
                "tasks": report.tasks,
                "collisions": report.collisions,
                "wall_seconds": round(report.wall_seconds, 3),
                "collisions_per_second": round(sweep_rate),
                "single_rate_x_workers": round(args.workers * rate),
                "ratio": round(sweep_rate / (args.workers * rate), 3),
                "ratio_vs_plain": round(sweep_rate / plain_rate, 3),
                "cpu_ratio": round(report.collisions / worker_cpu / cpu_rate, 3),
                "task_cpu_ratio": round(report.collisions / report.cpu_seconds / cpu_rate, 3),
                "worker_cpu_share": round(worker_cpu / (args.workers * report.wall_seconds), 3),
                "driver_scheduler_cpu_seconds": round(driver_cpu, 2),
                "failed": len(report.failures),
                "loadavg": os.getloadavg()[0],
            }
        ),
        flush=True,
    )


if __name__ == "__main__":
    main()
