"""The documentation: it builds without a warning, and it keeps up with the code and the README."""

from __future__ import annotations

import html
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
EQUATIONS = DOCS / "physics" / "equations.md"
PROCESS_WORDS = re.compile(
    r"\bstop [0-9]|\b[0-9a-z]+(th|nd|rd|st) round\b|\bsession\b|\bissue [0-9]", re.IGNORECASE
)


def _text(page: Path) -> str:
    """The text of an HTML page, tags removed and whitespace collapsed."""
    text = html.unescape(re.sub(r"<[^>]+>", " ", page.read_text()))
    return " ".join(text.split())


def _doc_sources() -> list[Path]:
    files = [ROOT / "README.md"]
    for pattern in ("*.md", "*.rst", "*.py"):
        files += [p for p in DOCS.rglob(pattern) if "_build" not in p.parts]
    return files


def _equation_rows() -> list[tuple[int, str]]:
    rows = []
    for line in EQUATIONS.read_text().splitlines():
        match = re.match(r"\| \((\d+)\) \| (`Eq:[^`]+`|\(none\)) \|", line)
        if match:
            rows.append((int(match.group(1)), match.group(2).strip("`")))
    return rows


def test_the_equation_table_numbers_every_equation_once_in_order():
    numbers = [number for number, _ in _equation_rows()]
    assert numbers == list(range(1, len(numbers) + 1))
    labels = [label for _, label in _equation_rows() if label != "(none)"]
    assert len(labels) == len(set(labels))


def test_every_equation_label_the_source_cites_has_its_number():
    cited = set()
    for path in (ROOT / "src").rglob("*.py"):
        cited |= set(re.findall(r"Eq:[A-Za-z0-9-]*[A-Za-z0-9]", path.read_text()))
    assert cited, "the source cites the paper's equations by label"
    numbered = {label for _, label in _equation_rows()}
    assert sorted(cited - numbered) == []


def test_readme_and_docs_speak_of_the_product_alone():
    hits = []
    for path in _doc_sources():
        for i, line in enumerate(path.read_text().splitlines(), start=1):
            if PROCESS_WORDS.search(line):
                hits.append(f"{path.relative_to(ROOT)}:{i}: {line.strip()}")
    assert hits == []


def test_readme_is_short_and_keeps_the_ci_test_command():
    readme = (ROOT / "README.md").read_text()
    assert len(readme.splitlines()) <= 150
    ci_commands = [
        line.strip()
        for line in (ROOT / ".ci" / "run").read_text().splitlines()
        if "pytest" in line and not line.lstrip().startswith("#")
    ]
    assert ci_commands, ".ci/run runs pytest"
    assert all(command in readme.splitlines() for command in ci_commands)


def test_every_figure_of_the_docs_is_a_committed_file():
    referenced = set()
    for path in _doc_sources():
        referenced |= set(re.findall(r"_static/([\w.-]+\.png)", path.read_text()))
    assert referenced
    assert sorted(name for name in referenced if not (DOCS / "_static" / name).is_file()) == []


@pytest.mark.slow
def test_the_docs_build_without_warnings(tmp_path):
    for module in ("sphinx", "myst_parser", "numpydoc", "furo"):
        pytest.importorskip(module)
    import typer

    from drivengas import config
    from drivengas.cli import app

    out = tmp_path / "html"
    build = subprocess.run(
        [
            sys.executable,
            "-m",
            "sphinx",
            "-W",
            "-q",
            "-b",
            "html",
            "-d",
            str(tmp_path / "doctrees"),
            str(DOCS),
            str(out),
        ],
        capture_output=True,
        text=True,
        env={**os.environ, "MPLBACKEND": "Agg"},
    )
    assert build.returncode == 0, build.stderr[-4000:]

    # the generated reference pages follow the code
    keys_page = _text(out / "reference" / "config.html")
    assert all(key.path in keys_page for key in config.KEYS)

    def commands(group, prefix="drivengas"):
        for name, command in getattr(group, "commands", {}).items():
            yield f"{prefix} {name}"
            yield from commands(command, f"{prefix} {name}")

    cli_page = _text(out / "reference" / "cli.html")
    names = list(commands(typer.main.get_command(app)))
    assert "drivengas theory force" in names
    assert all(name in cli_page for name in names)
