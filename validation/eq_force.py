"""How much of the driven force is the equilibrium fluid's structural force?

    drivengas sweep validation/eq_force.toml --out validation-output/eq-force
    python validation/eq_force.py validation-output/eq-force \
        [--driven validation-output/dt-force] [--dt 0.1]

Reads the replicas of the equilibrium partner of the reference state
(elastic, undriven, T = 1; eq_force.toml) and prints its force on the
intruders in T/R: (F_B - F_A)/2 along A -> B and F_B,x, each the mean of
the replica means with the error sqrt(sum sigma_r^2) / R of their block
errors, scaled by sqrt(chi^2 / dof) of the replicas where that exceeds 1.
With ``--driven`` (the store of dt_force.toml and dt_force_long.toml) it
also prints the driven force at bath step ``--dt``, the driven force minus
(T_s / T_MF) times the equilibrium one (a hard-disk fluid's structural
force scales with T at fixed density), and the theory's ``leading`` and
``nonequilibrium`` readings at the driven state (both leave the structural
force out), with the differences in standard deviations.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from drivengas.reproduce.analysis import combine_replicas, theory_force
from drivengas.sweep import Sweep, load_sweep, merge_sweep

sys.path.insert(0, str(Path(__file__).resolve().parent))  # the sibling script, run as a file
from dt_force import DEFAULT_SWEEPS, point_rows  # noqa: E402

HERE = Path(__file__).parent
FORCES = ("force_antisymmetric", "force_x", "temperature")


def combined(sweep: Sweep, out: Path) -> dict[str, float]:
    """The single state point of ``sweep``: mean, scaled error and chi^2/dof of FORCES."""
    point = merge_sweep(sweep, out, write=False)
    row: dict[str, float] = {"replicas": int(point["n_replicas"])}
    for name in FORCES:
        mean, err, chi2, n = combine_replicas(
            point[f"{name}_replica"].values, point[f"{name}_replica_err"].values
        )
        chi2_dof = float(chi2) / (int(n) - 1) if n >= 2 else math.nan
        scale = max(1.0, math.sqrt(chi2_dof)) if n >= 2 else 1.0
        row[name], row[f"{name}_err"] = float(mean), float(err) * scale
        row[f"{name}_chi2_dof"] = chi2_dof
    row["intervals"] = float(point["intervals"].sum())
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path, help="the equilibrium sweep's --out directory")
    parser.add_argument("--sweep", type=Path, default=HERE / "eq_force.toml", help="sweep file")
    parser.add_argument("--driven", type=Path, help="the dt-force sweeps' --out directory")
    parser.add_argument("--dt", type=float, default=0.1, help="bath step of the driven force")
    args = parser.parse_args()
    eq = combined(load_sweep(args.sweep), args.out)
    print(json.dumps({"equilibrium": eq}), flush=True)
    print(
        f"equilibrium partner ({eq['replicas']} replicas, {eq['intervals']:.0f} intervals):"
        f" (F_B - F_A)/2 = {eq['force_antisymmetric']:+.4f} +- {eq['force_antisymmetric_err']:.4f}"
        f" T/R (chi^2/dof {eq['force_antisymmetric_chi2_dof']:.2f}),"
        f" F_B,x = {eq['force_x']:+.4f} +- {eq['force_x_err']:.4f} T/R,"
        f" T = {eq['temperature']:.4f}"
    )
    if args.driven is None:
        return
    sweeps = [load_sweep(path) for path in DEFAULT_SWEEPS if path.exists()]
    rows = {row["dt"]: (row, sweep) for row, sweep in point_rows(sweeps, args.driven)}
    driven, sweep = rows[args.dt]
    (config,) = [p.config for p in sweep.points if math.isclose(p.config.dt, args.dt)]
    t_s = driven["temperature"]
    net = driven["force_antisymmetric"] - t_s * eq["force_antisymmetric"]
    net_err = math.hypot(driven["force_antisymmetric_err"], t_s * eq["force_antisymmetric_err"])
    print(
        f"driven, dt = {args.dt:g} ({driven['replicas']} replicas):"
        f" (F_B - F_A)/2 = {driven['force_antisymmetric']:+.4f}"
        f" +- {driven['force_antisymmetric_err']:.4f} T_MF/R, T_s/T_MF = {t_s:.4f}"
    )
    print(f"driven minus (T_s/T_MF) x equilibrium: {net:+.4f} +- {net_err:.4f} T_MF/R")
    for structure in ("leading", "nonequilibrium"):
        theory = theory_force(config, structure)
        print(
            f"  theory, {structure}: {theory:+.4f} T_MF/R;"
            f" simulation - theory = {net - theory:+.4f} ({(net - theory) / net_err:+.1f} sigma);"
            f" driven alone - theory = {(driven['force_antisymmetric'] - theory):+.4f}"
            f" ({(driven['force_antisymmetric'] - theory) / driven['force_antisymmetric_err']:+.1f}"
            " sigma)"
        )


if __name__ == "__main__":
    main()
