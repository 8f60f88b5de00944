"""The ``drivengas`` command: one module per command group; each parses, calls the library, prints.

Every command validates its options before any work and reports bad input as
``Error: --option = value ...`` with exit code 2 and no traceback.
"""

from __future__ import annotations

from typing import Annotated

import typer

from drivengas.cli.render import render_command
from drivengas.cli.reproduce import reproduce_command
from drivengas.cli.simulate import config_command, simulate
from drivengas.cli.sweep import sweep_command
from drivengas.cli.theory import theory_app

HELP_OPTIONS = {"help_option_names": ["-h", "--help"]}
"""Click context settings: ``-h`` as ``--help``; subcommands and groups inherit them."""

app = typer.Typer(
    help="Fluctuation-induced forces in randomly driven granular gases.",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    add_completion=False,
    rich_markup_mode=None,  # units are written in [brackets], which rich would eat
    context_settings=HELP_OPTIONS,
)


def _print_version(value: bool) -> None:
    if value:
        from drivengas import __version__

        typer.echo(f"drivengas {__version__}")
        raise typer.Exit()


@app.callback()
def _top(
    version: Annotated[
        bool,
        typer.Option(
            "--version",
            "-V",
            callback=_print_version,
            is_eager=True,
            help="Print the version and exit.",
        ),
    ] = False,
) -> None:
    """Fluctuation-induced forces in randomly driven granular gases."""


app.command("config")(config_command)
app.command("simulate")(simulate)
app.command("sweep")(sweep_command)
app.command("reproduce")(reproduce_command)
app.command("render")(render_command)
app.add_typer(theory_app, name="theory", context_settings=HELP_OPTIONS)


def main() -> None:
    """Entry point of ``python -m drivengas``."""
    app()


__all__ = ["app", "main"]
