"""The analysis of the validation scripts, apart from their runs and their printing.

The scripts under ``validation/`` (which regenerate the tables of
``docs/validation/``) import these functions from here, and
``tests/test_validation_scripts.py`` tests them here, so that the test suite
imports nothing from ``validation/``.  Each section names the script that
uses it.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import xarray as xr
from scipy import stats

from drivengas.analysis.structure import box_wave_vectors
from drivengas.config import Config
from drivengas.reproduce.analysis import combine_runs, gas_phi
from drivengas.theory import hydro

# validation/dt_force.py: replicas combined, spectra compared, a bias linear in dt


def mean_spectrum(spectra: np.ndarray, errors: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean over replicas (axis 0) of S(k) and its error sqrt(sum sigma_r^2) / R."""
    n = spectra.shape[0]
    return spectra.mean(axis=0), np.sqrt((errors**2).sum(axis=0)) / n


def spectrum_difference(
    a: tuple[np.ndarray, np.ndarray], b: tuple[np.ndarray, np.ndarray]
) -> dict[str, float]:
    """chi^2 of S_b - S_a over the k bins, (mean, error) pairs as from :func:`mean_spectrum`.

    The bins are taken as independent (distinct wave vectors of a
    translation-invariant gas are uncorrelated at second order).  Returns
    chi2, dof, p (the chance of a chi^2 at least this large when the two
    agree) and the largest |S_b - S_a| / S_a.
    """
    (mean_a, err_a), (mean_b, err_b) = a, b
    chi2 = float((((mean_b - mean_a) / np.hypot(err_a, err_b)) ** 2).sum())
    dof = int(mean_a.size)
    return {
        "chi2": chi2,
        "dof": dof,
        "p": float(stats.chi2.sf(chi2, dof)),
        "max_relative": float(np.max(np.abs(mean_b - mean_a) / np.abs(mean_a))),
    }


def linear_in_dt(dt: np.ndarray, values: np.ndarray, errors: np.ndarray) -> dict[str, float]:
    """Weighted least-squares fit values = v0 + slope x dt, and the constant model's chi^2.

    The kicks are a first-order splitting of the white noise, so a bath-step
    bias grows in proportion to dt: ``slope`` (per mean free time) is that
    bias per unit dt, ``slope_err`` its standard error.  ``chi2_constant``,
    ``p_constant``: the values' scatter about their weighted mean (no dt
    dependence at all), with len(dt) - 1 degrees of freedom.
    """
    w = 1.0 / errors**2
    design = np.vstack([np.ones_like(dt), dt]).T
    cov = np.linalg.inv(design.T @ (w[:, None] * design))
    v0, slope = cov @ (design.T @ (w * values))
    mean = (w * values).sum() / w.sum()
    chi2 = float((w * (values - mean) ** 2).sum())
    return {
        "v0": float(v0),
        "slope": float(slope),
        "slope_err": float(math.sqrt(cov[1, 1])),
        "chi2_constant": chi2,
        "p_constant": float(stats.chi2.sf(chi2, dt.size - 1)),
    }


# validation/force_fluctuations.py: the force's spread by interval length


