"""Hard spheres against exact and kinetic-theory results: Z, the identity, Haff, the driven gas.

    python validation/three_dimensions.py [--eta 0.2 0.3 0.4 0.45] [--n 1000 4000]
        [--collisions 2e7] [--seed 3] [--json]

Three kinds of check, printed as tables with one standard error:

1. Elastic, undriven NVE hard spheres (random start, 200 collisions per
   particle of equilibration; 20 blocks, error the standard error of the
   block means; T = 2 KE / (3 (N - 1)), zero total momentum): Z = p / (n T)
   from the collision virial against Kolafa, Labik & Malijevsky (2004) and the
   virial series to B10, at two N and extrapolated to N = infinity assuming
   Z_N = Z + c / N; and the exact identity omega sigma sqrt(m/T) =
   (2 D / sqrt(pi)) (Z - 1), D = 3, as a ratio.
2. Free cooling (no bath) at eta = 0.1, alpha = 0.9, N = 4000, from an
   equilibrated elastic gas, over half the Haff time t0 = 2 / zeta(T0) (before
   clustering): the slope of sqrt(T0 / T) - 1 against t, times t0, against
   Enskog's cooling rate with van Noije & Ernst's Sonine factor 1 + 3 a2 / 16.
3. The driven gas without intruders (``drivengas simulate`` with
   ``system.dimensions=3``): T_s / T_MF, the global a2 against van Noije &
   Ernst (d = 3, white noise), Z against Enskog (Carnahan-Starling), at the
   default 3D state (N = 3000, L = 40 R, eta = 0.196, alpha = 0.8) and in the
   dilute gas (eta = 0.02, L = 80 R) at alpha = 0.8 and 0.5.  The local a2
   (about each cell's own flow) is not measured in 3D; the dilute gas is
   nearly homogeneous on the scale of its box, where the global a2 is the
   local one.
"""

from __future__ import annotations

import argparse
import json
import math
import tempfile
import time

import numpy as np

from drivengas.config import load_config
from drivengas.geometry import Box
from drivengas.md import Simulation
from drivengas.md.runner import run_simulation
from drivengas.theory import hard_spheres

D = 3


def cube_side(n: int, eta: float) -> float:
    """Side [R] of the periodic cube of ``n`` spheres of radius 1 at volume fraction ``eta``."""
    return (n * 4.0 / 3.0 * math.pi / eta) ** (1.0 / 3.0)


def elastic_z(n: int, eta: float, collisions: float, seed: int) -> dict[str, float]:
    """Z, the identity ratio and their standard errors (20 blocks) of one elastic NVE run."""
    sim = Simulation(Box.cube(cube_side(n, eta)), n, seed=seed)
    sim.run(collisions=200 * n)
    temperature = 2.0 * sim.state.kinetic_energy() / (D * (n - 1))
    zs, ratios = [], []
    for _ in range(20):
        r = sim.run(collisions=int(collisions / 20))
        z = r.compressibility_factor(temperature)
        zs.append(z)
        sigma = 2.0  # contact distance [R]
        ratios.append(
            r.collision_frequency * sigma / math.sqrt(temperature)
            / (2 * D * (z - 1) / math.sqrt(math.pi))
        )  # fmt: skip
    sim.check_no_overlap()
    return {
        "z": float(np.mean(zs)),
        "z_err": float(np.std(zs, ddof=1) / math.sqrt(len(zs))),
        "identity_ratio": float(np.mean(ratios)),
        "identity_ratio_err": float(np.std(ratios, ddof=1) / math.sqrt(len(ratios))),
    }


