"""Why the driven gas runs hotter than T_MF: its collision frequency and its colliding pairs.

    python validation/temperature_balance.py [--phi 0.02 0.1 0.2356 0.457]
        [--box 200] [--cpp 20000] [--dt 0.1] [--out DIR] [--plot FILE.png]

Runs the driven gas without intruders (alpha = 0.8) at each area fraction
and box side given (every pair), and splits its steady temperature T_s
against the mean-field T_MF into the two assumptions of T_MF.  In the steady
state the kicks' 2 Gamma / m per particle per time leave through the
collisions, (omega / 2) (1 - alpha^2) T_coll, with omega the collision
frequency per particle and T_coll the colliding pairs' mean m v_n^2 / 4 (the
run's ``collision_temperature``; v_n the normal approach speed).  T_MF
takes both from molecular chaos at the Enskog level: omega = omega_E(T) (Enskog's,
with Henderson's chi at phi_gas) and T_coll = T.  With the measured ratios
r_omega = omega / omega_E(T_s) and r_T = T_coll / T_s, and omega_E ~ T^{1/2},

    T_s / T_MF = (r_omega r_T)^{-2/3}

holds as the energy balance does (the column ``balance`` checks it; the
run's Sonine a2 changes T_coll of uncorrelated pairs by 3 a2 / 16 < 0.2 %,
left out).  Which of the two ratios departs from 1, and whether it grows with
the box (long-wavelength density-temperature fluctuations: dense regions are
cold and collide more) or not (velocity correlations of the colliding pairs
at contact), is what this prints, one JSON line per run and a table.

A candidate for the part that grows with the box: T_s is taken about the
whole gas's mean velocity, so it holds the kinetic energy m <u^2> / 2 of the
long-wavelength flow u(r) that the kicks stir up (they do not conserve
momentum: S_perp = T / rho + n Gamma / (rho^2 nu k^2), and S_par alike),
while neighbours that collide share that flow.  In the linear theory that
energy is (1 / 2 L^2) sum over the box's modes of S_par + S_perp - 2 T / rho,
which grows as ln L; for each pair of consecutive boxes at one phi the
script prints the measured change of T_s - T_coll next to the theory's
change of that sum (:func:`flow_energy`, modes up to 1 / R; the
difference does not depend on that cut once both boxes resolve it).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from drivengas.md.runner import run_simulation
from drivengas.theory.force import REFERENCE_PHI

sys.path.insert(0, str(Path(__file__).resolve().parent))  # the sibling script, run as a file
from homogeneous import driven_gas_config  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the repository: tests/
from tests.validation_analysis import balance_row, figure, flow_energy  # noqa: E402

ALPHA = 0.8


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--phi", type=float, nargs="+", default=[REFERENCE_PHI])
    parser.add_argument("--box", type=float, nargs="+", default=[200.0], help="[R]")
    parser.add_argument("--cpp", type=float, default=20000.0, help="collisions per particle")
    parser.add_argument("--dt", type=float, default=0.1, help="bath step [mean free times]")
    parser.add_argument("--seed", type=int, default=2)
    parser.add_argument("--out", type=Path, default=Path("validation-output/temperature-balance"))
    parser.add_argument("--plot", type=Path, help="save the figure (PNG, PDF, ...)")
    args = parser.parse_args()
    rows = []
    for phi in args.phi:
        for box in args.box:
            config, n_particles = driven_gas_config(
                box,
                phi,
                args.dt,
                args.seed,
                f"system.alpha={ALPHA}",
                f"run.collisions_per_particle={args.cpp}",
                "run.equilibration=1000",
                "run.structure_every=0",
            )
            summary = run_simulation(config, args.out / f"phi{phi:.4f}-L{box:g}").summary
            row = {"phi": phi, "box": box, "n_particles": n_particles, **balance_row(summary)}
            row["a2"] = summary["a2"]
            print(json.dumps(row), flush=True)
            rows.append(row)
    print(
        "\n| phi | L [R] | N | T_s / T_MF | omega / omega_E(T_s) | T_coll / T_s | balance "
        "| (Z - 1) / (Z_E - 1) | r_omega sqrt(r_T) |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(
            f"| {r['phi']:.4g} | {r['box']:g} | {r['n_particles']} | "
            f"{r['temperature']:.4f} +- {r['temperature_err']:.4f} | "
            f"{r['r_omega']:.4f} +- {r['r_omega_err']:.4f} | "
            f"{r['r_t']:.4f} +- {r['r_t_err']:.4f} | {r['balance']:.4f} | "
            f"{r['z_ratio']:.4f} +- {r['z_ratio_err']:.4f} | {r['z_ratio_at_t_coll']:.4f} |"
        )
    pairs = [(a, b) for a, b in zip(rows, rows[1:], strict=False) if a["phi"] == b["phi"]]
    if pairs:
        print("\n| phi | L -> L' [R] | change of T_s - T_coll [T_MF] | theory's flow energy |")
        print("|---|---|---|---|")
    for a, b in pairs:
        excess = [r["temperature"] * (1.0 - r["r_t"]) for r in (a, b)]
        err = math.hypot(*(r["temperature"] * r["r_t_err"] for r in (a, b)))
        theory = flow_energy(b["phi"], ALPHA, b["box"]) - flow_energy(a["phi"], ALPHA, a["box"])
        print(
            f"| {a['phi']:.4g} | {a['box']:g} -> {b['box']:g} | "
            f"{excess[1] - excess[0]:+.4f} +- {err:.4f} | {theory:+.4f} |"
        )
    if args.plot:
        figure(rows, ALPHA).savefig(args.plot, dpi=150)
        print(f"wrote {args.plot}")


if __name__ == "__main__":
    main()
