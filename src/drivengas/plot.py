"""Plots of drivengas results: ``plot_*(data, ax=None) -> Axes``, ``figure_*(data) -> Figure``.

Contract: a ``plot_*`` function draws one Dataset of :mod:`drivengas.theory.figures`
(or a layout) on the given Axes, or on a new one, and returns the Axes; a
``figure_*`` function lays out a whole figure and returns it.  Nothing here
calls ``plt.show()``; axis labels carry units.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import matplotlib as mpl
import numpy as np
import xarray as xr
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from drivengas.geometry import Box, Disk, Ellipse, Intruder, Sphere

STRUCTURE_STYLE = {
    "leading": {"color": "tab:blue", "linestyle": "--", "label": "leading (1/k$^2$)"},
    "full": {"color": "tab:red", "linestyle": "-.", "label": "full S(k)"},
    "nonequilibrium": {"color": "tab:green", "linestyle": "-", "label": "nonequilibrium part"},
}
FORCE_LABEL = r"$F_B$ [$T_{\rm MF}/R$]"


def plain_log_ticks(axis: Any, values: np.ndarray) -> None:
    """Label a log axis at 1, 2, 3 and 5 times powers of ten within ``values``' range, plainly.

    Over less than a decade a log axis labels one tick or none, and its
    minor labels (3 x 10^0, 4 x 10^0, ...) run into each other.
    """
    from matplotlib.ticker import FixedLocator, FormatStrFormatter, NullFormatter

    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v) & (v > 0)]
    if v.size == 0:
        return
    low, high = float(v.min()), float(v.max())
    ticks = [
        m * 10.0**e
        for e in range(math.floor(math.log10(low)), math.ceil(math.log10(high)) + 1)
        for m in (1.0, 2.0, 3.0, 5.0)
        if low <= m * 10.0**e * (1 + 1e-9) and m * 10.0**e <= high * (1 + 1e-9)
    ]
    if len(ticks) < 2:
        ticks = [low, high]
    axis.set_major_locator(FixedLocator(ticks))
    axis.set_major_formatter(FormatStrFormatter("%.3g"))
    axis.set_minor_formatter(NullFormatter())


def _axes(ax: Axes | None) -> Axes:
    if ax is not None:
        return ax
    fig = Figure(figsize=(5.0, 3.8), layout="constrained")
    return fig.add_subplot()


def _structures(ds: xr.Dataset, structures: Sequence[str] | None) -> list[str]:
    available = [str(s) for s in ds["structure"].values]
    return available if structures is None else [s for s in structures if s in available]


def _mean_force(ds: xr.Dataset, structures: Sequence[str] | None) -> float:
    shown = _structures(ds, structures)
    return float(ds["force"].sel(structure=shown).mean()) if shown else 0.0


def _style(structure: str, **kw: Any) -> dict[str, Any]:
    return {**STRUCTURE_STYLE.get(structure, {"label": structure}), **kw}


def plot_force_vs_distance(
    ds: xr.Dataset,
    ax: Axes | None = None,
    structures: Sequence[str] | None = None,
    inset: bool = True,
) -> Axes:
    """Force on B against D_AB (Fig. 3a), with a log-log inset of |F| and a D^-2 guide."""
    ax = _axes(ax)
    d = ds["distance"].values
    for s in _structures(ds, structures):
        ax.plot(d, ds["force"].sel(structure=s).values, **_style(s))
    ax.axhline(0.0, color="0.6", linewidth=0.8)
    ax.set_xlabel(r"$D_{AB}$ [$R$]")
    ax.set_ylabel(FORCE_LABEL)
    ax.legend(
        fontsize="small", loc="upper left" if _mean_force(ds, structures) > 0 else "lower left"
    )
    if inset:
        # Put the inset where the curve is not: above a falling one, below a rising one.
        upper = _mean_force(ds, structures) > 0
        sub = ax.inset_axes((0.5, 0.5, 0.45, 0.42) if upper else (0.5, 0.1, 0.45, 0.42))
        for s in _structures(ds, structures):
            f = np.abs(ds["force"].sel(structure=s).values)
            keep = (f > 0) & (d < 0.9 * d.max())
            sub.loglog(d[keep], f[keep], **_style(s, label=None))
        ref = d[(d > d.min() * 1.3) & (d < 0.6 * d.max())]
        if ref.size:
            s0 = _structures(ds, structures)[-1]
            f0 = abs(float(ds["force"].sel(structure=s0).interp(distance=ref[0])))
            sub.loglog(ref, f0 * (ref / ref[0]) ** -2, color="0.3", linestyle=":", linewidth=1)
            sub.text(ref[-1], f0 * (ref[-1] / ref[0]) ** -2, r"$D^{-2}$", fontsize="x-small")
        from matplotlib.ticker import NullFormatter

        plain_log_ticks(sub.xaxis, d[(d > 0) & (d < 0.9 * d.max())])
        sub.yaxis.set_minor_formatter(NullFormatter())
        sub.tick_params(labelsize="x-small")
        sub.set_xlabel(r"$D_{AB}$", fontsize="x-small")
        sub.set_ylabel(r"$|F|$", fontsize="x-small")
    return ax


def plot_force_vs_phi(
    ds: xr.Dataset, ax: Axes | None = None, structures: Sequence[str] | None = None
) -> Axes:
    """Force on B against the area fraction (Fig. 3b), phi_c marked per reading."""
    ax = _axes(ax)
    for s in _structures(ds, structures):
        ax.plot(ds["phi"].values, ds["force"].sel(structure=s).values, **_style(s))
        phi_c = float(ds["phi_c"].sel(structure=s))
        if np.isfinite(phi_c):
            ax.axvline(phi_c, **_style(s, label=None, linewidth=0.8, alpha=0.7))
    ax.axhline(0.0, color="0.6", linewidth=0.8)
    # the packing fraction is a volume fraction in 3D
    fraction = "volume" if ds.attrs.get("dimensions") == 3 else "area"
    ax.set_xlabel(rf"{fraction} fraction $\phi$")
    ax.set_ylabel(FORCE_LABEL)
    ax.legend(fontsize="small")
    return ax


def plot_force_vs_eccentricity(
    ds: xr.Dataset,
    ax: Axes | None = None,
    x: str = "eccentricity",
    structures: Sequence[str] | None = None,
) -> Axes:
    """Force between ellipses of constant area over the disk force, against ``x`` (Fig. 5)."""
    ax = _axes(ax)
    for s in _structures(ds, structures):
        ratio = ds["force_ratio"].sel(structure=s)
        ax.plot(ds[x].values, ratio.values, **_style(s))
    ax.set_xlabel(r"eccentricity $\epsilon$" if x == "eccentricity" else r"$b$ [$R$]")
    ax.set_ylabel(r"$F / F_{\rm disks}$")
    ax.legend(fontsize="small")
    return ax


def plot_force_vs_orientation(
    ds: xr.Dataset, ax: Axes | None = None, structures: Sequence[str] | None = None
) -> Axes:
    """Force against theta_A for theta_B = theta_A (solid) and pi - theta_A (dotted) (Fig. 6)."""
    ax = _axes(ax)
    deg = np.degrees(ds["theta_a"].values)
    for s in _structures(ds, structures):
        for mode, ls in (("parallel", "-"), ("mirror", ":")):
            label = f"{STRUCTURE_STYLE.get(s, {}).get('label', s)}, " + (
                r"$\theta_B=\theta_A$" if mode == "parallel" else r"$\theta_B=\pi-\theta_A$"
            )
            ratio = ds["force_ratio"].sel(structure=s, mode=mode).values
            ax.plot(deg, ratio, **_style(s, linestyle=ls, label=label))
    ax.set_xlabel(r"$\theta_A$ [degrees]")
    ax.set_ylabel(r"$F / F(\theta_A=\theta_B=0)$")
    ax.set_xticks(np.arange(0, 181, 45))
    ax.legend(fontsize="x-small")
    return ax


def plot_orientation_map(ds: xr.Dataset, ax: Axes | None = None, **kw: Any) -> Axes:
    """Force over theta_A x theta_B as a colour map (Fig. 7)."""
    ax = _axes(ax)
    ta, tb = np.degrees(ds["theta_a"].values), np.degrees(ds["theta_b"].values)
    mesh = ax.pcolormesh(ta, tb, ds["force"].values.T, shading="nearest", **kw)
    cbar = ax.figure.colorbar(mesh, ax=ax)
    cbar.set_label(FORCE_LABEL)
    ax.set_xlabel(r"$\theta_A$ [degrees]")
    ax.set_ylabel(r"$\theta_B$ [degrees]")
    ax.set_aspect("equal")
    ax.set_xticks(np.arange(0, 181, 45))
    ax.set_yticks(np.arange(0, 181, 45))
    ax.set_title(f"{ds.attrs.get('structure', '')}", fontsize="small")
    return ax


def plot_transition_diagram(
    ds: xr.Dataset, ax: Axes | None = None, structures: Sequence[str] | None = None
) -> Axes:
    """phi_c against alpha, one line per D_AB, line style per reading (the phase diagram).

    Below a curve the force is repulsive, above it attractive.
    """
    ax = _axes(ax)
    distances = ds["distance"].values
    cmap = mpl.colormaps["viridis"]
    for s in _structures(ds, structures):
        for j, d in enumerate(distances):
            color = cmap(j / max(1, distances.size - 1))
            ax.plot(
                ds["alpha"].values,
                ds["phi_c"].sel(structure=s, distance=d).values,
                color=color,
                linestyle=STRUCTURE_STYLE.get(s, {}).get("linestyle", "-"),
                label=f"{s}" if j == 0 else None,
            )
    ax.set_xlabel(r"restitution coefficient $\alpha$")
    ax.set_ylabel(r"$\phi_c$")
    if not np.isfinite(ds["phi_c"].values).any():
        # spheres: neither reading changes sign in the fluid; no lines, so no key to them
        low, high = float(ds["alpha"].values.min()), float(ds["alpha"].values.max())
        pad = 0.0 if low < high else 0.05  # one alpha: identical limits would warn
        ax.set_xlim(low - pad, high + pad)
        ax.set_ylim(0.0, 0.5 if ds.attrs.get("dimensions") == 3 else 0.75)
        readings = ", ".join(_structures(ds, structures))
        d_range = f"{distances.min():g}-{distances.max():g}"
        ax.text(0.5, 0.5, f"no sign change in the fluid\n({readings};\n$D_{{AB}}$ = {d_range} $R$)",
                transform=ax.transAxes, ha="center", va="center")  # fmt: skip
        return ax
    norm = mpl.colors.Normalize(distances.min(), distances.max())
    cbar = ax.figure.colorbar(mpl.cm.ScalarMappable(norm=norm, cmap=cmap), ax=ax)
    cbar.set_label(r"$D_{AB}$ [$R$]")
    ax.legend(fontsize="small")
    return ax


def plot_structure_factors(
    ds: xr.Dataset, ax: Axes | None = None, components: Sequence[str] = ("nn", "nT", "tt")
) -> Axes:
    """|S_ab(k)| on log-log axes: full (solid), leading 1/k^2 (dashed), equilibrium (dotted).

    S_nT is negative; its magnitude is drawn.
    """
    ax = _axes(ax)
    k = ds["k"].values
    cmap = mpl.colormaps["tab10"]
    for c, name in enumerate(components):
        var = ds[f"S_{name}"]
        color = cmap(c)
        for model, ls in (("full", "-"), ("leading", "--"), ("equilibrium", ":")):
            values = np.abs(var.sel(model=model).values)
            if np.all(~np.isfinite(values)):
                continue
            label = f"{var.attrs['long_name']} [{var.attrs['units']}]" if model == "full" else None
            ax.loglog(k, values, color=color, linestyle=ls, label=label)
    ax.set_xlabel(r"$k$ [$1/R$]")
    ax.set_ylabel(r"$|S_{ab}(k)|$")
    ax.legend(
        fontsize="x-small",
        title=r"solid: full, dashed: 1/k$^2$, dotted: k$\to\infty$",
        title_fontsize="x-small",
    )
    return ax


def figure_structure_factors(ds: xr.Dataset) -> Figure:
    """S(k) of the driven gas against its 1/k^2 and equilibrium limits."""
    fig = Figure(figsize=(5.6, 4.2), layout="constrained")
    plot_structure_factors(ds, ax=fig.add_subplot())
    return fig


def _run_config(ds: xr.Dataset) -> dict[str, Any]:
    """The run's configuration as stored in ``config_toml`` (empty if absent)."""
    import tomllib

    try:
        return tomllib.loads(str(ds.attrs["config_toml"]))
    except (KeyError, tomllib.TOMLDecodeError):
        return {}


