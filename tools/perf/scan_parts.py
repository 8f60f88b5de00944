"""What a sphere's prediction costs, part by part: cell heads, list walk, copy, pair times.

    PYTHONPATH=src python tools/perf/scan_parts.py [--n 4000] [--predictions P] [--rounds 6]
        [--instructions]

Builds ``elastic_3d_n<N>`` of ``benchmarks/engine.py`` (elastic spheres at
eta = 0.3), relaxes it with the same warm-up, and then times, for random
spheres of the relaxed state at one time, four loops that each do a little
more of :func:`drivengas.md._kernels.predict.scan_lists`' work:

- ``heads``: gather the non-empty list heads of the 27 cells;
- ``walk``: and walk the lists (the chain of ``pint[j, NEXT]`` loads);
- ``copy``: and copy every candidate's separation and relative velocity
  into the rows, as the scan does;
- ``scan``: the whole scan, the pair times computed in blocks
  (:func:`~drivengas.md._kernels.predict.earliest_of_block`).

Prints one JSON line: the median over ``--rounds`` rounds (the first
dropped) of the time per prediction of each [ns], and the mean number of
candidates per prediction.  The spheres are drawn at random, so their rows
are as cold in the caches as in the event loop's predictions, which follow
the collisions around the box.  Each difference between neighbouring
columns is what one part costs; the machine is shared, so compare them
within one run.

With ``--instructions`` the four loops are counted instead of timed: each
runs under valgrind's callgrind (``--branch-sim=yes``) in two child
processes that differ only in the number of predictions (``--predictions``
and twice that), and the difference of their counts in numba's machine
code, as :mod:`instructions` takes it, gives per prediction the
instructions, conditional branches and simulated mispredictions of each
loop (keys ``<part>_instructions``, ``<part>_branches``,
``<part>_mispredicted``).  The children relax the state by 20 N
collisions, as the timed run does.  Needs valgrind; about 10 minutes at the
default ``--predictions 20000`` of this mode.
"""

from __future__ import annotations

import argparse
import json
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from drivengas.md._kernels_3d import _jit, cells, predict
from drivengas.md._kernels_3d import layout as K

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
from engine import elastic_3d, warm_up  # noqa: E402  (benchmarks/engine.py)
from instructions import callgrind  # noqa: E402  (tools/perf/instructions.py)

PARTS = ("heads", "walk", "copy", "scan")


@_jit.jit(inline="always")
def _heads(i, pint, cell_head, gi, heads):
    ncx = gi[K.NCX]
    ncy = gi[K.NCY]
    cx = pint[i, K.CX]
    xw, xe, rs, rc, rn = cells.neighbourhood(cx, pint[i, K.CY], ncx, ncy)
    below, layer, above = cells.layers(np.int64(pint[i, K.CZ]), gi[K.NCZ], ncx * ncy)
    m = predict.gather_layer(cell_head, below, xw, cx, xe, rs, rc, rn, heads, np.int64(0))
    m = predict.gather_layer(cell_head, layer, xw, cx, xe, rs, rc, rn, heads, m)
    return predict.gather_layer(cell_head, above, xw, cx, xe, rs, rc, rn, heads, m)


@_jit.jit  # the kernels' options: no reference counting, cached for the children
def _time_parts(part, spheres, t, pf, pint, cell_head, geo, gi, heads, rows):
    """Do ``part`` (0 heads, 1 walk, 2 copy, 3 scan) for every sphere; returns a sum to check."""
    total = 0.0
    for i in spheres:
        m = _heads(i, pint, cell_head, gi, heads)
        if part == 0:
            total += m
            continue
        s = t - pf[i, K.T]
        vxi, vyi, vzi = pf[i, K.VX], pf[i, K.VY], pf[i, K.VZ]
        xi = pf[i, K.X] + vxi * s
        yi = pf[i, K.Y] + vyi * s
        zi = pf[i, K.Z] + vzi * s
        if part == 3:
            best, partner = predict.scan_lists(
                heads, m, t, xi, yi, vxi, vyi, np.int64(-1), np.inf, pf, pint, geo, zi, vzi,
                rows,
            )  # fmt: skip
            total += partner
            continue
        k = np.int64(0)
        for q in range(m):
            j = heads[q]
            while j >= 0:
                if part == 2:
                    sj = t - pf[j, K.T]
                    o = k % K.PAIR_BLOCK
                    rows[K.R_DX * K.PAIR_BLOCK + o] = pf[j, K.X] + pf[j, K.VX] * sj - xi
                    rows[K.R_DY * K.PAIR_BLOCK + o] = pf[j, K.Y] + pf[j, K.VY] * sj - yi
                    rows[K.R_DZ * K.PAIR_BLOCK + o] = pf[j, K.Z] + pf[j, K.VZ] * sj - zi
                    rows[K.R_DVX * K.PAIR_BLOCK + o] = pf[j, K.VX] - vxi
                    rows[K.R_DVY * K.PAIR_BLOCK + o] = pf[j, K.VY] - vyi
                    rows[K.R_DVZ * K.PAIR_BLOCK + o] = pf[j, K.VZ] - vzi
                    rows[K.R_PARTNER * K.PAIR_BLOCK + o] = j
                k += 1
                j = pint[j, K.NEXT]
        total += k
    return total