def haff_slope(n: int, eta: float, alpha: float, seed: int, steps: int = 20) -> dict[str, float]:
    """Slope x t0 of sqrt(T0 / T) - 1 over t0 / 2 of free cooling, and the largest misfit."""
    box = Box.cube(cube_side(n, eta))
    elastic = Simulation(box, n, temperature=1.0, seed=seed)
    elastic.run(collisions=20 * n)
    # A pair that has just collided sits at 2R to round-off, and given positions
    # must not overlap at all: step on until no pair is closer than 2R.
    while elastic.overlaps(tol=0.0):
        elastic.run(collisions=n // 10)
    sim = Simulation(box, n, alpha=alpha, positions=elastic.positions(), seed=seed)
    sim.set_velocities(elastic.velocities())
    T0 = sim.temperature_with_drift()
    t0 = 2.0 / float(hard_spheres.cooling_rate(sim.phi_gas, alpha, T0))
    times, temps = [0.0], [T0]
    for _ in range(steps):
        sim.run(time=t0 / (2 * steps))
        times.append(sim.time)
        temps.append(sim.temperature_with_drift())
    sim.check_no_overlap()
    t, y = np.array(times), np.sqrt(T0 / np.array(temps)) - 1.0
    slope = float((t @ y) / (t @ t))
    return {"slope_t0": slope * t0, "misfit": float(np.max(np.abs(y - slope * t)))}


def driven_gas(box: float, phi: float | None, alpha: float, cpp: float, seed: int) -> dict:
    """Summary of a driven 3D run without intruders (``drivengas simulate`` route)."""
    assignments = [
        "system.dimensions=3",
        f"system.box={box}",
        "intruders=[]",
        f"system.alpha={alpha}",
        f"run.collisions_per_particle={cpp}",
        "run.equilibration=500",
        f"run.seed={seed}",
    ]
    if phi is not None:
        assignments.append(f"system.phi={phi}")
    config = load_config(assignments=assignments)
    with tempfile.TemporaryDirectory() as out:
        return run_simulation(config, out).summary


def _pm(value: float, err: float, digits: int = 5) -> str:
    return f"{value:.{digits}f} ± {err:.{digits}f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--eta", type=float, nargs="+", default=[0.2, 0.3, 0.4, 0.45])
    parser.add_argument("--n", type=int, nargs=2, default=[1000, 4000])
    parser.add_argument("--collisions", type=float, default=2e7)
    parser.add_argument("--seed", type=int, default=3)
    parser.add_argument("--haff-seeds", type=int, default=8)
    parser.add_argument("--cpp", type=float, default=10000.0)
    parser.add_argument("--json", action="store_true", help="also print one JSON line per row")
    args = parser.parse_args()
    start = time.perf_counter()
    n1, n2 = args.n

    print(f"## Elastic hard spheres: Z (virial), {args.collisions:.0e} collisions per run")
    print(
        f"| eta | Z, N = {n1} | Z, N = {n2} | Z, N -> inf | KLM | (Z_inf - KLM) / err "
        "| virial series | identity ratio (N = {n2}) |".replace("{n2}", str(n2))
    )
    print("|---|---|---|---|---|---|---|---|")
    for eta in args.eta:
        a = elastic_z(n1, eta, args.collisions, args.seed)
        b = elastic_z(n2, eta, args.collisions, args.seed)
        # Z_N = Z + c / N through the two sizes
        w = n2 / (n2 - n1)
        z_inf = w * b["z"] - (w - 1) * a["z"]
        err = math.hypot(w * b["z_err"], (w - 1) * a["z_err"])
        klm = float(hard_spheres.compressibility_factor_klm(eta))
        virial, virial_err = (float(x) for x in hard_spheres.virial_compressibility_factor(eta))
        print(
            f"| {eta} | {_pm(a['z'], a['z_err'])} | {_pm(b['z'], b['z_err'])} "
            f"| {_pm(z_inf, err)} | {klm:.5f} | {(z_inf - klm) / err:+.1f} "
            f"| {virial:.5f} ± {virial_err:.5f} "
            f"| {_pm(b['identity_ratio'], b['identity_ratio_err'])} |",
            flush=True,
        )
        if args.json:
            row = {"eta": eta, "n": [n1, n2], "small": a, "large": b, "z_inf": z_inf}
            row.update(z_inf_err=err, klm=klm, virial=virial, virial_err=virial_err)
            print(json.dumps(row), flush=True)

    alpha = 0.9
    rows = [haff_slope(4000, 0.1, alpha, seed) for seed in range(args.haff_seeds)]
    slopes = np.array([r["slope_t0"] for r in rows])
    sonine = 1.0 + 3.0 * float(hard_spheres.sonine_a2(alpha, "free_cooling")) / 16.0
    print(f"\n## Free cooling, eta = 0.1, alpha = {alpha}, N = 4000, {args.haff_seeds} seeds")
    print("| slope x t0 of sqrt(T0/T) - 1 | Enskog x (1 + 3 a2 / 16) | largest misfit of Haff |")
    print("|---|---|---|")
    print(
        f"| {_pm(slopes.mean(), slopes.std(ddof=1) / math.sqrt(len(slopes)), 4)} "
        f"| {sonine:.4f} | {max(r['misfit'] for r in rows):.4f} |",
        flush=True,
    )

    print(f"\n## Driven gas without intruders, {args.cpp:.0f} collisions per particle")
    print(
        "| state | N | T_s / T_MF | a2 | a2, van Noije & Ernst | Z | Z, Enskog (CS) "
        "| T_coll / T_MF |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for label, box, phi, alpha_d in (
        ("eta = 0.196, alpha = 0.8, L = 40 R", 40.0, None, 0.8),
        ("eta = 0.02, alpha = 0.8, L = 80 R", 80.0, 0.02, 0.8),
        ("eta = 0.02, alpha = 0.5, L = 80 R", 80.0, 0.02, 0.5),
    ):
        s = driven_gas(box, phi, alpha_d, args.cpp, args.seed)
        print(
            f"| {label} | {s['n_particles']} | {_pm(s['temperature'], s['temperature_err'], 4)} "
            f"| {_pm(s['a2'], s['a2_err'], 4)} | {s['a2_theory']:.4f} "
            f"| {_pm(s['z'], s['z_err'], 5)} | {s['z_enskog']:.5f} "
            f"| {_pm(s['collision_temperature'], s['collision_temperature_err'], 4)} |",
            flush=True,
        )
        if args.json:
            keys = ("n_particles", "phi_gas", "alpha", "temperature", "temperature_err", "a2",
                    "a2_err", "a2_theory", "z", "z_err", "z_enskog", "collision_temperature",
                    "collision_temperature_err", "measured_collisions_per_particle")  # fmt: skip
            print(json.dumps({k: s[k] for k in keys}), flush=True)
    print(f"\n(wall time {time.perf_counter() - start:.0f} s)")


if __name__ == "__main__":
    main()
