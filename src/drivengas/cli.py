"""The ``drivengas`` command: parse options, call the library, print.

Every command validates its options before any work and reports bad input as
``Error: --option = value ...`` with exit code 2 and no traceback.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated, Any, NoReturn

import numpy as np
import typer

from drivengas.theory.force import (
    REFERENCE_ALPHA,
    REFERENCE_BOX,
    REFERENCE_DISTANCE,
    REFERENCE_INTRUDER_RADIUS,
    REFERENCE_PHI,
    STRUCTURES,
)

app = typer.Typer(
    help="Fluctuation-induced forces in randomly driven granular gases.",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    add_completion=False,
    rich_markup_mode=None,  # units are written in [brackets], which rich would eat
)
theory_app = typer.Typer(
    help="Mode-coupling theory: forces, transition density, the paper's figures.",
    no_args_is_help=True,
    rich_markup_mode=None,
)
app.add_typer(theory_app, name="theory")


class UsageError(Exception):
    """Bad command-line input: printed as ``Error: ...``, exit code 2."""


@contextmanager
def _user_errors() -> Iterator[None]:
    """Turn ValueError (library input checks) and UsageError into exit code 2."""
    try:
        yield
    except (ValueError, UsageError) as err:
        typer.echo(f"Error: {err}", err=True)
        raise typer.Exit(2) from None


def _check_range(
    option: str, value: float, low: float, high: float, closed_low: bool, closed_high: bool
) -> None:
    ok_low = value >= low if closed_low else value > low
    ok_high = value <= high if closed_high else value < high
    if not (math.isfinite(value) and ok_low and ok_high):
        interval = f"{'[' if closed_low else '('}{low:g}, {high:g}{']' if closed_high else ')'}"
        raise UsageError(f"{option} = {value:g} is outside the allowed range {interval}")


def _check_structure(structure: str) -> None:
    if structure not in STRUCTURES:
        raise UsageError(f"--structure = {structure!r} is not one of {', '.join(STRUCTURES)}")


def _check_state(phi: float, alpha: float) -> None:
    from drivengas.theory.enskog import MAX_PHI

    _check_range("--phi", phi, 0.0, MAX_PHI, False, True)
    _check_range("--alpha", alpha, 0.0, 1.0, False, True)


PhiOption = Annotated[
    float, typer.Option(help="Area fraction of the gas (default: 3000 disks in L = 200 R).")
]
AlphaOption = Annotated[float, typer.Option(help="Normal restitution coefficient, in (0, 1].")]
BoxOption = Annotated[float, typer.Option(help="Side L of the square periodic box [R].")]
DistanceOption = Annotated[
    float, typer.Option(help="Centre-to-centre distance D_AB of intruders A and B [R].")
]
RadiusOption = Annotated[
    float, typer.Option("--intruder-radius", help="Radius R_I of disk intruders [R].")
]
StructureOption = Annotated[
    str, typer.Option(help="Structure-factor reading: leading, full or nonequilibrium.")
]
JsonOption = Annotated[bool, typer.Option("--json", help="Print one JSON object.")]


def _dump_json(value: Any) -> str:
    """:func:`drivengas.io.dump_json`, imported when needed (it loads xarray)."""
    from drivengas import io

    return io.dump_json(value)


SchedulerOption = Annotated[
    str | None, typer.Option(help="Address of a running Dask scheduler (tcp://host:port).")
]
SlurmFlag = Annotated[
    bool, typer.Option("--slurm", help="Start workers as Slurm jobs (dask-jobqueue).")
]
SlurmOptions = Annotated[
    list[str] | None,
    typer.Option(
        "--slurm-option",
        help="key=value passed to SLURMCluster (queue, account, walltime, memory, ...); "
        "repeatable.",
    ),
]
WorkersOption = Annotated[
    int | None,
    typer.Option(help="Worker processes (local: default one per core; --slurm: jobs)."),
]


CollisionalNoiseOption = Annotated[
    bool,
    typer.Option(
        "--collisional-noise",
        help="Add the shot noise of the collisional energy losses to the temperature "
        "equation (not in the paper; see drivengas.theory.hydro.collisional_loss_noise).",
    ),
]


@theory_app.command("force")
def theory_force(
    phi: PhiOption = REFERENCE_PHI,
    alpha: AlphaOption = REFERENCE_ALPHA,
    box: BoxOption = REFERENCE_BOX,
    distance: DistanceOption = REFERENCE_DISTANCE,
    intruder_radius: RadiusOption = REFERENCE_INTRUDER_RADIUS,
    shape: Annotated[str, typer.Option(help="Intruder shape: disk or ellipse.")] = "disk",
    a: Annotated[
        float | None, typer.Option("--a", help="Ellipse semi-major axis [R] (default 10).")
    ] = None,
    b: Annotated[
        float | None, typer.Option("--b", help="Ellipse semi-minor axis [R] (default 5).")
    ] = None,
    theta_a: Annotated[
        float, typer.Option(help="Orientation of A's major axis from x [degrees].")
    ] = 0.0,
    theta_b: Annotated[
        float, typer.Option(help="Orientation of B's major axis from x [degrees].")
    ] = 0.0,
    structure: StructureOption = "nonequilibrium",
    noise: Annotated[
        float | None,
        typer.Option(
            help="Noise strength Gamma [m^(1/2) E^(3/2)/R] in your energy unit E; "
            "sets t_mf. Default: the Gamma for which T_MF = 1."
        ),
    ] = None,
    collisional_noise: CollisionalNoiseOption = False,
    as_json: JsonOption = False,
) -> None:
    """Force on intruder B of the pair A-B (positive = repulsive), in T_MF/R."""
    with _user_errors():
        _check_state(phi, alpha)
        _check_structure(structure)
        if not (math.isfinite(box) and box > 0):
            raise UsageError(f"--box = {box:g} must be a positive length (in R)")
        if shape not in ("disk", "ellipse"):
            raise UsageError(f"--shape = {shape!r} is not one of disk, ellipse")
        if shape == "disk" and (a is not None or b is not None):
            raise UsageError("--a and --b apply to --shape ellipse only")
        if shape == "ellipse":
            a = 10.0 if a is None else a
            b = 5.0 if b is None else b
            if not b > 0:
                raise UsageError(f"--b = {b:g} must be > 0 (in R)")
            if not a >= b:
                raise UsageError(f"--a = {a:g} must be >= --b = {b:g} (a is the semi-major axis)")
        elif not intruder_radius > 0:
            raise UsageError(f"--intruder-radius = {intruder_radius:g} must be > 0 (in R)")
        if not distance > 0:
            raise UsageError(f"--distance = {distance:g} must be > 0 (in R)")
        if noise is not None and not noise > 0:
            raise UsageError(f"--noise = {noise:g} must be > 0")
        result = _force_result(
            phi, alpha, box, distance, intruder_radius, shape, a, b, theta_a, theta_b,
            structure, noise, collisional_noise,
        )  # fmt: skip
    if as_json:
        typer.echo(_dump_json(result))
        return
    _print_table(
        "drivengas theory force",
        [
            ("area fraction phi", result["phi"], ""),
            ("restitution alpha", result["alpha"], ""),
            ("box L", result["box"], "R"),
            ("distance D_AB", result["distance"], "R"),
            ("intruders", result["shape"], _shape_unit(result)),
            ("structure reading", result["structure"], ""),
            ("collisional-loss noise", "on" if result["collisional_noise"] else "off", ""),
            ("k_max", result["k_max"], "1/R"),
            ("T_MF", result["t_mf"], "E" if noise is not None else "T_MF"),
            ("force on B, x (+: repulsive)", result["force_x"], "T_MF/R"),
            ("force on B, y", result["force_y"], "T_MF/R"),
            ("force on A, x", result["force_a_x"], "T_MF/R"),
        ],
    )


def _check_pair_geometry(layout: tuple[Any, Any], box: Any) -> None:
    """Name the option and its allowed range when the pair A-B does not fit or touches."""
    from scipy.optimize import brentq

    from drivengas.geometry import contact_function, validate_intruders

    first, second = layout
    distance = second.x - first.x
    # Contact distance along x: the smallest D at which the pair stops overlapping.
    reach = first.half_extent("x") + second.half_extent("x")
    if first.shape == "disk":
        contact = reach
    else:
        contact = brentq(
            lambda d: contact_function(first, second, (d, 0.0)) - 1.0, 1e-9, reach, xtol=1e-10
        )
    if not distance > contact:
        raise UsageError(
            f"--distance = {distance:g} leaves no gap between intruders A and B: "
            f"it must be > {contact:.6g} R for these shapes"
        )
    width_y = 2.0 * max(first.half_extent("y"), second.half_extent("y"))
    need = max(distance + contact, width_y)
    if not box.lx > need:
        raise UsageError(
            f"--box = {box.lx:g} is too small for this pair: it must be > {need:.6g} R "
            "(the gap across the periodic boundary and the intruders' height must fit)"
        )
    validate_intruders(list(layout), box)


def _shape_unit(result: dict[str, Any]) -> str:
    if result["shape"] == "disk":
        return f"R_I = {result['intruder_radius']:g} R"
    return (
        f"a = {result['a']:g} R, b = {result['b']:g} R, "
        f"theta_A = {result['theta_a']:g} deg, theta_B = {result['theta_b']:g} deg"
    )


def _force_result(
    phi: float,
    alpha: float,
    box_side: float,
    distance: float,
    intruder_radius: float,
    shape: str,
    a: float | None,
    b: float | None,
    theta_a: float,
    theta_b: float,
    structure: str,
    noise: float | None,
    collisional_noise: bool = False,
) -> dict[str, Any]:
    from drivengas.geometry import Box
    from drivengas.theory import enskog, hydro
    from drivengas.theory.force import intruder_forces, k_max, pair_layout

    box = Box.square(box_side)
    layout = pair_layout(
        distance,
        box,
        shape,  # type: ignore[arg-type]
        radius=intruder_radius,
        a=a,
        b=b,
        theta_a=math.radians(theta_a),
        theta_b=math.radians(theta_b),
    )
    _check_pair_geometry(layout, box)
    coeffs = hydro.HydroCoefficients.from_state(phi, alpha, collisional_noise=collisional_noise)
    forces = intruder_forces(layout, box, coeffs, structure, validate=False)  # type: ignore[arg-type]
    t_mf = 1.0 if noise is None else float(enskog.t_mf(phi, alpha, noise))
    result: dict[str, Any] = {
        "force_x": float(forces[1, 0]),
        "force_y": float(forces[1, 1]),
        "force_a_x": float(forces[0, 0]),
        "force_a_y": float(forces[0, 1]),
        "force_units": "T_MF/R",
        "phi": phi,
        "alpha": alpha,
        "structure": structure,
        "collisional_noise": collisional_noise,
        "t_mf": t_mf,
        "noise": float(coeffs.noise) if noise is None else noise,
        "box": box_side,
        "distance": distance,
        "shape": shape,
        "k_max": k_max(phi),
        "k_perp": 2 * math.pi / box_side,
        "mean_free_path": float(enskog.mean_free_path(phi)),
        "n_particles_equivalent": phi * box_side**2 / math.pi,
    }
    if shape == "disk":
        result["intruder_radius"] = intruder_radius
    else:
        result.update(a=a, b=b, theta_a=theta_a, theta_b=theta_b)
    return result


@theory_app.command("transition")
def theory_transition(
    alpha: AlphaOption = REFERENCE_ALPHA,
    distance: DistanceOption = REFERENCE_DISTANCE,
    structure: StructureOption = "nonequilibrium",
    box: BoxOption = REFERENCE_BOX,
    intruder_radius: RadiusOption = REFERENCE_INTRUDER_RADIUS,
    collisional_noise: CollisionalNoiseOption = False,
    as_json: JsonOption = False,
) -> None:
    """Area fraction phi_c in [0.01, 0.75] where the force between two disks changes sign."""
    from drivengas.geometry import Box
    from drivengas.theory.force import pair_layout
    from drivengas.theory.transition import transition_densities

    with _user_errors():
        _check_range("--alpha", alpha, 0.0, 1.0, False, True)
        _check_structure(structure)
        if not (math.isfinite(box) and box > 0):
            raise UsageError(f"--box = {box:g} must be a positive length (in R)")
        if not distance > 0:
            raise UsageError(f"--distance = {distance:g} must be > 0 (in R)")
        if not intruder_radius > 0:
            raise UsageError(f"--intruder-radius = {intruder_radius:g} must be > 0 (in R)")
        the_box = Box.square(box)
        layout = pair_layout(distance, the_box, radius=intruder_radius)
        _check_pair_geometry(layout, the_box)
        start = time.perf_counter()
        roots = transition_densities(
            alpha, distance, structure, the_box, layout,  # type: ignore[arg-type]
            collisional_noise=collisional_noise,
        )  # fmt: skip
        seconds = time.perf_counter() - start
    result = {
        "phi_c": roots[0] if roots else None,
        "all_phi_c": roots,
        "alpha": alpha,
        "distance": distance,
        "structure": structure,
        "box": box,
        "intruder_radius": intruder_radius,
        "collisional_noise": collisional_noise,
        "seconds": seconds,
    }
    if as_json:
        typer.echo(_dump_json(result))
        return
    _print_table(
        "drivengas theory transition",
        [
            ("restitution alpha", alpha, ""),
            ("distance D_AB", distance, "R"),
            ("structure reading", structure, ""),
            ("collisional-loss noise", "on" if collisional_noise else "off", ""),
            (
                "phi_c",
                "none in [0.01, 0.75]" if not roots else ", ".join(f"{r:.6f}" for r in roots),
                "(repulsive below, attractive above)" if roots else "",
            ),
        ],
    )


FIGURES: dict[str, tuple[str, str]] = {
    "structure_factors": ("structure_factor_curves", "figure_structure_factors"),
    "fig3a_force_vs_distance": ("force_vs_distance", "figure_force_vs_distance"),
    "fig3b_force_vs_phi": ("force_vs_phi", "figure_force_vs_phi"),
    "fig5_force_vs_eccentricity": ("force_vs_eccentricity", "figure_force_vs_eccentricity"),
    "fig6_force_vs_orientation": ("force_vs_orientation", "figure_force_vs_orientation"),
    "fig7_orientation_map": ("orientation_map", "figure_orientation_map"),
    "phase_diagram_phi_c": ("transition_diagram", "figure_transition_diagram"),
}


@theory_app.command("figures")
def theory_figures(
    out: Annotated[Path, typer.Option(help="Directory for the netCDF and PNG files.")] = Path(
        "drivengas-figures"
    ),
    only: Annotated[
        list[str] | None,
        typer.Option(help=f"Only these figures (repeatable): {', '.join(FIGURES)}."),
    ] = None,
    collisional_noise: CollisionalNoiseOption = False,
) -> None:
    """Compute every theory figure of the paper; write NAME.nc and NAME.png into --out."""
    import matplotlib

    matplotlib.use("Agg")
    from drivengas import io, plot
    from drivengas.theory import figures

    with _user_errors():
        names = list(FIGURES) if not only else only
        unknown = [n for n in names if n not in FIGURES]
        if unknown:
            raise UsageError(f"--only = {unknown[0]!r} is not one of {', '.join(FIGURES)}")
        if out.exists() and not out.is_dir():
            raise UsageError(f"--out = {str(out)!r} exists and is not a directory")
    written = []
    with _progress(len(names)) as advance:
        for name in names:
            data_fn, figure_fn = FIGURES[name]
            start = time.perf_counter()
            ds = getattr(figures, data_fn)(collisional_noise=collisional_noise)
            config = {"figure": name, "function": data_fn, "collisional_noise": collisional_noise}
            io.write_dataset(ds, out / f"{name}.nc", config=config)
            fig = getattr(plot, figure_fn)(ds)
            with io.atomic_path(out / f"{name}.png") as tmp:
                fig.savefig(tmp, dpi=150, format="png")
            written.append((name, time.perf_counter() - start))
            advance(name)
    for name, seconds in written:
        typer.echo(f"{out / name}.nc, .png  ({seconds:.1f} s)")


@contextmanager
def _progress(total: int) -> Iterator[Callable[[str], None]]:
    """A rich progress bar on a terminal; silent otherwise."""
    if not sys.stderr.isatty():
        yield lambda name: None
        return
    from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

    with Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        TextColumn("{task.completed}/{task.total}"),
        TimeRemainingColumn(),
        transient=True,
    ) as progress:
        task = progress.add_task("figures", total=total)
        yield lambda name: progress.update(task, advance=1, description=name)


def _print_table(title: str, rows: list[tuple[str, Any, str]]) -> None:
    from rich.console import Console
    from rich.table import Table

    table = Table(title=title)
    table.add_column("quantity")
    table.add_column("value", justify="right")
    table.add_column("unit")
    for name, value, unit in rows:
        text = f"{value:.6g}" if isinstance(value, float) else str(value)
        table.add_row(name, text, unit)
    Console().print(table)


@app.command("config")
def config_command(
    toml: Annotated[
        bool, typer.Option("--toml", help="Print the default configuration as TOML.")
    ] = False,
) -> None:
    """Every configuration key of `drivengas simulate`, with unit, default and range."""
    from drivengas.config import describe_keys, load_config

    typer.echo(load_config().to_toml() if toml else describe_keys())


@app.command("simulate")
def simulate(
    config_file: Annotated[
        Path | None,
        typer.Argument(
            help="TOML configuration (default: the paper's reference state, short run)."
        ),
    ] = None,
    set_values: Annotated[
        list[str] | None,
        typer.Option("--set", help="section.key=value (a TOML value); repeatable."),
    ] = None,
    out: Annotated[Path, typer.Option(help="Directory for result.nc and checkpoint.pkl.")] = Path(
        "drivengas-run"
    ),
    resume: Annotated[
        bool, typer.Option("--resume", help="Continue from the checkpoint in --out.")
    ] = False,
    overwrite: Annotated[
        bool, typer.Option("--overwrite", help="Start afresh even if --out holds a run.")
    ] = False,
    as_json: JsonOption = False,
) -> None:
    """Event-driven simulation of the driven gas around fixed intruders.

    Forces are on intruder B (the second) along the A->B axis, positive =
    repulsive, in T_MF/R; `drivengas config` lists every key.
    """
    from drivengas.config import ConfigError, load_config
    from drivengas.md.runner import CHECKPOINT_NAME, RESULT_NAME, RunInterrupted, run_simulation

    with _user_errors():
        try:
            config = load_config(config_file, set_values or [])
        except ConfigError as err:
            raise UsageError(str(err)) from None
        if out.exists() and not out.is_dir():
            raise UsageError(f"--out = {str(out)!r} exists and is not a directory")
        existing = [n for n in (CHECKPOINT_NAME, RESULT_NAME) if (out / n).exists()]
        if existing and not (resume or overwrite):
            raise UsageError(
                f"--out = {str(out)!r} already holds {', '.join(existing)}: "
                "pass --resume to continue that run, --overwrite to replace it, "
                "or choose another --out"
            )
        if resume and not (out / CHECKPOINT_NAME).exists():
            raise UsageError(f"--resume: there is no {CHECKPOINT_NAME} in {str(out)!r}")
    if sys.stderr.isatty():
        typer.echo(
            f"drivengas simulate: N = {config.n_particles}, "
            f"{config.equilibration:g} + {config.collisions_per_particle:g} collisions per "
            "particle (the very first run also compiles the engine, about 25 s)",
            err=True,
        )
    try:
        with _simulation_progress() as progress:
            output = run_simulation(config, out, resume=resume, progress=progress)
    except RunInterrupted as err:
        typer.echo(f"Interrupted: {err}. Continue with --resume.", err=True)
        raise typer.Exit(130) from None
    except ValueError as err:  # a checkpoint of another configuration, say
        typer.echo(f"Error: {err}", err=True)
        raise typer.Exit(2) from None
    except RuntimeError as err:  # inelastic collapse and other engine failures
        typer.echo(f"Error: {err}", err=True)
        raise typer.Exit(1) from None
    summary = output.summary
    _write_simulation_figure(output.dataset, out / "result.png")
    if as_json:
        typer.echo(_dump_json(summary))
        return
    rows = [
        ("gas disks N", summary["n_particles"], ""),
        (
            "area fraction phi (box) / phi_gas",
            f"{summary['phi']:.4f} / {summary['phi_gas']:.4f}",
            "",
        ),
        ("collisions per particle", summary["collisions_per_particle"], ""),
        ("steady temperature T_s", _pm_text(summary, "temperature"), "T_MF"),
        ("T_MF", summary["t_mf"], "E"),
        ("Z = p / (n T) (Enskog)", f"{_pm_text(summary, 'z')} ({summary['z_enskog']:.4f})", ""),
        (
            "collision frequency (Enskog)",
            f"{_pm_text(summary, 'collision_frequency')} "
            f"({summary['collision_frequency_enskog']:.4f})",
            summary["collision_frequency_units"],
        ),
        ("collision temperature T_coll", _pm_text(summary, "collision_temperature"), "T_MF"),
        ("a2 (van Noije & Ernst)", f"{_pm_text(summary, 'a2')} ({summary['a2_theory']:.4f})", ""),
        (
            f"a2 local, cells of {summary['a2_local_cell']:g} R",
            _pm_text(summary, "a2_local"),
            "",
        ),
        ("energy balance", summary["energy_balance"], "E"),
        ("collisions per second", summary["collisions_per_second"], "1/s"),
        ("compiling the engine (cached after the first run)", summary["compile_seconds"], "s"),
    ]
    if summary["force_x"] is not None:
        rows.append(
            (
                "force on B along A->B",
                _pm_text(summary, "force_x"),
                "T_MF/R",
            )
        )
        rows.append(
            (
                "force on B across",
                _pm_text(summary, "force_y"),
                "T_MF/R",
            )
        )
    _print_table(f"drivengas simulate -> {out / RESULT_NAME}", rows)


def _write_simulation_figure(ds: Any, path: Path) -> None:
    """result.png: Fig. 2 panels, S(k) against the theory at the gas's phi_gas, maps."""
    import matplotlib

    matplotlib.use("Agg")
    from drivengas import io, plot
    from drivengas.theory.figures import structure_factor_curves

    predicted = None
    if "k" in ds.coords and float(ds.attrs.get("alpha", 1.0)) < 1.0:
        k = ds["k"].values
        # The theory at the measured steady temperature's state point (T in T_MF units).
        predicted = structure_factor_curves(
            k=np.geomspace(k.min(), k.max(), 100), phi=float(ds.attrs["phi_gas"]),
            alpha=float(ds.attrs["alpha"]),
        )  # fmt: skip
    fig = plot.figure_simulation(ds, predicted)
    with io.atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")


