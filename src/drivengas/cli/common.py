"""What the command groups share: input checks, option types, tables, progress bars.

Every command validates its options before any work and reports bad input as
``Error: --option = value ...`` with exit code 2 and no traceback.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated, Any, NoReturn

import typer

from drivengas.theory.force import STRUCTURES


class UsageError(Exception):
    """Bad command-line input: printed as ``Error: ...``, exit code 2."""


@contextmanager
def user_errors() -> Iterator[None]:
    """Turn ValueError (library input checks) and UsageError into exit code 2."""
    try:
        yield
    except (ValueError, UsageError) as err:
        typer.echo(f"Error: {err}", err=True)
        raise typer.Exit(2) from None


def check_range(
    option: str, value: float, low: float, high: float, closed_low: bool, closed_high: bool
) -> None:
    """Raise UsageError unless ``value`` lies in the interval (open or closed at each end)."""
    ok_low = value >= low if closed_low else value > low
    ok_high = value <= high if closed_high else value < high
    if not (math.isfinite(value) and ok_low and ok_high):
        interval = f"{'[' if closed_low else '('}{low:g}, {high:g}{']' if closed_high else ')'}"
        raise UsageError(f"{option} = {value:g} is outside the allowed range {interval}")


def check_structure(structure: str) -> None:
    """Raise UsageError unless ``structure`` is one of the theory's readings."""
    if structure not in STRUCTURES:
        raise UsageError(f"--structure = {structure!r} is not one of {', '.join(STRUCTURES)}")


def check_state(phi: float, alpha: float) -> None:
    """Raise UsageError unless (phi, alpha) is a state the theory covers."""
    from drivengas.theory.enskog import MAX_PHI

    check_range("--phi", phi, 0.0, MAX_PHI, False, True)
    check_range("--alpha", alpha, 0.0, 1.0, False, True)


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


def dump_json(value: Any) -> str:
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


def print_table(title: str, rows: list[tuple[str, Any, str]]) -> None:
    """Print (quantity, value, unit) rows as a rich table on stdout."""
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


def pm_text(values: dict[str, Any], key: str) -> str:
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


def interrupted(out: Path) -> NoReturn:
    """Ctrl-C during a sweep or reproduction: say how to continue; exit code 130."""
    typer.echo(
        f"Interrupted: finished replicas and checkpoints are in {out}; run the same "
        "command again to continue.",
        err=True,
    )
    raise typer.Exit(130) from None


def report_failures(failures: list[dict[str, Any]]) -> None:
    """Print each failed replica with its state point and error; exit code 1 if any."""
    for failure in failures:
        typer.echo(
            f"Failed: {failure['point']} replica {failure['replica']} "
            f"(seed {failure['seed']}): {failure['error']}",
            err=True,
        )
    if failures:
        raise typer.Exit(1)


def cluster_options(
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


@contextmanager
def sweep_progress() -> Iterator[Callable[[Any], None] | None]:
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
            left = "?" if not math.isfinite(p.seconds_left) else duration_text(p.seconds_left)
            bar.update(
                task,
                completed=p.tasks_done,
                total=p.tasks_total,
                rate=p.collisions_per_second,
                left=left,
                failed=f"{p.failed} failed" if p.failed else "",
            )

        yield update


def duration_text(seconds: float) -> str:
    """``h:mm:ss`` (or ``m:ss``) of a duration in seconds."""
    seconds = int(round(seconds))
    h, rest = divmod(seconds, 3600)
    m, s = divmod(rest, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m}:{s:02d}"
