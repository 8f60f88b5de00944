"""Speed of the theory route: one JSON line per case.

    python benchmarks/theory.py [--repeats N]

Each case prints ``case``, ``median_seconds`` (wall clock, median over the
repeats, after one warm-up call), ``min_seconds`` and ``repeats``.  The force
cases start from a new state point each call (Enskog coefficients, pressure
table, surface integrals) and report their ``relative_error`` against a run
at far higher resolution; ``coefficients`` is the first of these steps alone
(:meth:`HydroCoefficients.from_state` at the reference state).  On a shared
machine, compare cases within one run, and rerun before trusting a single
number.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from collections.abc import Callable

from drivengas.geometry import Box
from drivengas.theory import force as F
from drivengas.theory import hydro
from drivengas.theory.figures import orientation_map
from drivengas.theory.transition import transition_density

BOX = Box.square(F.REFERENCE_BOX)
LAYOUT = F.pair_layout(F.REFERENCE_DISTANCE, BOX)
FINE = F.QuadratureOptions(chebyshev_degree=96, ky_nodes=128, surface_nodes=48, rtol=1e-14)


def two_disk_force(structure: F.Structure, options: F.QuadratureOptions | None = None) -> float:
    """Force on B (x and y) at the reference state, from scratch."""
    coeffs = hydro.HydroCoefficients.from_state(F.REFERENCE_PHI, F.REFERENCE_ALPHA)
    forces = F.intruder_forces(LAYOUT, BOX, coeffs, structure, options, indices=[1])
    return float(forces[1, 0])


def measure(fn: Callable[[], object], repeats: int) -> tuple[float, float]:
    fn()  # warm-up: imports, the compiled kernels from the cache, quadrature nodes
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times), min(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=None, help="repeats per case")
    args = parser.parse_args()
    cases: list[tuple[str, Callable[[], object], int, dict[str, float]]] = []
    for structure in ("full", "leading"):
        value = two_disk_force(structure)
        reference = two_disk_force(structure, FINE)
        extra = {"force_x": value, "relative_error": abs(value / reference - 1.0)}
        cases.append((f"force_{structure}", lambda s=structure: two_disk_force(s), 200, extra))
    cases.append(
        (
            "coefficients",
            lambda: hydro.HydroCoefficients.from_state(F.REFERENCE_PHI, F.REFERENCE_ALPHA),
            2000,
            {},
        )
    )
    cases.append(("map_fig7", lambda: orientation_map(91), 3, {}))
    cases.append(
        (
            "phi_c",
            lambda: transition_density(F.REFERENCE_ALPHA, F.REFERENCE_DISTANCE, "nonequilibrium"),
            20,
            {"phi_c": float(transition_density())},
        )
    )
    for name, fn, default_repeats, extra in cases:
        median, best = measure(fn, args.repeats or default_repeats)
        line = {
            "case": name,
            "median_seconds": median,
            "min_seconds": best,
            "repeats": args.repeats or default_repeats,
            **extra,
        }
        print(json.dumps(line), flush=True)


if __name__ == "__main__":
    main()
