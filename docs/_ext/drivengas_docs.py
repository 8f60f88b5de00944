"""Sphinx extension of the drivengas documentation: reference pages generated from the code.

Contract: the directive ``drivengas-cli`` renders every command and option of
the ``drivengas`` Typer app (Typer's own documentation generator, on the click
object of :data:`drivengas.cli.app`); ``drivengas-config-keys`` renders
:data:`drivengas.config.KEYS` as a table (key, type, unit, default, allowed
range, meaning); ``drivengas-sweep-variables`` the variables of ``sweep.nc``
from the tables of :mod:`drivengas.sweep`; ``drivengas-result-variables``
every variable of ``result.nc``, read off a small run made at build time;
``drivengas-summary-keys`` the summary's keys from the observables'
declarations; so no such page can drift from the
code that reads the input or writes the output.  A docstring hook lets the
docstrings keep their plain-text physics notation (``|k|``, ``OUT/*.png``,
``NAME_``) under reStructuredText.
"""

from __future__ import annotations

import re
from typing import Any

import typer
import typer.cli
from docutils import nodes
from docutils.parsers.rst import Directive
from docutils.statemachine import StringList
from sphinx.application import Sphinx

from drivengas import config
from drivengas.cli import app

_KIND = {
    "int": "integer",
    "float": "number",
    "bool": "boolean",
    "str": "string",
    "box": "number, [Lx, Ly] or [Lx, Ly, Lz]",
    "intruders": "array of tables",
}


def _table(header: list[str], rows: list[list[str]], widths: list[int]) -> nodes.table:
    table = nodes.table(classes=["drivengas-keys"])
    group = nodes.tgroup(cols=len(header))
    table += group
    for width in widths:
        group += nodes.colspec(colwidth=width)
    head = nodes.thead()
    group += head
    body = nodes.tbody()
    group += body
    for target, cells, literal_first in ((head, [header], False), (body, rows, True)):
        for cells_of_row in cells:
            row = nodes.row()
            for i, text in enumerate(cells_of_row):
                entry = nodes.entry()
                para = nodes.paragraph()
                literal = literal_first and i == 0
                para += nodes.literal(text, text) if literal else nodes.Text(text)
                entry += para
                row += entry
            target += row
    return table


class ConfigKeys(Directive):
    """``.. drivengas-config-keys::``: every configuration key of :data:`drivengas.config.KEYS`."""

    has_content = False

    def run(self) -> list[nodes.Node]:
        """The table, one row per key."""
        rows = [
            [
                key.path,
                _KIND.get(key.kind, key.kind),
                key.unit or "-",
                key.default_text(),
                key.allowed_text(),
                key.doc,
            ]
            for key in config.KEYS
        ]
        header = ["key", "type", "unit", "default", "allowed", "meaning"]
        return [_table(header, rows, [18, 10, 10, 14, 12, 36])]


class SweepVariables(Directive):
    """``drivengas-sweep-variables``: the variables of ``sweep.nc``, from :mod:`drivengas.sweep`."""

    has_content = False

    def run(self) -> list[nodes.Node]:
        """The table, four rows per merged observable, one per other variable."""
        from drivengas import sweep

        rows = []
        for name, (units, long_name) in sweep.OBSERVABLES.items():
            rows.append([name, "grid", units, long_name + ", replicas merged (mean of the means)"])
            rows.append([f"{name}_err", "grid", units, f"standard error of {name}"])
            rows.append([f"{name}_replica", "grid x replica", units, long_name + ", per replica"])
            rows.append(
                [
                    f"{name}_replica_err",
                    "grid x replica",
                    units,
                    "block-averaged error, one replica",
                ]
            )
        for name, (units, long_name) in sweep.REPLICA_SCALARS.items():
            rows.append([name, "grid x replica", units, long_name])
        for name, (units, long_name) in sweep.POINT_SCALARS.items():
            rows.append([name, "grid", units, long_name])
        header = ["variable", "dimensions", "units", "meaning"]
        return [_table(header, rows, [22, 12, 14, 40])]


# A small run that has every variable: two intruders (a disk and an ellipse,
# so that torques and the axis profiles exist), S(k), maps and profiles.
_EXAMPLE_RUN = [
    "system.n_particles=300",
    "system.box=60.0",
    'intruders=[{shape="disk", x=20.0, y=30.0, radius=4.0},'
    ' {shape="ellipse", x=38.0, y=30.0, a=5.0, b=2.5, theta=30.0}]',
    "run.equilibration=10",
    "run.interval=10",
    "run.sample_every=2",
    "run.structure_every=2",
    "run.collisions_per_particle=40",
]


