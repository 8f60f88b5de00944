"""``drivengas config`` and ``drivengas simulate``: one event-driven run."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import numpy as np
import typer

from drivengas.cli.common import (
    JsonOption,
    UsageError,
    check_out_dir,
    dump_json,
    pm_text,
    print_table,
    simulation_progress,
    user_errors,
)

RESULT_FIGURE = "result.png"
"""The figure of a run's results, beside ``result.nc``."""
PROFILES_FIGURE = "profiles.png"
"""The figure of the gas around the intruders (runs with intruders)."""


def config_command(
    toml: Annotated[
        bool,
        typer.Option(
            "--toml",
            help="Print the default configuration as TOML to edit; keys whose default "
            "follows another key (alpha_wall, noise) are comments, so they keep following.",
        ),
    ] = False,
) -> None:
    """Every configuration key of `drivengas simulate`, with unit, default and range."""
    from drivengas.config import describe_keys, template_toml

    typer.echo(template_toml() if toml else describe_keys(), nl=not toml)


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
    out: Annotated[Path, typer.Option(help="Directory for result.nc and checkpoint.npz.")] = Path(
        "drivengas-run"
    ),
    resume: Annotated[
        bool,
        typer.Option(
            "--resume",
            help="Continue the run in --out from its checkpoint; a larger "
            "run.collisions_per_particle (or another run.checkpoint_minutes) extends "
            "it, finished or not; nothing else may change.",
        ),
    ] = False,
    overwrite: Annotated[
        bool,
        typer.Option(
            "--overwrite",
            help="Start afresh even if --out holds a run: its checkpoint, results, "
            "trajectory and figures are deleted first.",
        ),
    ] = False,
    trust_legacy_checkpoint: Annotated[
        bool,
        typer.Option(
            "--trust-legacy-checkpoint",
            help="With --resume: continue from the checkpoint.pkl of an earlier drivengas, "
            "converting it to checkpoint.npz.  It is a pickle, and loading a pickle can "
            "execute code: only for a file you made yourself.",
        ),
    ] = False,
    as_json: JsonOption = False,
) -> None:
    """Event-driven simulation of the driven gas around fixed intruders.

    Forces are in T_MF/R: with two intruders, on B (the second) along the
    A->B axis (positive = repulsive) and across it, and (F_B - F_A)/2; with
    any other number, on each intruder along the box's x and y axes.
    `drivengas config` lists every key.
    """
    from drivengas.config import ConfigError, load_config
    from drivengas.md.memory import GB, available_memory_bytes, check_memory
    from drivengas.md.runner import (
        CHECKPOINT_NAME,
        LEGACY_CHECKPOINT_NAME,
        RESULT_NAME,
        RunInterrupted,
        checkpoint_status,
        run_simulation,
    )
    from drivengas.trajectory import TRAJECTORY_NAME

    with user_errors():
        if resume and overwrite:
            raise UsageError(
                "--resume and --overwrite contradict each other: --resume continues the "
                "run in --out, --overwrite replaces it; pass one"
            )
        if trust_legacy_checkpoint and not resume:
            raise UsageError(
                "--trust-legacy-checkpoint applies to --resume only: it lets --resume "
                f"continue from a {LEGACY_CHECKPOINT_NAME}"
            )
        try:
            config = load_config(config_file, set_values or [])
        except ConfigError as err:
            raise UsageError(str(err)) from None
        check_out_dir(out)
        # every file a run leaves in --out: a new run must not mix with the old one's
        names = (
            CHECKPOINT_NAME,
            LEGACY_CHECKPOINT_NAME,
            RESULT_NAME,
            TRAJECTORY_NAME,
            RESULT_FIGURE,
            PROFILES_FIGURE,
        )
        existing = [n for n in names if (out / n).exists()]
        if existing and not (resume or overwrite):
            raise UsageError(
                f"--out = {str(out)!r} already holds {', '.join(existing)}: "
                "pass --resume to continue that run, --overwrite to replace it, "
                "or choose another --out"
            )
        if resume and not any((out / n).exists() for n in names[:2]):
            raise UsageError(f"--resume: there is no {CHECKPOINT_NAME} in {str(out)!r}")
        if resume:
            # an unreadable, foreign or untrusted legacy checkpoint: exit 2, nothing touched
            done, total = checkpoint_status(config, out, trust_legacy_checkpoint)
            if done == total and (out / RESULT_NAME).exists():
                kept = next(n for n in names if (out / n).exists())
                typer.echo(
                    f"Nothing to add: {str(out)!r} holds a finished run with all "
                    f"{config.intervals} "
                    f"intervals of run.interval = {config.interval:g} that "
                    f"run.collisions_per_particle = {config.collisions_per_particle:g} asks "
                    f"for; {RESULT_NAME}, {RESULT_FIGURE} and {kept} are unchanged "
                    "(a larger run.collisions_per_particle extends it)",
                    err=True,
                )
                raise typer.Exit(0)
        # before anything is allocated: a run that cannot fit is refused, not killed
        estimate = check_memory(config)
    if overwrite:
        # the old run's files go, so that none of them (a trajectory, a figure) is
        # left beside results it does not belong to
        for name in existing:
            (out / name).unlink()
    intervals = config.intervals
    measured = intervals * config.interval
    if measured != config.collisions_per_particle:
        typer.echo(
            f"Note: run.collisions_per_particle = {config.collisions_per_particle:g} is "
            f"{intervals} whole interval{'s' if intervals != 1 else ''} of run.interval = "
            f"{config.interval:g}: the run measures {measured:g} collisions per particle",
            err=True,
        )
    start = (
        f"N = {config.n_particles}, "
        f"{config.equilibration:g} + {measured:g} collisions per "
        "particle (the very first run also compiles the engine, about 25 s)"
    )
    if resume:
        start += (
            f"; resuming at step {done} of {total} ({100.0 * done / total:.0f} % done) "
            f"from {CHECKPOINT_NAME}"
        )
    try:
        with simulation_progress(start) as progress:
            output = run_simulation(
                config,
                out,
                resume=resume,
                progress=progress,
                trust_legacy_checkpoint=trust_legacy_checkpoint,
            )
    except RunInterrupted as err:
        typer.echo(f"Interrupted: {err}. Continue with --resume.", err=True)
        raise typer.Exit(130) from None
    except ValueError as err:  # a checkpoint of another configuration or unreadable, say
        typer.echo(f"Error: {err}", err=True)
        raise typer.Exit(2) from None
    except RuntimeError as err:  # inelastic collapse and other engine failures
        typer.echo(f"Error: {err}", err=True)
        raise typer.Exit(1) from None
    except MemoryError:  # the estimate fell short, or other programs took the memory
        available = available_memory_bytes()
        room = "unknown" if available is None else f"{available / GB:.3g} GB"
        typer.echo(
            f"Error: out of memory (the run was estimated at {estimate / GB:.3g} GB; "
            f"available now: {room}); lower system.n_particles or system.box, or set "
            "run.structure_every = 0",
            err=True,
        )
        raise typer.Exit(1) from None
    summary = output.summary
    profiles = "density_profile" in output.dataset
    # a few seconds (the theory's S(k) beside the measured one, matplotlib): said, not silent
    typer.echo(
        f"drivengas simulate: drawing {RESULT_FIGURE}"
        + (f" and {PROFILES_FIGURE}" if profiles else ""),
        err=True,
    )
    _write_simulation_figure(output.dataset, out / RESULT_FIGURE)
    if profiles:
        _write_profiles_figure(output.dataset, out / PROFILES_FIGURE)
    if as_json:
        typer.echo(dump_json(summary))
        return
    print_table(f"drivengas simulate -> {out / RESULT_NAME}", _summary_rows(summary))


