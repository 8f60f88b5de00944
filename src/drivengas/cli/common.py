"""What the command groups share: input checks, option types, tables, progress reports.

Every command validates its options before any work and reports bad input as
``Error: --option = value ...`` with exit code 2 and no traceback.
"""

from __future__ import annotations

import math
import os
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated, Any, NoReturn

import typer

from drivengas.geometry import SHAPES
from drivengas.theory.force import (
    REFERENCE_BOX,
    REFERENCE_PHI,
    STRUCTURES,
)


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


def check_length(option: str, value: float, what: str = "length (in R)") -> None:
    """Raise UsageError unless ``value`` is positive and finite."""
    if not (math.isfinite(value) and value > 0):
        raise UsageError(f"{option} = {value:g} must be a positive, finite {what}")


def check_structure(structure: str) -> None:
    """Raise UsageError unless ``structure`` is one of the theory's readings."""
    if structure not in STRUCTURES:
        raise UsageError(f"--structure = {structure!r} is not one of {', '.join(STRUCTURES)}")


def check_shape(shape: str) -> None:
    """Raise UsageError unless ``shape`` is one of the intruder shapes."""
    if shape not in SHAPES:
        raise UsageError(f"--shape = {shape!r} is not one of {', '.join(SHAPES)}")


def check_state(phi: float, alpha: float) -> None:
    """Raise UsageError unless (phi, alpha) is a state the theory covers."""
    from drivengas.theory.enskog import MAX_PHI

    check_range("--phi", phi, 0.0, MAX_PHI, False, True)
    check_range("--alpha", alpha, 0.0, 1.0, False, True)


def check_out_dir(out: Path, option: str = "--out") -> None:
    """Raise UsageError unless ``out`` is, or can be made, a writable directory.

    Checked before any work, so that a long run is not lost at its first
    write: ``out`` must be a directory or not exist, and the nearest of its
    ancestors that exists must be a directory this process may write to.
    """
    if out.exists():
        if not out.is_dir():
            raise UsageError(f"{option} = {str(out)!r} exists and is not a directory")
        if not os.access(out, os.W_OK | os.X_OK):
            raise UsageError(f"{option} = {str(out)!r} is a directory this user cannot write to")
        return
    parent = out.absolute().parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise UsageError(
            f"{option} = {str(out)!r} cannot be made: {str(parent)!r} is a file, not a directory"
        )
    if not os.access(parent, os.W_OK | os.X_OK):
        raise UsageError(
            f"{option} = {str(out)!r} cannot be made: this user cannot write to {str(parent)!r}"
        )


def _reference_phi_gas() -> float:
    """phi_gas of the reference run: its N disks over the box minus the two intruders."""
    from drivengas import reference
    from drivengas.geometry import Box, Disk
    from drivengas.geometry import phi_gas as gas_area_fraction

    disks = [Disk(0.0, 0.0, reference.INTRUDER_RADIUS)] * 2
    return gas_area_fraction(reference.N_PARTICLES, Box.square(reference.BOX), disks)


def parse_number(text: str) -> float:
    """An option's number, or Click's usage error naming the text that is not one."""
    try:
        return float(text)
    except ValueError:
        raise typer.BadParameter(f"{text!r} is not a number") from None


def parse_integer(text: str) -> int:
    """An option's integer, or Click's usage error naming the text that is not one."""
    try:
        return int(text)
    except ValueError:
        raise typer.BadParameter(f"{text!r} is not an integer") from None