class ResultVariables(Directive):
    """``drivengas-result-variables``: every variable and coordinate of ``result.nc``.

    Read off a small run made at build time (a few seconds once the engine
    is compiled), so the table is what the code writes, units included.
    """

    has_content = False

    def run(self) -> list[nodes.Node]:
        """The table, coordinates first, then the data variables."""
        from drivengas.config import load_config
        from drivengas.md.runner import run_simulation

        ds = run_simulation(load_config(None, _EXAMPLE_RUN)).dataset
        rows = []
        for kind, names in (("coordinate", list(ds.coords)), ("variable", list(ds.data_vars))):
            for name in names:
                var = ds[name]
                dims = ", ".join(str(d) for d in var.dims) or "-"
                rows.append([str(name), kind, dims, var.attrs.get("units", "-"),
                             var.attrs.get("long_name", "")])  # fmt: skip
        header = ["name", "kind", "dimensions", "units", "meaning"]
        return [_table(header, rows, [20, 10, 18, 12, 40])]


class SummaryKeys(Directive):
    """``drivengas-summary-keys``: the keys of ``simulate --json`` (and result.nc attributes).

    From the declarations of the run loop and of every built-in observable
    (:class:`drivengas.md.observables.Quantity`), the one place their units
    are written.
    """

    has_content = False

    def run(self) -> list[nodes.Node]:
        """The table, one row per key (and its ``_err`` twin where there is one)."""
        from drivengas.md.observables import BUILTIN, STATE_POINT_QUANTITIES
        from drivengas.md.runner import RUN_QUANTITIES

        declared = [*STATE_POINT_QUANTITIES, *RUN_QUANTITIES]
        for cls in BUILTIN:
            declared += list(cls.quantities)
        rows = []
        for q in declared:
            rows.append([q.name, q.units, q.long_name])
            if q.error:
                rows.append([f"{q.name}_err", q.units, f"standard error of {q.name}"])
        header = ["key", "units", "meaning"]
        return [_table(header, rows, [26, 16, 48])]


def cli_markdown(heading_level: int = 2) -> str:
    """Markdown of every command and option of ``drivengas``, top heading at ``heading_level``."""
    command = typer.main.get_command(app)
    ctx = typer.Context(command, info_name="drivengas")
    text = typer.cli.get_docs_for_click(obj=command, ctx=ctx, name="drivengas", title="drivengas")
    out = []
    fenced = False
    for line in text.splitlines():
        if line.startswith("```"):
            fenced = not fenced
        elif not fenced and line.startswith("#"):
            line = "#" * (heading_level - 1) + line
        out.append(line)
    return "\n".join(out)


class CommandLine(Directive):
    """``drivengas-cli`` (in a MyST page): every command, argument and option, with defaults."""

    has_content = False

    def run(self) -> list[nodes.Node]:
        """The Markdown of :func:`cli_markdown`, parsed in place."""
        container = nodes.section()
        lines = StringList(cli_markdown().splitlines(), source="drivengas-cli")
        self.state.nested_parse(lines, self.content_offset, container, match_titles=True)
        return list(container.children)


_LITERAL_INLINE = re.compile(r"(``.+?``)")
_TRAILING_UNDERSCORE = re.compile(r"(?<=\w)_(?=[\s.,;:)]|$)")


def _escape_plain(text: str) -> str:
    parts = _LITERAL_INLINE.split(text)
    for i in range(0, len(parts), 2):
        part = parts[i].replace("|", "\\|").replace("/*", "/\\*")
        parts[i] = _TRAILING_UNDERSCORE.sub("\\\\_", part)
    return "".join(parts)


def escape_docstring(lines: list[str]) -> None:
    """Escape, in place, what plain-text notation would make markup, outside literal blocks.

    ``|x|`` (absolute values) would be a substitution, ``/*`` the start of
    emphasis and ``NAME_`` a hyperlink reference; literal blocks (after a
    line ending in ``::``) and inline literals are left as they are.
    """
    literal_indent: int | None = None
    for i, line in enumerate(lines):
        stripped = line.strip()
        indent = len(line) - len(line.lstrip())
        if literal_indent is not None:
            if not stripped or indent > literal_indent:
                continue
            literal_indent = None
        if stripped.endswith("::"):
            literal_indent = indent
        lines[i] = _escape_plain(line)


def _process_docstring(
    app: Sphinx, what: str, name: str, obj: Any, options: Any, lines: list[str]
) -> None:
    escape_docstring(lines)


def setup(app: Sphinx) -> dict[str, Any]:
    """Register the directives and the docstring hook (before numpydoc's)."""
    app.add_directive("drivengas-config-keys", ConfigKeys)
    app.add_directive("drivengas-cli", CommandLine)
    app.add_directive("drivengas-sweep-variables", SweepVariables)
    app.add_directive("drivengas-result-variables", ResultVariables)
    app.add_directive("drivengas-summary-keys", SummaryKeys)
    app.connect("autodoc-process-docstring", _process_docstring, priority=100)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
