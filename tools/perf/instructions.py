"""Instructions, branches and mispredicted branches per collision, counted by valgrind.

    PYTHONPATH=src python tools/perf/instructions.py [--case elastic_n3000]
        [--collisions 50000] [--warm W] [--dt DT]

A rate on a shared machine can swing by 1.5x between its phases; counts of
executed instructions do not.  The case of ``benchmarks/engine.py`` runs
under valgrind's callgrind (``--branch-sim=yes``: instructions, conditional
branches and their mispredictions by a simulated two-level predictor, not
the real core's) in two child processes: both build the case, relax it by
``--warm`` collisions (default min(20 N, 2 x 10^6), the warm-up of the other
scripts: after only 10^4 at N = 3000 the counts were 12 % lower than in the
steady state), then run ``--collisions`` more, once and twice.  The
difference of their counts in numba's machine code (callgrind's object
``???``: the interpreter, numpy and the C library left out) is what the
second ``--collisions`` cost: the set-up cancels.  Prints one JSON line:
per collision, instructions, conditional branches and simulated
mispredictions of the engine's machine code, and the event mix of those
collisions (crossings, stale events, kicks per collision).

The children compile nothing under valgrind: they are given the host's
CPU name and features (``NUMBA_CPU_NAME``, ``NUMBA_CPU_FEATURES``), so that
numba loads the machine code this process compiled or found in its cache,
the code the other benchmarks time.  Needs valgrind (Debian: ``apt-get
install valgrind``); valgrind runs the engine at 5000-7000 collisions per
second, so the default case takes ~1.5 minutes (``reference_driven`` ~2);
``elastic_n1e6``, whose children relax by 2 x 10^6 collisions each, would
take an hour or more by that rate.
Instructions per collision divided by the core's clock and a rate give
its instructions per cycle (IPC): the core's, not valgrind's.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "benchmarks"))  # the cases and warm-up of benchmarks/engine.py
from engine import DEFAULT_DT, build, warm_up  # noqa: E402

COUNTS = ("collisions", "crossings", "wall_collisions", "invalid_events", "kicks", "bath_steps")
EVENTS = ("Ir", "Bc", "Bcm")  # instructions, conditional branches, their mispredictions


def child(case: str, dt: float, warm: int | None, collisions: int) -> None:
    """Under valgrind: relax, run, print the run's event counts as JSON."""
    sim = build(case, dt)
    if warm is None:
        warm_up(sim)  # the other scripts' warm-up: min(20 N, 2 x 10^6) collisions
    else:
        sim.compile()
        sim.run(collisions=warm)
    r = sim.run(collisions=collisions)
    print(json.dumps({key: getattr(r, key) for key in COUNTS}), flush=True)


def jit_totals(callgrind_out: Path) -> dict[str, int]:
    """The ``Ir``, ``Bc``, ``Bcm`` self costs of numba's machine code in a callgrind file.

    Numba's code lies in anonymous memory, which callgrind names the
    object ``???``; the interpreter, numpy and the C library are left
    out.  Their counts differ from process to process by ~0.1 % of the
    ~3 x 10^9 instructions of a start-up, which in a difference of two
    processes was +-60 instructions per collision; the machine code's
    counts are the same for the same trajectory.
    """
    events: list[str] = []
    n_positions = 1  # "positions: line" unless the file says otherwise
    names: dict[str, str] = {}  # callgrind's compressed object names "(id) name"
    found = dict.fromkeys(EVENTS, 0)
    in_jit = False
    call_cost_next = False
    for line in callgrind_out.read_text().splitlines():
        if not line:
            continue
        if line.startswith("events:"):
            events = line.split()[1:]
        elif line.startswith("positions:"):
            n_positions = len(line.split()) - 1
        elif line.startswith(("ob=", "cob=")):
            ident, _, name = line.split("=", 1)[1].strip().partition(" ")
            if name:
                names[ident] = name
            if line.startswith("ob="):
                in_jit = names.get(ident, ident) == "???"
        elif line.startswith("calls="):
            call_cost_next = True  # the next cost line is a call's inclusive cost
        elif line[0].isdigit() or line[0] in "+-*":
            if call_cost_next:
                call_cost_next = False
            elif in_jit:
                values = line.split()[n_positions:]
                for name, value in zip(events, values, strict=False):
                    if name in found:
                        found[name] += int(value)
    if not events:
        sys.exit(f"{callgrind_out}: no events line (valgrind failed?)")
    return found