def _with_note(text: str, note: str) -> str:
    return f"{text} {note}" if note and "+-" in text else text


def _memory_text(n_bytes: int) -> tuple[str, str]:
    """(value, unit) of a byte count in MB below a gigabyte, else in GB."""
    if n_bytes >= 1e9:
        return f"{n_bytes / 1e9:.3g}", "GB"
    return f"{n_bytes / 1e6:.3g}", "MB"


def _summary_rows(summary: dict[str, Any]) -> list[tuple[str, Any, str]]:
    """The (quantity, value, unit) rows of the `drivengas simulate` table.

    An error bar that rests on few samples says so beside it: the forces'
    errors come from the interval series and carry
    :func:`~drivengas.analysis.statistics.few_intervals_note`; the errors of
    T_s, Z, the collision frequency, T_coll and a2 come from the per-step
    series (one sample per ``run.sample_every``, usually hundreds) and a2
    local's from the structure samples, and the same rule holds for them
    with their own sample counts: an error estimated from fewer than
    MIN_INTERVALS_FOR_ERRORS samples is flagged.
    """
    from drivengas.analysis.statistics import few_intervals_note
    from drivengas.geometry import label
    from drivengas.md.observables import describe

    def units(key: str) -> str:
        return describe(key)[key][0]  # the observables' declaration

    energy = "E (unit of system.temperature)"
    step_note = few_intervals_note(int(summary.get("measured_steps", 0)), "samples")
    sample_note = few_intervals_note(int(summary.get("structure_samples", 0)), "samples")
    force_note = few_intervals_note(int(summary["intervals"]))

    def per_step(key: str) -> str:
        return _with_note(pm_text(summary, key), step_note)

    memory, memory_unit = _memory_text(int(summary["memory_bytes"]))
    three = summary.get("dimensions") == 3  # hard spheres: volume fractions, three components
    rows: list[tuple[str, Any, str]] = [
        ("gas spheres N" if three else "gas disks N", summary["n_particles"], ""),
        (
            f"{'volume' if three else 'area'} fraction phi (box) / phi_gas",
            f"{summary['phi']:.4f} / {summary['phi_gas']:.4f}",
            "",
        ),
        (
            "alpha (gas-gas) / alpha_wall (gas-intruder)",
            f"{summary['alpha']:g} / {summary['alpha_wall']:g}",
            "",
        ),
        (
            "collisions per particle, total (incl. equilibration)",
            summary["collisions_per_particle"],
            "",
        ),
        (
            "collisions per particle, measured (after equilibration)",
            summary["measured_collisions_per_particle"],
            "",
        ),
        (
            "force intervals measured",
            summary["intervals"] if summary.get("intruder_forces") else "none: no intruders",
            "",
        ),
        ("steady temperature T_s", per_step("temperature"), units("temperature")),
        ("mean-field temperature T_MF", summary["t_mf"], energy),
        ("Z = p / (n T) (Enskog)", f"{per_step('z')} ({summary['z_enskog']:.4f})", ""),
        (
            "collision frequency (Enskog)",
            f"{per_step('collision_frequency')} ({summary['collision_frequency_enskog']:.4f})",
            summary["collision_frequency_units"],
        ),
        (
            "collision temperature T_coll",
            per_step("collision_temperature"),
            units("collision_temperature"),
        ),
        ("a2 (van Noije & Ernst)", f"{per_step('a2')} ({summary['a2_theory']:.4f})", ""),
        *(
            []
            if three and summary.get("structure_samples", 0) == 0  # 3D default: not sampled
            else [
                (
                    f"a2 local, cells of {summary['a2_local_cell']:g} R",
                    _with_note(pm_text(summary, "a2_local"), sample_note),
                    "",
                )
            ]
        ),
        ("energy balance (change - injected + lost)", summary["energy_balance"], energy),
        ("memory (estimated)", memory, memory_unit),
        ("collisions per second", summary["collisions_per_second"], "1/s"),
        ("compiling the engine (cached after the first run)", summary["compile_seconds"], "s"),
    ]
    forces = summary.get("intruder_forces") or []
    if len(forces) == 2:
        for name, key in (
            ("force on B along A->B (x-axis of the pair; +: repulsive)", "force_x"),
            ("force on B across A->B (y-axis of the pair)", "force_y"),
            *([("force on B across A->B (z-axis of the pair)", "force_z")] if three else []),
            ("(F_B - F_A)/2 along A->B: the force to quote", "force_antisymmetric"),
        ):
            rows.append((name, _with_note(pm_text(summary, key), force_note), units(key)))
    else:
        for entry in forces:
            where = ", ".join(f"{entry[axis]:g}" for axis in ("x", "y", "z") if axis in entry)
            name = f"force on {label(entry['index'])} ({entry['shape']} at ({where})), box frame"
            value = f"F_x = {pm_text(entry, 'fx')}, F_y = {pm_text(entry, 'fy')}"
            if three:
                value += f", F_z = {pm_text(entry, 'fz')}"
            rows.append((name, _with_note(value, force_note), summary["force_units"]))
    for entry in forces:
        if entry["shape"] == "ellipse":  # a disk's torque is zero up to round-off
            name = f"torque on {label(entry['index'])} (ellipse; +: counter-clockwise)"
            value = _with_note(pm_text(entry, "torque"), force_note)
            rows.append((name, value, summary.get("torque_units", "T_MF")))
    return rows


