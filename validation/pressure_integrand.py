"""Does the theory's force recipe, fed the simulation's own S(k), give the simulated force?

    python validation/pressure_integrand.py RESULT.nc|DIR [...] [--dt DT] [--k-cut 0.3]
        [--at-ts] [--collisional-noise] [--flow-term] [--plot FILE.png]

Reads simulation results at one driven state point with two intruders (each
``result.nc`` given, or every ``result.nc`` under a directory given, e.g. a
sweep store's point directory or ``validation/dt_convergence.py``'s
output; the runs must share N, the box, phi_gas and alpha, and may differ
in seed and bath step, which the S(k) and the force do not resolve at the
default step and below: README, the dt-force table; ``--dt`` keeps the runs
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
from collections.abc import Callable
from pathlib import Path

import numpy as np
import xarray as xr

from drivengas.analysis.structure import box_wave_vectors
from drivengas.config import Config, config_of_result
from drivengas.reproduce.analysis import (
    MEASURED_K_CUT,
    combine_replicas,
    combine_runs,
    gas_phi,
    measured_structure_force,
)
from drivengas.theory import hydro

BANDS = (0.03, 0.06, 0.12, 0.25, 0.5, 1.0)  # edges of the k bands of the table [1/R]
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


FIELDS = {"nn": (0, 0), "nT": (0, 1), "TT": (1, 1), "ll": (2, 2), "tt": (3, 3)}
"""Measured S_ab and their element of the theory's S(k) matrix (fields n, T, v_l, v_t)."""


def flow_term(
    k_vectors: np.ndarray,
    longitudinal: Callable[[np.ndarray], np.ndarray],
    transverse: Callable[[np.ndarray], np.ndarray],
    lx: float,
    ly: float,
    q_max: float = 1.0,
) -> np.ndarray:
    """What the flow adds to the measured S_TT at second order: S_ww(k) [T_MF^2 R^2].

    The simulation's delta T(k) (:mod:`drivengas.analysis.structure`) is the
    kinetic energy density about the whole gas's mean velocity, divided by
    n, so besides the temperature it holds w(r) = m |u(r)|^2 / 2 of the
    flow u.  For a Gaussian flow with the box's modes q (0 < |q| < q_max),
    spectra S_u(q) = S_l(q) qhat qhat + S_t(q) (1 - qhat qhat) (the excess
    of S_par, S_perp over the thermal T / rho), Wick's theorem gives

        S_ww(k) = <|w(k)|^2> / V = (m^2 / 2 V) sum_q tr[S_u(q) S_u(k - q)],

    a 1/k^2-like rise at small k that the linear theory's S_TT does not
    have.  (The cross term of flow and thermal velocities is white, the
    T_s^2 / n that the theory at T_s has at large k.)  m = 1.
    ``k_vectors``: (n, 2) box modes [1/R]; off the box's lattice, k - q
    would come arbitrarily close to 0 and S_u(k - q) diverge.
    """
    i, j = box_wave_vectors(lx, ly, q_max)  # one of each +-q: add the other
    qx = np.concatenate([i, -i]) * 2 * math.pi / lx
    qy = np.concatenate([j, -j]) * 2 * math.pi / ly

    def tensor(px: np.ndarray, py: np.ndarray) -> np.ndarray:
        p = np.hypot(px, py)
        out = np.zeros(p.shape + (2, 2))
        ok = (p > 0) & (p < q_max)
        ux, uy = px[ok] / p[ok], py[ok] / p[ok]
        s_l, s_t = longitudinal(p[ok]), transverse(p[ok])
        proj = np.stack([np.stack([ux * ux, ux * uy], -1), np.stack([uy * ux, uy * uy], -1)], -2)
        out[ok] = s_l[:, None, None] * proj + s_t[:, None, None] * (np.eye(2) - proj)
        return out

    s_q = tensor(qx, qy)
    keep = np.abs(s_q).sum(axis=(1, 2)) > 0
    qx, qy, s_q = qx[keep], qy[keep], s_q[keep]
    k_vectors = np.atleast_2d(k_vectors)
    out = np.empty(len(k_vectors))
    for n, (kx, ky) in enumerate(k_vectors):
        out[n] = 0.5 * np.einsum("nab,nba->", s_q, tensor(kx - qx, ky - qy)) / (lx * ly)
    return out


