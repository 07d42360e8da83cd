"""What every command shares: -h and --version, plain help, documented exit codes, shared defaults."""

from __future__ import annotations

import click
import pytest
import typer
from typer.testing import CliRunner

from clients.cli import app

runner = CliRunner()


def _commands(group: click.Group, prefix: tuple[str, ...] = ()) -> list[tuple[str, ...]]:
    out: list[tuple[str, ...]] = []
    for name, command in sorted(group.commands.items()):
        out.append((*prefix, name))
        if isinstance(command, click.Group) or hasattr(command, "commands"):  # typer groups too
            out.extend(_commands(command, (*prefix, name)))
    return out


COMMANDS = _commands(typer.main.get_group(app))


def test_version_and_short_help() -> None:
    version = runner.invoke(app, ["--version"])
    assert version.exit_code == 0 and version.stdout.startswith("inspect-assist ")
    short = runner.invoke(app, ["-h"])
    assert short.exit_code == 0 and "Usage:" in short.stdout
    assert "Exit codes: 0 success, 1 runtime failure, 2 usage error." in short.stdout


@pytest.mark.parametrize("command", COMMANDS, ids=" ".join)
def test_help_is_plain_text(command: tuple[str, ...]) -> None:
    result = runner.invoke(app, [*command, "-h"])
    assert result.exit_code == 0, result.output
    assert "<bool>" not in result.stdout  # no type placeholder on plain flags
    assert "``" not in result.stdout  # no reST markup
    assert "╭" not in result.stdout  # no boxes that wrap off a terminal


def test_usage_errors_exit_2() -> None:
    assert runner.invoke(app, ["kb", "check", "--no-such-flag"]).exit_code == 2
    assert runner.invoke(app, ["sim", "lattice", "--out", "x", "--yaw", "a,b"]).exit_code == 2


def test_protocols_keys_default_site_is_the_services() -> None:
    from assistant.config import ServiceConfig

    result = runner.invoke(app, ["protocols", "keys"])
    assert result.exit_code == 0
    site = ServiceConfig().site
    assert f"inspect/{site}/deficit/" in result.stdout


def _params(command: tuple[str, ...]) -> list[click.Parameter]:
    node = typer.main.get_group(app)
    for name in command:
        node = node.commands[name]  # type: ignore[attr-defined]
    return list(node.params)


@pytest.mark.parametrize("command", COMMANDS, ids=" ".join)
def test_no_default_reads_a_file_relative_to_the_working_directory(command: tuple[str, ...]) -> None:
    """Inputs that default to shipped files resolve them from the package, so a command run from any
    directory finds them; only output folders may be relative to where it runs."""
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    for param in _params(command):
        default = param.default
        if isinstance(default, (str, Path)) and str(default) and not Path(default).is_absolute():
            assert not (root / default).is_file(), f"{' '.join(command)} {param.name}: default {default!r}"
