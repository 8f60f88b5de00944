"""``drivengas sweep``: a grid of state points times replicas on Dask."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Any

import typer

from drivengas.cli.common import (
    JsonOption,
    SchedulerOption,
    SlurmFlag,
    SlurmOptions,
    UsageError,
    WorkersOption,
    cluster_options,
    dump_json,
    interrupted,
    pm_text,
    print_table,
    report_failures,
    sweep_progress,
    table_console,
    user_errors,
)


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

    with user_errors():
        slurm_options = cluster_options("sweep", scheduler, slurm, slurm_option, workers, out)
        try:
            sweep = load_sweep(sweep_file)
        except SweepError as err:
            raise UsageError(str(err)) from None
    _warn_default_drift(sweep, out, sweep_file)
    n_runs = len(sweep.unique_points()) * sweep.replicas
    typer.echo(  # the start line, on a terminal and in a batch log alike
        f"drivengas sweep: {len(sweep.points)} state points x {sweep.replicas} replicas "
        f"({n_runs} runs) -> {out}",
        err=True,
    )
    try:
        report, merged = _run_sweep(sweep, out, scheduler, workers, slurm_options)
    except SweepError as err:  # e.g. no scheduler at --scheduler
        typer.echo(f"Error: {err}", err=True)
        raise typer.Exit(2) from None
    except KeyboardInterrupt:
        interrupted(out)
    points = point_summaries(sweep, merged)
    result = {
        **report.to_dict(),
        "out": str(out),
        "merged": str(out / "sweep.nc"),
        "state_points": points,
    }
    if as_json:
        typer.echo(dump_json(result))
    else:
        rows: list[tuple[str, Any, str]] = [
            ("state points x replicas", f"{len(sweep.points)} x {sweep.replicas}", ""),
            ("replicas already done (skipped)", report.skipped, ""),
            ("replicas finished now", report.finished, ""),
            ("tasks (chunks) run", report.tasks, ""),
            (
                "collisions per second, all workers",
                "n/a (nothing ran)"
                if math.isnan(report.collisions_per_second)
                else report.collisions_per_second,
                "1/s",
            ),
            ("wall time", report.wall_seconds, "s"),
            ("failed replicas", len(report.failures), ""),
        ]
        print_table(f"drivengas sweep -> {out / 'sweep.nc'}", rows)
        _print_points(points)
    report_failures(report.failures)


POINT_QUANTITIES = (
    ("temperature", "T_s/T_MF"),
    ("z", "Z"),
    ("force_antisymmetric", "(F_B - F_A)/2"),
)
"""The merged observables the summary shows per state point: (name in sweep.nc, heading)."""


def point_summaries(sweep: Any, merged: Any) -> list[dict[str, Any]]:
    """Per state point: its grid values, finished replicas, intervals and main observables.

    Parameters
    ----------
    sweep : drivengas.sweep.Sweep
        The sweep.
    merged : xarray.Dataset
        Its :func:`drivengas.sweep.merge_sweep` Dataset: each value is the mean
        over the finished replicas, its error the larger of the replicas'
        scatter / sqrt(R) and their propagated errors (R >= 2), else the one
        replica's block-averaged error.

    Returns
    -------
    list of dict
        One per state point in grid order: ``point`` {key: value text},
        ``replicas`` (finished), ``intervals`` (force intervals, summed over
        the finished replicas), and ``temperature`` [T_MF], ``z`` [1],
        ``force_antisymmetric`` [T_MF/R], each with ``_err``; None where
        nothing finished (or, for the force, without two intruders).
    """
    import numpy as np

    def number(name: str, index: tuple[int, ...]) -> float | None:
        value = float(merged[name].values[index])
        return value if np.isfinite(value) else None

    summaries = []
    for point in sweep.points:
        intervals = merged["intervals"].values[point.index]
        entry: dict[str, Any] = {
            "point": sweep.describe(point),
            "replicas": int(merged["n_replicas"].values[point.index]),
            "intervals": int(np.nansum(intervals)),
        }
        for name, _ in POINT_QUANTITIES:
            entry[name] = number(name, point.index)
            entry[f"{name}_err"] = number(f"{name}_err", point.index)
        summaries.append(entry)
    return summaries


def _print_points(points: list[dict[str, Any]]) -> None:
    """The state points' table: grid values, replicas, intervals, T_s, Z, (F_B - F_A)/2.

    An error from fewer than MIN_INTERVALS_FOR_ERRORS intervals carries a
    ``*``, explained under the table (a column would not fit 80 characters).
    """
    from rich import box
    from rich.table import Table
    from rich.text import Text

    from drivengas.analysis.statistics import few_intervals_note

    table = Table(
        title="per state point: mean over the R replicas +- the larger of their scatter / "
        "sqrt(R) and their errors propagated (R = 1: its block error); T_s in T_MF, "
        "(F_B - F_A)/2 along A->B in T_MF/R",
        # no column rules, one space between columns: the numbers fit 80 characters
        box=box.SIMPLE_HEAD,
        collapse_padding=True,
        pad_edge=False,
    )
    table.add_column("state point", overflow="fold", min_width=12)
    table.add_column("R", justify="right", no_wrap=True)
    table.add_column("intervals", justify="right", no_wrap=True)
    for _, heading in POINT_QUANTITIES:
        table.add_column(heading, justify="right", no_wrap=True)
    footnotes = []
    for point in points:
        where = ", ".join(f"{k} = {v}" for k, v in point["point"].items()) or "the one point"
        note = few_intervals_note(point["intervals"]) if point["replicas"] else ""
        cells = [where, str(point["replicas"]), str(point["intervals"])]
        for name, _ in POINT_QUANTITIES:
            text = pm_text(point, name)
            cells.append(f"{text} *" if note and "+-" in text else text)
        if note and any("+-" in cell for cell in cells):
            footnotes.append(f"* {where}: {note.strip('()')}")
        table.add_row(*(Text(cell) for cell in cells))  # grid values are not markup
    console = table_console()
    console.print(table)
    for line in footnotes:
        console.print(Text(line), soft_wrap=True)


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
        with dask_client(scheduler, workers, slurm) as client, sweep_progress() as progress:
            report = run_sweep(sweep, out, client, progress=progress)
    return report, merge_sweep(sweep, out)