def _run_geometry(ds: xr.Dataset) -> tuple[Box | None, list[Intruder]]:
    """The box and intruders of a simulation result, from its stored configuration."""
    from drivengas.config import IntruderSpec

    config = _run_config(ds)
    side = config.get("system", {}).get("box")
    if side is None:
        return None, []
    d = int(config.get("system", {}).get("dimensions", 2))
    sides = [side] * d if isinstance(side, int | float) else side  # a 3D box: (lx, ly, lz)
    shapes = [IntruderSpec(**spec).to_geometry() for spec in config.get("intruders", [])]
    return Box(*(float(v) for v in sides)), shapes


def _particle_measure(ds: xr.Dataset) -> float:
    """The area pi (a disk) or the volume 4 pi / 3 (a sphere) of a gas particle [R^2 or R^3]."""
    return 4.0 * math.pi / 3.0 if int(ds.attrs.get("dimensions", 2)) == 3 else math.pi


def time_axis(ds: xr.Dataset, name: str) -> tuple[np.ndarray, str]:
    """Times of coordinate ``name`` in R sqrt(m / T_MF) and the axis label.

    Results store times in R sqrt(m/E), E the unit of ``system.temperature``;
    with the run's T_MF known the axis is in its natural unit.
    """
    t = ds[name].values
    t_mf = ds.attrs.get("t_mf")
    if t_mf is None:
        return t, r"$t$ [$R\sqrt{m/E}$], $E$: unit of system.temperature"
    return t * np.sqrt(float(t_mf)), r"$t$ [$R\sqrt{m/T_{\rm MF}}$]"


