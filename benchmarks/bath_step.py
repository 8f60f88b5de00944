"""Where the driven engine's time goes: the O(N) bath step against the events.

    PYTHONPATH=src python benchmarks/bath_step.py [--dt 0.025 0.05 0.1 0.2 0.4 0.8] [--slices 6]

Runs the driven reference state (``benchmarks/engine.py``'s
``reference_driven``) at several bath steps dt in one process, in
alternating slices of 1.5 x 10^5 collisions (so that the machine's load
falls on every dt alike), and prints one JSON line per dt: CPU time per
bath step, collisions per step and collisions per CPU-second (medians over
the slices).  Then a least-squares fit over the dt values of

    CPU time per step = a + b x (collisions per step),

whose intercept a is the cost of one bath step with no event (advance,
kick, predict and queue all N particles: ``a / N`` per particle) and whose
slope b is the cost of one collision with its share of crossings and
stale events.  The driven throughput at any dt is then
collisions per step / (a + b x collisions per step).
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import numpy as np
from engine import reference_driven

SLICE_COLLISIONS = 150_000


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--dt", type=float, nargs="+", default=[0.025, 0.05, 0.1, 0.2, 0.4, 0.8], help="[t_mf]"
    )
    parser.add_argument("--slices", type=int, default=6, help="slices per dt")
    args = parser.parse_args()
    sims = {dt: reference_driven(dt) for dt in args.dt}
    for sim in sims.values():  # compile, first rebuild, relax from the initial state
        sim.run(collisions=2 * SLICE_COLLISIONS)
    per_step: dict[float, list[float]] = {dt: [] for dt in args.dt}
    coll_per_step: dict[float, list[float]] = {dt: [] for dt in args.dt}
    for _ in range(args.slices):
        for dt, sim in sims.items():
            start = time.process_time()
            result = sim.run(collisions=SLICE_COLLISIONS)
            cpu = time.process_time() - start
            per_step[dt].append(cpu / result.bath_steps)
            coll_per_step[dt].append(result.collisions / result.bath_steps)
    n = next(iter(sims.values())).n_particles
    x, y = [], []
    for dt in args.dt:
        seconds, collisions = statistics.median(per_step[dt]), statistics.median(coll_per_step[dt])
        x.append(collisions)
        y.append(seconds)
        line = {
            "dt_mean_free_times": dt,
            "cpu_us_per_step": seconds * 1e6,
            "collisions_per_step": collisions,
            "collisions_per_cpu_second": collisions / seconds,
        }
        print(json.dumps(line), flush=True)
    b, a = np.polyfit(np.array(x), np.array(y), 1)
    fit = {
        "fit": "cpu per step = a + b x collisions per step",
        "a_us_per_step": a * 1e6,
        "a_ns_per_particle": a / n * 1e9,
        "b_us_per_collision": b * 1e6,
        "n_particles": n,
    }
    print(json.dumps(fit), flush=True)


if __name__ == "__main__":
    main()