@contextmanager
def _simulation_progress() -> Iterator[Callable[[Any], None] | None]:
    """A rich progress bar (simulated time, cpp, collisions/s, time left) on a terminal."""
    if not sys.stderr.isatty():
        yield None
        return
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

    with Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        TextColumn("t = {task.fields[t]:.4g}"),
        TextColumn("{task.fields[cpp]:.0f} coll/particle"),
        TextColumn("{task.fields[rate]:.3g} coll/s"),
        TimeRemainingColumn(),
        console=Console(stderr=True),
    ) as bar:
        task = bar.add_task("starting", total=1, t=0.0, cpp=0.0, rate=0.0)

        def update(p: Any) -> None:
            bar.update(
                task,
                completed=p.step,
                total=p.total_steps,
                description=p.phase,
                t=p.time,
                cpp=p.collisions_per_particle,
                rate=p.collisions_per_second,
            )

        yield update


def _warn_default_drift(sweep: Any, out: Path, sweep_file: Path) -> None:
    """Say on stderr which stored points differ from the sweep's only in keys it leaves unset."""
    from drivengas.sweep import default_drift

    for found in default_drift(sweep, out):
        keys = found["keys"]
        where = ", ".join(f"{k} = {v}" for k, v in found["point"].items()) or "its one point"
        changes = "; ".join(
            f"{k}: {old!r} in the store, {new!r} now" for k, (old, new) in keys.items()
        )
        settings = ", ".join(f"{k} = {old!r}" for k, (old, _) in keys.items())
        typer.echo(
            f"drivengas sweep: note: {found['dir']} ({found['finished']} finished replicas) "
            f"differs from this sweep's point ({where}) only in keys that {sweep_file} does "
            f"not set ({changes}). If a default has changed since it ran, this sweep runs "
            f"the point afresh; to continue the stored one, set {settings} in the sweep "
            "file's [base].",
            err=True,
        )