def plot_temperature_series(ds: xr.Dataset, ax: Axes | None = None) -> Axes:
    """T(t) / T_MF of a simulation from its random start (paper Fig. 2a), steady mean dashed."""
    ax = _axes(ax)
    t, label = time_axis(ds, "sample_time")
    ax.plot(t, ds["temperature"].values, color="tab:blue", linewidth=0.8)
    steady = ds.attrs.get("temperature")
    if steady is not None:
        ax.axhline(float(steady), color="0.3", linestyle="--", linewidth=1, label="steady mean")
        ax.legend(fontsize="small")
    ax.set_xlabel(label)
    ax.set_ylabel(r"$T / T_{\rm MF}$")
    return ax


def _force_component(ds: xr.Dataset, intruder: int) -> tuple[np.ndarray, str]:
    """Series of the force on ``intruder`` [T_MF/R] and its symbol.

    With two intruders: along A -> B (the paper's F, the summary's
    ``force_x``); otherwise along the box's x axis.
    """
    from drivengas.geometry import label

    force = ds["force"].isel(intruder=intruder).values
    name = label(intruder)
    axis = ds.attrs.get("pair_axis")
    if ds.sizes.get("intruder", 0) == 2 and axis is not None:
        return force @ np.asarray(axis, dtype=float), rf"$F_{name}$ along A$\to$B"
    return force[:, 0], rf"$F_{{{name},x}}$ (box frame)"


def _too_short(ax: Axes, n: int) -> None:
    """The visible note on a force panel whose series is too short for statistics."""
    from drivengas.analysis.statistics import MIN_INTERVALS_FOR_FIT

    ax.text(
        0.5, 0.5, f"too short for statistics:\n{n} intervals (a fit needs {MIN_INTERVALS_FOR_FIT})",
        transform=ax.transAxes, ha="center", va="center", color="tab:red", fontsize="medium",
        bbox={"facecolor": "white", "edgecolor": "tab:red", "alpha": 0.85},
    )  # fmt: skip


def plot_force_series(ds: xr.Dataset, ax: Axes | None = None, intruder: int = 1) -> Axes:
    """Force on one intruder per interval against time (paper Fig. 2b), its mean in red.

    With two intruders the force is along A -> B, else along the box's x
    axis; a series shorter than MIN_INTERVALS_FOR_FIT intervals says so.
    """
    from drivengas.analysis.statistics import MIN_INTERVALS_FOR_FIT

    ax = _axes(ax)
    f, symbol = _force_component(ds, intruder)
    t, label = time_axis(ds, "interval_end")
    ax.plot(t, f, color="tab:gray", linewidth=0.6, marker="." if f.size < 50 else None)
    if f.size:
        mean = float(np.mean(f))
        ax.axhline(mean, color="tab:red", linewidth=1, label=f"mean {mean:.3g}")
        ax.legend(fontsize="x-small", loc="upper right")
    if f.size < MIN_INTERVALS_FOR_FIT:
        _too_short(ax, f.size)
    ax.set_xlabel(label)
    ax.set_ylabel(rf"{symbol} [$T_{{\rm MF}}/R$]")
    return ax


def plot_force_distribution(ds: xr.Dataset, ax: Axes | None = None, intruder: int = 1) -> Axes:
    """Distribution of the per-interval force with its Gaussian fit (paper Fig. 2c).

    Below MIN_INTERVALS_FOR_FIT intervals: the histogram alone, no fit, and a note.
    """
    from drivengas.analysis.statistics import MIN_INTERVALS_FOR_FIT, gaussian_fit

    ax = _axes(ax)
    f, symbol = _force_component(ds, intruder)
    if f.size >= 2:
        ax.hist(f, bins=max(10, int(np.sqrt(f.size))), density=True, color="0.75")
    if f.size >= MIN_INTERVALS_FOR_FIT:
        mean, sd = gaussian_fit(f)
        grid = np.linspace(mean - 4 * sd, mean + 4 * sd, 200)
        gauss = np.exp(-0.5 * ((grid - mean) / sd) ** 2) / (sd * np.sqrt(2 * np.pi))
        ax.plot(grid, gauss, "k--", label=f"Gaussian: mean {mean:.3g}, sd {sd:.3g}")
        ax.legend(fontsize="x-small", title=f"{f.size} intervals", title_fontsize="x-small")
    else:
        _too_short(ax, f.size)
    ax.set_xlabel(rf"{symbol} [$T_{{\rm MF}}/R$]")
    ax.set_ylabel("probability density")
    return ax


def sonine_component(u: np.ndarray) -> np.ndarray:
    """The second Sonine polynomial of one velocity component u [sqrt(T/m)]: u^4/8 - 3u^2/4 + 3/8.

    A d-dimensional distribution G(c) [1 + a2 S2(c^2)] has, for each
    component, the one-dimensional marginal G(u) [1 + a2 S2_1(u^2 / 2)]
    with the same a2 (its kurtosis is 3 (1 + a2) in every dimension), and
    S2_1(x) = x^2/2 - 3x/2 + 3/8 in x = u^2/2 is this polynomial.
    """
    return u**4 / 8.0 - 0.75 * u**2 + 0.375


def _unit_gaussian(u: np.ndarray) -> np.ndarray:
    """The density of a component of unit variance, exp(-u^2/2) / sqrt(2 pi)."""
    return np.exp(-0.5 * u**2) / math.sqrt(2.0 * math.pi)


def plot_velocity_distribution(ds: xr.Dataset, ax: Axes | None = None) -> Axes:
    """The distribution of a velocity component against the Gaussian, on a log scale.

    ``velocity_pdf`` of the run (components in units of their thermal speed
    sqrt(T/m)), the unit Gaussian, and the Gaussian with the first Sonine
    correction of the measured a2 (:func:`sonine_component`).
    """
    ax = _axes(ax)
    u = ds["velocity"].values
    pdf = ds["velocity_pdf"].values
    gauss = _unit_gaussian(u)
    seen = pdf > 0
    ax.semilogy(u[seen], pdf[seen], "o", ms=2.5, color="tab:blue", label="measured")
    ax.semilogy(u, gauss, "k--", lw=0.9, label="Gaussian")
    a2 = float(ds.attrs.get("a2", math.nan))
    if math.isfinite(a2):
        ax.semilogy(u, gauss * (1.0 + a2 * sonine_component(u)), color="tab:red", lw=0.9,
                    label=rf"Sonine, $a_2$ = {a2:.4f}")  # fmt: skip
    ax.set_ylim(max(float(pdf[seen].min()) if seen.any() else 1e-6, 1e-7) / 2, 1.0)
    ax.set_xlabel(r"velocity component $c_i$ [$\sqrt{T/m}$]")
    ax.set_ylabel("probability density")
    ax.legend(fontsize="x-small")
    return ax


