"""``drivengas config`` and ``drivengas simulate``: one event-driven run."""

from __future__ import annotations

import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import typer

from drivengas.cli.common import (
    JsonOption,
    UsageError,
    dump_json,
    pm_text,
    print_table,
    user_errors,
)


def config_command(
    toml: Annotated[
        bool, typer.Option("--toml", help="Print the default configuration as TOML.")
    ] = False,
) -> None:
    """Every configuration key of `drivengas simulate`, with unit, default and range."""
    from drivengas.config import describe_keys, load_config

    typer.echo(load_config().to_toml() if toml else describe_keys())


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

    with user_errors():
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
        typer.echo(dump_json(summary))
        return
    rows = [
        ("gas disks N", summary["n_particles"], ""),
        (
            "area fraction phi (box) / phi_gas",
            f"{summary['phi']:.4f} / {summary['phi_gas']:.4f}",
            "",
        ),
        ("collisions per particle", summary["collisions_per_particle"], ""),
        ("steady temperature T_s", pm_text(summary, "temperature"), "T_MF"),
        ("T_MF", summary["t_mf"], "E"),
        ("Z = p / (n T) (Enskog)", f"{pm_text(summary, 'z')} ({summary['z_enskog']:.4f})", ""),
        (
            "collision frequency (Enskog)",
            f"{pm_text(summary, 'collision_frequency')} "
            f"({summary['collision_frequency_enskog']:.4f})",
            summary["collision_frequency_units"],
        ),
        ("collision temperature T_coll", pm_text(summary, "collision_temperature"), "T_MF"),
        ("a2 (van Noije & Ernst)", f"{pm_text(summary, 'a2')} ({summary['a2_theory']:.4f})", ""),
        (
            f"a2 local, cells of {summary['a2_local_cell']:g} R",
            pm_text(summary, "a2_local"),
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
                pm_text(summary, "force_x"),
                "T_MF/R",
            )
        )
        rows.append(
            (
                "force on B across",
                pm_text(summary, "force_y"),
                "T_MF/R",
            )
        )
    print_table(f"drivengas simulate -> {out / RESULT_NAME}", rows)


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
