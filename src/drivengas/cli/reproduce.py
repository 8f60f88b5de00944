"""``drivengas reproduce``: the paper's simulations and theory side by side."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Any

import typer

from drivengas.cli.common import (
    CollisionalNoiseOption,
    JsonOption,
    SchedulerOption,
    SlurmFlag,
    SlurmOptions,
    UsageError,
    WorkersOption,
    cluster_options,
    dump_json,
    interrupted,
    parse_number,
    pm_text,
    print_table,
    report_failures,
    sweep_progress,
    user_errors,
)


def reproduce_command(
    out: Annotated[
        Path, typer.Option(help="Output directory; rerunning continues what is unfinished.")
    ] = Path("drivengas-reproduce"),
    budget: Annotated[
        float,
        typer.Option(
            parser=parse_number,
            help="Wall-time budget in minutes, everything included: the simulations are "
            "sized to fit it, up to the paper's statistics. Checked right after a short "
            "calibration of the engine on the workers, before any study runs: a budget "
            "below the shortest plan (4 intervals per replica, with the fixed costs) is "
            "refused (exit code 2, nothing written), naming the shortest budget that works.",
        ),
    ] = 30.0,
    study: Annotated[
        str,
        typer.Option(
            help="What to reproduce: paper (the paper's 2D studies), three_dimensions (F(D_AB) "
            "and F(phi) of two spheres in a periodic cube, at the 3D reference state of "
            "drivengas.reference) or finite_size (the force between two intruders in boxes of "
            "1, 2 and 4 times a base box, in 2D and in 3D). An OUT planned for one study is "
            "not continued with another."
        ),
    ] = "paper",
    scheduler: SchedulerOption = None,
    slurm: SlurmFlag = False,
    slurm_option: SlurmOptions = None,
    workers: WorkersOption = None,
    collisional_noise: CollisionalNoiseOption = False,
    as_json: JsonOption = False,
) -> None:
    """Reproduce the paper (or a 3D study): simulations and theory side by side, OUT/report.md.

    Runs the paper's Fig. 2 and Fig. 3 simulations, two ellipses at several
    orientations, the bath-step check and the force against the gas-intruder
    restitution alpha_wall (0.6, 0.8, 0.9, 1), sized to the budget, on Dask; writes
    every figure with simulation points on the theory's lines and a report
    with the table paper vs. ours.
    """
    from drivengas.analysis.statistics import few_intervals_note
    from drivengas.reproduce import ReproduceError, reproduce
    from drivengas.reproduce.plan import SUITES
    from drivengas.reproduce.report import boundary_text, phi_c_text
    from drivengas.sweep import SweepError, dask_client

    with user_errors():
        if study not in SUITES:
            raise UsageError(f"--study = {study} is not one of {', '.join(SUITES)}")
        if not (math.isfinite(budget) and budget > 0):
            raise UsageError(f"--budget = {budget:g} is outside the allowed range (0, inf) [min]")
        slurm_options = cluster_options("reproduce", scheduler, slurm, slurm_option, workers, out)
    command = f"drivengas reproduce --out {out} --budget {budget:g}"
    if study != "paper":
        command += f" --study {study}"
    if collisional_noise:
        command += " --collisional-noise"
    name = "drivengas reproduce"

    def log(text: str) -> None:  # plain lines, on a terminal and in a batch log alike
        typer.echo(f"{name}: {text}", err=True)

    try:
        with sweep_progress(name) as progress:
            numbers = reproduce(
                out,
                budget,
                lambda: dask_client(scheduler, workers, slurm_options),
                workers=workers if scheduler is None else None,
                progress=progress,
                log=log,
                command=command,
                collisional_noise=collisional_noise,
                setup=SUITES[study](),
            )
    except (ReproduceError, SweepError) as err:  # OUT planned for another budget, no scheduler
        typer.echo(f"Error: {err}", err=True)
        raise typer.Exit(2) from None
    except KeyboardInterrupt:
        interrupted(out)
    if as_json:
        typer.echo(dump_json({**numbers, "report": str(out / "report.md")}))
    elif numbers.get("study", "paper") != "paper":
        _print_suite(numbers, out)
    else:
        ref = numbers["reference"]
        few = few_intervals_note(ref["intervals_per_replica"])

        def pm(key: str) -> str:  # every error bar with the note of a short run
            return f"{pm_text(ref, key)} {few}".rstrip()

        rows: list[tuple[str, Any, str]] = [
            ("F_B,x at the reference (paper F_0 = 0.015)", pm("force_x"), "T_MF/R"),
            ("(F_B - F_A)/2 at the reference", pm("force_antisymmetric"), "T_MF/R"),
            (
                "intervals at the reference (paper: 10^4)",
                f"{ref['intervals']} ({ref['replicas']} replicas x {ref['intervals_per_replica']})",
                "",
            ),  # fmt: skip
            ("T_s / T_MF", pm("temperature"), ""),
        ]
        if ref.get("contact_value_enskog") is not None:
            rows.append(
                (
                    f"g(2R) at the reference (Enskog chi {ref['contact_value_enskog']:.4f})",
                    pm("contact_value"),
                    "",
                )
            )
        for row in numbers.get("alpha_wall", {}).get("rows", []):
            rows.append(
                (
                    f"(F_B - F_A)/2 at alpha_wall = {row['alpha_wall']:g}",
                    f"{pm_text(row, 'force')} {few}".rstrip(),
                    "T_MF/R",
                )
            )
        rows += [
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
        rows.append(("phi_c simulation", phi_c_text(sim, prefix=""), ""))
        print_table(f"drivengas reproduce -> {out / 'report.md'}", rows)
        typer.echo(numbers["verdict"])
        if numbers.get("alpha_wall", {}).get("rows"):
            typer.echo(boundary_text(numbers["alpha_wall"]))
    report_failures(numbers["failures"])


def _print_suite(numbers: dict[str, Any], out: Path) -> None:
    """The console summary of ``--study three_dimensions`` or ``finite_size``."""
    from drivengas.analysis.statistics import few_intervals_note
    from drivengas.reproduce.outlook import size_text

    rows: list[tuple[str, Any, str]] = []
    if numbers["study"] == "three_dimensions":
        ref = numbers["reference"]
        few = few_intervals_note(ref["intervals_per_replica"])

        def pm(key: str) -> str:
            return f"{pm_text(ref, key)} {few}".rstrip()

        rows += [
            ("(F_B - F_A)/2 at the 3D reference", pm("force_antisymmetric"), "T_MF/R"),
            ("F_B,x at the 3D reference", pm("force_x"), "T_MF/R"),
        ]
        rows += [(f"theory, {r}", v, "T_MF/R") for r, v in ref["theory"].items()]
        rows += [
            ("intervals at the reference",
             f"{ref['intervals']} ({ref['replicas']} replicas x {ref['intervals_per_replica']})",
             ""),
            ("T_s / T_MF", pm("temperature"), ""),
        ]  # fmt: skip
    else:
        for d in (2, 3):
            for box in numbers[f"boxes_{d}d"]:
                rows.append(
                    (f"{d}D, L = {box['box']:g} R: (F_B - F_A)/2",
                     pm_text(box, "force_antisymmetric"), "T_MF/R")
                )  # fmt: skip
    rows += [
        ("wall time, this invocation", numbers["wall_minutes"], "min"),
        (f"wall time, all {numbers['invocations']} invocation(s)",
         numbers["total_wall_minutes"], "min"),
    ]  # fmt: skip
    print_table(f"drivengas reproduce --study {numbers['study']} -> {out / 'report.md'}", rows)
    if numbers["study"] == "finite_size":
        for d in (2, 3):
            typer.echo(size_text(d, numbers[f"size_dependence_{d}d"]))
    typer.echo(numbers["verdict"])
