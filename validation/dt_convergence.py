"""The white-noise limit: does a result change when the bath step dt is halved?

    python validation/dt_convergence.py [--dt 0.05 0.1 0.2 0.4] [--cpp 20000] [--out DIR]

Runs the paper's reference state (N = 3000, L = 200 R, alpha = 0.8, two
disk intruders R_I = 10 R at D_AB = 30 R) once per bath step dt (in mean free
times) with the same seed and length, and prints one JSON line per dt with
the steady temperature T_s / T_MF, a2, Z, the collision frequency, S_nn and
S_perp at the smallest wave numbers, and the intruder forces, each with its
block-averaged error; then a Markdown table.  Every run's result.nc is kept
under --out.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from drivengas.config import load_config
from drivengas.md.runner import run_simulation


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dt", type=float, nargs="+", default=[0.05, 0.1, 0.2, 0.4])
    parser.add_argument("--cpp", type=float, default=20000.0, help="measured collisions/particle")
    parser.add_argument("--equilibration", type=float, default=1000.0)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--out", type=Path, default=Path("validation-output/dt"))
    args = parser.parse_args()
    rows = []
    for dt in args.dt:
        config = load_config(
            assignments=[
                f"bath.dt={dt}",
                f"run.collisions_per_particle={args.cpp}",
                f"run.equilibration={args.equilibration}",
                f"run.seed={args.seed}",
            ]
        )
        out = run_simulation(config, args.out / f"dt{dt:g}")
        s, ds = out.summary, out.dataset
        row = {
            "dt": dt,
            "temperature": s["temperature"],
            "temperature_err": s["temperature_err"],
            "z_err": s["z_err"],
            "a2": s["a2"],
            "a2_err": s["a2_err"],
            "z": s["z"],
            "collision_frequency": s["collision_frequency"],
            "S_nn_kmin": float(ds["S_nn"][0]),
            "S_nn_kmin_err": float(ds["S_nn_err"][0]),
            "S_perp_kmin": float(ds["S_tt"][0]),
            "S_perp_kmin_err": float(ds["S_tt_err"][0]),
            "force_x": s["force_x"],
            "force_x_err": s["force_x_err"],
            "force_antisymmetric": s.get("force_antisymmetric"),
            "force_antisymmetric_err": s.get("force_antisymmetric_err"),
            "intervals": s["intervals"],
            "collisions_per_second": s["collisions_per_second"],
        }
        rows.append(row)
        print(json.dumps(row), flush=True)
    print(
        "\n| dt [t_mf] | T_s/T_MF | a2 | Z | S_nn(k_min) | S_perp(k_min) | (F_B-F_A)/2 [T_MF/R] |"
    )
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        cells = [
            f"{r['dt']:g}",
            f"{r['temperature']:.4f} +- {r['temperature_err']:.4f}",
            f"{r['a2']:.4f} +- {r['a2_err']:.4f}",
            f"{r['z']:.4f} +- {r['z_err']:.4f}",
            f"{r['S_nn_kmin']:.3f} +- {r['S_nn_kmin_err']:.3f}",
            f"{r['S_perp_kmin']:.0f} +- {r['S_perp_kmin_err']:.0f}",
            f"{r['force_antisymmetric']:.4f} +- {r['force_antisymmetric_err']:.4f}",
        ]
        print("| " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
