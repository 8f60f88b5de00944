"""``drivengas reproduce``: plan, simulate on Dask, compute the theory, write figures and report.

Contract: :func:`reproduce` fills ``OUT`` as below and returns the report's
numbers (the ``report.json`` mapping).  Rerun with the same ``OUT`` it reuses
the plan and every finished replica (a killed reproduction continues where
it stopped, with the bits of an uninterrupted one, as a sweep does) and only
redoes theory, figures and report.

    OUT/plan.json          setup, budget, calibrated rate, run lengths
    OUT/timing.json        wall time of every invocation
    OUT/store/             the sweep store of all studies (points/<hash>/replica-<r>)
    OUT/data/sim_*.nc      each study merged (drivengas.sweep.merge_sweep)
    OUT/data/table_*.nc    each study's combined values and theory (analysis.study_table)
    OUT/data/theory_*.nc   the theory curves
    OUT/data/profiles_reference.nc  the gas at the intruders, reference replicas combined
    OUT/figures/*.png      the figures
    OUT/report.md          the report, figures embedded
    OUT/report.json        its numbers
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Mapping
from contextlib import AbstractContextManager, ExitStack
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from drivengas import io
from drivengas.analysis.statistics import MIN_INTERVALS_FOR_ERRORS, few_intervals_note
from drivengas.reproduce import analysis, report
from drivengas.reproduce.plan import AnySetup, Plan, Setup, calibrate, plan_reproduction, studies
from drivengas.sweep import (
    Sweep,
    SweepProgress,
    merge_sweep,
    replica_dir,
    run_sweep,
    unfinished_replicas,
)

PLAN_NAME = "plan.json"
TIMING_NAME = "timing.json"
STORE_NAME = "store"


class ReproduceError(ValueError):
    """A reproduction that cannot go on as asked (the message says why and what to do)."""


def _load_plan(path: Path, setup: AnySetup, budget_minutes: float) -> Plan | None:
    if not path.exists():
        return None
    stored = json.loads(path.read_text())
    study = stored.get("study", "paper")  # a plan stored before the suites existed: the paper's
    if study != setup.study:
        raise ReproduceError(
            f"{path.parent} was planned for --study {study}, not --study {setup.study}; "
            f"rerun with --study {study} to continue it, or use another --out"
        )
    if type(setup).from_dict(stored["setup"]) != setup:
        raise ReproduceError(
            f"{path} was planned for other state points; use another --out for this setup"
        )
    plan = Plan(**stored["plan"])
    if not math.isclose(plan.budget_minutes, budget_minutes):
        raise ReproduceError(
            f"{path.parent} was planned for --budget {plan.budget_minutes:g}; rerun with "
            f"--budget {plan.budget_minutes:g} to continue it, or use another --out"
        )
    return plan


def _replica_runs(sweep: Sweep, store: Path, index: int = 0) -> list[xr.Dataset]:
    """The finished replicas' results (``result.nc``) of point ``index`` of a study."""
    from drivengas.md.runner import RESULT_NAME

    point = sweep.points[index]
    runs = []
    for r in range(sweep.replicas):
        path = replica_dir(store, point, r) / RESULT_NAME
        if path.exists():
            runs.append(io.read_dataset(path))
    return runs


def _boundary_runs(sweep: Sweep, store: Path, reference: Sweep) -> list[list[xr.Dataset]]:
    """The replicas of each point of the boundary study; the reference point with all its own."""
    ref_digest = reference.points[0].digest
    return [
        _replica_runs(reference, store) if point.digest == ref_digest
        else _replica_runs(sweep, store, j)
        for j, point in enumerate(sweep.points)
    ]  # fmt: skip