def plot_velocity_deviation(ds: xr.Dataset, ax: Axes | None = None) -> Axes:
    """The velocity distribution's deviation from the Gaussian, P(c_i) / G(c_i) - 1.

    Against a2 S2(c_i) (:func:`sonine_component`) of the measured a2 and of
    van Noije & Ernst's (``a2_theory``), in the bins of at least 400 counts
    (a Poisson error of 5 % or less; ``velocity_counts``).
    """
    ax = _axes(ax)
    u = ds["velocity"].values
    pdf = ds["velocity_pdf"].values
    counts = ds["velocity_counts"].values
    gauss = _unit_gaussian(u)
    keep = counts >= 400
    ratio = pdf[keep] / gauss[keep]
    ax.errorbar(u[keep], ratio - 1.0, yerr=ratio / np.sqrt(counts[keep]), fmt="o", ms=2.5,
                color="tab:blue", label="measured")  # fmt: skip
    grid = np.linspace(float(u[keep].min()), float(u[keep].max()), 200) if keep.any() else u
    for key, style, name in (("a2", "-", "measured"), ("a2_theory", ":", "van Noije & Ernst")):
        a2 = float(ds.attrs.get(key, math.nan))
        if math.isfinite(a2):
            ax.plot(grid, a2 * sonine_component(grid), style, color="tab:red", lw=0.9,
                    label=rf"$a_2 S_2$, {name} $a_2$ = {a2:.4f}")  # fmt: skip
    ax.axhline(0.0, color="0.6", lw=0.7)
    ax.set_xlabel(r"velocity component $c_i$ [$\sqrt{T/m}$]")
    ax.set_ylabel(r"$P(c_i)\,/\,G(c_i) - 1$")
    ax.legend(fontsize="x-small")
    return ax


def _energy_power(units: str) -> int:
    """Power of the energy unit in a units string: 'E^2 R^2' -> 2, 'E R^2/m' -> 1, '1/R^2' -> 0."""
    if "E^2" in units or "T_MF^2" in units:
        return 2
    return 1 if "E" in units or "T_MF" in units else 0


def plot_structure_comparison(
    measured: xr.Dataset,
    predicted: xr.Dataset | None = None,
    ax: Axes | None = None,
    components: Sequence[str] = ("nn", "nT", "tt", "ll"),
) -> Axes:
    """Measured |S(k)| (points with error bars) against the theory's full S(k) (lines).

    Both in T_MF units: a measured S in the unit E of ``system.temperature``
    is divided by T_MF [E] to its power (the result's ``t_mf``), the unit the
    theory's S is in.  S_nT is negative; magnitudes are drawn.
    """
    ax = _axes(ax)
    cmap = mpl.colormaps["tab10"]
    t_mf = measured.attrs.get("t_mf")
    # values above their errors set the lower limit: S_nT at large k is noise about
    # zero, and its error bars would otherwise stretch the axis over decades
    significant: list[np.ndarray] = []
    for c, name in enumerate(components):
        var = f"S_{name}"
        if var not in measured:
            continue
        units = str(measured[var].attrs.get("units", ""))
        power = _energy_power(units)
        scale = float(t_mf) ** power if t_mf is not None else 1.0
        shown = units.replace("E", "T_MF") if t_mf is not None else units
        symbol = f"|{var}|" if name == "nT" else var
        values = np.abs(measured[var].values) / scale
        errors = measured[f"{var}_err"].values / scale
        significant.append(values[(values > errors) & (values > 0)])
        ax.errorbar(
            measured["k"].values,
            values,
            yerr=errors,
            fmt="o",
            markersize=3,
            color=cmap(c),
            label=f"{symbol} [{shown}]",
        )
        if predicted is not None and var in predicted:
            ax.plot(
                predicted["k"].values,
                np.abs(predicted[var].sel(model="full").values),
                color=cmap(c),
            )
    ax.set_xscale("log")
    ax.set_yscale("log")
    plain_log_ticks(ax.xaxis, measured["k"].values)  # k spans less than a decade
    shown_values = np.concatenate(significant) if significant else np.empty(0)
    if shown_values.size:
        ax.set_ylim(bottom=0.3 * float(shown_values.min()))
    ax.set_xlabel(r"$k$ [$1/R$]")
    ax.set_ylabel(r"$|S_{ab}(k)|$")
    title = "points: measured, lines: theory" if predicted is not None else "measured"
    ax.legend(fontsize="x-small", title=title, title_fontsize="x-small", ncols=2)
    return ax


def _draw_intruders(ax: Axes, box: Box, intruders: Sequence[Intruder]) -> None:
    """Intruders as grey shapes labelled A, B, ..., periodic images included, clipped to the box."""
    from matplotlib.patches import Ellipse as EllipsePatch

    from drivengas.geometry import label

    for i, body in enumerate(intruders):
        if isinstance(body, Disk):
            w = h = 2 * body.radius
            angle = 0.0
        else:
            w, h, angle = 2 * body.a, 2 * body.b, float(np.degrees(body.theta))
        for sx in (-box.lx, 0.0, box.lx):
            for sy in (-box.ly, 0.0, box.ly):
                ax.add_patch(
                    EllipsePatch(
                        (body.x + sx, body.y + sy), w, h, angle=angle,
                        facecolor="0.55", edgecolor="k", linewidth=0.8, zorder=3,
                    )
                )  # fmt: skip
        ax.text(body.x, body.y, label(i), color="white", ha="center", va="center", zorder=4)
    ax.set_xlim(0, box.lx)
    ax.set_ylim(0, box.ly)


def plot_field_map(ds: xr.Dataset, name: str = "density_map", ax: Axes | None = None) -> Axes:
    """A density or temperature map of the gas, with the intruders drawn over it.

    Bins no disk ever entered (inside and at the rims of the intruders) are
    grey in either map: the temperature is undefined there and the density
    zero, and both maps show them alike.
    """
    ax = _axes(ax)
    var = ds[name]
    values = var.values
    if "density_map" in ds:
        values = np.where(ds["density_map"].values > 0, values, np.nan)
    cmap = mpl.colormaps["viridis"].with_extremes(bad="0.8")
    mesh = ax.pcolormesh(ds["x"].values, ds["y"].values, values, shading="nearest", cmap=cmap)
    cbar = ax.figure.colorbar(mesh, ax=ax)
    cbar.set_label(f"{var.attrs.get('long_name', name)} [{var.attrs.get('units', '')}]")
    box, intruders = _run_geometry(ds)
    if box is not None:
        _draw_intruders(ax, box, intruders)
    ax.set_aspect("equal")
    ax.set_xlabel(r"$x$ [$R$]")
    ax.set_ylabel(r"$y$ [$R$]")
    return ax