def _write_profiles_figure(ds: Any, path: Path) -> None:
    """profiles.png (runs with intruders): n and T at each surface and on the axis, g(r)."""
    import matplotlib

    matplotlib.use("Agg")
    from drivengas import io, plot

    fig = plot.figure_profiles(ds)
    with io.atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")


def _write_simulation_figure(ds: Any, path: Path) -> None:
    """result.png: Fig. 2 panels, S(k) against the theory at the gas's phi_gas, maps."""
    import matplotlib

    matplotlib.use("Agg")
    from drivengas import io, plot
    from drivengas.theory.figures import structure_factor_curves

    predicted = None
    driven = float(ds.attrs.get("alpha", 1.0)) < 1.0 and float(ds.attrs.get("noise", 0.0)) > 0
    if "k" in ds.coords and driven:
        k = ds["k"].values
        # The theory of the driven gas at phi_gas and alpha, in T_MF units; the figure
        # draws the measured S in the same units.
        predicted = structure_factor_curves(
            k=np.geomspace(k.min(), k.max(), 100), phi=float(ds.attrs["phi_gas"]),
            alpha=float(ds.attrs["alpha"]), dimensions=int(ds.attrs.get("dimensions", 2)),
        )  # fmt: skip
    fig = plot.figure_simulation(ds, predicted)
    with io.atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