PhiOption = Annotated[
    float,
    typer.Option(
        parser=parse_number,
        help="Area fraction phi of the homogeneous gas whose structure factors, pressure "
        "and T_MF the theory uses; the intruders take no area from it (default: "
        f"{round(REFERENCE_PHI * REFERENCE_BOX**2 / math.pi)} disks in L = {REFERENCE_BOX:g} "
        "R). To compare with a simulation, pass that run's phi_gas, the area fraction of "
        "its gas outside the intruders (printed by drivengas simulate; "
        f"{_reference_phi_gas():.4f} at system.phi = {REFERENCE_PHI:.4g}), not its "
        f"system.phi.  With --dimensions 3, the volume fraction of hard spheres, "
        f"in (0, 0.494].  [default: {REFERENCE_PHI:.4g}]",
        # written into the help: a string show_default is printed in parentheses
        show_default=False,
    ),
]
AlphaOption = Annotated[
    float, typer.Option(parser=parse_number, help="Normal restitution coefficient, in (0, 1].")
]
BoxOption = Annotated[
    float,
    typer.Option(
        parser=parse_number, help="Side L of the square (--dimensions 3: cubic) periodic box [R]."
    ),
]
DistanceOption = Annotated[
    float,
    typer.Option(
        parser=parse_number, help="Centre-to-centre distance D_AB of intruders A and B [R]."
    ),
]
RadiusOption = Annotated[
    float,
    typer.Option(
        "--intruder-radius",
        parser=parse_number,
        help="Radius R_I of disk (or sphere) intruders [R].",
    ),
]
StructureOption = Annotated[
    str,
    typer.Option(
        metavar=f"[{'|'.join(STRUCTURES)}]",
        help=f"Structure-factor reading, one of {', '.join(STRUCTURES)}.",
    ),
]
ShapeOption = Annotated[
    str,
    typer.Option(
        metavar=f"[{'|'.join(SHAPES)}]", help=f"Intruder shape, one of {', '.join(SHAPES)}."
    ),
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
    typer.Option(
        parser=parse_integer,
        help="Worker processes (local: default one per core; --slurm: jobs).",
    ),
]


CollisionalNoiseOption = Annotated[
    bool,
    typer.Option(
        "--collisional-noise",
        help="Add the shot noise of the collisional energy losses to the temperature "
        "equation (not in the paper; see drivengas.theory.hydro.collisional_loss_noise).",
    ),
]


PIPED_TABLE_WIDTH = 120
"""Columns of a table printed to a file or a pipe."""


def print_table(title: str, rows: list[tuple[str, Any, str]]) -> None:
    """Print (quantity, value, unit) rows as a rich table on stdout."""
    from rich.table import Table

    table = Table(title=title)
    table.add_column("quantity")
    table.add_column("value", justify="right")
    table.add_column("unit")
    for name, value, unit in rows:
        text = f"{value:.6g}" if isinstance(value, float) else str(value)
        table.add_row(name, text, unit)
    table_console().print(table)


def table_console() -> Any:
    """The rich Console tables go to: stdout, 120 columns wide in a log or a pipe.

    Off a terminal rich would assume 80 columns and wrap every row; a
    terminal, or ``COLUMNS``, sets its own width.
    """
    from rich.console import Console

    piped = not sys.stdout.isatty() and "COLUMNS" not in os.environ
    return Console(width=PIPED_TABLE_WIDTH if piped else None)


def pm_text(values: dict[str, Any], key: str) -> str:
    """``value +- error``, both to the error's second significant digit.

    Without a (finite, nonzero) error, the value to 4 significant digits; with
    an error at round-off (below 1e-10 of the value, e.g. T_s of an elastic,
    undriven gas), the value to 10 digits and the error to one.
    """
    value, error = values.get(key), values.get(f"{key}_err")
    if value is None or not math.isfinite(value):
        return "n/a"
    if error is None or not math.isfinite(error) or error <= 0:
        return f"{value:.4g}"
    if error < 1e-10 * abs(value):
        return f"{value:.10g} +- {error:.0e}"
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
    check_out_dir(out)
    _check_store(command, out)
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
        from distributed.comm.addressing import get_address_host_port
    except ImportError:
        raise UsageError(
            f"drivengas {command} needs Dask: pip install 'drivengas[sweep]'"
        ) from None
    if scheduler is not None:
        try:
            get_address_host_port(scheduler)
        except ValueError as err:
            raise UsageError(
                f"--scheduler = {scheduler!r} is not a scheduler's address ({err}): give the "
                "address the running scheduler prints, such as tcp://10.0.0.5:8786"
            ) from None
    return slurm_options


