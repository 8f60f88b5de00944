"""Does the theory's force recipe, fed the simulation's own S(k), give the simulated force?

    python validation/pressure_integrand.py RESULT.nc|DIR [...] [--dt DT] [--k-cut 0.3]
        [--at-ts] [--collisional-noise] [--flow-term] [--plot FILE.png]

Reads simulation results at one driven state point with two intruders (each
``result.nc`` given, or every ``result.nc`` under a directory given, e.g. a
sweep store's point directory or ``validation/dt_convergence.py``'s
output; the runs must share N, the box, phi_gas and alpha, and may differ
in seed and bath step, which the S(k) and the force do not resolve at the
default step and below: ``docs/validation/bath-step.md``; ``--dt`` keeps the runs
at one bath step, e.g. one point of a dt-force store) and
compares the pressure integrand of the force recipe (``Eq:PressureExp3``)

    G(k) = g'(n) S_nT(k) + (1/2) T g''(n) S_nn(k) - G_inf          [T_MF],

built from the measured S_nn and S_nT (replicas combined; their errors
taken as independent), with the theory's (the ``nonequilibrium`` reading:
full hydrodynamic S(k) at T_MF minus its k -> infinity limit G_inf; g', g''
and G_inf from Enskog theory at the gas's phi_gas in both).  Prints the
ratio G_measured / G_theory in bands of k and its weighted mean r over
k <= K_CUT (least squares of G_measured = r G_theory, error scaled by
sqrt(chi^2/dof) where that exceeds 1), then the force on B along A -> B
[T_MF/R] by the theory's recipe
(:func:`drivengas.reproduce.analysis.measured_structure_force`, which
``drivengas reproduce`` reports too):

* with the theory's G (``nonequilibrium``), F_th, and with the theory's G
  through the interpolant below (a check of the quadrature);
* with the measured G for k <= K_CUT, interpolated linearly in ln k
  between the box's shells (whose first is the smallest mode, so nothing is
  extrapolated), and the theory's above; the error propagates the bins'
  errors through the linear functional;

next to the measured (F_B - F_A)/2 of the same runs, replicas combined.
Above k ~ 0.4 / R the measured S_nn rises to the fluid's local structure
(the first peak of S(k) at k ~ pi / R), which the hydrodynamic G leaves out;
K_CUT = 0.3 / R (k l_mf < 1) keeps to the range the theory describes.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np
import xarray as xr

from drivengas.config import Config, config_of_result
from drivengas.reproduce.analysis import (
    MEASURED_K_CUT,
    combine_replicas,
    combine_runs,
    gas_phi,
    measured_structure_force,
)

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the repository: tests/
from tests.validation_analysis import band_fits, field_ratios, ratio_fit  # noqa: E402

STATE_KEYS = ("phi_gas", "alpha", "n_particles", "box_area")


def result_files(paths: list[Path]) -> list[Path]:
    """Every result.nc named or under a named directory, sorted."""
    files: list[Path] = []
    for path in paths:
        files.extend(sorted(path.rglob("result.nc")) if path.is_dir() else [path])
    if not files:
        raise SystemExit("no result.nc found")
    return files


def load_runs(files: list[Path], dt: float | None = None) -> tuple[list[xr.Dataset], Config]:
    """The results (at bath step ``dt`` only, if given) and the first one's config.

    All must share the state point and its k grid.
    """
    runs = [xr.open_dataset(f) for f in files]
    if dt is not None:
        kept = [(f, run) for f, run in zip(files, runs, strict=True)
                if config_of_result(run.attrs).dt == dt]  # fmt: skip
        if not kept:
            raise SystemExit(f"no result.nc at bath step dt = {dt:g}")
        files, runs = [f for f, _ in kept], [run for _, run in kept]
    first = runs[0]
    for f, run in zip(files, runs, strict=True):
        for key in STATE_KEYS:
            if not math.isclose(float(run.attrs[key]), float(first.attrs[key]), rel_tol=1e-9):
                raise SystemExit(f"{f}: {key} = {run.attrs[key]} differs from {files[0]}")
        if "S_nn" not in run or not np.array_equal(run["k"].values, first["k"].values):
            raise SystemExit(f"{f}: no structure factors on the k grid of {files[0]}")
    config = config_of_result(first.attrs)
    if len(config.intruders) != 2 or config.noise == 0.0:
        raise SystemExit("needs a driven run with two intruders")
    return runs, config


def steady_temperature(runs: list[xr.Dataset]) -> list[float]:
    """[T_s / T_MF, its error] over the runs (the attributes, not the time series)."""
    t_mf = np.array([float(run.attrs["t_mf"]) for run in runs])
    values = np.array([float(run.attrs["temperature"]) for run in runs]) / t_mf
    errors = np.array([float(run.attrs["temperature_err"]) for run in runs]) / t_mf
    mean, err, _, _ = combine_replicas(values, errors)
    return [float(mean), float(err)]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("paths", type=Path, nargs="+", help="result.nc files or directories")
    parser.add_argument(
        "--k-cut", type=float, default=MEASURED_K_CUT, help="[1/R] measured G up to here"
    )
    parser.add_argument("--dt", type=float, help="only runs at this bath step [t_mf]")
    parser.add_argument(
        "--at-ts",
        action="store_true",
        help="compare each S_ab with the theory at the runs' T_s instead of T_MF",
    )
    parser.add_argument(
        "--collisional-noise",
        action="store_true",
        help="that theory with the shot noise of the collisional losses in C22",
    )
    parser.add_argument(
        "--flow-term",
        action="store_true",
        help="add to the theory's S_TT what the estimator picks up from the flow (flow_term)",
    )
    parser.add_argument("--plot", type=Path, help="save G k^2 against k (PNG, PDF, ...)")
    args = parser.parse_args()
    runs, config = load_runs(result_files(args.paths), args.dt)
    recipe = measured_structure_force(runs, args.k_cut, config)
    k = recipe["k"]
    g = {"measured": recipe["measured"], "measured_err": recipe["measured_err"]}
    g["theory"] = recipe["theory_g"]

    rows = band_fits(k, g["measured"], g["measured_err"], g["theory"])
    cut = k <= args.k_cut
    fit = ratio_fit(g["measured"][cut], g["measured_err"][cut], g["theory"][cut])
    f_th, f_interp, f_above = (
        recipe["theory"],
        recipe["theory_interpolated"],
        recipe["theory_above_cut"],
    )
    f_g, f_g_err = recipe["force"], recipe["force_err"]
    f_meas, f_meas_err = (float(v) for v in combine_runs(runs, "force_antisymmetric"))
    t_s = steady_temperature(runs)
    t_theory = t_s[0] if args.at_ts else 1.0
    report = {
        "runs": len(runs),
        "bath_steps": sorted({float(config_of_result(run.attrs).dt) for run in runs}),
        "intervals": int(sum(int(run.attrs["intervals"]) for run in runs)),
        "phi_gas": gas_phi(config),
        "k_cut": args.k_cut,
        "ratio": fit,
        "bands": rows,
        "force_theory": f_th,
        "force_theory_interpolated": f_interp,
        "force_theory_above_cut": f_above,
        "force_measured_g": f_g,
        "force_measured_g_err": f_g_err,
        "force_simulated": f_meas,
        "force_simulated_err": f_meas_err,
        "temperature_over_t_mf": t_s,
        "fields_theory": {
            "temperature": t_theory,
            "collisional_noise": args.collisional_noise,
            "flow_term": args.flow_term,
        },
        "fields": field_ratios(runs, config, t_theory, args.collisional_noise, args.flow_term),
    }
    print(json.dumps(report), flush=True)

    print(f"\n{len(runs)} runs, {report['intervals']} intervals; phi_gas = {report['phi_gas']:.4f}")
    print("\n| k [1/R] | bins | G measured / G theory | chi^2/dof |")
    print("|---|---|---|---|")
    for row in rows:
        chi = row["chi2"] / row["dof"] if row["dof"] else math.nan
        print(f"| {row['k_lo']:g}-{row['k_hi']:g} | {row['bins']} | "
              f"{row['r']:.3f} +- {row['r_err']:.3f} | {chi:.2f} |")  # fmt: skip
    print(
        f"\nr (k <= {args.k_cut:g} / R) = {fit['r']:.3f} +- {fit['r_err']:.3f}"
        f" (chi^2 = {fit['chi2']:.1f} for {fit['dof']} dof)"
    )
    t_s, t_s_err = report["temperature_over_t_mf"]
    noise = "with the collisional-loss noise" if args.collisional_noise else "paper's noise"
    if args.flow_term:
        noise += "; S_TT with the flow's second-order term"
    print(
        f"\neach S_ab measured / theory (Lyapunov, T = {t_theory:.4f} T_MF, {noise}; "
        f"T_s / T_MF = {t_s:.4f} +- {t_s_err:.4f}):"
    )
    fields = report["fields"]
    print("| k [1/R] | " + " | ".join(f"S_{name}" for name in fields) + " |")
    print("|---" * (len(fields) + 1) + "|")
    for b, row in enumerate(rows):
        cells = [f"{fields[name][b]['r']:.3f} +- {fields[name][b]['r_err']:.3f}" for name in fields]
        print(f"| {row['k_lo']:g}-{row['k_hi']:g} | " + " | ".join(cells) + " |")
    print("\nforce on B, (F_B - F_A)/2 [T_MF/R]:")
    print(f"  theory (nonequilibrium)          {f_th:+.4f}")
    print(f"    through the interpolant        {f_interp:+.4f} (from k > k_cut: {f_above:+.4f})")
    print(f"  measured G to k_cut, theory above {f_g:+.4f} +- {f_g_err:.4f}")
    print(f"  simulated                          {f_meas:+.4f} +- {f_meas_err:.4f}")
    if args.plot:
        from drivengas.reproduce.report import figure_pressure_integrand

        note = (
            f"{len(runs)} runs, {report['intervals']} intervals, phi_gas = {report['phi_gas']:.4f}"
        )
        figure_pressure_integrand(recipe, (f_meas, f_meas_err), note).savefig(args.plot, dpi=150)
        print(f"wrote {args.plot}")


if __name__ == "__main__":
    main()