def _simulation_title(ds: xr.Dataset) -> str:
    """N, phi_gas, alpha, alpha_wall, dt, run length and seed of a result, on one line."""
    config = _run_config(ds)
    system, bath, run = (config.get(s, {}) for s in ("system", "bath", "run"))
    attrs = ds.attrs
    alpha = attrs.get("alpha", system.get("alpha"))
    alpha_wall = attrs.get("alpha_wall", system.get("alpha_wall", alpha))
    parts = [
        f"$N$ = {attrs.get('n_particles', system.get('n_particles'))}",
        rf"$\phi_{{\rm gas}}$ = {float(attrs['phi_gas']):.4f}" if "phi_gas" in attrs else None,
        rf"$\alpha$ = {alpha:g}" if alpha is not None else None,
        rf"$\alpha_{{\rm wall}}$ = {alpha_wall:g}" if alpha_wall is not None else None,
        rf"$\Delta t$ = {bath['dt']:g} mean free times" if "dt" in bath else None,
        f"run {run['equilibration']:g} + {run['collisions_per_particle']:g} collisions per "
        f"particle ({ds.sizes.get('interval', 0)} intervals of {run['interval']:g})"
        if {"equilibration", "collisions_per_particle", "interval"} <= run.keys()
        else None,
        f"seed {attrs.get('seed', run.get('seed'))}",
    ]
    return ", ".join(p for p in parts if p is not None)


def plot_surface_profiles(
    ds: xr.Dataset, name: str = "density_profile", ax: Axes | None = None
) -> Axes:
    """``density_profile`` or ``temperature_profile`` against the surface distance, per intruder.

    The density is drawn relative to the gas's mean density N / free area
    (``ds.attrs["phi_gas"] / pi``) when the result has it.
    """
    ax = _axes(ax)
    d = ds["surface_distance"].values
    scale, unit = 1.0, ds[name].attrs.get("units", "")
    if name == "density_profile" and "phi_gas" in ds.attrs:
        scale, unit = float(ds.attrs["phi_gas"]) / _particle_measure(ds), "n_gas"
    for i, intruder in enumerate(ds["intruder"].values):
        value = ds[name].isel(intruder=i).values / scale
        error = ds[f"{name}_err"].isel(intruder=i).values / scale
        ax.errorbar(d, value, yerr=error, fmt="o-", ms=2.5, lw=0.8, capsize=0,
                    label=f"{intruder}")  # fmt: skip
    steady = float(ds.attrs.get("temperature", 1.0)) if unit != "n_gas" else 1.0
    ax.axhline(steady, color="0.6", lw=0.7, ls=":")  # n_gas, or the steady T_s
    ax.set_xscale("log")
    plain_log_ticks(ax.xaxis, d)
    ax.set_xlabel(r"distance of the centre from the surface $d$ [$R$] (contact: 1)")
    label = r"$n(d)\,/\,n_{\rm gas}$" if unit == "n_gas" else rf"$T(d)$ [{unit}]"
    ax.set_ylabel(label)
    ax.legend(title="intruder", fontsize="small")
    return ax


def _axis_pair(ds: xr.Dataset) -> list[tuple[str, float, float]]:
    """A run's two intruders on its axis: (name, centre, half-chord along A -> B) [R], or none."""
    box, intruders = _run_geometry(ds)
    if box is None or len(intruders) != 2:
        return []
    a, b = intruders
    d = np.array(b.center) - np.array(a.center)
    d -= np.round(d / box.sides) * box.sides
    e = d / np.linalg.norm(d)
    half = 0.5 * float(np.linalg.norm(d))
    pair = []
    for name_of, centre, shape in (("A", -half, a), ("B", half, b)):
        if isinstance(shape, Sphere):
            reach = shape.radius
        else:
            c1, c2, c3 = shape.quadratic_form  # the shape's half-chord along e
            reach = 1.0 / math.sqrt(c1 * e[0] ** 2 + 2 * c3 * e[0] * e[1] + c2 * e[1] ** 2)
        pair.append((name_of, centre, reach))
    return pair