def theory_flow_term(k: np.ndarray, coeffs: hydro.HydroCoefficients, lx: float, ly: float):
    """:func:`flow_term` with the theory's S_par, S_perp minus T / rho.

    For each |k| of ``k`` (the results' shells), the box mode of the nearest
    magnitude.
    """
    thermal = coeffs.temperature / coeffs.rho
    i, j = box_wave_vectors(lx, ly, 1.05 * float(np.max(k)))
    kx, ky = 2 * math.pi * i / lx, 2 * math.pi * j / ly
    nearest = np.abs(np.hypot(kx, ky)[None, :] - np.asarray(k)[:, None]).argmin(axis=1)

    def part(index: int) -> Callable[[np.ndarray], np.ndarray]:
        return lambda q: hydro.structure_factors(q, coeffs).real[:, index, index] - thermal

    return flow_term(np.stack([kx[nearest], ky[nearest]], -1), part(2), part(3), lx, ly)


def field_ratios(
    runs: list[xr.Dataset],
    config: Config,
    temperature: float = 1.0,
    collisional_noise: bool = False,
    flow: bool = False,
) -> dict[str, list[dict[str, float]]]:
    """Each measured S_ab over the theory's, by k band (:data:`BANDS`), :func:`ratio_fit`.

    The theory is the full linear one (:func:`drivengas.theory.hydro.structure_factors`,
    the Lyapunov solution with Enskog's coefficients) at the gas's phi_gas
    and alpha, at ``temperature`` [T_MF, the units of the results] (the
    paper's T_MF by default; the runs' T_s / T_MF puts the theory at the
    gas's own temperature, with the noise that makes it steady), with the
    paper's noise or with :func:`drivengas.theory.hydro.collisional_loss_noise`
    added (``collisional_noise``).  Which fields
    depart from it tells where the force's integrand G does: the velocity
    fields test the viscosities and the momentum noise, S_TT the
    temperature equation.  With ``flow``, the theory's S_TT gets
    :func:`theory_flow_term`, what the estimator picks up from the flow.
    """
    coeffs = hydro.HydroCoefficients.from_state(
        gas_phi(config), config.alpha, temperature, collisional_noise=collisional_noise
    )
    k = runs[0]["k"].values
    theory = hydro.structure_factors(k, coeffs).real
    if flow:
        theory[:, 1, 1] += theory_flow_term(k, coeffs, *config.box)
    out: dict[str, list[dict[str, float]]] = {}
    for name, (a, b) in FIELDS.items():
        if f"S_{name}" not in runs[0]:
            continue
        mean, err = combine_runs(runs, f"S_{name}")
        out[name] = band_fits(k, mean, err, theory[:, a, b])
    return out


def band_fits(
    k: np.ndarray, measured: np.ndarray, error: np.ndarray, theory: np.ndarray
) -> list[dict[str, float]]:
    """:func:`ratio_fit` in each k band of :data:`BANDS` that holds a shell."""
    rows = []
    for lo, hi in zip(BANDS[:-1], BANDS[1:], strict=True):
        band = (k >= lo) & (k < hi)
        if band.any():
            fit = ratio_fit(measured[band], error[band], theory[band])
            rows.append({"k_lo": lo, "k_hi": hi, "bins": int(band.sum()), **fit})
    return rows


def steady_temperature(runs: list[xr.Dataset]) -> list[float]:
    """[T_s / T_MF, its error] over the runs (the attributes, not the time series)."""
    t_mf = np.array([float(run.attrs["t_mf"]) for run in runs])
    values = np.array([float(run.attrs["temperature"]) for run in runs]) / t_mf
    errors = np.array([float(run.attrs["temperature_err"]) for run in runs]) / t_mf
    mean, err, _, _ = combine_replicas(values, errors)
    return [float(mean), float(err)]


def ratio_fit(measured: np.ndarray, error: np.ndarray, theory: np.ndarray) -> dict[str, float]:
    """Least squares of measured = r theory: r, its error (scaled by sqrt(chi^2/dof) > 1), chi^2."""
    w = 1.0 / error**2
    norm = float(np.sum(w * theory**2))
    r = float(np.sum(w * measured * theory)) / norm
    chi2 = float(np.sum(w * (measured - r * theory) ** 2))
    dof = measured.size - 1
    scale = max(1.0, math.sqrt(chi2 / dof)) if dof > 0 else 1.0
    return {"r": r, "r_err": scale / math.sqrt(norm), "chi2": chi2, "dof": dof}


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