def _theory(setup: Setup, phi_gas: float, collisional_noise: bool) -> dict[str, xr.Dataset]:
    """The theory curves of the report's figures at the reference state (phi = phi_gas)."""
    from drivengas.theory import figures

    n = setup.theory_points
    noise = collisional_noise
    alpha, side, radius, d = setup.alpha, setup.box, setup.intruder_radius, setup.distance
    a, b = setup.ellipse_a, setup.ellipse_b
    return {
        "distance": figures.force_vs_distance(
            np.linspace(2 * radius + 0.5, 0.5 * side, n), phi=phi_gas, alpha=alpha,
            box_side=side, radius=radius, collisional_noise=noise,
        ),
        "phi": figures.force_vs_phi(
            np.linspace(0.02, 0.70, n), alpha=alpha, distance=d, box_side=side, radius=radius,
            collisional_noise=noise,
        ),
        "eccentricity": figures.force_vs_eccentricity(
            np.linspace(0.2 * radius, radius, max(n // 2, 3)), area_radius=radius, phi=phi_gas,
            alpha=alpha, distance=d, box_side=side, collisional_noise=noise,
        ),
        "orientation": figures.force_vs_orientation(
            np.linspace(0.0, np.pi, n), a=a, b=b, phi=phi_gas, alpha=alpha, distance=d,
            box_side=side, collisional_noise=noise,
        ),
        "orientation_map": figures.orientation_map(
            min(n, 46), a=a, b=b, phi=phi_gas, alpha=alpha, distance=d, box_side=side,
            collisional_noise=noise,
        ),
        "structure": figures.structure_factor_curves(
            np.geomspace(2 * np.pi / side, 1.0, 100), phi=phi_gas, alpha=alpha, box_side=side,
            collisional_noise=noise,
        ),
    }  # fmt: skip


def _rows(table: xr.Dataset, keys: tuple[str, ...]) -> list[dict[str, Any]]:
    readings = [str(r) for r in table["reading"].values]
    rows = []
    for j in range(table.sizes["point"]):
        row: dict[str, Any] = {}
        for key in keys:
            value = table[key].values[j]
            row[key] = value.item() if hasattr(value, "item") else value
        theory = table["theory_force"].values[:, j]
        row["theory"] = {r: float(theory[i]) for i, r in enumerate(readings)}
        rows.append(row)
    return rows


FORCE_KEYS = ("force_antisymmetric", "force_antisymmetric_err", "force_x", "force_x_err",
              "n_replicas", "intervals")  # fmt: skip


def _eq_keys(setup: Setup) -> tuple[str, ...]:
    if not setup.equilibrium:
        return ()
    return ("force_equilibrium", "force_equilibrium_err", "force_nonequilibrium",
            "force_nonequilibrium_err")  # fmt: skip


def _names(readings: list[str]) -> str:
    quoted = [f"`{r}`" for r in readings]
    return quoted[0] if len(quoted) == 1 else ", ".join(quoted[:-1]) + " and " + quoted[-1]


def _verdict(
    support: dict[str, dict[str, Any]],
    separation: list[dict[str, Any]],
    decision: dict[str, Any],
) -> str:
    """The report's verdict in words (:func:`drivengas.reproduce.analysis.decide_reading`)."""
    best = decision["best"]
    if best is None:
        return "No force point has an error bar yet: no reading can be judged."
    s = support[best]
    pairs = {r: p for p in separation if best in p["readings"]
             for r in p["readings"] if r != best}  # fmt: skip
    others = [r for r in sorted(support, key=lambda r: support[r]["chi2"]) if r in pairs]

    def fit(r: str) -> str:
        q = support[r]
        return f"chi^2 / point = {q['chi2_per_point']:.3g} (p = {q['p_value']:.3g})"

    def apart(r: str) -> str:
        p = pairs[r]
        return f"`{r}` by {p['separation']:.3g} standard errors at {p['point']}"

    told = [r for r in others if pairs[r]["resolved"]]
    sigmas = analysis.VERDICT_SIGMAS
    if decision["decided"]:
        text = (
            f"The simulation supports the `{best}` reading: {fit(best)} over {s['points']} "
            f"state points"
        )
        if others:
            text += "; " + ", ".join(f"`{r}` {fit(r)}" for r in others)
            text += f". Its predictions differ from those of {', '.join(apart(r) for r in told)}"
        text += "."
        if s["p_value"] < 0.01:
            text += " None is consistent with the simulation at p > 0.01."
        return text
    parts = []
    unresolved = decision["unresolved"]
    if unresolved:
        n = decision["intervals_per_replica"]
        reasons = []
        close = [r for r in unresolved if (pairs[r]["max_separation"] or 0.0) <= sigmas]
        if close:
            widest = max(pairs[r]["max_separation"] or 0.0 for r in close)
            reasons.append(
                f"the predictions of `{best}` and {_names(close)} differ by at most "
                f"{widest:.2g} standard errors of the simulated value at any state point "
                f"(more than {sigmas:g} needed)"
            )
        if n is not None and n < MIN_INTERVALS_FOR_ERRORS:
            reasons.append(
                f"the replicas have {n} intervals each, too few for reliable errors "
                f"(at least {MIN_INTERVALS_FOR_ERRORS})"
            )
        text = (
            f"Not enough statistics to decide between {_names([best, *unresolved])}: "
            + "; ".join(reasons)
            + "."
        )
        needs = [
            (r, pairs[r]["intervals_per_replica_needed"])
            for r in unresolved
            if pairs[r]["intervals_per_replica_needed"] is not None
        ]
        if needs:
            first, *rest = needs
            text += (
                f" Errors shrink as 1/sqrt(intervals): telling `{best}` from `{first[0]}` "
                f"would need about {first[1]} intervals per replica"
                + "".join(f", from `{r}` about {k}" for r, k in rest)
                + f" (now {n})."
            )
        never = [r for r in unresolved if pairs[r]["intervals_per_replica_needed"] is None]
        if never:
            text += (
                f" The predictions of `{best}` and {_names(never)} coincide at the simulated "
                "state points: no run length tells them apart."
            )
        parts.append(text)
    if decision["unfavoured"]:
        parts.append(
            f"The data tell `{best}` apart from {_names(decision['unfavoured'])} but favour "
            f"neither: their chi^2 differ by less than {analysis.CHI2_PREFERENCE:g}."
        )
    if told:
        parts.append(
            f"Told apart from `{best}`: "
            + "; ".join(f"{apart(r)}, {fit(r)}" for r in told)
            + f" (`{best}`: {fit(best)})."
        )
    if s["p_value"] < 0.01:  # undecided between readings that all miss the data
        also = "".join(f"; `{r}` {fit(r)}" for r in others)
        parts.insert(
            0,
            "No reading is consistent with the simulation at p > 0.01: the closest, "
            f"`{best}`, has {fit(best)} over {s['points']} state points{also}.",
        )
    return " ".join(parts)


def reproduce(
    out: str | Path,
    budget_minutes: float,
    client: Callable[[], AbstractContextManager[Any]],
    setup: AnySetup | None = None,
    workers: int | None = None,
    progress: Callable[[SweepProgress], None] | None = None,
    log: Callable[[str], None] = lambda text: None,
    command: str = "drivengas reproduce",
    collisional_noise: bool = False,
    allow_short: bool = False,
) -> dict[str, Any]:
    """Run the reproduction into ``out`` (module docstring); returns the report's numbers.

    ``client`` opens a Dask client (a context manager, entered only when
    simulations remain); ``workers`` is how many the plan counts on
    (default: the client's worker threads).  ``collisional_noise`` puts
    :func:`drivengas.theory.hydro.collisional_loss_noise` into every theory
    number and curve (not in the paper); the simulations do not depend on
    it, so a finished OUT is re-reported either way without rerunning them.

    A budget below the shortest plan (:mod:`drivengas.reproduce.plan`) raises
    :class:`ReproduceError` right after the calibration, naming the shortest
    budget that works, with nothing written to ``out``; ``allow_short`` runs
    the shortest plan instead (over budget).

    ``setup`` chooses the suite (``--study``): :class:`~drivengas.reproduce.plan.Setup`
    (the paper's, default), :class:`~drivengas.reproduce.plan.SphereSetup` or
    :class:`~drivengas.reproduce.plan.FiniteSizeSetup` (reported by
    :mod:`drivengas.reproduce.outlook`).  An ``out`` planned for another
    suite is refused.
    """
    start = time.perf_counter()
    setup = setup or Setup()
    out = Path(out)
    store = out / STORE_NAME
    plan = _load_plan(out / PLAN_NAME, setup, budget_minutes)
    failures: list[dict[str, Any]] = []
    with ExitStack() as stack:
        dask_client = None
        if plan is None:
            dask_client = stack.enter_context(client())
            dask_client.wait_for_workers(workers or 1)
            if workers is None:
                workers = max(1, len(dask_client.scheduler_info()["workers"]))
            log(f"calibrating the engine's throughput on {workers} worker(s) ...")
            calibration = calibrate(setup, dask_client, workers)
            plan = plan_reproduction(
                setup, budget_minutes, calibration.rate, workers, time.perf_counter() - start,
                calibration.task_seconds,
            )  # fmt: skip
            if plan.short and not allow_short:
                raise ReproduceError(plan.refusal(setup))
            io.atomic_write_bytes(
                out / PLAN_NAME,
                json.dumps(
                    {"study": setup.study, "setup": setup.to_dict(), "plan": plan.to_dict()},
                    indent=2,
                ).encode(),
            )
        log(f"plan: {plan.describe(setup)}")
        sweeps = studies(setup, plan.collisions_per_particle, plan.chunk_collisions_per_particle)
        if unfinished_replicas(list(sweeps.values()), store):
            if dask_client is None:
                dask_client = stack.enter_context(client())
            result = run_sweep(list(sweeps.values()), store, dask_client, progress=progress)
            failures = result.failures
    sim_seconds = time.perf_counter() - start
    log("theory, figures and report ...")
    markdown: Callable[[Mapping[str, Any]], str]
    if isinstance(setup, Setup):
        numbers = _paper_outputs(setup, plan, sweeps, store, out, collisional_noise)
        markdown = report.markdown
    else:
        from drivengas.reproduce import outlook

        numbers = outlook.outputs(setup, plan, sweeps, store, out, collisional_noise)
        markdown = outlook.markdown
    numbers["study"] = setup.study
    numbers["failures"] = failures
    numbers["collisional_noise"] = collisional_noise
    numbers["budget_minutes"] = budget_minutes
    numbers["simulation_minutes"] = sim_seconds / 60.0
    numbers["wall_minutes"] = (time.perf_counter() - start) / 60.0
    # every invocation's wall time, so that a resumed reproduction reports its total
    history = json.loads((out / TIMING_NAME).read_text()) if (out / TIMING_NAME).exists() else []
    history.append(
        {"wall_minutes": numbers["wall_minutes"], "simulation_minutes": sim_seconds / 60.0}
    )
    io.atomic_write_bytes(out / TIMING_NAME, json.dumps(history, indent=2).encode())
    numbers["invocations"] = len(history)
    numbers["total_wall_minutes"] = sum(h["wall_minutes"] for h in history)
    numbers["command"] = command
    io.atomic_write_bytes(out / "report.json", io.dump_json(numbers, indent=2).encode())
    io.atomic_write_bytes(out / "report.md", markdown(numbers).encode())
    return numbers


def study_tables(
    sweeps: dict[str, Sweep], store: Path, data_dir: Path, collisional_noise: bool
) -> dict[str, xr.Dataset]:
    """Each study merged (written as ``sim_<study>.nc``) and tabled (``analysis.study_table``)."""
    tables = {}
    for name, sweep in sweeps.items():
        merged = merge_sweep(sweep, store, write=False)
        io.write_dataset(merged, data_dir / f"sim_{name}.nc", config={"study": name})
        tables[name] = analysis.study_table(sweep, merged, collisional_noise=collisional_noise)
    return tables


EQUILIBRIUM_PARTNERS = (
    ("reference", "distance", "equilibrium_distance"),
    ("distance", "distance", "equilibrium_distance"),
    ("phi", "n_particles", "equilibrium_phi"),
)
"""(driven study, the coordinate its points are matched on, its equilibrium partner)."""


def pair_with_reference(
    tables: dict[str, xr.Dataset], sharing: tuple[str, ...], equilibrium: bool
) -> None:
    """The reference state's replicas shared, and the equilibrium partners subtracted, in place.

    The studies ``sharing`` the reference state get all its replicas there;
    with ``equilibrium``, each driven force of :data:`EQUILIBRIUM_PARTNERS` is
    set beside its equilibrium partner's (``analysis.subtract_equilibrium``).
    """
    for name in sharing:
        tables[name] = analysis.share_reference(tables[name], tables["reference"])
    if equilibrium:
        for name, key, partner in EQUILIBRIUM_PARTNERS:
            tables[name] = analysis.subtract_equilibrium(tables[name], tables[partner], key)


def write_tables(tables: dict[str, xr.Dataset], data_dir: Path, collisional_noise: bool) -> None:
    """Each study's table as ``table_<study>.nc``."""
    for name, table in tables.items():
        io.write_dataset(
            table,
            data_dir / f"table_{name}.nc",
            config={"study": name, "collisional_noise": collisional_noise},
        )


def _paper_outputs(
    setup: Setup,
    plan: Plan,
    sweeps: dict[str, Sweep],
    store: Path,
    out: Path,
    collisional_noise: bool,
) -> dict[str, Any]:
    """Tables, theory curves and figures of the paper's suite; returns the report's numbers."""
    data_dir = out / "data"
    tables = study_tables(sweeps, store, data_dir, collisional_noise)
    pair_with_reference(tables, ("distance", "phi", "dt", "alpha_wall"), setup.equilibrium)
    # the gas at each intruder's surface, from the profiles of every replica
    tables["alpha_wall"] = analysis.add_contact_profiles(
        tables["alpha_wall"], _boundary_runs(sweeps["alpha_wall"], store, sweeps["reference"])
    )
    write_tables(tables, data_dir, collisional_noise)
    reference_config = sweeps["reference"].points[0].config
    phi_gas = analysis.gas_phi(reference_config)
    theory = _theory(setup, phi_gas, collisional_noise)
    for name, ds in theory.items():
        io.write_dataset(ds, data_dir / f"theory_{name}.nc", config={"curve": name})
    runs = _replica_runs(sweeps["reference"], store)
    # the theory's recipe fed the simulation's own S_nn, S_nT: does it give the force?
    recipe = (
        analysis.measured_structure_force(
            runs, config=reference_config, collisional_noise=collisional_noise
        )
        if runs and all("S_nn" in run for run in runs)
        else None
    )
    profiles = analysis.pool_profiles(runs)
    if profiles is not None:
        name = "reference"
        io.write_dataset(profiles, data_dir / f"profiles_{name}.nc", config={"study": name})
    material = _Material(setup, plan, tables, theory, runs, phi_gas, recipe, profiles)
    numbers = _numbers(material)
    numbers["figures"] = _figures(material, numbers["phi_c"], out / "figures")
    return numbers


def _finite(value: Any) -> float | None:
    value = float(value)
    return value if math.isfinite(value) else None


@dataclass(frozen=True)
class _Material:
    """What the report is made of: the plan, its sweeps and their tables, the theory."""

    setup: Setup
    plan: Plan
    tables: dict[str, xr.Dataset]
    theory: dict[str, xr.Dataset]
    runs: list[xr.Dataset]  # the finished replicas of the reference state (result.nc)
    phi_gas: float
    recipe: dict[str, Any] | None  # analysis.measured_structure_force at the reference state
    profiles: xr.Dataset | None  # analysis.pool_profiles of the reference state's replicas


def _numbers(m: _Material) -> dict[str, Any]:
    from drivengas.analysis.statistics import gaussian_fit
    from drivengas.theory import enskog

    setup, tables, theory = m.setup, m.tables, m.theory
    ref_table = tables["reference"]
    runs = m.runs
    pooled = [run["force"].isel(intruder=1, component=0).values for run in runs]
    force_sd = gaussian_fit(np.concatenate(pooled))[1] if pooled else math.nan
    readings = [str(r) for r in ref_table["reading"].values]
    reference: dict[str, Any] = {
        key: _finite(ref_table[key].values[0])
        for key in ("force_x", "force_x_err", "force_antisymmetric", "force_antisymmetric_err",
                    "temperature", "temperature_err", "collision_temperature",
                    "collision_temperature_err", "a2", "a2_err", "a2_local",
                    "a2_local_err", "z", "z_err")
    }  # fmt: skip
    reference.update(
        force_sd=_finite(force_sd),
        intervals=int(ref_table["intervals"].values[0]),
        intervals_per_replica=int(ref_table["intervals"].values[0])
        // max(1, int(ref_table["n_replicas"].values[0])),
        collisions=float(
            ref_table["measured_collisions_per_particle"].values[0] * setup.n_particles / 2
        ),
        replicas=int(ref_table["n_replicas"].values[0]),
        phi=setup.phi,
        phi_gas=m.phi_gas,
        a2_theory=float(enskog.sonine_a2(setup.alpha)),
        z_enskog=float(enskog.collisional_compressibility_factor(m.phi_gas, setup.alpha)),
        theory={r: float(ref_table["theory_force"].values[i, 0]) for i, r in enumerate(readings)},
    )
    phi_table = tables["phi"]
    force_tables = {k: tables[k] for k in ("reference", "distance", "phi", "ellipse")}
    scatter = analysis.replica_scatter(force_tables)
    with np.errstate(invalid="ignore", divide="ignore"):
        per_replica = phi_table["intervals"].values / phi_table["n_replicas"].values
    roots = {
        name: analysis.sign_change(
            phi_table["phi_gas"].values, phi_table[name].values,
            phi_table[f"{name}_err"].values, scatter["scale"], per_replica,
        )
        for name in ("force_antisymmetric", "force_nonequilibrium")
        if name in phi_table
    }  # fmt: skip
    for name in _eq_keys(setup):
        if name in ref_table:
            reference[name] = _finite(ref_table[name].values[0])
    if m.profiles is not None and "contact_value" in m.profiles.attrs:
        reference.update(
            contact_value=_finite(m.profiles.attrs["contact_value"]),
            contact_value_err=_finite(m.profiles.attrs["contact_value_err"]),
            contact_value_enskog=float(enskog.contact_value(m.phi_gas)),
        )
    if m.recipe is not None:
        reference.update(
            force_measured_structure=m.recipe["force"],
            force_measured_structure_err=m.recipe["force_err"],
            measured_structure_k_cut=m.recipe["k_cut"],
        )
    theory_roots = {
        str(r): _finite(v)
        for r, v in zip(
            theory["phi"]["structure"].values, theory["phi"]["phi_c"].values, strict=True
        )  # fmt: skip
    }
    comparisons: dict[str, str | dict[str, str]] = {"raw": "force_antisymmetric"}
    if setup.equilibrium:
        # each reading against what it describes: full includes the equilibrium part
        # of the pressure fluctuations, leading and nonequilibrium leave it out
        comparisons["matched"] = {
            r: "force_antisymmetric" if r == "full" else "force_nonequilibrium" for r in readings
        }
    support = {
        kind: analysis.reading_support(force_tables, observables, error_scale=scatter["scale"])
        for kind, observables in comparisons.items()
    }
    separation = {
        kind: analysis.reading_separation(force_tables, observables, scatter["scale"])
        for kind, observables in comparisons.items()
    }
    kind = "matched" if setup.equilibrium else "raw"
    decision = {"comparison": kind, **analysis.decide_reading(support[kind], separation[kind])}
    return {
        "setup": setup.to_dict(),
        "plan": m.plan.to_dict(),
        "plan_text": m.plan.describe(setup),
        "reference": reference,
        "phi_c": {
            "simulation": roots["force_antisymmetric"],
            "simulation_nonequilibrium": roots.get("force_nonequilibrium"),
            "theory": theory_roots,
        },
        "distance": _rows(tables["distance"], ("distance", *FORCE_KEYS, *_eq_keys(setup))),
        "phi": _rows(tables["phi"], ("phi_gas", "n_particles", *FORCE_KEYS, *_eq_keys(setup))),
        "ellipse": analysis.orientation_ratios(tables["ellipse"]),
        "dt": _rows(
            tables["dt"],
            ("dt", "temperature", "temperature_err", "a2", "a2_err", "z", "z_err", *FORCE_KEYS),
        ),
        "alpha_wall": _boundary_numbers(tables["alpha_wall"], scatter["scale"]),
        "support": support,
        "separation": separation,
        "decision": decision,
        "error_check": scatter,
        "verdict": _verdict(support[kind], separation[kind], decision),
    }


def _boundary_numbers(table: xr.Dataset, error_scale: float) -> dict[str, Any]:
    """The boundary study in numbers: the force against alpha_wall, the gas at the surfaces."""
    out = analysis.boundary_dependence(table, error_scale=error_scale)
    order = np.argsort(table["alpha_wall"].values)
    readings = [str(r) for r in table["reading"].values]
    for row, j in zip(out["rows"], order, strict=True):
        row.update(
            temperature=_finite(table["temperature"].values[j]),
            temperature_err=_finite(table["temperature_err"].values[j]),
            n_replicas=int(table["n_replicas"].values[j]),
            intervals=int(table["intervals"].values[j]),
        )
        for name in ("contact_density", "contact_temperature"):
            for i, intruder in enumerate(table["intruder"].values):
                row[f"{name}_{str(intruder).lower()}"] = _finite(table[name].values[j, i])
                row[f"{name}_{str(intruder).lower()}_err"] = _finite(
                    table[f"{name}_err"].values[j, i]
                )
    out["gas_density"] = float(table["contact_density_gas"].values[0])
    # the theory has no alpha_wall: one value per reading, that of the reference state
    out["theory"] = {r: float(table["theory_force"].values[i, 0]) for i, r in enumerate(readings)}
    return out


def _figures(m: _Material, phi_c: dict[str, Any], directory: Path) -> dict[str, str]:
    """Write the PNGs; returns {name: path relative to OUT}."""
    from drivengas import plot

    setup, plan, tables, theory = m.setup, m.plan, m.tables, m.theory
    note = (
        f"simulation: {plan.collisions_per_particle:.0f} collisions per particle per replica "
        f"({setup.replicas} replicas per state point, {setup.reference_replicas} at the "
        f"reference), budget {plan.budget_minutes:g} min; the reference state has "
        f"{100 * plan.paper_fraction:.3g} % of the paper's statistics"
    )
    few = few_intervals_note(int(plan.collisions_per_particle // setup.interval))
    if few:
        note += f"; every error bar {few}"
    runs = m.runs
    made = {
        "fig3a_force_vs_distance": report.figure_force_curve(
            tables["distance"], theory["distance"], "distance", r"$D_{AB}$ [$R$]", note
        ),
        "fig3b_force_vs_phi": report.figure_force_curve(
            tables["phi"], theory["phi"], "phi", r"$\phi_{\rm gas}$", note, phi_c=phi_c
        ),
        "fig5_force_vs_eccentricity": plot.figure_force_vs_eccentricity(theory["eccentricity"]),
        "fig6_force_vs_orientation": report.figure_orientation(
            tables["ellipse"], theory["orientation"], note
        ),
        "fig7_orientation_map": report.figure_orientation_map(
            theory["orientation_map"], tables["ellipse"], note
        ),
        "bath_step": report.figure_dt(tables["dt"], note),
    }  # fmt: skip
    if runs:
        made["fig2_reference"] = report.figure_reference(runs, note)
        made["structure_factors"] = report.figure_structure(runs, theory["structure"], note)
    if m.recipe is not None:
        ref = tables["reference"]
        simulated = (
            float(ref["force_antisymmetric"].values[0]),
            float(ref["force_antisymmetric_err"].values[0]),
        )
        made["pressure_integrand"] = report.figure_pressure_integrand(m.recipe, simulated, note)
    if m.profiles is not None:
        made["profiles_reference"] = report.figure_profiles(m.profiles, note)
    if "contact_density" in tables["alpha_wall"]:
        made["boundary_alpha_wall"] = report.figure_boundary(tables["alpha_wall"], note)
    order = ("fig2_reference", "fig3a_force_vs_distance", "fig3b_force_vs_phi",
             "fig5_force_vs_eccentricity", "fig6_force_vs_orientation", "fig7_orientation_map",
             "structure_factors", "pressure_integrand", "profiles_reference", "bath_step",
             "boundary_alpha_wall")  # fmt: skip
    paths = {}
    for name in order:
        if name not in made:
            continue
        path = directory / f"{name}.png"
        with io.atomic_path(path) as tmp:
            made[name].savefig(tmp, dpi=120, format="png")
        paths[name] = f"figures/{name}.png"
    return paths