def spread_by_interval(force: np.ndarray, joins: list[int], interval: float) -> list[dict]:
    """sd of F_B,x and of its common and antisymmetric parts for intervals joined m at a time.

    ``force`` is (interval, intruder, component) in the lab frame with A at
    the left of B on the x axis.
    """
    rows = []
    for m in joins:
        usable = force.shape[0] // m * m
        joined = force[:usable].reshape(usable // m, m, *force.shape[1:]).mean(axis=1)
        a, b = joined[:, 0, 0], joined[:, 1, 0]
        rows.append(
            {
                "tau": m * interval,
                "intervals": int(joined.shape[0]),
                "sd_force_x": float(np.std(b, ddof=1)),
                "sd_common": float(np.std(0.5 * (a + b), ddof=1)),
                "sd_antisymmetric": float(np.std(0.5 * (b - a), ddof=1)),
                "correlation_ab": float(np.corrcoef(a, b)[0, 1]),
            }
        )
    return rows


def tau_of_sd(rows: list[dict], target: float) -> float:
    """tau at which sd_force_x = target, interpolated in log-log; NaN outside the rows."""
    tau = np.log([r["tau"] for r in rows])
    sd = np.log([r["sd_force_x"] for r in rows])
    order = np.argsort(sd)
    if not sd.min() <= np.log(target) <= sd.max():
        return float("nan")
    return float(np.exp(np.interp(np.log(target), sd[order], tau[order])))


# validation/local_frame.py: velocities about each cell's own flow


def local_frame_velocities(
    positions: np.ndarray, velocities: np.ndarray, box: float, cell: float
) -> np.ndarray:
    """Each velocity about its cell's mean, times sqrt(N_c / (N_c - 1)) (0 if alone).

    Cells of side ~``cell`` tile the square box of side ``box`` [R]; the
    factor makes the cell's mean m |c|^2 / 2 an unbiased estimate of its T.
    """
    per_side = max(1, round(box / cell))
    index = np.floor(np.mod(positions, box) / (box / per_side)).astype(int)
    index = np.minimum(index, per_side - 1)
    cells = index[:, 0] * per_side + index[:, 1]
    count = np.bincount(cells, minlength=per_side**2)
    mean = (
        np.stack(
            [np.bincount(cells, weights=velocities[:, a], minlength=per_side**2) for a in (0, 1)],
            -1,
        )
        / np.maximum(count, 1)[:, None]
    )
    n_c = count[cells]
    scale = np.where(n_c > 1, np.sqrt(n_c / np.maximum(n_c - 1, 1)), 0.0)
    return (velocities - mean[cells]) * scale[:, None]


# validation/pressure_integrand.py (and local_frame.py): measured S(k) against the theory

BANDS = (0.03, 0.06, 0.12, 0.25, 0.5, 1.0)  # edges of the k bands of the table [1/R]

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


def ratio_fit(measured: np.ndarray, error: np.ndarray, theory: np.ndarray) -> dict[str, float]:
    """Least squares of measured = r theory: r, its error (scaled by sqrt(chi^2/dof) > 1), chi^2."""
    w = 1.0 / error**2
    norm = float(np.sum(w * theory**2))
    r = float(np.sum(w * measured * theory)) / norm
    chi2 = float(np.sum(w * (measured - r * theory) ** 2))
    dof = measured.size - 1
    scale = max(1.0, math.sqrt(chi2 / dof)) if dof > 0 else 1.0
    return {"r": r, "r_err": scale / math.sqrt(norm), "chi2": chi2, "dof": dof}


# validation/temperature_balance.py: the steady temperature split into its two ratios


def balance_row(summary: dict) -> dict[str, float]:
    """r_omega, r_T with errors, (r_omega r_T)^{-2/3} / (T_s / T_MF), from a run's summary.

    Also (Z - 1) / (Z_E - 1), the virial pressure against Enskog's at
    phi_gas, and r_omega sqrt(r_T), what that ratio is for pairs that
    collide at the rate measured with the approach speeds of T_coll (the
    virial per collision goes as |v_n|).
    """
    t_s, t_s_err = summary["temperature"], summary["temperature_err"]
    r_omega = summary["collision_frequency"] / summary["collision_frequency_enskog"]
    r_omega_err = summary["collision_frequency_err"] / summary["collision_frequency_enskog"]
    t_coll, t_coll_err = summary["collision_temperature"], summary["collision_temperature_err"]
    r_t = t_coll / t_s
    r_t_err = r_t * math.hypot(t_coll_err / t_coll, t_s_err / t_s)
    return {
        "temperature": t_s,
        "temperature_err": t_s_err,
        "r_omega": r_omega,
        "r_omega_err": r_omega_err,
        "r_t": r_t,
        "r_t_err": r_t_err,
        "balance": (r_omega * r_t) ** (-2.0 / 3.0) / t_s,
        "z_ratio": (summary["z"] - 1.0) / (summary["z_enskog"] - 1.0),
        "z_ratio_err": summary["z_err"] / (summary["z_enskog"] - 1.0),
        "z_ratio_at_t_coll": r_omega * math.sqrt(r_t),
    }


def flow_energy(phi: float, alpha: float, box: float, k_max: float = 1.0) -> float:
    """The linear theory's m <u^2> / 2 of the flow, box modes 0 < |k| < k_max [T_MF].

    (1 / 2 L^2) sum_k [S_ll(k) + S_tt(k) - 2 T / rho] over the modes
    k = 2 pi (i, j) / L of a square box of side ``box`` [R], with the paper's
    theory (:func:`drivengas.theory.hydro.structure_factors`) at T_MF; the
    subtracted T / rho per component is the thermal part, which the
    colliding pairs do see.  Diverges as ln(k_max L): compare differences.
    """
    coeffs = hydro.HydroCoefficients.from_state(phi, alpha)
    i, j = box_wave_vectors(box, box, k_max)  # one of each +-k: the sum counts both
    k = 2 * math.pi * np.hypot(i, j) / box
    s = hydro.structure_factors(k[k < k_max], coeffs).real
    thermal = coeffs.temperature / coeffs.rho
    return float(2 * np.sum(s[:, 2, 2] + s[:, 3, 3] - 2 * thermal) / (2 * box**2))


def figure(rows: list[dict], alpha: float = 0.8):
    """T_s, T_coll [T_MF] and omega / omega_E against L, and T_s - T_coll with the flow energy.

    One line per phi, the runs at restitution coefficient ``alpha``.  The
    right panel draws the theory's :func:`flow_energy` shifted by the
    weighted mean of (measured - theory): its ln L slope is the prediction,
    its offset depends on the cut.
    """
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10.0, 3.8), layout="constrained")
    left, right = fig.subplots(1, 2)
    for n, phi in enumerate(sorted({r["phi"] for r in rows})):
        at = sorted((r for r in rows if r["phi"] == phi), key=lambda r: r["box"])
        box = np.array([r["box"] for r in at])
        t_s = np.array([r["temperature"] for r in at])
        r_t = np.array([r["r_t"] for r in at])
        label = f"phi = {phi:.4g}"
        names = ("T_s", "T_coll", "omega / omega_E(T_s)") if n == 0 else (None,) * 3
        (line,) = left.plot(box, t_s, "o-", label=names[0])
        left.plot(box, t_s * r_t, "s--", color=line.get_color(), label=names[1])
        left.plot(box, [r["r_omega"] for r in at], "^:", color=line.get_color(), label=names[2])
        excess = t_s * (1.0 - r_t)
        err = t_s * np.array([r["r_t_err"] for r in at])
        right.errorbar(box, excess, err, fmt="o", color=line.get_color(), label=label)
        if box.size >= 2:
            fine = np.geomspace(box[0], box[-1], 12)
            theory = np.array([flow_energy(phi, alpha, b) for b in fine])
            at_runs = np.array([flow_energy(phi, alpha, b) for b in box])
            w = 1.0 / err**2
            shift = float(np.sum(w * (excess - at_runs)) / np.sum(w))
            right.plot(fine, theory + shift, "-", color=line.get_color(),
                       label="flow energy, linear theory (offset fitted)")  # fmt: skip
    for ax in (left, right):
        ax.set_xscale("log")
        ax.set_xlabel("box side L [R]")
    left.axhline(1.0, color="0.5", lw=0.8)
    left.set_ylabel("[T_MF]; ratio")
    left.set_title("steady, collision and mean-field temperatures")
    right.set_ylabel("T_s - T_coll [T_MF]")
    right.set_title("the gas's excess over what its collisions see")
    left.legend(fontsize=7, title="colours: phi, right", title_fontsize=7)
    right.legend(fontsize=7)
    return fig