@app.command("sweep")
def sweep_command(
    sweep_file: Annotated[
        Path, typer.Argument(help="Sweep file: [base] config, [grid] key = [values], replicas.")
    ],
    scheduler: SchedulerOption = None,
    slurm: SlurmFlag = False,
    slurm_option: SlurmOptions = None,
    workers: WorkersOption = None,
    out: Annotated[Path, typer.Option(help="Output store; rerunning skips what is done.")] = Path(
        "drivengas-sweep"
    ),
    as_json: JsonOption = False,
) -> None:
    """Run a grid of state points times replicas on Dask; merge them into OUT/sweep.nc.

    Each replica runs in checkpointed chunks; a killed sweep, rerun with the
    same --out, finishes with the results an uninterrupted one would have.
    """
    from drivengas.sweep import SweepError, load_sweep

    with _user_errors():
        slurm_options = _cluster_options("sweep", scheduler, slurm, slurm_option, workers, out)
        try:
            sweep = load_sweep(sweep_file)
        except SweepError as err:
            raise UsageError(str(err)) from None
    _warn_default_drift(sweep, out, sweep_file)
    n_runs = len(sweep.unique_points()) * sweep.replicas
    if sys.stderr.isatty():
        typer.echo(
            f"drivengas sweep: {len(sweep.points)} state points x {sweep.replicas} replicas "
            f"({n_runs} runs) -> {out}",
            err=True,
        )
    try:
        report, merged = _run_sweep(sweep, out, scheduler, workers, slurm_options)
    except KeyboardInterrupt:
        _interrupted(out)
    result = {**report.to_dict(), "out": str(out), "merged": str(out / "sweep.nc")}
    if as_json:
        typer.echo(_dump_json(result))
    else:
        rows: list[tuple[str, Any, str]] = [
            ("state points x replicas", f"{len(sweep.points)} x {sweep.replicas}", ""),
            ("replicas already done (skipped)", report.skipped, ""),
            ("replicas finished now", report.finished, ""),
            ("tasks (chunks) run", report.tasks, ""),
            ("collisions per second, all workers", report.collisions_per_second, "1/s"),
            ("wall time", report.wall_seconds, "s"),
            ("failed replicas", len(report.failures), ""),
        ]
        _print_table(f"drivengas sweep -> {out / 'sweep.nc'}", rows)
    _report_failures(report.failures)


