"""The suites of the paper's outlook: two spheres in 3D, and the force against the box size.

Contract: :func:`outputs` turns the finished studies of a
:class:`~drivengas.reproduce.plan.SphereSetup` (``--study three_dimensions``)
or a :class:`~drivengas.reproduce.plan.FiniteSizeSetup` (``--study
finite_size``) into data files, figures and the report's numbers, and
:func:`markdown` renders those numbers; :func:`drivengas.reproduce.reproduce`
plans, runs and resumes them as it does the paper's suite.

    OUT/data/sim_<study>.nc     each study merged
    OUT/data/table_<study>.nc   its combined values and theory (analysis.study_table)
    OUT/data/theory_*.nc        the theory's curves
    OUT/figures/*.png           the figures

Both compare (F_B - F_A)/2, which cancels the drag of a drifting gas, with
the theory's force on B along A -> B in each reading, by the chi^2 and the
verdict rules of :mod:`drivengas.reproduce.analysis`.  The 3D pair runs
equilibrium partners (``SphereSetup.equilibrium``) and, as the paper's
suite, compares ``full`` with the force and ``leading`` and
``nonequilibrium`` with the force minus its equilibrium part (the
``matched`` comparison; ``raw`` compares every reading with the force).
The box-size suite runs none: the structural force is short-ranged and
cancels in F(L_max) - F(L_min).  S(k) and the profiles are not measured
(``run.structure_every = 0``).

The force against the box size.  For each dimension the simulated force at
the largest box minus that at the smallest, F(L_max) - F(L_min), has the
error sqrt(e_max^2 + e_min^2) (independent runs); the L-dependence is
resolved when that difference exceeds
:data:`~drivengas.reproduce.analysis.VERDICT_SIGMAS` = 3 of its standard
errors with replicas of at least
:data:`~drivengas.analysis.statistics.MIN_INTERVALS_FOR_ERRORS` intervals.
The theory's difference is given in the same standard errors: what a run of
this length could resolve were the theory exact.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr
from matplotlib.figure import Figure
from matplotlib.ticker import NullFormatter

from drivengas import io
from drivengas.analysis.statistics import (
    MIN_INTERVALS_FOR_ERRORS,
    few_intervals_note,
    gaussian_fit,
)
from drivengas.reproduce import analysis, report
from drivengas.reproduce.plan import FiniteSizeSetup, Plan, SphereSetup
from drivengas.sweep import Sweep

REFERENCE_KEYS = ("force_x", "force_x_err", "force_antisymmetric", "force_antisymmetric_err",
                  "temperature", "temperature_err", "collision_temperature",
                  "collision_temperature_err", "a2", "a2_err", "z", "z_err")  # fmt: skip
EQUILIBRIUM_KEYS = ("force_equilibrium", "force_equilibrium_err", "force_nonequilibrium",
                    "force_nonequilibrium_err")  # fmt: skip
ROW_KEYS = ("force_antisymmetric", "force_antisymmetric_err", "force_x", "force_x_err",
            "n_replicas", "intervals", "temperature", "temperature_err")  # fmt: skip


def _finite(value: Any) -> float | None:
    value = float(value)
    return value if math.isfinite(value) else None


def _save(figures: Mapping[str, Figure], directory: Path) -> dict[str, str]:
    paths = {}
    for name, fig in figures.items():
        path = directory / f"{name}.png"
        with io.atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=120, format="png")
        paths[name] = f"figures/{name}.png"
    return paths


def _readings(table: xr.Dataset) -> list[str]:
    return [str(r) for r in table["reading"].values]


def _comparison(
    tables: Mapping[str, xr.Dataset], observables: Mapping[str, str] | str = "force_antisymmetric"
) -> dict[str, Any]:
    """chi^2 per reading, the pairs' separation, the decision and the verdict.

    ``observables`` as for :func:`drivengas.reproduce.analysis.reading_support`:
    ``force_antisymmetric`` for all (the ``raw`` comparison) or per reading
    (``matched``).
    """
    from drivengas.reproduce.run import _verdict

    kind = "raw" if isinstance(observables, str) else "matched"
    scatter = analysis.replica_scatter(tables)
    support = analysis.reading_support(tables, observables, error_scale=scatter["scale"])
    separation = analysis.reading_separation(tables, observables, scatter["scale"])
    decision = {"comparison": kind, **analysis.decide_reading(support, separation)}
    return {
        "support": support,
        "separation": separation,
        "decision": decision,
        "error_check": scatter,
        "verdict": _verdict(support, separation, decision),
    }


def _run_note(plan: Plan, interval: float, replicas: str) -> str:
    note = (
        f"simulation: {plan.collisions_per_particle:.0f} collisions per particle per replica "
        f"({replicas}), budget {plan.budget_minutes:g} min"
    )
    few = few_intervals_note(int(plan.collisions_per_particle // interval))
    return note + (f"; every error bar {few}" if few else "")


def outputs(
    setup: SphereSetup | FiniteSizeSetup,
    plan: Plan,
    sweeps: dict[str, Sweep],
    store: Path,
    out: Path,
    collisional_noise: bool,
) -> dict[str, Any]:
    """Tables, theory, figures and the report's numbers of a suite (module docstring)."""
    if isinstance(setup, SphereSetup):
        return _spheres(setup, plan, sweeps, store, out, collisional_noise)
    return _finite_size(setup, plan, sweeps, store, out, collisional_noise)


