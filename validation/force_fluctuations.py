"""How large is the force's spread per interval, and what sets it?

    python validation/force_fluctuations.py [--cpp 40000] [--interval 25] [--out DIR]

The paper (Sec. V B) fits the distribution of F_B,x per interval of
tau ~ 250 collisions per particle with a Gaussian of standard deviation
sigma = 0.612 T_MF/R.  This runs the reference state (N = 3000, L = 200 R,
alpha = 0.8, two disks R_I = 10 R at D_AB = 30 R, dt = 0.1) twice, with the
paper's independent kicks (the gas's momentum random-walks, and the drifting
gas drags both intruders the same way) and with the mean kick removed
(momentum conserved, no drift), in short intervals of --interval
collisions per particle that are then joined into intervals of
tau = 1, 2, 4, ... times as long.  For each tau it prints the standard
deviation of F_B,x, of the common part (F_A,x + F_B,x) / 2 (lab frame: the
drag) and of the antisymmetric part (F_B,x - F_A,x) / 2, and the
correlation of F_A,x with F_B,x; then the tau at which the sd of F_B,x
would be the paper's 0.612 (log-log interpolation).  Forces in T_MF/R,
tau in collisions per particle (cpp = 2 x collisions / N).

An interval's force is impulse / duration, so joining m intervals of
(nearly) equal duration averages their forces; the tau = 250 row is what
`drivengas simulate` reports as the spread of the force.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from drivengas.config import load_config
from drivengas.md.runner import run_simulation

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the repository: tests/
from tests.validation_analysis import spread_by_interval, tau_of_sd  # noqa: E402

PAPER_SD = 0.612
"""The paper's standard deviation of F_B,x per interval, T_MF/R (Sec. V B)."""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cpp", type=float, default=40000.0)
    parser.add_argument("--interval", type=float, default=25.0)
    parser.add_argument("--seed", type=int, default=4)
    parser.add_argument("--out", type=Path, default=Path("validation-output/force-fluctuations"))
    args = parser.parse_args()
    joins = [m for m in (1, 2, 4, 10, 20, 40, 80) if m * 8 <= args.cpp / args.interval]
    for label, conserve in (("paper kicks", False), ("mean kick removed", True)):
        config = load_config(
            assignments=[
                f"run.collisions_per_particle={args.cpp}",
                f"run.interval={args.interval}",
                "run.equilibration=1000",
                f"run.seed={args.seed}",
                f"bath.remove_mean_kick={str(conserve).lower()}",
            ]
        )
        out = run_simulation(config, args.out / ("conserving" if conserve else "paper"))
        rows = spread_by_interval(out.dataset["force"].values, joins, args.interval)
        result = {
            "kicks": label,
            "remove_mean_kick": conserve,
            "collisions_per_particle": out.summary["measured_collisions_per_particle"],
            "tau_at_paper_sd": tau_of_sd(rows, PAPER_SD),
            "rows": rows,
        }
        print(json.dumps(result), flush=True)
        print(f"\n{label} (tau for sd = {PAPER_SD}: {result['tau_at_paper_sd']:.0f} cpp)")
        print("| tau [cpp] | intervals | sd F_B,x | sd common | sd antisym. | corr(F_A,x, F_B,x) |")
        print("|---|---|---|---|---|---|")
        for r in rows:
            print(
                f"| {r['tau']:g} | {r['intervals']} | {r['sd_force_x']:.3f} | "
                f"{r['sd_common']:.3f} | {r['sd_antisymmetric']:.3f} | {r['correlation_ab']:+.2f} |"
            )


if __name__ == "__main__":
    main()
