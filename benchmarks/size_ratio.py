"""The rate at large N over the rate at N = 3000, measured side by side in one process.

    PYTHONPATH=src python benchmarks/size_ratio.py [--large-case elastic_n1e6]
        [--slices 12] [--seconds 1.5] [--processes 1]

``benchmarks/engine.py`` measures its cases one after the other, and on
this shared machine the speed can move by 20 % between them, so its
``ratio_to_n3000`` moves with it.  Here both systems are built (N = 10^6
needs ~240 MB and a minute of set-up), warmed up, and run in alternating
slices of about ``--seconds`` CPU-seconds each, the order swapped every
slice, so that the machine's load falls on both alike.  Prints one JSON
line: the median rate of each (collisions per CPU-second) and the median
and quartiles of the per-slice ratios large / N = 3000 (the issue's goal:
at least 0.5, "within 2x").  ``--processes K`` runs it in K fresh
processes, one after the other, and ends with a summary line with the
median of their ratios (processes differ by more than the slices within
one; quote that line).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from pathlib import Path

from engine import alternate, build, in_fresh_processes, ratio_quartiles, warm_up

SMALL = "elastic_n3000"


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--large-case", default="elastic_n1e6", help="an elastic_n<N> case")
    p.add_argument("--slices", type=int, default=12, help="slices of each size")
    p.add_argument("--seconds", type=float, default=1.5, help="CPU seconds per slice")
    p.add_argument("--processes", type=int, default=1, help="fresh processes, one after the other")
    args = p.parse_args(argv)
    if args.slices < 2 or args.seconds <= 0 or args.processes < 1:
        sys.exit("--slices must be >= 2, --seconds > 0 and --processes >= 1")
    if args.processes > 1:
        child_argv = ["--large-case", args.large_case, "--slices", str(args.slices)]
        child_argv += ["--seconds", str(args.seconds)]
        ratios = in_fresh_processes(
            str(Path(__file__).resolve()), child_argv, args.processes, "ratio_large_over_small"
        )
        summary = {
            "small_case": SMALL,
            "large_case": args.large_case,
            "processes": args.processes,
            "ratios_large_over_small": ratios,
            "ratio_median_over_processes": round(statistics.median(ratios), 3),
        }
        print(json.dumps(summary), flush=True)
        return
    sims = {name: build(name) for name in (SMALL, args.large_case)}
    chunk = {}
    for name, sim in sims.items():
        # the slices sized from the warm-up's rate
        chunk[name] = max(int(args.seconds * warm_up(sim)), 1000)
    rates = alternate(sims, chunk, args.slices)
    ratios = [b / a for a, b in zip(rates[SMALL], rates[args.large_case], strict=True)]
    median, q1, q3 = ratio_quartiles(ratios)
    print(
        json.dumps(
            {
                "small_case": SMALL,
                "large_case": args.large_case,
                "collisions_per_cpu_second_small": round(statistics.median(rates[SMALL])),
                "collisions_per_cpu_second_large": round(statistics.median(rates[args.large_case])),
                "ratio_large_over_small": median,
                "ratio_q1": q1,
                "ratio_q3": q3,
                "slices": args.slices,
            }
        ),
        flush=True,
    )


if __name__ == "__main__":
    main()