# --------------------------------------------------------------------------- 3D pair


def _resolved_etas(etas: np.ndarray, alpha: float, side: float) -> np.ndarray:
    """The volume fractions at which a cube of ``side`` [R] holds hydrodynamic modes.

    The theory's k-integral ends at k_max = 2 pi / max(l*, 2R)
    (:func:`drivengas.theory.spheres.k_max`); a dilute gas's l* exceeds a
    small box, and the theory has no force there.
    """
    from drivengas.theory import hydro, spheres

    keep = [
        eta for eta in etas
        if 2 * math.pi / spheres.k_max(
            hydro.HydroCoefficients.from_state(float(eta), alpha, dimensions=3)
        ) < side
    ]  # fmt: skip
    return np.asarray(keep, dtype=float)


def _spheres(
    setup: SphereSetup,
    plan: Plan,
    sweeps: dict[str, Sweep],
    store: Path,
    out: Path,
    noise: bool,
) -> dict[str, Any]:
    from drivengas.reproduce.run import (
        _replica_runs,
        _rows,
        pair_with_reference,
        study_tables,
        write_tables,
    )
    from drivengas.theory import figures, hard_spheres

    data_dir = out / "data"
    tables = study_tables(sweeps, store, data_dir, noise)
    pair_with_reference(tables, ("distance", "phi"), setup.equilibrium)
    write_tables(tables, data_dir, noise)
    ref = tables["reference"]
    eta_gas = float(ref["phi_gas"].values[0])
    n = setup.theory_points
    radius, side = setup.intruder_radius, setup.box
    theory = {
        "distance": figures.force_vs_distance(
            np.linspace(2 * radius + 0.5, 0.5 * side, n), phi_gas=eta_gas, alpha=setup.alpha,
            box_side=side, radius=radius, collisional_noise=noise, dimensions=3,
        ),
        "phi": figures.force_vs_phi(
            _resolved_etas(np.linspace(0.02, 0.45, n), setup.alpha, side), alpha=setup.alpha,
            distance=setup.distance, box_side=side, radius=radius, collisional_noise=noise,
            dimensions=3,
        ),
    }  # fmt: skip
    for name, ds in theory.items():
        io.write_dataset(ds, data_dir / f"theory_3d_{name}.nc", config={"curve": name})
    runs = _replica_runs(sweeps["reference"], store)
    pooled = [
        (run["force"].isel(intruder=1, component=0).values
         - run["force"].isel(intruder=0, component=0).values) / 2
        for run in runs
    ]  # fmt: skip
    sd = gaussian_fit(np.concatenate(pooled))[1] if pooled else math.nan
    readings = _readings(ref)
    reference: dict[str, Any] = {key: _finite(ref[key].values[0]) for key in REFERENCE_KEYS}
    intervals, replicas = int(ref["intervals"].values[0]), int(ref["n_replicas"].values[0])
    err = reference["force_antisymmetric_err"]
    theory_ref = {r: float(ref["theory_force"].values[i, 0]) for i, r in enumerate(readings)}
    reference.update(
        eta_gas=eta_gas,
        n_particles=int(ref["n_particles"].values[0]),
        distance=setup.distance,
        box=setup.box,
        intruder_radius=setup.intruder_radius,
        alpha=setup.alpha,
        force_antisymmetric_sd=_finite(sd),
        intervals=intervals,
        replicas=replicas,
        intervals_per_replica=intervals // max(1, replicas),
        a2_theory=float(hard_spheres.sonine_a2(setup.alpha)),
        theory=theory_ref,
        # how far each reading's prediction is from zero, in standard errors of the
        # simulated value: what the state was chosen to resolve (>= 5 for `leading`)
        theory_sigmas={r: (abs(v) / err if err else None) for r, v in theory_ref.items()},
        deviation_sigmas={
            r: ((reference["force_antisymmetric"] - v) / err if err else None)
            for r, v in theory_ref.items()
        },
    )
    eq_keys = EQUILIBRIUM_KEYS if setup.equilibrium else ()
    for key in eq_keys:
        reference[key] = _finite(ref[key].values[0])
    force_tables = {k: tables[k] for k in ("reference", "distance", "phi")}
    comparisons: dict[str, dict[str, Any]] = {"raw": _comparison(force_tables)}
    if setup.equilibrium:
        # each reading against what it describes: full includes the equilibrium part
        # of the pressure fluctuations, leading and nonequilibrium leave it out
        matched = {r: "force_antisymmetric" if r == "full" else "force_nonequilibrium"
                   for r in readings}  # fmt: skip
        comparisons["matched"] = _comparison(force_tables, matched)
    kind = "matched" if setup.equilibrium else "raw"
    numbers: dict[str, Any] = {
        "setup": setup.to_dict(),
        "plan": plan.to_dict(),
        "plan_text": plan.describe(setup),
        "reference": reference,
        "distance": _rows(tables["distance"], ("distance", "n_particles", *ROW_KEYS, *eq_keys)),
        "phi": _rows(tables["phi"], ("phi_gas", "n_particles", *ROW_KEYS, *eq_keys)),
        "comparisons": comparisons,
        **comparisons[kind],
    }
    note = _run_note(
        plan, setup.interval,
        f"{setup.replicas} replicas per state point, {setup.reference_replicas} at the reference",
    )  # fmt: skip
    made = {
        "force_vs_distance_3d": report.figure_force_curve(
            tables["distance"], theory["distance"], "distance", r"$D_{AB}$ [$R$]", note
        ),
        "force_vs_phi_3d": report.figure_force_curve(
            tables["phi"], theory["phi"], "phi", r"volume fraction $\eta_{\rm gas}$", note
        ),
    }
    numbers["figures"] = _save(made, out / "figures")
    return numbers