def _check_store(command: str, out: Path) -> None:
    """Raise UsageError if ``out`` holds the files of another command's output.

    A sweep's store (``points/``, ``sweep.nc``), a reproduction
    (``plan.json``, ``store/``) and a single run (``checkpoint.npz``,
    ``result.nc``) each need a directory of their own: written into another
    one's, the merge would replace a ``sweep.nc`` it did not make, or files
    of different runs would mix.
    """
    from drivengas.md.runner import CHECKPOINT_NAME, RESULT_NAME
    from drivengas.reproduce.run import PLAN_NAME, STORE_NAME
    from drivengas.sweep import MERGED_NAME

    owners = {
        "simulate": (CHECKPOINT_NAME, RESULT_NAME),
        "reproduce": (PLAN_NAME, STORE_NAME),
        "sweep": ("points", MERGED_NAME),
    }
    for owner, names in owners.items():
        found = [name for name in names if (out / name).exists()]
        if owner == command:
            if command == "sweep" and found == [MERGED_NAME]:
                raise UsageError(
                    f"--out = {str(out)!r} holds a {MERGED_NAME} but no points/: it is not "
                    "a sweep's store, and the merge would replace that file; choose another --out"
                )
            continue
        if found:
            raise UsageError(
                f"--out = {str(out)!r} holds {', '.join(found)} of a `drivengas {owner}` "
                f"output: `drivengas {command}` needs a directory of its own"
            )


PROGRESS_EVERY_FRACTION = 0.1
"""A plain progress line whenever this fraction more of the work is done ..."""
PROGRESS_EVERY_SECONDS = 300.0
"""... or this much wall time [s] has passed since the last line, whichever comes first."""


class ProgressLines:
    """Plain progress lines for a log: what a command prints when stderr is not a terminal.

    A Slurm log or a ``nohup`` file keeps every byte a progress bar redraws,
    so instead of a bar: a line at the start (:meth:`start`); a line at the
    first update (the rate shows early); then a line whenever
    ``every_fraction`` more of the work is done or ``every_seconds`` have
    passed since the last line, whichever comes first; and a line at the end
    (the update that reaches 100 %, else :meth:`finish` or :meth:`stop`).
    Each update line gives the percentage done, the collisions per second,
    the estimated time left and the time since the reporter was made::

        drivengas simulate: 40% done (measuring), 2.31e+06 collisions/s, 1:02 left, 0:41 elapsed

    Parameters
    ----------
    name : str
        Prefix of every line (``drivengas simulate``).
    write : callable, optional
        Prints one line (default: to stderr, flushed).
    clock : callable, optional
        Monotonic wall time [s] (default :func:`time.monotonic`).
    every_fraction : float, optional
        Fraction of the work between lines.
    every_seconds : float, optional
        Wall time between lines [s].
    """

    def __init__(
        self,
        name: str,
        write: Callable[[str], None] | None = None,
        clock: Callable[[], float] = time.monotonic,
        every_fraction: float = PROGRESS_EVERY_FRACTION,
        every_seconds: float = PROGRESS_EVERY_SECONDS,
    ) -> None:
        self.name = name
        self._write = write or (lambda text: typer.echo(text, err=True))
        self._clock = clock
        self.every_fraction = every_fraction
        self.every_seconds = every_seconds
        self._started = clock()
        self._last_time: float | None = None  # of the last update line
        self._last_fraction = 0.0
        self._latest: tuple[float, float, str] | None = None  # fraction, rate, detail
        self._ended = False

    def start(self, text: str) -> None:
        """Print the start line, ``name: text``."""
        self._write(f"{self.name}: {text}")

    def update(
        self, fraction: float, collisions_per_second: float, seconds_left: float, detail: str = ""
    ) -> None:
        """Report the state of the work; prints a line when one is due (class docstring).

        Parameters
        ----------
        fraction : float
            Fraction of the work done, in [0, 1].
        collisions_per_second : float
            Collisions per wall-clock second [1/s] (NaN or 0: not known yet).
        seconds_left : float
            Estimated wall time left [s] (inf: not known yet).
        detail : str, optional
            Shown in parentheses after the percentage (the phase, tasks done).
        """
        if self._ended:
            return
        now = self._clock()
        fraction = min(max(float(fraction), 0.0), 1.0)
        self._latest = (fraction, collisions_per_second, detail)
        due = (
            self._last_time is None
            or fraction >= 1.0
            # (the tolerance: 0.3 - 0.2 < 0.1 in binary)
            or fraction - self._last_fraction >= self.every_fraction - 1e-9
            or now - self._last_time >= self.every_seconds
        )
        if not due:
            return
        left = 0.0 if fraction >= 1.0 else seconds_left
        self._write(
            f"{self.name}: {_percent_text(fraction)} done{_detail_text(detail)}, "
            f"{_rate_text(collisions_per_second)}, {_left_text(left)} left, "
            f"{duration_text(now - self._started)} elapsed"
        )
        self._last_time, self._last_fraction = now, fraction
        self._ended = fraction >= 1.0

    def finish(self) -> None:
        """The end line of work that ended normally, unless the 100 % line was it."""
        if self._ended:
            return
        self._ended = True
        elapsed = duration_text(self._clock() - self._started)
        if self._latest is None:  # nothing was left to run
            self._write(f"{self.name}: finished, {elapsed} elapsed")
            return
        fraction, rate, detail = self._latest
        self._write(
            f"{self.name}: ended at {_percent_text(fraction)} done{_detail_text(detail)}, "
            f"{_rate_text(rate)}, {elapsed} elapsed"
        )

    def stop(self) -> None:
        """The end line of work stopped by an error or an interrupt (after an update only)."""
        if self._ended or self._latest is None:
            return
        self._ended = True
        fraction, _, detail = self._latest
        self._write(
            f"{self.name}: stopped at {_percent_text(fraction)} done{_detail_text(detail)}, "
            f"{duration_text(self._clock() - self._started)} elapsed"
        )

    @contextmanager
    def running(self) -> Iterator[ProgressLines]:
        """Within the block the work runs; at its end :meth:`finish`, or :meth:`stop` on error."""
        try:
            yield self
        except BaseException:
            self.stop()
            raise
        self.finish()


