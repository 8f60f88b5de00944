"""``drivengas sweep``: a grid of state points times replicas on Dask."""

from __future__ import annotations

import sys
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
    print_table,
    report_failures,
    sweep_progress,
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
    if sys.stderr.isatty():
        typer.echo(
            f"drivengas sweep: {len(sweep.points)} state points x {sweep.replicas} replicas "
            f"({n_runs} runs) -> {out}",
            err=True,
        )
    try:
        report, merged = _run_sweep(sweep, out, scheduler, workers, slurm_options)
    except KeyboardInterrupt:
        interrupted(out)
    result = {**report.to_dict(), "out": str(out), "merged": str(out / "sweep.nc")}
    if as_json:
        typer.echo(dump_json(result))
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
        print_table(f"drivengas sweep -> {out / 'sweep.nc'}", rows)
    report_failures(report.failures)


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
