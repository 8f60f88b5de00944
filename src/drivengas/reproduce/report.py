"""Figures of the reproduction (simulation points on theory lines) and the Markdown report.

Contract: each ``figure_*`` takes the study tables of
:mod:`drivengas.reproduce.analysis` (and the theory Datasets of
:mod:`drivengas.theory.figures`) and returns a matplotlib Figure whose
caption line (``note``) says how long the simulations ran;
:func:`markdown` renders the report's numbers (the ``report.json`` mapping)
as Markdown with the figures embedded.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import xarray as xr
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.ticker import NullFormatter

from drivengas import reference
from drivengas.analysis.statistics import MIN_INTERVALS_FOR_ERRORS, few_intervals_note, gaussian_fit
from drivengas.plot import (
    STRUCTURE_STYLE,
    plot_axis_profile,
    plot_orientation_map,
    plot_pair_correlation,
    plot_surface_profiles,
    plot_temperature_series,
    time_axis,
)
from drivengas.reproduce.analysis import ELASTIC_WALL, PHI_C_SIGMAS, combine_runs

PAPER_F0, PAPER_SD, PAPER_PHI_C = reference.PAPER_F0, reference.PAPER_SD, reference.PAPER_PHI_C

SIM_STYLE: dict[str, Any] = {"fmt": "o", "color": "k", "markersize": 4, "capsize": 2, "zorder": 5}
SIM_LABEL = r"simulation $(F_B - F_A)/2$"


def _note(fig: Figure, note: str) -> None:
    fig.suptitle(note, fontsize="x-small", color="0.35")


def _sim_points(ax: Axes, x: np.ndarray, table: xr.Dataset, label: str = SIM_LABEL) -> None:
    ax.errorbar(
        x, table["force_antisymmetric"].values, yerr=table["force_antisymmetric_err"].values,
        label=label, **SIM_STYLE,
    )  # fmt: skip
    ax.errorbar(
        x, table["force_x"].values, yerr=table["force_x_err"].values, fmt="s", mfc="none",
        color="0.45", markersize=4, capsize=2, label=r"simulation $F_{B,x}$", zorder=4,
    )  # fmt: skip
    if "force_nonequilibrium" in table:
        shift = 0.006 * (np.nanmax(x) - np.nanmin(x) + 1e-12)  # keep the error bars apart
        ax.errorbar(
            x + shift, table["force_nonequilibrium"].values,
            yerr=table["force_nonequilibrium_err"].values, fmt="D", color="tab:purple",
            markersize=4, capsize=2, zorder=6, label="simulation minus its equilibrium force",
        )  # fmt: skip
        ax.errorbar(
            x - shift, table["force_equilibrium"].values,
            yerr=table["force_equilibrium_err"].values, fmt="^", mfc="none", color="tab:orange",
            markersize=4, capsize=2, zorder=4, label="equilibrium (elastic, undriven) force",
        )  # fmt: skip


def _style(reading: str) -> dict[str, Any]:
    """Line colour and style of a reading (as in the theory figures), without its label."""
    style = {"color": "tab:gray", "linestyle": "-", **STRUCTURE_STYLE.get(reading, {})}
    style.pop("label", None)
    return style


def figure_reference(runs: Sequence[xr.Dataset], note: str) -> Figure:
    """Paper Fig. 2: (a) T(t) / T_MF from a random start, (b) force series, (c) its distribution.

    (a) and (b) show the first replica; (c) pools the intervals of all
    replicas, with the Gaussian fit and the paper's F_0 and sigma.
    """
    fig = Figure(figsize=(13.0, 4.0), layout="constrained")
    ax_t, ax_f, ax_p = fig.subplots(1, 3)
    first = runs[0]
    plot_temperature_series(first, ax=ax_t)
    ax_t.set_xscale("log")  # the cooling from the start takes ~1 % of the run
    ax_t.set_title("(a) temperature from a random start", fontsize="medium")
    series = first["force"].isel(intruder=1, component=0).values
    shown = slice(0, min(series.size, 400))
    t, t_label = time_axis(first, "interval_end")
    ax_f.plot(t[shown], series[shown], color="0.4", linewidth=0.7)
    ax_f.axhline(0.0, color="k", linewidth=0.5)
    ax_f.set_xlabel(t_label)
    ax_f.set_ylabel(r"$F_{B,x}$ per interval [$T_{\rm MF}/R$]")
    ax_f.set_title("(b) force on B, one interval per point", fontsize="medium")
    pooled = np.concatenate([run["force"].isel(intruder=1, component=0).values for run in runs])
    if pooled.size >= 2:
        mean, sd = gaussian_fit(pooled)
        ax_p.hist(pooled, bins=max(10, int(np.sqrt(pooled.size))), density=True, color="0.8")
        grid = np.linspace(mean - 4 * sd, mean + 4 * sd, 300)
        gauss = np.exp(-0.5 * ((grid - mean) / sd) ** 2) / (sd * math.sqrt(2 * math.pi))
        ax_p.plot(grid, gauss, "k--", label=f"Gaussian fit: mean {mean:.3f}, sd {sd:.3f}")
        paper = np.exp(-0.5 * ((grid - PAPER_F0) / PAPER_SD) ** 2) / (
            PAPER_SD * math.sqrt(2 * math.pi)
        )
        ax_p.plot(grid, paper, color="tab:red", linewidth=0.8,
                  label=f"paper: mean {PAPER_F0}, sd {PAPER_SD}")  # fmt: skip
        ax_p.legend(fontsize="x-small")
    ax_p.set_xlabel(r"$F_{B,x}$ per interval [$T_{\rm MF}/R$]")
    ax_p.set_ylabel("probability density")
    ax_p.set_title(f"(c) {pooled.size} intervals, all replicas", fontsize="medium")
    _note(fig, note)
    return fig


def figure_force_curve(
    table: xr.Dataset,
    theory: xr.Dataset,
    x: str,
    xlabel: str,
    note: str,
    phi_c: Mapping[str, Any] | None = None,
) -> Figure:
    """Paper Fig. 3a (x = "distance") or 3b (x = "phi"): one panel per theory reading.

    The readings differ by two orders of magnitude (``full`` is attractive),
    hence a panel each; simulation points are the same in all panels.  The
    simulated phi_c (``phi_c["simulation"]``, :func:`drivengas.reproduce.analysis.sign_change`)
    is marked only when its sign change is significant; otherwise the
    caption says so.
    """
    readings = [str(r) for r in theory["structure"].values]
    fig = Figure(figsize=(4.4 * len(readings), 3.9), layout="constrained")
    axes = fig.subplots(1, len(readings), squeeze=False)[0]
    coord = "distance" if x == "distance" else "phi"
    sim_x = table["distance"].values if x == "distance" else table["phi_gas"].values
    for ax, reading in zip(axes, readings, strict=True):
        ax.plot(theory[coord].values, theory["force"].sel(structure=reading).values,
                label=f"theory: {reading}", **_style(reading))  # fmt: skip
        _sim_points(ax, sim_x, table)
        ax.axhline(0.0, color="k", linewidth=0.5)
        if phi_c is not None:
            theory_root = phi_c["theory"].get(reading)
            if theory_root is not None:
                ax.axvline(theory_root, color=_style(reading)["color"], linestyle=":",
                           label=rf"theory $\phi_c$ = {theory_root:.3f}")  # fmt: skip
            sim = phi_c.get("simulation")
            if sim is not None and sim["significant"]:
                ax.axvspan(*sim["between"], color="0.85", zorder=0,
                           label=rf"simulation $\phi_c$ = {sim['phi_c']:.2f}")  # fmt: skip
        ax.set_xlabel(xlabel)
        ax.set_ylabel(r"$F$ [$T_{\rm MF}/R$]")
        ax.set_title(reading, fontsize="medium")
        ax.legend(fontsize="x-small")
        if reading != "full":  # full is ~100 x larger: keep the simulation visible
            # every simulated series _sim_points draws, with its error bars
            drawn = ("force_antisymmetric", "force_x", "force_nonequilibrium", "force_equilibrium")
            shown = [n for n in drawn if n in table]
            values = np.concatenate(
                [table[n].values + table[f"{n}_err"].values for n in shown]
                + [table[n].values - table[f"{n}_err"].values for n in shown]
                + [theory["force"].sel(structure=reading).values]
            )
            values = values[np.isfinite(values)]
            if values.size:
                pad = 0.1 * (values.max() - values.min() + 1e-12)
                ax.set_ylim(values.min() - pad, values.max() + pad)
    sim = None if phi_c is None else phi_c.get("simulation")
    if phi_c is not None:
        note += "\n" + phi_c_text(sim)
    _note(fig, note)
    return fig


def phi_c_text(root: Mapping[str, Any] | None, prefix: str = "simulation: ") -> str:
    """The simulated phi_c in words: its value only when the sign change is significant."""
    if root is None:
        return f"{prefix}no sign change in the simulated range, no phi_c"
    lo, hi = root["between"]
    if root["significant"]:
        return (
            f"{prefix}phi_c = {root['phi_c']:.3f} (the force changes sign between "
            f"{lo:.3f} and {hi:.3f}, both beyond {PHI_C_SIGMAS:g} standard errors from zero)"
        )
    text = (
        f"{prefix}no phi_c: the sign change between {lo:.3f} and {hi:.3f} is not "
        f"significant ({root['sigmas'][0]:.2g} and {root['sigmas'][1]:.2g} standard errors "
        f"from zero, more than {PHI_C_SIGMAS:g} needed"
    )
    n = root.get("intervals_per_replica")
    if n is not None and n < MIN_INTERVALS_FOR_ERRORS:
        text += f", with errors from {n} intervals per replica, below {MIN_INTERVALS_FOR_ERRORS}"
    return text + ")"


def figure_orientation(table: xr.Dataset, theory: xr.Dataset, note: str) -> Figure:
    """Paper Fig. 6 in absolute forces, with the simulated ellipse pairs as points.

    Lines: theta_B = theta_A (parallel) and theta_B = 180 deg - theta_A
    (mirror) against theta_A; points: the simulated orientations, filled
    when parallel, open when mirrored, others (neither) as crosses.
    """
    readings = [str(r) for r in theory["structure"].values]
    fig = Figure(figsize=(4.4 * len(readings), 3.9), layout="constrained")
    axes = fig.subplots(1, len(readings), squeeze=False)[0]
    theta = np.degrees(theory["theta_a"].values)
    ta, tb = table["theta_a"].values, table["theta_b"].values
    groups = {
        "parallel": np.isclose(ta, tb),
        "mirror": np.isclose(ta + tb, 180.0) & ~np.isclose(ta, tb),
    }
    groups["other"] = ~(groups["parallel"] | groups["mirror"])
    marker = {"parallel": ("o", "k"), "mirror": ("o", "none"), "other": ("x", "k")}
    for ax, reading in zip(axes, readings, strict=True):
        for mode, ls in (("parallel", "-"), ("mirror", "--")):
            ax.plot(theta, theory["force"].sel(structure=reading, mode=mode).values,
                    color=_style(reading)["color"], linestyle=ls,
                    label=f"theory {reading}, {mode}")  # fmt: skip
        for mode, mask in groups.items():
            if mask.any():
                m, face = marker[mode]
                ax.errorbar(
                    ta[mask], table["force_antisymmetric"].values[mask],
                    yerr=table["force_antisymmetric_err"].values[mask], fmt=m, mfc=face,
                    color="k", capsize=2, label=f"simulation, {mode}", zorder=5,
                )  # fmt: skip
        ax.axhline(0.0, color="k", linewidth=0.5)
        ax.set_xlabel(r"$\theta_A$ [degree]")
        ax.set_ylabel(r"$F$ [$T_{\rm MF}/R$]")
        ax.set_title(reading, fontsize="medium")
        ax.legend(fontsize="x-small")
    _note(fig, note)
    return fig


def figure_orientation_map(theory: xr.Dataset, table: xr.Dataset, note: str) -> Figure:
    """Paper Fig. 7 (theory) with the simulated orientations marked."""
    fig = Figure(figsize=(5.6, 4.6), layout="constrained")
    ax = fig.add_subplot()
    plot_orientation_map(theory, ax=ax)
    for ta, tb, f, e in zip(table["theta_a"].values, table["theta_b"].values,
                            table["force_antisymmetric"].values,
                            table["force_antisymmetric_err"].values, strict=True):  # fmt: skip
        ax.plot(ta, tb, "wo", markeredgecolor="k")
        ax.annotate(f"{f:.3f}\n±{e:.3f}", (ta, tb), fontsize="x-small", color="w",
                    xytext=(4, 4), textcoords="offset points")  # fmt: skip
    _note(fig, note)
    return fig


def figure_structure(runs: Sequence[xr.Dataset], theory: xr.Dataset, note: str) -> Figure:
    """S_nn, S_nT, S_par, S_perp measured (replicas combined) against the theory."""
    panels = (
        ("nn", r"$S_{nn}$ [$1/R^2$]"),
        ("nT", r"$S_{nT}$ [$T_{\rm MF}$]"),
        ("ll", r"$S_\parallel$ [$T_{\rm MF} R^2/m$]"),
        ("tt", r"$S_\perp$ [$T_{\rm MF} R^2/m$]"),
    )
    fig = Figure(figsize=(10.0, 7.5), layout="constrained")
    axes = fig.subplots(2, 2).ravel()
    for ax, (name, label) in zip(axes, panels, strict=True):
        var = f"S_{name}"
        usable = [run for run in runs if var in run]
        if usable:
            k = usable[0]["k"].values
            mean, err = combine_runs(usable, var)
            ax.errorbar(k, mean, yerr=err, fmt="o", color="k", markersize=3, capsize=1.5,
                        label=f"simulation ({len(usable)} replicas)")  # fmt: skip
        for model, style in (("full", "-"), ("leading", "--"), ("equilibrium", ":")):
            curve = theory[var].sel(model=model).values
            if np.all(np.isnan(curve)):
                continue
            ax.plot(theory["k"].values, curve, color="tab:blue", linestyle=style,
                    label=f"theory: {model}")  # fmt: skip
        ax.set_xscale("log")
        if name != "nT":
            ax.set_yscale("log")
        ax.set_xlabel(r"$k$ [$1/R$]")
        ax.set_ylabel(label)
        ax.legend(fontsize="x-small")
    _note(fig, note)
    return fig


def figure_pressure_integrand(
    recipe: Mapping[str, Any], simulated: tuple[float, float] | None, note: str = ""
) -> Figure:
    """The force recipe's integrand G(k) k^2, measured against the theory, with the forces.

    ``recipe`` as :func:`drivengas.reproduce.analysis.measured_structure_force`
    returns it; ``simulated``: the measured (F_B - F_A)/2 and its error
    [T_MF/R].  G k^2 is flat where G ~ 1/k^2; the grey line is the cut
    below which the measured G enters the force.
    """
    fig = Figure(figsize=(6.4, 4.6), layout="constrained")
    ax = fig.add_subplot()
    k, k_cut = np.asarray(recipe["k"]), float(recipe["k_cut"])
    shown = k <= 2.0 * k_cut
    k2 = k[shown] ** 2
    ax.errorbar(k[shown], np.asarray(recipe["measured"])[shown] * k2,
                yerr=np.asarray(recipe["measured_err"])[shown] * k2,
                label="from the simulated S(k)", **SIM_STYLE)  # fmt: skip
    ax.plot(k[shown], np.asarray(recipe["theory_g"])[shown] * k2, label="theory: nonequilibrium",
            **_style("nonequilibrium"))  # fmt: skip
    ax.axvline(k_cut, color="0.6", linewidth=0.8)
    ax.axhline(0.0, color="0.8", linewidth=0.6)
    ax.set_xscale("log")
    ticks = [t for t in (0.03, 0.05, 0.1, 0.2, 0.3, 0.5, 1.0) if k[0] <= t <= k[shown][-1]]
    ax.set_xticks(ticks, [f"{t:g}" for t in ticks])
    ax.minorticks_off()
    ax.set_xlabel(r"$k$ [$1/R$]")
    ax.set_ylabel(r"$G(k)\,k^2$ [$T_{\rm MF}/R^2$]")
    lines = [
        f"force on B [T_MF/R]: theory {recipe['theory']:+.4f}",
        f"recipe with measured G (k R <= {k_cut:g}): "
        f"{recipe['force']:+.4f} ± {recipe['force_err']:.4f}",
    ]
    if simulated is not None:
        lines.append(f"simulated (F_B - F_A)/2: {simulated[0]:+.4f} ± {simulated[1]:.4f}")
    ax.text(0.02, 0.97, "\n".join(lines), transform=ax.transAxes, va="top", fontsize="small")
    ax.legend(fontsize="small", loc="center left")
    _note(fig, note)
    return fig


def figure_dt(table: xr.Dataset, note: str) -> Figure:
    """The white-noise limit: T_s / T_MF, a2, Z and (F_B - F_A)/2 against the bath step."""
    fig = Figure(figsize=(10.0, 7.0), layout="constrained")
    axes = fig.subplots(2, 2).ravel()
    dt = table["dt"].values
    panels = (
        ("temperature", r"$T_s / T_{\rm MF}$"),
        ("a2", r"$a_2$"),
        ("z", r"$Z = p / (nT)$"),
        ("force_antisymmetric", r"$(F_B - F_A)/2$ [$T_{\rm MF}/R$]"),
    )
    for ax, (name, label) in zip(axes, panels, strict=True):
        ax.errorbar(dt, table[name].values, yerr=table[f"{name}_err"].values, **SIM_STYLE)
        ax.set_xscale("log")
        ax.set_xticks(dt, [f"{v:g}" for v in dt])
        ax.minorticks_off()
        ax.set_xlabel(r"bath step $\Delta t$ [mean free times]")
        ax.set_ylabel(label)
    _note(fig, note)
    return fig


def figure_profiles(pooled: xr.Dataset, note: str) -> Figure:
    """The gas at the intruders of one state point, its replicas combined.

    ``pooled`` as :func:`drivengas.reproduce.analysis.pool_profiles` returns
    it: n(d) / n_gas and T(d) against the distance d from each intruder's
    surface, n and T along the axis A -> B, g(r) with its contact value
    against Enskog's chi, and the numbers at contact.
    """
    fig = Figure(figsize=(13.0, 7.8), layout="constrained")
    axes = fig.subplots(2, 3)
    for ax, name in ((axes[0, 0], "density_profile"), (axes[1, 0], "temperature_profile")):
        plot_surface_profiles(pooled, name, ax=ax)
        d = pooled["surface_distance"].values
        ticks = [t for t in (1, 2, 5, 10, 20, 50, 100) if d.min() / 1.5 <= t <= d.max() * 1.5]
        ax.set_xticks(ticks, [f"{t:g}" for t in ticks])  # log axis: no crowded minor labels
        ax.xaxis.set_minor_formatter(NullFormatter())
    if "axis_density" in pooled:
        plot_axis_profile(pooled, "axis_density", ax=axes[0, 1])
        plot_axis_profile(pooled, "axis_temperature", ax=axes[1, 1])
    else:
        for ax in axes[:, 1]:
            ax.set_axis_off()
    if "pair_correlation" in pooled:
        plot_pair_correlation(pooled, ax=axes[0, 2])
    else:
        axes[0, 2].set_axis_off()
    text = axes[1, 2]
    text.set_axis_off()
    replicas = int(pooled.attrs.get("n_replicas", 1))
    lines = [f"{replicas} replica(s) combined"]
    if "contact_value" in pooled.attrs:
        lines.append(
            f"g(2R): {_pm(pooled.attrs['contact_value'], pooled.attrs.get('contact_value_err'), 3)}"
        )
    if "contact_value_enskog" in pooled.attrs:
        lines.append(f"Enskog chi(phi_gas): {float(pooled.attrs['contact_value_enskog']):.3f}")
    first = pooled.isel(surface_distance=0)
    n_gas = float(pooled.attrs.get("phi_gas", math.nan)) / math.pi
    for i, intruder in enumerate(pooled["intruder"].values):
        n = first["density_profile"].values[i] / n_gas
        n_err = first["density_profile_err"].values[i] / n_gas
        t = first["temperature_profile"].values[i]
        t_err = first["temperature_profile_err"].values[i]
        lines.append(f"at {intruder}'s surface: n / n_gas {_pm(n, n_err, 3)}, "
                     f"T / T_MF {_pm(t, t_err, 3)}")  # fmt: skip
    if "temperature" in pooled.attrs:
        t_s = _pm(pooled.attrs["temperature"], pooled.attrs.get("temperature_err"), 3)
        lines.append(f"T_s / T_MF: {t_s}")
    text.text(0.0, 1.0, "\n".join(lines), va="top", fontsize="small", transform=text.transAxes)
    _note(fig, note)
    return fig


def figure_boundary(table: xr.Dataset, note: str) -> Figure:
    """The intruders' boundary: the force, and the gas at the surfaces, against alpha_wall.

    ``table``: the boundary study with its contact profiles
    (:func:`drivengas.reproduce.analysis.add_contact_profiles`).  (a) the
    simulated forces, with the theory's ``leading`` and ``nonequilibrium``
    values as horizontal lines (the theory has no alpha_wall); (b) the
    density and (c) the temperature of the gas at each intruder's surface,
    with T_s.
    """
    fig = Figure(figsize=(13.0, 4.0), layout="constrained")
    ax_f, ax_n, ax_t = fig.subplots(1, 3)
    aw = table["alpha_wall"].values
    _sim_points(ax_f, aw, table)
    readings = [str(r) for r in table["reading"].values]
    for reading in ("leading", "nonequilibrium"):
        if reading in readings:
            value = float(table["theory_force"].values[readings.index(reading), 0])
            ax_f.axhline(value, label=f"theory: {reading} = {value:.4f}", **_style(reading))
    ax_f.axhline(0.0, color="k", linewidth=0.5)
    ax_f.set_ylabel(r"$F$ [$T_{\rm MF}/R$]")
    ax_f.set_title("(a) force on B", fontsize="medium")
    ax_f.legend(fontsize="x-small")
    n_gas = table["contact_density_gas"].values
    for i, intruder in enumerate(table["intruder"].values):
        shift = (i - 0.5) * 0.004  # keep the two intruders' error bars apart
        ax_n.errorbar(aw + shift, table["contact_density"].values[:, i] / n_gas,
                      yerr=table["contact_density_err"].values[:, i] / n_gas, fmt="o-",
                      markersize=4, capsize=2, label=f"at {intruder}")  # fmt: skip
        ax_t.errorbar(aw + shift, table["contact_temperature"].values[:, i],
                      yerr=table["contact_temperature_err"].values[:, i], fmt="o-",
                      markersize=4, capsize=2, label=f"at {intruder}")  # fmt: skip
    ax_t.errorbar(aw, table["temperature"].values, yerr=table["temperature_err"].values,
                  fmt="s--", mfc="none", color="0.4", markersize=4, capsize=2,
                  label=r"$T_s$, the whole gas")  # fmt: skip
    ax_n.axhline(1.0, color="0.6", linewidth=0.7, linestyle=":")
    ax_n.set_ylabel(r"$n\,/\,n_{\rm gas}$ at the surface")
    ax_n.set_title("(b) gas density at contact", fontsize="medium")
    ax_t.set_ylabel(r"$T\,/\,T_{\rm MF}$ at the surface")
    ax_t.set_title("(c) gas temperature at contact", fontsize="medium")
    for ax in (ax_f, ax_n, ax_t):
        ax.set_xlabel(r"gas-intruder restitution $\alpha_{\rm wall}$")
    ax_n.legend(fontsize="x-small")
    ax_t.legend(fontsize="x-small")
    _note(fig, note)
    return fig


# --------------------------------------------------------------------------- Markdown


def _pm(value: Any, error: Any, digits: int = 4, note: str = "") -> str:
    """``value ± error``, with ``note`` (:func:`few_intervals_note`) beside the error."""
    if value is None or not np.isfinite(value):
        return "n/a"
    if error is None or not np.isfinite(error):
        return f"{value:.{digits}f}"
    return f"{value:.{digits}f} ± {error:.{digits}f}" + (f" {note}" if note else "")


def _per_replica(row: Mapping[str, Any]) -> int | None:
    """Force intervals of each replica of a state point (all its replicas run as long)."""
    intervals, replicas = row.get("intervals"), row.get("n_replicas")
    if intervals is None or not replicas:
        return None
    return int(intervals) // int(replicas)


def _num(value: Any, digits: int = 4) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "none"
    return f"{value:.{digits}f}"


def ratio_meaningful(boundary: Mapping[str, Any]) -> bool:
    """Whether the elastic-wall force is clear of zero, so that fractions of it mean something."""
    e_sig = boundary["elastic_sigmas"]
    return e_sig is not None and math.isfinite(e_sig) and e_sig > boundary["sigmas"]


def boundary_text(boundary: Mapping[str, Any]) -> str:
    """How much of the force each gas-intruder restitution carries, in words.

    ``boundary`` as :func:`drivengas.reproduce.analysis.boundary_dependence`
    returns it: a dependence on alpha_wall is claimed only where the force
    differs from the elastic wall's by more than its ``sigmas``.
    """
    elastic = boundary.get("elastic")
    if elastic is None:
        return (
            f"The boundary study has no elastic-wall point (alpha_wall = {ELASTIC_WALL:g}): "
            "nothing to compare the forces with."
        )
    sigmas = boundary["sigmas"]
    scale = boundary["error_scale"]
    counts = [r["intervals_per_replica"] for r in boundary["rows"]
              if r["intervals_per_replica"] is not None]  # fmt: skip
    n = min(counts) if counts else None
    few = few_intervals_note(n) if n is not None else ""
    scaled = (
        f"; the comparisons take the errors times the Birge ratio {scale:.2f}" if scale != 1.0
        else ""
    )  # fmt: skip
    e_sig = boundary["elastic_sigmas"]
    text = (
        f"With the elastic wall (alpha_wall = {ELASTIC_WALL:g}) the simulated (F_B - F_A)/2 is "
        f"{_pm(elastic['force'], elastic['force_err'], note=few)} T_MF/R, {e_sig:.2g} "
        f"standard errors from zero{scaled}. "
    )
    others = [r for r in boundary["rows"] if r["alpha_wall"] != ELASTIC_WALL]
    parts = []
    for r in others:
        part = (
            f"alpha_wall = {r['alpha_wall']:g}: {_pm(r['force'], r['force_err'], note=few)}, "
            f"{r['sigmas']:.2g} standard errors from it"
        )
        if ratio_meaningful(boundary):
            part += f", {_pm(r['ratio'], r['ratio_err'], 2, note=few)} times the elastic-wall force"
        parts.append(part)
    if parts:
        text += "Against it: " + "; ".join(parts) + ". "
    if not ratio_meaningful(boundary):
        text += (
            f"The elastic-wall force is within {sigmas:g} standard errors of zero, so no "
            "fraction of it is quoted. "
        )
    differs = [r for r in others if r["differs"]]
    if differs:
        text += (
            "The force depends on the gas-intruder boundary: at alpha_wall = "
            + ", ".join(f"{r['alpha_wall']:g}" for r in differs)
            + f" it differs from the elastic wall's by more than {sigmas:g} standard errors "
            "of the difference. The theory, which knows nothing of this boundary, predicts "
            "one force for all of them."
        )
        return text
    widest = max((r for r in others if math.isfinite(r["sigmas"])),
                 key=lambda r: r["sigmas"], default=None)  # fmt: skip
    text += (
        f"No dependence on alpha_wall is resolved: no force differs from the elastic "
        f"wall's by more than {sigmas:g} standard errors of the difference"
    )
    if not boundary["reliable"] and n is not None:
        text += (
            f", and the replicas have {n} intervals each, too few for reliable errors "
            f"(at least {MIN_INTERVALS_FOR_ERRORS})"
        )
    text += "."
    if widest is not None and widest["sigmas"] > 0 and n:
        factor = max((sigmas / widest["sigmas"]) ** 2, MIN_INTERVALS_FOR_ERRORS / n)
        text += (
            f" Errors shrink as 1/sqrt(intervals): the largest difference (alpha_wall = "
            f"{widest['alpha_wall']:g}, {widest['sigmas']:.2g} standard errors) would be "
            f"resolved with about {math.ceil(round(n * factor, 6))} intervals per replica, "
            "were it real."
        )
    return text


def boundary_lines(boundary: Mapping[str, Any], few: str = "") -> list[str]:
    """The report's section on the intruders' boundary: its table and :func:`boundary_text`."""
    n_gas = boundary["gas_density"]
    theory = boundary.get("theory", {})
    shown = [r for r in ("leading", "nonequilibrium") if r in theory]
    lines = [
        "## The intruders' boundary: the force against alpha_wall",
        "",
        "The theory has no gas-intruder restitution alpha_wall (its force is "
        + ", ".join(f"`{r}` {theory[r]:.4f}" for r in shown)
        + " T_MF/R at every alpha_wall here); the simulation at the reference state with "
        "alpha_wall varied measures how much of the force the boundary carries. The gas at "
        "each intruder's surface is the first bin of the profiles (disk centres 1 to 1.5 R "
        f"from the surface), its density relative to the gas's mean n_gas = {n_gas:.4f} / R^2.",
        "",
        "| alpha_wall | (F_B - F_A)/2 | F / F(alpha_wall = 1) | (F - F_1) / error | "
        "intervals | n/n_gas at A | n/n_gas at B | T/T_MF at A | T/T_MF at B | T_s / T_MF |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]

    def density(r: Mapping[str, Any], at: str) -> str:
        value, err = r.get(f"contact_density_{at}"), r.get(f"contact_density_{at}_err")
        if value is None:
            return "n/a"
        return _pm(value / n_gas, None if err is None else err / n_gas, 3, note=few)

    for r in boundary["rows"]:
        elastic = r["alpha_wall"] == ELASTIC_WALL
        ratio = (
            "1" if elastic
            else _pm(r["ratio"], r["ratio_err"], 2, note=few) if ratio_meaningful(boundary)
            else "n/a (F_1 within the criterion of zero)"
        )  # fmt: skip
        gap = "-" if elastic or not math.isfinite(r["sigmas"]) else f"{r['sigmas']:.2g}"
        per = r["intervals_per_replica"]
        cells = [
            f"{r['alpha_wall']:g}",
            _pm(r["force"], r["force_err"], note=few),
            ratio,
            gap + (" (differs)" if r["differs"] else ""),
            f"{r['intervals']} ({r['n_replicas']} x {per})",
            density(r, "a"),
            density(r, "b"),
            _pm(r.get("contact_temperature_a"), r.get("contact_temperature_a_err"), 3, note=few),
            _pm(r.get("contact_temperature_b"), r.get("contact_temperature_b_err"), 3, note=few),
            _pm(r.get("temperature"), r.get("temperature_err"), 3, note=few),
        ]
        lines.append("| " + " | ".join(cells) + " |")
    lines += [
        "",
        f"Criterion: {boundary['criterion']}.",
        "",
        boundary_text(boundary),
        "",
    ]
    return lines


def markdown(report: Mapping[str, Any]) -> str:
    """The report (``report.md``) from the ``report.json`` mapping."""
    ref = report["reference"]
    th = ref["theory"]
    readings = list(th)
    lines = [
        "# drivengas reproduce: Shaebani, Sarabadani & Wolf, simulation against theory",
        "",
        f"Budget {report['budget_minutes']:g} min, wall time {report['total_wall_minutes']:.1f} "
        f"min (over {report['invocations']} invocation(s) of the command). "
        f"Plan: {report['plan_text']}",
        "",
        "Forces in T_MF/R on intruder B along A -> B (positive: repulsive). Simulation: "
        "(F_B - F_A)/2, which cancels the drag of the drifting gas, and F_B,x (the paper's "
        "F); errors are one standard error (block averaging within a replica, replicas "
        "combined). Theory at the gas's phi_gas and T = T_MF, in each reading of the "
        "structure factors (docs/physics/corrections.md: `leading`, `full`, "
        "`nonequilibrium`)"
        + (
            ", with the shot noise of the collisional energy losses in C22 "
            "(`--collisional-noise`; not in the paper)."
            if report.get("collisional_noise")
            else "; the paper's noise (no `--collisional-noise`)."
        ),
        "",
        "## Paper against ours",
        "",
        "| quantity | paper | simulation | " + " | ".join(f"theory: {r}" for r in readings) + " |",
        "|---|---|---|" + "---|" * len(readings),
    ]

    def row(name: str, paper: str, sim: str, theory: Sequence[str]) -> None:
        lines.append(f"| {name} | {paper} | {sim} | " + " | ".join(theory) + " |")

    per_replica = ref.get("intervals_per_replica")
    few = few_intervals_note(per_replica) if per_replica is not None else ""
    run_length = (
        f"{ref['intervals']} intervals ({ref['replicas']} replicas x {per_replica}), "
        f"{ref['collisions']:.3g} collisions"
    )
    row("F_0 = F_B,x, reference state", f"{PAPER_F0} (>10^4 intervals)",
        f"{_pm(ref['force_x'], ref['force_x_err'], note=few)} ({run_length})",
        [_num(th[r]) for r in readings])  # fmt: skip
    row("(F_B - F_A)/2, reference state", "",
        _pm(ref["force_antisymmetric"], ref["force_antisymmetric_err"], note=few),
        [_num(th[r]) for r in readings])  # fmt: skip
    if ref.get("force_nonequilibrium") is not None:
        row("(F_B - F_A)/2 minus the equilibrium force, reference state", "",
            _pm(ref["force_nonequilibrium"], ref["force_nonequilibrium_err"], note=few),
            [_num(th[r]) for r in readings])  # fmt: skip
        row("equilibrium force (elastic, undriven, at T_s), reference state", "",
            _pm(ref["force_equilibrium"], ref["force_equilibrium_err"], note=few),
            [""] * len(readings))  # fmt: skip
    if ref.get("force_measured_structure") is not None:
        row(f"the theory's recipe fed the simulated S_nn, S_nT (k R <= "
            f"{ref['measured_structure_k_cut']:g}; `nonequilibrium` above), reference state", "",
            _pm(ref["force_measured_structure"], ref["force_measured_structure_err"], note=few),
            [""] * len(readings))  # fmt: skip
    row("sd of F_B,x per interval", f"{PAPER_SD}", _num(ref["force_sd"], 3), [""] * len(readings))

    def root_text(root: Mapping[str, Any] | None) -> str:
        return phi_c_text(root, prefix="")

    distance = report["setup"]["distance"]
    row(f"phi_c (D_AB = {distance:g} R), (F_B - F_A)/2", f"~{PAPER_PHI_C}",
        root_text(report["phi_c"]["simulation"]),
        [_num(report["phi_c"]["theory"].get(r), 3) for r in readings])  # fmt: skip
    if "simulation_nonequilibrium" in report["phi_c"] and report["setup"].get("equilibrium"):
        row(f"phi_c (D_AB = {distance:g} R), minus the equilibrium force", "",
            root_text(report["phi_c"]["simulation_nonequilibrium"]),
            [_num(report["phi_c"]["theory"].get(r), 3) for r in readings])  # fmt: skip
    row("T_s / T_MF", "converges (Fig. 2a)",
        _pm(ref["temperature"], ref["temperature_err"], note=few),
        ["1 (mean field)"] * len(readings))  # fmt: skip
    if ref.get("collision_temperature") is not None:
        row("T_coll / T_MF, the colliding pairs' m v_n^2 / 4 (docs/physics/corrections.md: "
            "why T_s is above T_MF)", "",
            _pm(ref["collision_temperature"], ref["collision_temperature_err"], note=few),
            ["1 (molecular chaos)"] * len(readings))  # fmt: skip
    row("a2", "", _pm(ref["a2"], ref["a2_err"], note=few),
        [f"{ref['a2_theory']:.4f} (van Noije & Ernst)"] + [""] * (len(readings) - 1))  # fmt: skip
    if ref.get("a2_local") is not None:
        theory_a2 = f"{ref['a2_theory']:.4f} (van Noije & Ernst)"
        row("a2 about each cell's own flow and temperature", "",
            _pm(ref["a2_local"], ref.get("a2_local_err"), note=few),
            [theory_a2] + [""] * (len(readings) - 1))  # fmt: skip
    row("Z = p / (n T)", "", _pm(ref["z"], ref["z_err"], note=few),
        [f"{ref['z_enskog']:.4f} (Enskog)"] + [""] * (len(readings) - 1))  # fmt: skip
    if ref.get("contact_value_enskog") is not None:
        row("g(2R), the gas's pair correlation at contact", "",
            _pm(ref.get("contact_value"), ref.get("contact_value_err"), note=few),
            [f"{ref['contact_value_enskog']:.4f} (Enskog chi, all readings)"]
            + [""] * (len(readings) - 1))  # fmt: skip
    for e in report["ellipse"]:
        if e["theta_a"] == 0.0 and e["theta_b"] == 0.0:
            continue  # the ratio's denominator
        row(
            f"ellipses F(theta_A = {e['theta_a']:g}, theta_B = {e['theta_b']:g}) / F(0, 0)",
            "",
            _pm(e["ratio"], e["ratio_err"], 2, note=few),
            [_num(e["theory_ratio"].get(r), 3) for r in readings],
        )
    check = report["error_check"]
    lines += ["", "## Which theory reading the simulation supports", ""]
    lines += [
        "Check of the error bars first: the replicas of each state point scatter about "
        f"their mean with chi^2 / dof = {check['chi2_per_dof']:.2f} ({check['dof']} degrees "
        "of freedom; near 1 when the block-averaged errors are right), so the errors below "
        f"are multiplied by the Birge ratio S = {check['scale']:.2f} "
        "(max(1, sqrt(chi^2 / dof))).",
        "",
    ]
    titles = {
        "raw": "Every reading against the simulated (F_B - F_A)/2:",
        "matched": "Each reading against the force it describes: `full` against "
        "(F_B - F_A)/2, `leading` and `nonequilibrium` (which leave out the equilibrium "
        "part of the pressure fluctuations) against (F_B - F_A)/2 minus the equilibrium "
        "force of the same state (points with an equilibrium partner):",
    }
    for kind, table in report["support"].items():
        lines += [
            titles[kind],
            "",
            "| reading | compared with | chi^2 | points | chi^2 / point | p |",
            "|---|---|---|---|---|---|",
        ]
        for reading, s in table.items():
            lines.append(
                f"| {reading} | {s['observable']} | {s['chi2']:.4g} | {s['points']} | "
                f"{s['chi2_per_point']:.3g} | {s['p_value']:.3g} |"
            )
        lines.append("")
        pairs = report.get("separation", {}).get(kind)
        if pairs:
            lines += [
                "How far apart the readings' predictions are, in standard errors of the "
                "simulated value (the state point where they are best told apart):",
                "",
                "| readings | separation | at | intervals per replica | "
                "told apart | intervals per replica needed |",
                "|---|---|---|---|---|---|",
            ]
            for p in pairs:
                needed = p["intervals_per_replica_needed"]
                gap = "n/a" if p["separation"] is None else f"{p['separation']:.3g}"
                lines.append(
                    f"| {' / '.join(p['readings'])} | {gap} | "
                    f"{p['point'] or 'no common point'} | {p['intervals_per_replica']} | "
                    f"{'yes' if p['resolved'] else 'no'} | "
                    f"{'-' if p['resolved'] else ('never' if needed is None else needed)} |"
                )
            lines.append("")
    decision = report.get("decision")
    if decision is not None:
        lines += [
            f"Criterion ({decision['comparison']} comparison): {decision['criterion']}; "
            "errors shrink as 1/sqrt(intervals), which gives the intervals needed.",
            "",
        ]
    lines += [report["verdict"], ""]
    lines += [
        "Notes: the theory is evaluated at T = T_MF (the measured T_s / T_MF above would "
        "scale a force proportional to T by that factor); at the densities of the phi study "
        "the same noise Gamma gives another T_MF, in whose units those forces are; "
        "chi^2 counts every state point once, with the simulation's errors only. The "
        "equilibrium partner of a state point is the same box, intruders and N with "
        "alpha = 1 and no driving (T = 1): the structural (depletion) force of an "
        "equilibrium hard-disk fluid at that density, scaled to the driven gas's T_s; "
        "the driven inelastic gas's own short-range structure differs slightly from it.",
        "",
    ]
    boundary = report.get("alpha_wall")
    if boundary is not None and boundary["rows"]:
        lines += boundary_lines(boundary, few)
    figures = report["figures"]
    captions = {
        "fig2_reference": "Fig. 2: the reference state.",
        "fig3a_force_vs_distance": "Fig. 3a: force against D_AB.",
        "fig3b_force_vs_phi": "Fig. 3b: force against the gas's area fraction phi_gas.",
        "fig5_force_vs_eccentricity": "Fig. 5 (theory): ellipses of constant area.",
        "fig6_force_vs_orientation": "Fig. 6: two ellipses (a = 2b) against theta_A, with "
        "the simulated orientations.",
        "fig7_orientation_map": "Fig. 7 (theory, nonequilibrium reading) with the simulated "
        "orientations and their (F_B - F_A)/2.",
        "structure_factors": "S(k) measured at the reference state against the theory.",
        "pressure_integrand": "The force recipe's integrand G(k) = g' S_nT + T g'' S_nn / 2 "
        "- G_inf from the measured S(k) against the theory's, and the force each gives.",
        "bath_step": "The white-noise limit: results against the bath step.",
        "profiles_reference": "The gas at the intruders, reference state, replicas combined: "
        "density and temperature against the distance from each surface and along the axis "
        "A -> B, and g(r) with its contact value against the Enskog chi.",
        "boundary_alpha_wall": "The intruders' boundary: the force and the gas at the "
        "surfaces against the gas-intruder restitution alpha_wall.",
    }
    lines += ["## Figures", ""]
    for name, path in figures.items():
        lines += [f"### {captions.get(name, name)}", "", f"![{name}]({path})", ""]
    lines += ["## State points", ""]
    forces = [
        ("(F_B - F_A)/2", "force_antisymmetric", "force_antisymmetric_err"),
        ("F_B,x", "force_x", "force_x_err"),
        ("replicas", "n_replicas", None),
        ("intervals", "intervals", None),
    ]
    with_eq = [
        *forces,
        ("equilibrium force", "force_equilibrium", "force_equilibrium_err"),
        ("(F_B - F_A)/2 minus equilibrium", "force_nonequilibrium", "force_nonequilibrium_err"),
    ]
    tables = {
        "distance": ([("D_AB [R]", "distance", None), *with_eq], True),
        "phi": ([("phi_gas", "phi_gas", None), ("N", "n_particles", None), *with_eq], True),
        "dt": (
            [
                ("dt [mean free times]", "dt", None),
                ("T_s / T_MF", "temperature", "temperature_err"),
                ("a2", "a2", "a2_err"),
                ("Z", "z", "z_err"),
                *forces,
            ],
            False,
        ),
    }
    for study, (columns, with_theory) in tables.items():
        rows = report[study]
        if not rows:
            continue
        headers = [c[0] for c in columns] + (
            [f"theory: {r}" for r in readings] if with_theory else []
        )
        lines += [f"**{study}**", "", "| " + " | ".join(headers) + " |"]
        lines.append("|" + "---|" * len(headers))
        for r in rows:
            cells = []
            for _, key, err in columns:
                value = r.get(key)
                if err is not None:
                    n = _per_replica(r)
                    cells.append(_pm(value, r[err], note=few_intervals_note(n) if n else ""))
                elif key == "intervals" and _per_replica(r) is not None:
                    cells.append(f"{value} ({r['n_replicas']} x {_per_replica(r)})")
                elif isinstance(value, float):
                    cells.append(f"{value:.4g}")
                else:
                    cells.append(str(value))
            if with_theory:
                cells += [_num(r["theory"].get(x)) for x in readings]
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
    lines += [
        "Reproduce: `" + report["command"] + "` (rerun with the same --out to reuse the "
        "finished simulations).",
        "",
    ]
    return "\n".join(lines)