@app.command("reproduce")
def reproduce_command(
    out: Annotated[
        Path, typer.Option(help="Output directory; rerunning continues what is unfinished.")
    ] = Path("drivengas-reproduce"),
    budget: Annotated[
        float,
        typer.Option(
            help="Wall-time budget in minutes: the simulations are sized to fit it, up to "
            "the paper's statistics."
        ),
    ] = 30.0,
    scheduler: SchedulerOption = None,
    slurm: SlurmFlag = False,
    slurm_option: SlurmOptions = None,
    workers: WorkersOption = None,
    collisional_noise: CollisionalNoiseOption = False,
    as_json: JsonOption = False,
) -> None:
    """Reproduce the paper: simulations and theory side by side, figures, OUT/report.md.

    Runs the paper's Fig. 2 and Fig. 3 simulations, two ellipses at several
    orientations and the bath-step check, sized to the budget, on Dask; writes
    every figure with simulation points on the theory's lines and a report
    with the table paper vs. ours.
    """
    from drivengas.reproduce import ReproduceError, reproduce
    from drivengas.sweep import dask_client

    with _user_errors():
        if not (math.isfinite(budget) and budget > 0):
            raise UsageError(f"--budget = {budget:g} is outside the allowed range (0, inf) [min]")
        slurm_options = _cluster_options("reproduce", scheduler, slurm, slurm_option, workers, out)
    command = f"drivengas reproduce --out {out} --budget {budget:g}"
    if collisional_noise:
        command += " --collisional-noise"
    log = (lambda text: typer.echo(text, err=True)) if sys.stderr.isatty() else (lambda t: None)
    try:
        with _sweep_progress() as progress:
            numbers = reproduce(
                out,
                budget,
                lambda: dask_client(scheduler, workers, slurm_options),
                workers=workers if scheduler is None else None,
                progress=progress,
                log=log,
                command=command,
                collisional_noise=collisional_noise,
            )
    except ReproduceError as err:  # e.g. OUT planned for another budget
        typer.echo(f"Error: {err}", err=True)
        raise typer.Exit(2) from None
    except KeyboardInterrupt:
        _interrupted(out)
    if as_json:
        typer.echo(_dump_json({**numbers, "report": str(out / "report.md")}))
    else:
        ref = numbers["reference"]
        rows: list[tuple[str, Any, str]] = [
            ("F_B,x at the reference (paper F_0 = 0.015)", _pm_text(ref, "force_x"), "T_MF/R"),
            ("(F_B - F_A)/2 at the reference", _pm_text(ref, "force_antisymmetric"), "T_MF/R"),
            ("intervals at the reference (paper: 10^4)", ref["intervals"], ""),
            ("T_s / T_MF", _pm_text(ref, "temperature"), ""),
            ("wall time, this invocation", numbers["wall_minutes"], "min"),
            (
                f"wall time, all {numbers['invocations']} invocation(s)",
                numbers["total_wall_minutes"],
                "min",
            ),  # fmt: skip
        ]
        for reading, value in numbers["phi_c"]["theory"].items():
            rows.append((f"phi_c theory, {reading}", "none" if value is None else value, ""))
        sim = numbers["phi_c"]["simulation"]
        rows.append(("phi_c simulation", "none" if sim is None else sim["phi_c"], ""))
        _print_table(f"drivengas reproduce -> {out / 'report.md'}", rows)
        typer.echo(numbers["verdict"])
    _report_failures(numbers["failures"])