def callgrind(child_args: list[str], out: Path) -> tuple[str, dict[str, int]]:
    """Run this interpreter on ``child_args`` under callgrind; its stdout and JIT totals.

    The child is given the host's CPU name and features, so that numba
    loads the machine code compiled (or cached) outside valgrind instead
    of compiling for valgrind's emulated CPU.  Exits with valgrind's
    stderr if the child fails.
    """
    from llvmlite import binding

    env = dict(os.environ)
    env["NUMBA_CPU_NAME"] = binding.get_host_cpu_name()
    env["NUMBA_CPU_FEATURES"] = binding.get_host_cpu_features().flatten()
    env["PYTHONHASHSEED"] = "0"
    command = [
        "valgrind",
        "--tool=callgrind",
        "--branch-sim=yes",
        "--smc-check=all-non-file",  # numba's code is written to anonymous memory
        f"--callgrind-out-file={out}",
        sys.executable,
        *child_args,
    ]
    run = subprocess.run(command, capture_output=True, text=True, env=env, check=False)
    if run.returncode != 0:
        sys.exit(f"valgrind exited with {run.returncode}:\n{run.stderr[-3000:]}")
    return run.stdout, jit_totals(out)


def under_valgrind(args: argparse.Namespace, collisions: int, where: Path) -> tuple[dict, dict]:
    """One child under callgrind; returns (its event counts, its instruction totals)."""
    stdout, totals = callgrind(
        [
            str(Path(__file__).resolve()),
            "--case",
            args.case,
            "--dt",
            repr(args.dt),
            *([] if args.warm is None else ["--warm", str(args.warm)]),
            "--collisions",
            str(collisions),
            "--child",
        ],
        where / f"callgrind.{collisions}.out",
    )
    return json.loads(stdout.strip().splitlines()[-1]), totals


def main(argv: list[str] | None = None) -> None:
    """Count the case's instructions per collision under callgrind."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--case", default="elastic_n3000")
    p.add_argument("--collisions", type=int, default=50_000)
    p.add_argument(
        "--warm", type=int, default=None, help="collisions before the counted run (min(20 N, 2e6))"
    )
    p.add_argument("--dt", type=float, default=DEFAULT_DT, help="bath step [t_mf]")
    p.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.collisions <= 0 or (args.warm is not None and args.warm < 0):
        p.error("--collisions must be positive and --warm non-negative")
    if args.child:
        child(args.case, args.dt, args.warm, args.collisions)
        return
    if shutil.which("valgrind") is None:
        sys.exit("valgrind not found (Debian: apt-get install valgrind)")
    # compile (or load) the engine here, outside valgrind, for the children to load
    build(args.case, args.dt).compile()
    with tempfile.TemporaryDirectory() as tmp:
        counts1, ir1 = under_valgrind(args, args.collisions, Path(tmp))
        counts2, ir2 = under_valgrind(args, 2 * args.collisions, Path(tmp))
    extra = {key: counts2[key] - counts1[key] for key in COUNTS}
    n = extra["collisions"]
    line = {
        "case": args.case,
        "collisions_counted": n,
        "instructions_per_collision": round((ir2["Ir"] - ir1["Ir"]) / n, 1),
        "conditional_branches_per_collision": round((ir2["Bc"] - ir1["Bc"]) / n, 1),
        "mispredicted_per_collision": round((ir2["Bcm"] - ir1["Bcm"]) / n, 2),
        "crossings_per_collision": round(extra["crossings"] / n, 3),
        "stale_events_per_collision": round(extra["invalid_events"] / n, 3),
        "intruder_collisions_per_collision": round(extra["wall_collisions"] / n, 4),
        "kicks_per_collision": round(extra["kicks"] / n, 2),
    }
    print(json.dumps(line), flush=True)


if __name__ == "__main__":
    main()