def _percent_text(fraction: float) -> str:
    # floored, so that 100% means done
    return f"{math.floor(100.0 * fraction + 1e-9):d}%"


def _detail_text(detail: str) -> str:
    return f" ({detail})" if detail else ""


def _rate_text(rate: float) -> str:
    return f"{rate:.3g} collisions/s" if math.isfinite(rate) and rate > 0 else "? collisions/s"


def _left_text(seconds: float) -> str:
    return duration_text(seconds) if math.isfinite(seconds) and seconds >= 0 else "?"


@contextmanager
def simulation_progress(start: str | None = None) -> Iterator[Callable[[Any], None]]:
    """Progress of one run: a rich bar on a terminal, else :class:`ProgressLines`.

    Parameters
    ----------
    start : str, optional
        What the run is, printed first as ``drivengas simulate: start``.

    Yields
    ------
    callable
        Takes a :class:`drivengas.md.runner.Progress` after every step.
    """
    name = "drivengas simulate"
    if not sys.stderr.isatty():
        lines = ProgressLines(name)
        if start:
            lines.start(start)

        def report(p: Any) -> None:
            # run time so far per step (this and earlier invocations, no compilation)
            left = p.wall_seconds * (p.total_steps - p.step) / p.step if p.step > 0 else math.inf
            lines.update(p.step / max(p.total_steps, 1), p.collisions_per_second, left, p.phase)

        with lines.running():
            yield report
        return
    if start:
        typer.echo(f"{name}: {start}", err=True)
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


@contextmanager
def sweep_progress(name: str = "drivengas sweep") -> Iterator[Callable[[Any], None]]:
    """Progress of a sweep's tasks: a rich bar on a terminal, else :class:`ProgressLines`.

    Parameters
    ----------
    name : str
        The command, prefix of the plain lines (``drivengas reproduce``).

    Yields
    ------
    callable
        Takes a :class:`drivengas.sweep.SweepProgress` after every task.
    """
    if not sys.stderr.isatty():
        lines = ProgressLines(name)

        def report(p: Any) -> None:
            fraction = p.tasks_done / p.tasks_total if p.tasks_total else 1.0
            detail = f"{p.tasks_done}/{p.tasks_total} tasks"
            if p.failed:
                detail += f", {p.failed} failed"
            lines.update(fraction, p.collisions_per_second, p.seconds_left, detail)

        with lines.running():
            yield report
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
