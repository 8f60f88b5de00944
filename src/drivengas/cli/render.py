"""``drivengas render``: a picture or a movie of a run's trajectory (``DIR/trajectory.gsd``)."""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated

import typer

from drivengas.cli.common import (
    PROGRESS_EVERY_FRACTION,
    UsageError,
    check_range,
    duration_text,
    parse_integer,
    parse_number,
    user_errors,
)

COLORS = ("speed", "temperature", "none")
"""The colourings of ``--color`` (:data:`drivengas.plot.SNAPSHOT_COLORS`)."""

MAX_FPS = 120.0


def _trajectory_path(directory: Path) -> Path:
    from drivengas.trajectory import TRAJECTORY_NAME

    path = directory / TRAJECTORY_NAME if directory.is_dir() else directory
    if not path.is_file():
        where = (
            f"{str(directory)!r} holds no {TRAJECTORY_NAME}"
            if directory.is_dir()
            else f"{str(directory)!r} does not exist"
        )
        raise UsageError(
            f"DIR = {where}: run drivengas simulate with --set run.snapshot_every=<collisions "
            "per particle between frames>, or write frames from Python with "
            "drivengas.trajectory.TrajectoryWriter"
        )
    return path


@contextmanager
def movie_progress(total: int) -> Iterator[Callable[[int, int], None]]:
    """Progress of a movie: a rich bar on a terminal, else a plain line every 10 % of the frames."""
    name = "drivengas render"
    if not sys.stderr.isatty():
        start = time.monotonic()
        last = [-1.0]

        def report(done: int, of: int) -> None:
            fraction = done / max(of, 1)
            if fraction - last[0] >= PROGRESS_EVERY_FRACTION - 1e-9 or done == of:
                last[0] = fraction
                typer.echo(
                    f"{name}: {math.floor(100 * fraction + 1e-9):d}% ({done}/{of} frames), "
                    f"{duration_text(time.monotonic() - start)} elapsed",
                    err=True,
                )

        yield report
        return
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeRemainingColumn,
    )

    with Progress(
        TextColumn("movie"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("frames"),
        TimeRemainingColumn(),
        console=Console(stderr=True),
    ) as bar:
        task = bar.add_task("movie", total=total)

        def update(done: int, of: int) -> None:
            bar.update(task, completed=done, total=of)

        yield update


def render_command(
    directory: Annotated[
        Path,
        typer.Argument(
            metavar="DIR",
            help="Run directory holding trajectory.gsd (or a trajectory.gsd itself).",
        ),
    ],
    frame: Annotated[
        int | None,
        typer.Option(
            "--frame",
            parser=parse_integer,
            help="Frame to draw, 0 the first; negative counts from the end.  [default: the last]",
            show_default=False,
        ),
    ] = None,
    color: Annotated[
        str,
        typer.Option(
            "--color",
            metavar="[speed|temperature|none]",
            help="Colour of the disks: speed |v|, local temperature (the kinetic temperature "
            "of the disks within 5 R of each disk; in 3D of the spheres within 5 R), or none.",
        ),
    ] = "speed",
    out: Annotated[
        Path | None,
        typer.Option(
            "--out",
            help="Picture to write, in the format of its extension (png, pdf, svg, ...).  "
            "[default: DIR/snapshot.png]",
            show_default=False,
        ),
    ] = None,
    movie: Annotated[
        Path | None,
        typer.Option(
            "--movie",
            help="Write a movie of every frame instead: .gif (Pillow) or .mp4 (needs "
            "imageio-ffmpeg: pip install 'drivengas[movie]').",
        ),
    ] = None,
    fps: Annotated[
        float, typer.Option("--fps", parser=parse_number, help="Frames per second of --movie.")
    ] = 20.0,
    z: Annotated[
        float | None,
        typer.Option(
            "--z",
            parser=parse_number,
            help="A 3D trajectory is drawn as its section by the plane at this height z "
            "[R], in [0, Lz]: the spheres it cuts, as the disks it cuts them in.  "
            "[default: Lz/2, the box's middle]",
            show_default=False,
        ),
    ] = None,
) -> None:
    """Draw the gas disks and the intruders of a run to scale, from DIR/trajectory.gsd.

    A picture of one frame (--out), or a movie of them all (--movie), coloured
    by speed or local temperature, titled with the state point (from
    DIR/result.nc when there is one) and the time.  Frames are written by a run
    with run.snapshot_every > 0.  A run of spheres (system.dimensions = 3) is
    drawn as a section: the plane z = --z (default the box's middle) cuts the
    spheres within one radius of it in disks, drawn to scale, and the title
    says where the plane lies and how many spheres it cuts.
    """
    from drivengas.render import (
        check_image_path,
        check_movie_path,
        check_section_z,
        render_movie,
        render_snapshot,
        state_point,
    )
    from drivengas.trajectory import TrajectoryReader, count_frames

    with user_errors():
        if color not in COLORS:
            raise UsageError(f"--color = {color!r} is not one of {', '.join(COLORS)}")
        if movie is not None and out is not None:
            raise UsageError("--out and --movie: pass one (--out a picture, --movie a movie)")
        if movie is not None and frame is not None:
            raise UsageError("--frame picks the frame of a picture; --movie shows every frame")
        check_range("--fps", fps, 0.0, MAX_FPS, False, True)
        path = _trajectory_path(directory)
        run_dir = path.parent
        if movie is not None:
            check_movie_path(movie)
        else:
            out = run_dir / "snapshot.png" if out is None else out
            check_image_path(out)
        frames = count_frames(path)
        with TrajectoryReader(path) as reader:
            check_section_z(reader.read(0), z)
        if frame is not None and not -frames <= frame < frames:
            raise UsageError(
                f"--frame = {frame} is outside the {frames} frames of {str(path)!r} "
                f"(0 to {frames - 1}, or -{frames} to -1 from the end)"
            )
        state = state_point(run_dir)
    if movie is not None:
        with movie_progress(frames) as progress:
            render_movie(path, movie, fps=fps, color=color, state=state, progress=progress, z=z)
        typer.echo(f"wrote {movie} ({frames} frames at {fps:g} per second)")
        return
    assert out is not None
    index = frames - 1 if frame is None else frame % frames
    render_snapshot(path, out, frame=index, color=color, state=state, z=z)
    typer.echo(f"wrote {out} (frame {index} of {frames})")