def _pm_text(values: dict[str, Any], key: str) -> str:
    """``value +- error``, both to the error's second significant digit.

    Without a (finite, nonzero) error, the value to 4 significant digits.
    """
    value, error = values.get(key), values.get(f"{key}_err")
    if value is None or not math.isfinite(value):
        return "n/a"
    if error is None or not math.isfinite(error) or error <= 0:
        return f"{value:.4g}"
    decimals = max(0, 1 - math.floor(math.log10(error)))
    return f"{value:.{decimals}f} +- {error:.{decimals}f}"


def _interrupted(out: Path) -> NoReturn:
    """Ctrl-C during a sweep or reproduction: say how to continue; exit code 130."""
    typer.echo(
        f"Interrupted: finished replicas and checkpoints are in {out}; run the same "
        "command again to continue.",
        err=True,
    )
    raise typer.Exit(130) from None


def _report_failures(failures: list[dict[str, Any]]) -> None:
    """Print each failed replica with its state point and error; exit code 1 if any."""
    for failure in failures:
        typer.echo(
            f"Failed: {failure['point']} replica {failure['replica']} "
            f"(seed {failure['seed']}): {failure['error']}",
            err=True,
        )
    if failures:
        raise typer.Exit(1)


def _cluster_options(
    command: str,
    scheduler: str | None,
    slurm: bool,
    slurm_option: list[str] | None,
    workers: int | None,
    out: Path,
) -> dict[str, Any] | None:
    """Check the cluster options shared by sweep and reproduce; the SLURMCluster options."""
    from drivengas.sweep import SweepError, parse_slurm_options

    if scheduler is not None and slurm:
        raise UsageError("--scheduler and --slurm exclude each other: give one")
    if slurm_option and not slurm:
        raise UsageError("--slurm-option applies to --slurm only")
    if workers is not None and scheduler is not None:
        raise UsageError("--workers applies to the local cluster and --slurm, not --scheduler")
    if workers is not None and workers < 1:
        raise UsageError(f"--workers = {workers} is outside the allowed range [1, inf)")
    if out.exists() and not out.is_dir():
        raise UsageError(f"--out = {str(out)!r} exists and is not a directory")
    try:
        slurm_options = parse_slurm_options(slurm_option or []) if slurm else None
    except SweepError as err:
        raise UsageError(str(err)) from None
    if slurm:
        try:
            import dask_jobqueue  # noqa: F401
        except ImportError:
            raise UsageError(
                "--slurm needs dask-jobqueue: pip install 'drivengas[slurm]'"
            ) from None
    try:
        import distributed  # noqa: F401
    except ImportError:
        raise UsageError(
            f"drivengas {command} needs Dask: pip install 'drivengas[sweep]'"
        ) from None
    return slurm_options


