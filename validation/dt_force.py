"""Does the steady state, and the intruder force, change when the bath step dt is halved?

    drivengas sweep validation/dt_force.toml --out validation-output/dt-force
    drivengas sweep validation/dt_force_long.toml --out validation-output/dt-force   # optional
    python validation/dt_force.py validation-output/dt-force [--sweep FILE ...]

Reads the replicas of the sweeps (the reference state at each dt of their
grids; by default both files beside this script, which share a store and
their common replicas; for each dt the sweep with the most finished
replicas counts) and prints one JSON line per dt, then a Markdown table:
T_s / T_MF, a2, Z and the forces in T_MF/R ((F_B - F_A)/2 along A -> B, and
F_B,x alone, which the drifting gas's drag makes noisier), each as the mean
of the replica means with the error sqrt(sum sigma_r^2) / R of the
replicas' own block errors, scaled by sqrt(chi^2 / dof) of the replicas
about their mean where that exceeds 1 (chi^2 / dof is near 1 if the block
errors are right; the force's is printed).  Then each dt against the next
smaller one: the difference of each quantity and its number of standard
deviations, and for the structure factors S_nn, S_nT, S_TT, S_ll, S_tt at
k R <= K_MAX (the hydrodynamic range that the theory uses) the chi^2 of
the difference over all those k bins, its p-value, and the largest
relative difference.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np
import xarray as xr

from drivengas import io
from drivengas.md.runner import RESULT_NAME
from drivengas.reproduce.analysis import combine_replicas
from drivengas.sweep import Sweep, load_sweep, merge_sweep, replica_dir

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the repository: tests/
from tests.validation_analysis import linear_in_dt, mean_spectrum, spectrum_difference  # noqa: E402

OBSERVABLES = ("temperature", "a2", "z", "force_antisymmetric", "force_x")
STRUCTURE_FACTORS = ("S_nn", "S_nT", "S_TT", "S_ll", "S_tt")
K_MAX = 0.3  # 1/R: the hydrodynamic range (k l_mf < 1 at the reference state)
HERE = Path(__file__).parent
DEFAULT_SWEEPS = (HERE / "dt_force.toml", HERE / "dt_force_long.toml")


def point_spectra(
    sweep: Sweep, out: Path, dt: float, k_max: float = K_MAX
) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Replica-mean S(k) at k R <= k_max of the state point at bath step ``dt``."""
    (point,) = [p for p in sweep.points if math.isclose(p.config.dt, dt)]
    paths = [replica_dir(out, point, r) / RESULT_NAME for r in range(sweep.replicas)]
    values: dict[str, list[np.ndarray]] = {name: [] for name in STRUCTURE_FACTORS}
    errors: dict[str, list[np.ndarray]] = {name: [] for name in STRUCTURE_FACTORS}
    for path in paths:
        if not path.exists():
            continue
        with xr.open_dataset(path, engine=io.ENGINE) as ds:
            low = ds.sel(k=ds.k[ds.k <= k_max])
            for name in STRUCTURE_FACTORS:
                values[name].append(low[name].values)
                errors[name].append(low[f"{name}_err"].values)
    return {
        name: mean_spectrum(np.array(values[name]), np.array(errors[name]))
        for name in STRUCTURE_FACTORS
    }


def point_rows(sweeps: list[Sweep], out: Path) -> list[tuple[dict[str, float], Sweep]]:
    """One row per dt (the sweep with the most finished replicas there) and that sweep."""
    best: dict[float, tuple[dict[str, float], Sweep]] = {}
    for sweep in sweeps:
        merged = merge_sweep(sweep, out, write=False)
        for dt in merged["dt"].values:
            point = merged.sel(dt=dt)
            n_finished = int(point["n_replicas"])
            if n_finished == 0 or (
                float(dt) in best and best[float(dt)][0]["replicas"] >= n_finished
            ):
                continue
            row: dict[str, float] = {"dt": float(dt), "replicas": n_finished}
            for name in OBSERVABLES:
                mean, err, chi2, n = combine_replicas(
                    point[f"{name}_replica"].values, point[f"{name}_replica_err"].values
                )
                chi2_dof = float(chi2) / (int(n) - 1) if n >= 2 else math.nan
                row[name], row[f"{name}_chi2_dof"] = float(mean), chi2_dof
                # scaled up where the replicas scatter more than their errors say
                # (the PDG's scale factor): the block error of a single run can be
                # short (Z's was, before its ratio error; replicas 0-14 keep it)
                row[f"{name}_err"] = float(err) * max(1.0, math.sqrt(chi2_dof) if n >= 2 else 1.0)
            row["intervals"] = float(point["intervals"].sum())
            best[float(dt)] = (row, sweep)
    return [best[dt] for dt in sorted(best)]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path, help="the sweeps' --out directory")
    parser.add_argument(
        "--sweep",
        type=Path,
        action="append",
        help="sweep file (repeatable; default: dt_force.toml and dt_force_long.toml)",
    )
    args = parser.parse_args()
    sweeps = [load_sweep(path) for path in (args.sweep or DEFAULT_SWEEPS) if path.exists()]
    ordered = point_rows(sweeps, args.out)
    rows = [row for row, _ in ordered]
    for row in rows:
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
    spectra = [point_spectra(sweep, args.out, row["dt"]) for row, sweep in ordered]
    print(f"\nEach dt against the next smaller one (S(k) at k R <= {K_MAX}):")
    for (small, large), (s_small, s_large) in zip(
        zip(rows, rows[1:], strict=False), zip(spectra, spectra[1:], strict=False), strict=True
    ):
        for name in ("force_antisymmetric", "force_x", "temperature", "a2", "z"):
            diff = large[name] - small[name]
            err = math.hypot(large[f"{name}_err"], small[f"{name}_err"])
            print(
                f"{name}: dt {large['dt']:g} - dt {small['dt']:g} = {diff:+.5f} +- {err:.5f}"
                f" ({diff / err:+.1f} sigma)"
            )
        for name in STRUCTURE_FACTORS:
            d = spectrum_difference(s_small[name], s_large[name])
            print(
                f"{name}(k): dt {large['dt']:g} vs dt {small['dt']:g}: chi^2 = {d['chi2']:.1f}"
                f" for {d['dof']} bins (p = {d['p']:.2f}),"
                f" largest relative difference {d['max_relative']:.3f}"
            )
    if len(rows) >= 3:
        print("\nLinear in dt over all points (bias = slope x dt):")
        dts = np.array([r["dt"] for r in rows])
        for name in ("force_antisymmetric", "force_x", "temperature", "a2", "z"):
            fit = linear_in_dt(
                dts, np.array([r[name] for r in rows]), np.array([r[f"{name}_err"] for r in rows])
            )
            print(
                f"{name}: slope {fit['slope']:+.5f} +- {fit['slope_err']:.5f} per t_mf"
                f" ({fit['slope'] / fit['slope_err']:+.1f} sigma), dt -> 0: {fit['v0']:+.5f};"
                f" constant: chi^2 = {fit['chi2_constant']:.1f} for {dts.size - 1} dof"
                f" (p = {fit['p_constant']:.3f})"
            )


if __name__ == "__main__":
    main()
