"""Two versions of the engine in one process, in alternating slices: the ratio of their rates.

    PYTHONPATH=src python tools/perf/ab.py --old REV [--case elastic_n3000] [--slices 20]
        [--collisions 200000] [--dt DT] [--processes 1]

A shared machine's speed drifts by ~10 % within an hour, so two separate
runs of ``benchmarks/engine.py`` tell versions apart only beyond that.
Here the version at git revision ``REV`` (exported with ``git archive``
into a temporary directory and imported as ``drivengas_old``) and the
version on ``PYTHONPATH`` run the same case of ``benchmarks/engine.py``
side by side in one process: alternating slices of ``--collisions``
collisions, the order of the two swapped every slice, so that the
machine's load falls on both alike.  Prints one JSON line: the median rate
of each (collisions per CPU-second) and the median and quartiles of the
per-slice ratios new / old.  Compilation of both versions and a warm-up
slice each are excluded.

The per-slice quartiles say how steady the ratio was within one process,
not how it varies between processes, which differ by more than their
quartiles: the same two versions gave 0.869 in one process and 0.99-1.01
in three others (``docs/developer/engine.md``, "Measuring a change").
``--processes K`` runs the comparison in K fresh processes, one after the
other, prints each one's line and then a summary line with the median of
their ratios: quote that one.
"""

from __future__ import annotations

import argparse
import io
import json
import re
import shutil
import statistics
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "benchmarks"))  # the cases and slices of benchmarks/engine.py
from engine import DEFAULT_DT, alternate, build, in_fresh_processes, ratio_quartiles  # noqa: E402

OLD = "drivengas_old"


def export(rev: str, where: Path) -> None:
    """Write ``src/drivengas`` at ``rev`` to ``where/drivengas_old``, its imports renamed."""
    tar = subprocess.run(
        ["git", "-C", str(REPO), "archive", rev, "src/drivengas"],
        capture_output=True,
        check=False,
    )
    if tar.returncode != 0:
        sys.exit(f"git archive {rev}: {tar.stderr.decode().strip()}")
    with tarfile.open(fileobj=io.BytesIO(tar.stdout)) as archive:
        # (the "data" filter where this Python has it: 3.11.4 on)
        safe = {"filter": "data"} if hasattr(tarfile, "data_filter") else {}
        archive.extractall(where, **safe)
    (where / "src" / "drivengas").rename(where / OLD)
    for path in (where / OLD).rglob("*.py"):
        path.write_text(re.sub(r"\bdrivengas\b", OLD, path.read_text()))


def main(argv: list[str] | None = None) -> None:
    """Compare the two versions, in one process or in --processes fresh ones."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--old", required=True, help="git revision to compare against")
    p.add_argument("--case", default="elastic_n3000", help="a case of benchmarks/engine.py")
    p.add_argument("--slices", type=int, default=20, help="slices of each version")
    p.add_argument("--collisions", type=int, default=200_000, help="collisions per slice")
    p.add_argument("--dt", type=float, default=DEFAULT_DT, help="bath step [t_mf]")
    p.add_argument("--processes", type=int, default=1, help="fresh processes, one after the other")
    args = p.parse_args(argv)
    if args.slices < 2 or args.collisions < 1 or args.processes < 1:
        sys.exit("--slices must be >= 2, --collisions and --processes >= 1")
    if args.processes > 1:
        _in_processes(args)
        return
    tmp = Path(tempfile.mkdtemp(prefix="drivengas-ab-"))
    try:
        export(args.old, tmp)
        sys.path.insert(0, str(tmp))
        sims = {
            "old": build(args.case, args.dt, OLD),
            "new": build(args.case, args.dt),
        }
        for sim in sims.values():
            sim.run(collisions=args.collisions)  # compile, warm up
        rates = alternate(sims, dict.fromkeys(sims, args.collisions), args.slices)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    ratios = [b / a for a, b in zip(rates["old"], rates["new"], strict=True)]
    median, q1, q3 = ratio_quartiles(ratios)
    line = {
        "case": args.case,
        "old": args.old,
        "collisions_per_cpu_second_old": round(statistics.median(rates["old"])),
        "collisions_per_cpu_second_new": round(statistics.median(rates["new"])),
        "ratio_new_over_old": median,
        "ratio_q1": q1,
        "ratio_q3": q3,
        "slices": args.slices,
        "collisions_per_slice": args.collisions,
    }
    print(json.dumps(line), flush=True)


def _in_processes(args: argparse.Namespace) -> None:
    """Run the comparison in ``args.processes`` fresh processes; print each line and a summary."""
    argv = []
    for name in ("old", "case", "slices", "collisions", "dt"):
        argv += [f"--{name}", str(getattr(args, name))]
    ratios = in_fresh_processes(
        str(Path(__file__).resolve()), argv, args.processes, "ratio_new_over_old"
    )
    summary = {
        "case": args.case,
        "old": args.old,
        "processes": args.processes,
        "ratios_new_over_old": ratios,
        "ratio_median_over_processes": round(statistics.median(ratios), 3),
    }
    print(json.dumps(summary), flush=True)


if __name__ == "__main__":
    main()
