"""The top-level command: `drivengas --version` / `-V`, and `-h` as `--help` everywhere."""

import importlib.metadata
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest
import typer
from typer.testing import CliRunner

import drivengas
from drivengas.cli import app

runner = CliRunner()
PYPROJECT = Path(__file__).resolve().parents[2] / "pyproject.toml"


def _command_paths() -> list[list[str]]:
    """Every command and group of the click tree, as argument lists (the root is [])."""
    paths = []

    def walk(command, path: list[str]) -> None:
        paths.append(path)
        # (a group has subcommands; typer's own click copy has its own Group class)
        for name, sub in getattr(command, "commands", {}).items():
            walk(sub, [*path, name])

    walk(typer.main.get_command(app), [])
    return paths


def test_version_agrees_with_the_package_metadata_and_pyproject():
    declared = tomllib.loads(PYPROJECT.read_text())["project"]["version"]
    assert drivengas.__version__ == importlib.metadata.version("drivengas") == declared


@pytest.mark.parametrize("flag", ["--version", "-V"])
def test_version_flag(flag):
    result = runner.invoke(app, [flag])
    assert result.exit_code == 0, result.output
    assert result.stdout == f"drivengas {drivengas.__version__}\n"


def test_version_through_python_m():
    done = subprocess.run(
        [sys.executable, "-m", "drivengas", "-V"], capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == f"drivengas {drivengas.__version__}"


def test_every_command_and_group_is_reached():
    paths = _command_paths()
    for expected in ([], ["simulate"], ["sweep"], ["reproduce"], ["config"], ["theory"]):
        assert expected in paths
    assert any(p[:1] == ["theory"] and len(p) == 2 for p in paths)


@pytest.mark.parametrize("path", _command_paths(), ids=lambda p: " ".join(p) or "drivengas")
def test_short_help_is_help(path):
    short = runner.invoke(app, [*path, "-h"])
    long = runner.invoke(app, [*path, "--help"])
    assert short.exit_code == 0 and long.exit_code == 0, short.output
    assert short.stdout.startswith("Usage: ")
    assert short.stdout == long.stdout
    assert "-h, --help" in short.stdout