# --------------------------------------------------------------------------- box size


def _theory_line(setup: FiniteSizeSetup, dimensions: int, noise: bool) -> xr.Dataset:
    """The theory's F(L) at the suite's geometry in ``dimensions`` (figures.finite_size)."""
    from drivengas.theory import figures

    base, radius, distance = setup.geometry(dimensions)
    lo, hi = base * min(setup.multiples), base * max(setup.multiples)
    ratios = np.geomspace(lo / distance, hi / distance, setup.theory_points)
    both = figures.finite_size(
        ratios, phi_gas=setup.phi, alpha=setup.alpha, distance=distance, radius=radius,
        collisional_noise=noise,
    )  # fmt: skip
    return both.sel(dimensions=dimensions)


def size_dependence(rows: Sequence[Mapping[str, Any]], readings: Sequence[str]) -> dict[str, Any]:
    """F(L_max) - F(L_min) of one dimension, simulated and in theory (module docstring).

    ``rows``: one per box with ``box``, ``force_antisymmetric(_err)``,
    ``intervals``, ``n_replicas`` and ``theory`` {reading: force}.
    """
    ordered = sorted(rows, key=lambda r: r["box"])
    small, large = ordered[0], ordered[-1]
    out: dict[str, Any] = {"box_min": small["box"], "box_max": large["box"]}

    def number(row: Mapping[str, Any], key: str) -> float:
        value = row.get(key)
        return math.nan if value is None else float(value)

    values = [number(r, "force_antisymmetric") for r in (small, large)]
    errors = [number(r, "force_antisymmetric_err") for r in (small, large)]
    sigma = math.hypot(errors[0], errors[1])  # NaN when either is unknown
    difference = values[1] - values[0]
    per_replica = min(
        (int(r["intervals"]) // int(r["n_replicas"]) for r in (small, large) if r["n_replicas"]),
        default=0,
    )
    sigmas = abs(difference) / sigma if sigma > 0 else math.nan
    out.update(
        difference=_finite(difference),
        difference_err=_finite(sigma),
        sigmas=_finite(sigmas),
        intervals_per_replica=per_replica,
        resolved=bool(
            math.isfinite(sigmas)
            and sigmas > analysis.VERDICT_SIGMAS
            and per_replica >= MIN_INTERVALS_FOR_ERRORS
        ),
        theory={r: large["theory"][r] - small["theory"][r] for r in readings},
        theory_sigmas={
            r: (
                _finite(abs(large["theory"][r] - small["theory"][r]) / sigma) if sigma > 0 else None
            )
            for r in readings
        },
    )
    return out


def size_text(dimensions: int, dep: Mapping[str, Any]) -> str:
    """Whether the simulation resolves the force's dependence on L, in words."""
    head = (
        f"{dimensions}D: F(L = {dep['box_max']:g} R) - F(L = {dep['box_min']:g} R) = "
        f"{report._pm(dep['difference'], dep['difference_err'])} T_MF/R"
    )
    theory = ", ".join(
        f"`{r}` {v:+.4f}" + (f" ({s:.2g} standard errors)" if s is not None else "")
        for (r, v), s in zip(dep["theory"].items(), dep["theory_sigmas"].values(), strict=True)
    )
    if dep["sigmas"] is None:
        verdict = "no error bar yet"
    elif dep["resolved"]:
        verdict = f"resolved: {dep['sigmas']:.2g} standard errors from zero"
    else:
        verdict = (
            f"not resolved: {dep['sigmas']:.2g} standard errors from zero (more than "
            f"{analysis.VERDICT_SIGMAS:g} needed"
            + (
                f", with replicas of at least {MIN_INTERVALS_FOR_ERRORS} intervals"
                if dep["intervals_per_replica"] < MIN_INTERVALS_FOR_ERRORS
                else ""
            )
            + ")"
        )
    return f"{head}, {verdict}; theory: {theory}."


def _finite_size(
    setup: FiniteSizeSetup,
    plan: Plan,
    sweeps: dict[str, Sweep],
    store: Path,
    out: Path,
    noise: bool,
) -> dict[str, Any]:
    from drivengas.reproduce.run import _rows, study_tables, write_tables

    data_dir = out / "data"
    tables = study_tables(sweeps, store, data_dir, noise)
    write_tables(tables, data_dir, noise)
    readings = _readings(next(iter(tables.values())))
    numbers: dict[str, Any] = {
        "setup": setup.to_dict(),
        "plan": plan.to_dict(),
        "plan_text": plan.describe(setup),
    }
    lines: dict[int, xr.Dataset] = {}
    for d in (2, 3):
        names = [setup.name(d, m) for m in setup.multiples]
        rows = []
        for name, m in zip(names, setup.multiples, strict=True):
            (row,) = _rows(tables[name], ("phi_gas", "n_particles", "distance", *ROW_KEYS))
            row.update(multiple=m, box=setup.geometry(d)[0] * m)
            rows.append(row)
        lines[d] = _theory_line(setup, d, noise)
        io.write_dataset(lines[d], data_dir / f"theory_finite_size_{d}d.nc",
                         config={"curve": f"finite size {d}D"})  # fmt: skip
        numbers[f"boxes_{d}d"] = rows
        numbers[f"size_dependence_{d}d"] = size_dependence(rows, readings)
        numbers[f"comparison_{d}d"] = _comparison({name: tables[name] for name in names})
    numbers.update(_comparison(tables))
    note = _run_note(plan, setup.interval, f"{setup.replicas} replicas per box")
    numbers["figures"] = _save(
        {"force_vs_box": figure_size(numbers, lines, readings, note)}, out / "figures"
    )
    return numbers


def figure_size(
    numbers: Mapping[str, Any], lines: Mapping[int, xr.Dataset], readings: Sequence[str],
    note: str,
) -> Figure:  # fmt: skip
    """F against L in 2D (top) and 3D (bottom), one column per reading, simulation as points."""
    fig = Figure(figsize=(4.2 * len(readings), 7.4), layout="constrained")
    axes = fig.subplots(2, len(readings), squeeze=False)
    for row, d in zip(axes, (2, 3), strict=True):
        boxes = numbers[f"boxes_{d}d"]
        x = np.array([b["box"] for b in boxes])
        y = np.array([np.nan if b["force_antisymmetric"] is None else b["force_antisymmetric"]
                      for b in boxes])  # fmt: skip
        e = np.array([np.nan if b["force_antisymmetric_err"] is None
                      else b["force_antisymmetric_err"] for b in boxes])  # fmt: skip
        line = lines[d]
        for ax, reading in zip(row, readings, strict=True):
            ax.plot(line["box"].values, line["force"].sel(structure=reading).values,
                    label=f"theory: {reading}", **report._style(reading))  # fmt: skip
            ax.scatter(x, [b["theory"][reading] for b in boxes], marker="x",
                       color=report._style(reading)["color"], zorder=4,
                       label="theory at the simulated N")  # fmt: skip
            ax.errorbar(x, y, yerr=e, label=report.SIM_LABEL, **report.SIM_STYLE)
            ax.set_xscale("log")
            ax.set_xticks(x, [f"{v:g}" for v in x])  # the simulated boxes, in plain numbers
            ax.xaxis.set_minor_formatter(NullFormatter())
            ax.axhline(0.0, color="k", linewidth=0.5)
            ax.set_xlabel(r"box side $L$ [$R$]")
            ax.set_ylabel(r"$F$ [$T_{\rm MF}/R$]")
            ax.set_title(f"{d}D, {reading}", fontsize="medium")
            ax.legend(fontsize="x-small")
            if reading != "full":  # full is ~100 x larger: keep the simulation visible
                values = np.concatenate([y + e, y - e, line["force"].sel(structure=reading).values])
                values = values[np.isfinite(values)]
                if values.size:
                    pad = 0.1 * (values.max() - values.min() + 1e-12)
                    ax.set_ylim(values.min() - pad, values.max() + pad)
    report._note(fig, note)
    return fig


# --------------------------------------------------------------------------- Markdown


def _table(lines: list[str], rows: Sequence[Mapping[str, Any]], x: str, label: str,
           readings: Sequence[str], note: str) -> None:  # fmt: skip
    eq = bool(rows) and "force_nonequilibrium" in rows[0]
    extra = " equilibrium force (at T_s) | (F_B - F_A)/2 minus it |" if eq else ""
    lines += [
        f"| {label} | N | (F_B - F_A)/2 | F_B,x |{extra} "
        + " | ".join(f"theory: {r}" for r in readings)
        + " | intervals |",
        "|---|---|---|---|" + "---|" * (len(readings) + 2 * eq) + "---|",
    ]
    for row in rows:
        columns = ""
        if eq:
            columns = (
                f" {report._pm(row['force_equilibrium'], row['force_equilibrium_err'], note=note)}"
                f" | {report._pm(row['force_nonequilibrium'], row['force_nonequilibrium_err'], note=note)} |"  # noqa: E501
            )
        lines.append(
            f"| {row[x]:.4g} | {row['n_particles']} | "
            f"{report._pm(row['force_antisymmetric'], row['force_antisymmetric_err'], note=note)}"
            f" | {report._pm(row['force_x'], row['force_x_err'], note=note)} |{columns} "
            + " | ".join(report._num(row["theory"][r]) for r in readings)
            + f" | {row['intervals']} ({row['n_replicas']} replicas) |"
        )
    lines.append("")


def _support_lines(numbers: Mapping[str, Any]) -> list[str]:
    lines = [
        f"Comparison `{numbers['decision']['comparison']}`.",
        "",
        "| reading | compared with | chi^2 | points | chi^2 / point | p |",
        "|---|---|---|---|---|---|",
    ]
    for reading, s in numbers["support"].items():
        lines.append(
            f"| `{reading}` | {s['observable']} | {s['chi2']:.4g} | {s['points']} | "
            f"{report._num(s['chi2_per_point'], 3)} | {report._num(s['p_value'], 3)} |"
        )
    check = numbers["error_check"]
    lines += [
        "",
        f"Replica scatter against the block errors: chi^2 / dof = "
        f"{report._num(check['chi2_per_dof'], 3)} ({check['dof']} dof); errors in the chi^2 "
        f"are scaled by {check['scale']:.3g}.",
        "",
        f"**Verdict.** {numbers['verdict']}",
        "",
    ]
    return lines


def _figure_lines(numbers: Mapping[str, Any]) -> list[str]:
    return [f"![{name}]({path})\n" for name, path in numbers["figures"].items()]


def _footer(numbers: Mapping[str, Any]) -> list[str]:
    return [
        "## How this was made",
        "",
        f"`{numbers['command']}` (drivengas reproduce --study {numbers['study']}); the "
        "simulations, merged studies, tables and theory curves are in `data/`, the plan "
        "in `plan.json`, the wall time of every invocation in `timing.json`.",
        "",
    ]


def markdown(numbers: Mapping[str, Any]) -> str:
    """The report (``report.md``) of a suite from its ``report.json`` mapping."""
    head = [
        f"Budget {numbers['budget_minutes']:g} min, wall time "
        f"{numbers['total_wall_minutes']:.1f} min (over {numbers['invocations']} "
        f"invocation(s) of the command). Plan: {numbers['plan_text']}",
        "",
        "Forces in T_MF/R on intruder B along A -> B (positive: repulsive). Simulation: "
        "(F_B - F_A)/2, which cancels the drag of the drifting gas, and F_B,x; errors are "
        "one standard error (block averaging within a replica, replicas combined). Theory "
        "at the gas's own packing fraction and T = T_MF, in each reading of the structure "
        "factors (`leading`, `full`, `nonequilibrium`)"
        + ("; with `--collisional-noise`." if numbers.get("collisional_noise") else "."),
        "",
    ]
    if numbers["study"] == "three_dimensions":
        return "\n".join(_markdown_spheres(numbers, head))
    return "\n".join(_markdown_size(numbers, head))


def _markdown_spheres(numbers: Mapping[str, Any], head: list[str]) -> list[str]:
    ref = numbers["reference"]
    readings = list(ref["theory"])
    few = few_intervals_note(ref["intervals_per_replica"])
    lines = [
        "# drivengas reproduce: two spheres in a driven granular gas, simulation against theory",
        "",
        *head,
        f"Reference state: two spheres of radius {ref['intruder_radius']:g} R at D_AB = "
        f"{ref['distance']:g} R on the x axis of a periodic cube of side {ref['box']:g} R, "
        f"N = {ref['n_particles']} gas spheres at volume fraction {ref['eta_gas']:.4f} "
        f"outside the intruders, alpha = {ref['alpha']:g} (the default state: "
        "drivengas.reference, 3D block).",
        "",
        "## The reference state",
        "",
        "| quantity | simulation | " + " | ".join(f"theory: {r}" for r in readings) + " |",
        "|---|---|" + "---|" * len(readings),
        f"| (F_B - F_A)/2 | {report._pm(ref['force_antisymmetric'], ref['force_antisymmetric_err'], note=few)} | "  # noqa: E501
        + " | ".join(report._num(ref["theory"][r]) for r in readings)
        + " |",
        "| theory minus 0, in standard errors of the simulation | | "
        + " | ".join(report._num(ref["theory_sigmas"][r], 1) for r in readings)
        + " |",
        "| simulation minus theory, in standard errors | | "
        + " | ".join(report._num(ref["deviation_sigmas"][r], 1) for r in readings)
        + " |",
        *(
            [
                f"| (F_B - F_A)/2 minus the equilibrium force | "
                f"{report._pm(ref['force_nonequilibrium'], ref['force_nonequilibrium_err'], note=few)} | "  # noqa: E501
                + " | ".join(report._num(ref["theory"][r]) for r in readings)
                + " |",
                f"| equilibrium force (elastic, undriven, at T_s) | "
                f"{report._pm(ref['force_equilibrium'], ref['force_equilibrium_err'], note=few)} |"
                + " |"
                * len(readings),
            ]
            if "force_nonequilibrium" in ref
            else []
        ),
        f"| F_B,x | {report._pm(ref['force_x'], ref['force_x_err'], note=few)} | "
        + " | ".join(report._num(ref["theory"][r]) for r in readings)
        + " |",
        f"| sd of (F_B - F_A)/2 per interval | {report._num(ref['force_antisymmetric_sd'], 3)} | "
        + " | ".join("" for _ in readings)
        + " |",
        f"| intervals | {ref['intervals']} ({ref['replicas']} replicas x "
        f"{ref['intervals_per_replica']}) |" + " |" * len(readings),
        f"| T_s / T_MF | {report._pm(ref['temperature'], ref['temperature_err'], note=few)} | "
        + " | ".join("1 (mean field)" for _ in readings)
        + " |",
        f"| a2 | {report._pm(ref['a2'], ref['a2_err'], note=few)} | "
        f"{ref['a2_theory']:.4f} (van Noije & Ernst, d = 3) |" + " |" * (len(readings) - 1),
        f"| Z = p / (n T) | {report._pm(ref['z'], ref['z_err'], note=few)} |"
        + " |" * len(readings),
        "",
        "## F(D_AB)",
        "",
    ]
    _table(lines, numbers["distance"], "distance", "D_AB [R]", readings, few)
    lines += ["## F(eta)", ""]
    _table(lines, numbers["phi"], "phi_gas", "eta_gas", readings, few)
    lines += ["## Which reading", ""]
    lines += _support_lines(numbers)
    lines += ["## Figures", "", *_figure_lines(numbers), *_footer(numbers)]
    return lines


def _markdown_size(numbers: Mapping[str, Any], head: list[str]) -> list[str]:
    setup = numbers["setup"]
    readings = list(numbers["boxes_2d"][0]["theory"])
    per = min(
        (b["intervals"] // b["n_replicas"] for d in (2, 3) for b in numbers[f"boxes_{d}d"]
         if b["n_replicas"]), default=0,
    )  # fmt: skip
    few = few_intervals_note(per)
    lines = [
        "# drivengas reproduce: the force against the box size, in 2D and in 3D",
        "",
        *head,
        f"The paper's outlook: the force grows as ln(L) in 2D and tends to a limit in 3D. "
        f"Two intruders at fixed packing fraction {setup['phi']:g} (of the gas outside "
        f"them) and alpha = {setup['alpha']:g}: disks of radius {setup['radius_2d']:g} R at "
        f"D_AB = {setup['distance_2d']:g} R in squares of side {setup['box_2d']:g} R x "
        f"{setup['multiples']}, spheres of radius {setup['radius_3d']:g} R at D_AB = "
        f"{setup['distance_3d']:g} R in cubes of side {setup['box_3d']:g} R x "
        f"{setup['multiples']}.",
        "",
    ]
    for d in (2, 3):
        lines += [f"## {d}D", ""]
        _table(lines, numbers[f"boxes_{d}d"], "box", "L [R]", readings, few)
        lines += [size_text(d, numbers[f"size_dependence_{d}d"]), ""]
        comparison = numbers[f"comparison_{d}d"]
        lines += [
            f"chi^2 over the {d}D boxes: "
            + ", ".join(
                f"`{r}` {s['chi2']:.4g} ({s['points']} points)"
                for r, s in comparison["support"].items()
            )
            + ".",
            "",
        ]
    lines += ["## Which reading, both dimensions", ""]
    lines += _support_lines(numbers)
    lines += ["## Figures", "", *_figure_lines(numbers), *_footer(numbers)]
    return lines
