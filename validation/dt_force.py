"""Does the intruder force change when the bath step dt is halved?

    drivengas sweep validation/dt_force.toml --out validation-output/dt-force
    python validation/dt_force.py validation-output/dt-force [--sweep validation/dt_force.toml]

Reads the replicas of the sweep (the reference state at each dt of its
grid) and prints one JSON line per dt, then a Markdown table: T_s / T_MF,
a2, Z and the forces in T_MF/R ((F_B - F_A)/2 along A -> B, and F_B,x alone,
which the drifting gas's drag makes noisier), each as the mean of the
replica means with the error sqrt(sum sigma_r^2) / R of the replicas' own
block errors, and the replicas' chi^2 / dof about their mean (near 1 if
the block errors are right).  Last, each dt against the next smaller one:
the difference of the forces and its number of standard deviations.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from drivengas.reproduce.analysis import combine_replicas
from drivengas.sweep import load_sweep, merge_sweep

OBSERVABLES = ("temperature", "a2", "z", "force_antisymmetric", "force_x")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path, help="the sweep's --out directory")
    parser.add_argument(
        "--sweep", type=Path, default=Path(__file__).with_name("dt_force.toml"), help="sweep file"
    )
    args = parser.parse_args()
    merged = merge_sweep(load_sweep(args.sweep), args.out, write=False)
    rows = []
    for dt in merged["dt"].values:
        point = merged.sel(dt=dt)
        row: dict[str, float] = {"dt": float(dt)}
        for name in OBSERVABLES:
            mean, err, chi2, n = combine_replicas(
                point[f"{name}_replica"].values, point[f"{name}_replica_err"].values
            )
            row[name], row[f"{name}_err"] = float(mean), float(err)
            row[f"{name}_chi2_dof"] = float(chi2) / (int(n) - 1) if n >= 2 else math.nan
        row["replicas"] = int(point["n_replicas"])
        row["intervals"] = float(point["intervals"].sum())
        rows.append(row)
        print(json.dumps(row), flush=True)
    print(
        "\n| dt [t_mf] | replicas | intervals | T_s/T_MF | a2 | Z | (F_B-F_A)/2 [T_MF/R]"
        " | chi^2/dof | F_B,x [T_MF/R] |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(
            f"| {r['dt']:g} | {r['replicas']} | {r['intervals']:.0f} "
            f"| {r['temperature']:.4f} +- {r['temperature_err']:.4f} "
            f"| {r['a2']:.5f} +- {r['a2_err']:.5f} | {r['z']:.5f} +- {r['z_err']:.5f} "
            f"| {r['force_antisymmetric']:+.4f} +- {r['force_antisymmetric_err']:.4f} "
            f"| {r['force_antisymmetric_chi2_dof']:.2f} "
            f"| {r['force_x']:+.4f} +- {r['force_x_err']:.4f} |"
        )
    ordered = sorted(rows, key=lambda r: r["dt"])
    for small, large in zip(ordered, ordered[1:], strict=False):
        for name in ("force_antisymmetric", "force_x", "temperature", "a2", "z"):
            diff = large[name] - small[name]
            err = math.hypot(large[f"{name}_err"], small[f"{name}_err"])
            print(
                f"{name}: dt {large['dt']:g} - dt {small['dt']:g} = {diff:+.5f} +- {err:.5f}"
                f" ({diff / err:+.1f} sigma)"
            )


if __name__ == "__main__":
    main()