def _relaxed(n: int):
    """The relaxed ``elastic_3d_n<N>`` and the kernels' arrays of its state at one time."""
    sim = elastic_3d(n)
    warm_up(sim)
    s = sim.state
    t = float(s.pf[:, K.T].max())  # every sphere's clock is at most the event time
    heads = np.zeros(K.N_HEADS, dtype=np.int32)
    return (t, s.pf, s.pint, s.cell_head, s.geo, s.gi, heads, s.pair_rows)


def _child(n: int, part: int, predictions: int) -> None:
    """Under valgrind: relax, then run loop ``part`` for ``predictions`` random spheres."""
    arrays = _relaxed(n)
    spheres = np.random.default_rng(0).integers(0, n, predictions)
    _time_parts(part, spheres, *arrays)


def _count(args: argparse.Namespace) -> dict:
    """Instructions, branches and simulated mispredictions per prediction of each loop."""
    if shutil.which("valgrind") is None:
        sys.exit("valgrind not found (Debian: apt-get install valgrind)")
    arrays = _relaxed(args.n)
    _time_parts(0, np.arange(10), *arrays)  # compiles (or loads) the loops here, for the children
    line: dict = {"case": f"elastic_3d_n{args.n}", "predictions": args.predictions}
    with tempfile.TemporaryDirectory() as tmp:
        for part, name in enumerate(PARTS):
            totals = [
                callgrind(
                    [str(Path(__file__).resolve()), "--n", str(args.n), "--child", str(part),
                     "--predictions", str(predictions)],
                    Path(tmp) / f"callgrind.{part}.{predictions}.out",
                )[1]
                for predictions in (args.predictions, 2 * args.predictions)
            ]  # fmt: skip
            per = {key: (totals[1][key] - totals[0][key]) / args.predictions for key in totals[0]}
            line[f"{name}_instructions"] = round(per["Ir"], 1)
            line[f"{name}_branches"] = round(per["Bc"], 1)
            line[f"{name}_mispredicted"] = round(per["Bcm"], 2)
    return line


def main(argv: list[str] | None = None) -> None:
    """Time (or count) the four parts and print their medians (counts)."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--n", type=int, default=4000, help="spheres (elastic_3d_n<N>)")
    p.add_argument(
        "--predictions",
        type=int,
        default=None,
        help="per part and round (default 400000; counted: 20000)",
    )
    p.add_argument("--rounds", type=int, default=6)
    p.add_argument(
        "--instructions", action="store_true", help="count under valgrind instead of timing"
    )
    p.add_argument("--child", type=int, default=None, help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.predictions is None:
        args.predictions = 20_000 if args.instructions else 400_000
    if args.predictions <= 0:
        p.error("--predictions must be positive")
    if args.child is not None:
        _child(args.n, args.child, args.predictions)
        return
    if args.instructions:
        print(json.dumps(_count(args)))
        return
    arrays = _relaxed(args.n)
    spheres = np.random.default_rng(0).integers(0, args.n, args.predictions)
    times: dict[str, list[float]] = {name: [] for name in PARTS}
    for part in range(len(PARTS)):
        _time_parts(part, spheres[:100], *arrays)  # compile
    for _ in range(args.rounds):
        for part, name in enumerate(PARTS):
            start = time.perf_counter()
            _time_parts(part, spheres, *arrays)
            times[name].append((time.perf_counter() - start) / args.predictions * 1e9)
    heads_total = _time_parts(0, spheres, *arrays)  # non-empty lists
    walked = _time_parts(1, spheres, *arrays)
    line = {"case": f"elastic_3d_n{args.n}", "predictions": args.predictions}
    line |= {f"{name}_ns": round(statistics.median(v[1:]), 1) for name, v in times.items()}
    line["lists_per_prediction"] = round(heads_total / args.predictions, 2)
    line["candidates_per_prediction"] = round(walked / args.predictions, 2)
    print(json.dumps(line))


if __name__ == "__main__":
    main()