def _run_sweep(
    sweep: Any, out: Path, scheduler: str | None, workers: int | None, slurm: Any
) -> tuple[Any, Any]:
    from drivengas.sweep import (
        SweepReport,
        dask_client,
        merge_sweep,
        run_sweep,
        unfinished_replicas,
    )

    if unfinished_replicas(sweep, out) == 0:  # all done: no cluster needed
        report = SweepReport(len(sweep.points), sweep.replicas)
        report.skipped = len(sweep.unique_points()) * sweep.replicas
    else:
        with dask_client(scheduler, workers, slurm) as client, _sweep_progress() as progress:
            report = run_sweep(sweep, out, client, progress=progress)
    return report, merge_sweep(sweep, out)


@contextmanager
def _sweep_progress() -> Iterator[Callable[[Any], None] | None]:
    """A rich progress bar (tasks done, collisions/s over all workers, time left) on a terminal."""
    if not sys.stderr.isatty():
        yield None
        return
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn

    with Progress(
        TextColumn("sweep"),
        BarColumn(),
        TextColumn("{task.completed}/{task.total} tasks"),
        TextColumn("{task.fields[rate]:.3g} coll/s"),
        TextColumn("{task.fields[left]} left"),
        TextColumn("{task.fields[failed]}"),
        console=Console(stderr=True),
    ) as bar:
        task = bar.add_task("sweep", total=None, rate=0.0, left="?", failed="")

        def update(p: Any) -> None:
            left = "?" if not math.isfinite(p.seconds_left) else _duration(p.seconds_left)
            bar.update(
                task,
                completed=p.tasks_done,
                total=p.tasks_total,
                rate=p.collisions_per_second,
                left=left,
                failed=f"{p.failed} failed" if p.failed else "",
            )

        yield update


def _duration(seconds: float) -> str:
    seconds = int(round(seconds))
    h, rest = divmod(seconds, 3600)
    m, s = divmod(rest, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m}:{s:02d}"


def main() -> None:
    """Entry point of ``python -m drivengas``."""
    app()