def plot_axis_profile(
    ds: xr.Dataset, name: str = "axis_density", ax: Axes | None = None, merge: int = 4
) -> Axes:
    """``axis_density`` or ``axis_temperature`` along A -> B, the intruders' extents shaded.

    ``merge`` neighbouring bins are drawn as one (by their free areas, and for
    the temperature by their disks), so that a short run reads; the view is
    the pair and 25 R either side of it.  Bins within 1 R of an intruder's
    surface along the axis are not drawn (shaded lighter): no centre lies
    there, while their free area, in which ``axis_density`` (like
    ``phi_gas``) is defined, includes that band, so that their density
    would read as a depletion the gas does not have.
    """
    ax = _axes(ax)
    x = ds["axis_position"].values
    pair = _axis_pair(ds)
    bin_width = float(np.diff(x[:2])[0]) if x.size > 1 else 0.0
    excluded = np.zeros(x.size, dtype=bool)
    for _, centre, reach in pair:
        excluded |= np.abs(x - centre) - 0.5 * bin_width < reach + 1.0
    area = np.where(excluded, 0.0, np.nan_to_num(ds["axis_bin_area"].values))
    n = ds["axis_density"].values
    weight = area * np.nan_to_num(n) if name == "axis_temperature" else area
    value = np.nan_to_num(ds[name].values)
    error = np.nan_to_num(ds[f"{name}_err"].values)
    k = max(1, int(merge))
    cut = (x.size // k) * k
    groups = weight[:cut].reshape(-1, k)
    total = groups.sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        merged = np.where(total > 0, (groups * value[:cut].reshape(-1, k)).sum(axis=1) / total,
                          np.nan)  # fmt: skip
        merged_err = np.sqrt(((groups * error[:cut].reshape(-1, k)) ** 2).sum(axis=1)) / total
    centres = x[:cut].reshape(-1, k).mean(axis=1)
    scale, unit = 1.0, ds[name].attrs.get("units", "")
    if name == "axis_density" and "phi_gas" in ds.attrs:
        scale, unit = float(ds.attrs["phi_gas"]) / _particle_measure(ds), "n_gas"
    ax.errorbar(centres, merged / scale, yerr=merged_err / scale, fmt="o-", ms=2.5, lw=0.8)
    view = float(np.abs(x).max())
    for name_of, centre, reach in pair:
        ax.axvspan(centre - reach - 1.0, centre + reach + 1.0, color="0.93", zorder=0)
        ax.axvspan(centre - reach, centre + reach, color="0.85", zorder=0)
        ax.text(centre, 0.97, name_of, transform=ax.get_xaxis_transform(), ha="center",
                va="top", fontsize="small")  # fmt: skip
    if pair:
        view = min(view, abs(pair[1][1]) + max(reach for _, _, reach in pair) + 25.0)
    ax.set_xlim(-view, view)
    steady = float(ds.attrs.get("temperature", 1.0)) if unit != "n_gas" else 1.0
    ax.axhline(steady, color="0.6", lw=0.7, ls=":")
    width = k * bin_width
    ax.set_xlabel(rf"position along A$\to$B from the midpoint [$R$] (bins of {width:g} $R$)")
    ylabel = r"$n\,/\,n_{\rm gas}$ on the axis" if unit == "n_gas" else f"T on the axis [{unit}]"
    ax.set_ylabel(ylabel)
    return ax


def plot_pair_correlation(ds: xr.Dataset, ax: Axes | None = None) -> Axes:
    """g(r) of the gas with its extrapolated contact value and the Enskog chi(phi_gas) marked."""
    ax = _axes(ax)
    r = ds["r"].values
    keep = r >= 1.9
    ax.plot(r[keep], ds["pair_correlation"].values[keep], lw=0.9, label="measured g(r)")
    value = ds.attrs.get("contact_value")
    if value is not None and np.isfinite(float(value)):
        error = float(ds.attrs.get("contact_value_err", float("nan")))
        ax.errorbar([2.0], [float(value)], yerr=[error], fmt="o", color="C0", ms=4,
                    label=f"contact value {float(value):.3f}")  # fmt: skip
    if "phi_gas" in ds.attrs:
        from drivengas.theory import enskog

        theory = enskog.for_dimensions(int(ds.attrs.get("dimensions", 2)))
        chi = float(theory.contact_value(float(ds.attrs["phi_gas"])))
        ax.plot([2.0], [chi], marker="*", ms=9, color="C3", ls="none",
                label=rf"Enskog $\chi(\phi_{{\rm gas}})$ = {chi:.3f}")  # fmt: skip
    ax.axhline(1.0, color="0.6", lw=0.7, ls=":")
    ax.set_xlabel(r"$r$ [$R$] (contact: 2)")
    ax.set_ylabel(r"$g(r)$")
    ax.legend(fontsize="small")
    return ax


def figure_profiles(ds: xr.Dataset) -> Figure:
    """The gas at the intruders: n(d) and T(d) from each surface, the axis of a pair, g(r)."""
    fig = Figure(figsize=(13.0, 7.8), layout="constrained")
    fig.suptitle(_simulation_title(ds), fontsize="medium")
    axes = fig.subplots(2, 3)
    plot_surface_profiles(ds, "density_profile", ax=axes[0, 0])
    plot_surface_profiles(ds, "temperature_profile", ax=axes[1, 0])
    if "axis_density" in ds:
        plot_axis_profile(ds, "axis_density", ax=axes[0, 1])
        plot_axis_profile(ds, "axis_temperature", ax=axes[1, 1])
    else:
        for ax in axes[:, 1]:
            ax.text(0.5, 0.5, "axis profiles: two intruders only", ha="center", va="center")
            ax.set_axis_off()
    if "pair_correlation" in ds:
        plot_pair_correlation(ds, ax=axes[0, 2])
    else:
        axes[0, 2].set_axis_off()
    axes[1, 2].set_axis_off()
    return fig


def figure_simulation(ds: xr.Dataset, predicted: xr.Dataset | None = None) -> Figure:
    """Overview of one run: T(t), force series and distribution (Fig. 2), S(k), maps.

    The force panels show B along A -> B with two intruders, else A along
    the box's x axis; ``predicted`` (:func:`~drivengas.theory.figures.structure_factor_curves`)
    adds the theory's S(k) to the measured one.  The velocity distribution
    and its deviation from the Gaussian take the first two panels left
    free (no intruders, no S(k), no maps: three dimensions); a run with
    neither intruders nor S(k) gets one row.
    """
    n_intruders = ds["force"].sizes.get("intruder", 0)
    two_rows = bool(n_intruders) or "S_nn" in ds or "density_map" in ds
    fig = Figure(figsize=(13.0, 7.8 if two_rows else 4.2), layout="constrained")
    fig.suptitle(_simulation_title(ds), fontsize="medium")
    axes = fig.subplots(2 if two_rows else 1, 3, squeeze=False)
    plot_temperature_series(ds, ax=axes[0, 0])
    free = []  # panels with nothing of their own, in reading order
    intruder = 1 if n_intruders == 2 else 0
    if n_intruders:
        plot_force_series(ds, ax=axes[0, 1], intruder=intruder)
        plot_force_distribution(ds, ax=axes[0, 2], intruder=intruder)
    else:
        free += [axes[0, 1], axes[0, 2]]
    if two_rows:
        if "S_nn" in ds:
            plot_structure_comparison(ds, predicted, ax=axes[1, 0])
        else:
            free.append(axes[1, 0])
        if "density_map" in ds:
            plot_field_map(ds, "density_map", ax=axes[1, 1])
            plot_field_map(ds, "temperature_map", ax=axes[1, 2])
        else:
            free += [axes[1, 1], axes[1, 2]]
    if "velocity_counts" in ds and len(free) >= 2:
        plot_velocity_distribution(ds, ax=free.pop(0))
        plot_velocity_deviation(ds, ax=free.pop(0))
    for ax in free:
        if not n_intruders and ax in axes[0, 1:]:
            ax.text(0.5, 0.5, "no intruders: no force", ha="center", va="center")
        ax.set_axis_off()
    return fig


def plot_layout(intruders: Sequence[Intruder], box: Box, ax: Axes | None = None) -> Axes:
    """The intruders in the periodic box (the paper's Figs. 1 and 4), labelled A, B, ..."""
    from matplotlib.patches import Ellipse as EllipsePatch
    from matplotlib.patches import Rectangle

    from drivengas.geometry import label

    ax = _axes(ax)
    ax.add_patch(Rectangle((0, 0), box.lx, box.ly, fill=False, edgecolor="0.4"))
    for i, body in enumerate(intruders):
        if isinstance(body, Disk):
            w = h = 2 * body.radius
            angle = 0.0
        elif isinstance(body, Ellipse):
            w, h, angle = 2 * body.a, 2 * body.b, float(np.degrees(body.theta))
        for sx in (-box.lx, 0.0, box.lx):
            for sy in (-box.ly, 0.0, box.ly):
                ax.add_patch(
                    EllipsePatch(
                        (body.x + sx, body.y + sy), w, h, angle=angle, color="0.3", alpha=0.8
                    )
                )
        ax.text(body.x, body.y, label(i), color="white", ha="center", va="center")
    ax.set_xlim(0, box.lx)
    ax.set_ylim(0, box.ly)
    ax.set_aspect("equal")
    ax.set_xlabel(r"$x$ [$R$]")
    ax.set_ylabel(r"$y$ [$R$]")
    return ax


def _per_structure(ds: xr.Dataset, draw: Any, width: float = 4.2, **kw: Any) -> Figure:
    structures = _structures(ds, None)
    fig = Figure(figsize=(width * len(structures), 3.6), layout="constrained")
    axes = fig.subplots(1, len(structures), squeeze=False)[0]
    for ax, s in zip(axes, structures, strict=True):
        draw(ds, ax=ax, structures=[s], **kw)
    return fig


def figure_force_vs_distance(ds: xr.Dataset) -> Figure:
    """Fig. 3a: one panel per structure reading (their magnitudes differ by ~100)."""
    return _per_structure(ds, plot_force_vs_distance)


def figure_force_vs_phi(ds: xr.Dataset) -> Figure:
    """Fig. 3b: one panel per structure reading."""
    return _per_structure(ds, plot_force_vs_phi)


def figure_force_vs_eccentricity(ds: xr.Dataset) -> Figure:
    """Fig. 5: (a) against the eccentricity, (b) against b."""
    fig = Figure(figsize=(8.4, 3.6), layout="constrained")
    left, right = fig.subplots(1, 2)
    plot_force_vs_eccentricity(ds, ax=left, x="eccentricity")
    plot_force_vs_eccentricity(ds, ax=right, x="b")
    return fig


def figure_force_vs_orientation(ds: xr.Dataset) -> Figure:
    """Fig. 6: one panel per structure reading."""
    return _per_structure(ds, plot_force_vs_orientation)


def figure_orientation_map(ds: xr.Dataset) -> Figure:
    """Fig. 7."""
    fig = Figure(figsize=(5.2, 4.4), layout="constrained")
    plot_orientation_map(ds, ax=fig.add_subplot())
    return fig


def figure_transition_diagram(ds: xr.Dataset) -> Figure:
    """phi_c(alpha, D_AB)."""
    fig = Figure(figsize=(5.6, 4.2), layout="constrained")
    plot_transition_diagram(ds, ax=fig.add_subplot())
    return fig


def plot_finite_size(
    ds: xr.Dataset, dimensions: int, structure: str, ax: Axes | None = None
) -> Axes:
    """Force on B against the box side L / D_AB on a log axis, one dimension and reading.

    In 2D with the asymptotic slope dF/d ln L = -A R_I / pi as a dotted line
    through the last point; in 3D with the extrapolated limit dashed
    (:func:`drivengas.theory.figures.finite_size`).
    """
    ax = _axes(ax)
    ratio = ds["ratio"].values
    force = ds["force"].sel(dimensions=dimensions, structure=structure).values
    ax.semilogx(ratio, force, marker="o", markersize=3, **_style(structure))
    if dimensions == 2:
        slope = float(ds["log_slope_2d"])
        guide = force[-1] + slope * np.log(ratio / ratio[-1])
        label = r"slope $-A R_I/\pi$ per $\ln L$"
        ax.semilogx(ratio, guide, color="0.3", linestyle=":", linewidth=1, label=label)
    else:
        limit = float(ds["limit_3d"].sel(structure=structure))
        if np.isfinite(limit):
            ax.axhline(limit, color="0.3", linestyle="--", linewidth=1, label=r"$L\to\infty$")
    from matplotlib.ticker import NullFormatter

    ax.set_xticks(ratio, [f"{r:g}" for r in ratio])
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set_xlabel(r"$L / D_{AB}$")
    ax.set_ylabel(FORCE_LABEL)
    ax.set_title(f"{dimensions}D", fontsize="small")
    ax.legend(fontsize="x-small")
    return ax


def figure_finite_size(ds: xr.Dataset) -> Figure:
    """F(L) in 2D (top row: grows as ln L) and 3D (bottom: a limit), one column per reading."""
    structures = _structures(ds, None)
    fig = Figure(figsize=(4.2 * len(structures), 6.8), layout="constrained")
    axes = fig.subplots(2, len(structures), squeeze=False)
    for row, dimensions in enumerate((2, 3)):
        for ax, s in zip(axes[row], structures, strict=True):
            plot_finite_size(ds, dimensions, s, ax=ax)
    return fig


# -- snapshots of a trajectory (drivengas.trajectory) ------------------------------------

SNAPSHOT_COLORS: tuple[str, ...] = ("speed", "temperature", "none")
"""What a snapshot's disks are coloured by (:func:`plot_snapshot`)."""

LOCAL_TEMPERATURE_RADIUS = 5.0
"""Radius [R] of the neighbourhood whose kinetic temperature colours a disk.

At the reference density (phi = 0.24) a disk of 5 R around a gas disk holds
about six centres: local enough to show the cooling near the intruders,
enough disks for a temperature."""


def _frame_box(frame: xr.Dataset) -> Box:
    lx, ly = (float(s) for s in frame.attrs["box"][:2])
    return Box(lx, ly)


def _gas(frame: xr.Dataset) -> tuple[np.ndarray, np.ndarray]:
    """Gas positions in drivengas's frame [0, L) [R] and velocities [sqrt(E/m)], (N, 2) each."""
    from drivengas.trajectory import from_gsd_frame

    box = _frame_box(frame)
    gas = frame["typeid"].values == 0
    xy = from_gsd_frame(frame["position"].values[gas], (box.lx, box.ly))
    return xy, frame["velocity"].values[gas, :2].astype(float)


def local_temperature(
    positions: np.ndarray,
    velocities: np.ndarray,
    box: Box,
    radius: float = LOCAL_TEMPERATURE_RADIUS,
) -> np.ndarray:
    """Kinetic temperature of each disk's neighbourhood, m <|v - V|^2> / d [E] (d = 2 or 3).

    The mean is over the disks (or spheres, in a 3D box) whose centres lie
    within ``radius`` [R] of the particle's centre (periodic box; the
    particle itself included); V is the gas's mean velocity, so that a drift
    of the whole gas does not count as heat.
    """
    from scipy.spatial import cKDTree

    sides = np.array(box.sides)
    xy = np.mod(positions, sides)
    xy[xy >= sides] = 0.0  # mod can round up to the side itself
    c = velocities - velocities.mean(axis=0)
    energy = 0.5 * np.sum(c * c, axis=1)
    pairs = cKDTree(xy, boxsize=sides).query_pairs(radius, output_type="ndarray")
    n = len(xy)
    i, j = pairs[:, 0], pairs[:, 1]
    total = energy + np.bincount(i, energy[j], n) + np.bincount(j, energy[i], n)
    count = 1.0 + np.bincount(i, minlength=n) + np.bincount(j, minlength=n)
    return (2.0 / len(sides)) * total / count  # energy per particle = d T / 2


def snapshot_values(frame: xr.Dataset, color: str) -> tuple[np.ndarray | None, str]:
    """The gas disks' colour values of ``color`` (:data:`SNAPSHOT_COLORS`) and their label.

    Speeds are in sqrt(T_MF/m) and temperatures in T_MF when the frame knows
    ``t_mf`` (the run's state point), else in sqrt(E/m) and E.
    """
    if color not in SNAPSHOT_COLORS:
        raise ValueError(f"color = {color!r} is not one of {', '.join(SNAPSHOT_COLORS)}")
    if color == "none":
        return None, ""
    xy, v = _gas(frame)
    t_mf = frame.attrs.get("t_mf")
    unit = 1.0 if t_mf is None else float(t_mf)
    energy = "E" if t_mf is None else r"T_{\rm MF}"
    if color == "speed":
        return np.hypot(v[:, 0], v[:, 1]) / np.sqrt(unit), rf"speed $|v|$ [$\sqrt{{{energy}/m}}$]"
    label = rf"local $T$ (disks within {LOCAL_TEMPERATURE_RADIUS:g} $R$) [${energy}$]"
    return local_temperature(xy, v, _frame_box(frame)) / unit, label


SNAPSHOT_COLOR_QUANTILE = 0.995
"""The colour scale ends at this quantile of the values: a few fast disks do not wash it out."""


def snapshot_norm(samples: Sequence[np.ndarray]) -> mpl.colors.Normalize:
    """Colour scale from 0 to the largest :data:`SNAPSHOT_COLOR_QUANTILE` of ``samples``."""
    tops = [float(np.quantile(v, SNAPSHOT_COLOR_QUANTILE)) for v in samples if len(v)]
    top = max(tops, default=1.0)
    return mpl.colors.Normalize(0.0, top if top > 0 else 1.0)


def _periodic_images(xy: np.ndarray, box: Box, margin: float) -> tuple[np.ndarray, np.ndarray]:
    """Centres plus the images of those within ``margin`` of a side; index of each's original."""
    parts, index = [xy], [np.arange(len(xy))]
    x, y = xy[:, 0], xy[:, 1]
    near = {
        (1, 0): x < margin, (-1, 0): x > box.lx - margin,
        (0, 1): y < margin, (0, -1): y > box.ly - margin,
    }  # fmt: skip
    for sx in (-1, 0, 1):
        for sy in (-1, 0, 1):
            if sx == sy == 0:
                continue
            mask = np.ones(len(xy), dtype=bool)
            if sx:
                mask &= near[(sx, 0)]
            if sy:
                mask &= near[(0, sy)]
            rows = np.flatnonzero(mask)
            parts.append(xy[rows] + [sx * box.lx, sy * box.ly])
            index.append(rows)
    return np.concatenate(parts), np.concatenate(index)


def _scale_length(side: float) -> float:
    """A round length (1, 2 or 5 x 10^k) of at most a fifth of ``side``."""
    top = side / 5.0
    k = 10.0 ** math.floor(math.log10(top))
    return max(m * k for m in (1.0, 2.0, 5.0) if m * k <= top)


def snapshot_title(frame: xr.Dataset) -> str:
    """N, phi_gas, alpha and the time of a trajectory frame, on one line.

    From the frame's attributes (the state point the trajectory or the run's
    ``result.nc`` holds); phi_gas, if absent, from the file's own box and
    intruders.
    """
    from drivengas.geometry import phi_gas
    from drivengas.trajectory import intruders_of

    attrs = frame.attrs
    phi = attrs.get("phi_gas")
    if phi is None:
        phi = phi_gas(frame_gas_count(frame), _frame_box(frame), intruders_of(frame))
    return frame_state_line(frame, float(phi), r"\phi")


def frame_gas_count(frame: xr.Dataset) -> int:
    """The number of gas particles of a trajectory frame (its attribute, else type 0's count)."""
    return int(frame.attrs.get("n_gas", int(np.sum(frame["typeid"].values == 0))))


def frame_state_line(frame: xr.Dataset, fraction: float, symbol: str) -> str:
    """N, the gas's packing fraction (LaTeX ``symbol``), alpha, the time and the frame, one line."""
    attrs = frame.attrs
    t = float(frame["time"])
    t_mf = attrs.get("t_mf")
    if t_mf is None:
        time_text = rf"$t$ = {t:.4g} $R\sqrt{{m/E}}$"
    else:
        time_text = rf"$t$ = {t * math.sqrt(float(t_mf)):.4g} $R\sqrt{{m/T_{{\rm MF}}}}$"
    parts = [
        f"$N$ = {frame_gas_count(frame)}",
        rf"${symbol}_{{\rm gas}}$ = {fraction:.4f}",
        rf"$\alpha$ = {float(attrs['alpha']):g}" if "alpha" in attrs else None,
        time_text,
        f"frame {int(frame['frame'])}" if "frame" in frame.coords else None,
    ]
    return ", ".join(p for p in parts if p is not None)


def plot_snapshot(
    frame: xr.Dataset,
    ax: Axes | None = None,
    color: str = "speed",
    norm: Any = None,
    cmap: str = "viridis",
) -> Axes:
    """The gas disks and the intruders of one trajectory frame, to scale, in the periodic box.

    Disks are circles of radius R coloured by ``color`` (:func:`snapshot_values`;
    ``"none"``: one colour), drawn with their periodic images where they
    cross a side; intruders are their shapes in grey, labelled A, B, ...; a
    colour bar and a scale bar go with them.  Coordinates are drivengas's,
    [0, Lx) x [0, Ly) [R] (the GSD file's centred frame shifted by L/2).

    Parameters
    ----------
    frame : xarray.Dataset
        One frame of :func:`drivengas.trajectory.read_trajectory` (``frames=k``).
    ax : Axes, optional
        Where to draw (default a new figure's).
    color : {"speed", "temperature", "none"}
        What colours the disks.
    norm : matplotlib.colors.Normalize, optional
        Colour scale (default :func:`snapshot_norm` of this frame); a movie
        fixes one for all its frames.
    cmap : str
        Colour map.

    Returns
    -------
    Axes
        With the gas collection's gid ``"gas"``, for updating it in place.
    """
    from matplotlib.collections import EllipseCollection

    from drivengas.trajectory import GAS_DIAMETER, intruders_of

    ax = _axes(ax)
    box = _frame_box(frame)
    xy, _ = _gas(frame)
    values, label = snapshot_values(frame, color)
    offsets, index = _periodic_images(xy, box, 0.5 * GAS_DIAMETER)
    disks = EllipseCollection(
        GAS_DIAMETER, GAS_DIAMETER, 0.0, units="xy", offsets=offsets,
        offset_transform=ax.transData, linewidths=0.0, gid="gas",
    )  # fmt: skip
    colour_disks(disks, values, index, norm, cmap)
    ax.add_collection(disks)
    _draw_intruders(ax, box, intruders_of(frame))
    return finish_frame_axes(ax, box, disks, values, label)


def colour_disks(disks: Any, values: Any, index: Any, norm: Any, cmap: str) -> None:
    """Colour a frame's disk collection by ``values[index]`` (one colour if ``values`` is None)."""
    if values is None:
        disks.set_facecolor("tab:blue")
        return
    disks.set_array(values[index])
    disks.set_cmap(cmap)
    disks.set_norm(snapshot_norm([values]) if norm is None else norm)


def finish_frame_axes(ax: Axes, box: Any, disks: Any, values: Any, label: str) -> Axes:
    """The frame of a snapshot: the box's outline, the colour bar, a scale bar, equal axes in R."""
    from matplotlib.patches import Rectangle
    from mpl_toolkits.axes_grid1.anchored_artists import AnchoredSizeBar

    ax.add_patch(Rectangle((0, 0), box.lx, box.ly, fill=False, edgecolor="k", linewidth=1.0))
    if values is not None:
        ax.figure.colorbar(disks, ax=ax, label=label, shrink=0.85, extend="max")
    length = _scale_length(min(box.lx, box.ly))
    ax.add_artist(
        AnchoredSizeBar(
            ax.transData, length, f"{length:g} $R$", "lower left", pad=0.4, borderpad=0.6,
            sep=3, size_vertical=0.01 * box.ly, frameon=True,
        )
    )  # fmt: skip
    ax.set_aspect("equal")
    ax.set_xlabel(r"$x$ [$R$]")
    ax.set_ylabel(r"$y$ [$R$]")
    return ax


def figure_snapshot(
    frame: xr.Dataset, color: str = "speed", norm: Any = None, title: str | None = None
) -> Figure:
    """One trajectory frame (:func:`plot_snapshot`) titled with its state point and time."""
    fig = Figure(figsize=(6.4, 5.6), layout="constrained")
    ax = plot_snapshot(frame, ax=fig.add_subplot(), color=color, norm=norm)
    ax.set_title(snapshot_title(frame) if title is None else title, fontsize="medium")
    return fig
