"""The ``inspect-assist`` console command.

Each subcommand group lives in its own module under ``clients/commands`` and exposes ``app`` (a
``typer.Typer``) or ``register(root)``. Command modules keep heavy imports (torch, ultralytics,
faster-whisper) inside the command functions so that ``inspect-assist --help`` stays fast.
"""

from __future__ import annotations

import importlib
from importlib.metadata import PackageNotFoundError, version

import typer

from clients.commands._output import CONTEXT_SETTINGS, EXIT_CODES_HELP

__all__ = ["app", "main"]

# (module, group name or None for top-level commands registered by the module itself)
_COMMAND_MODULES: list[tuple[str, str | None]] = [
    ("clients.commands.kb", "kb"),
    ("clients.commands.protocols", "protocols"),
    ("clients.commands.sim", "sim"),
    ("clients.commands.detector", "detector"),
    ("clients.commands.replay", "replay"),
    ("clients.commands.evaluate", "evaluate"),
    ("clients.commands.trace", "trace"),
    ("clients.commands.bench", "bench"),
    ("clients.commands.detector_state", None),
    ("clients.commands.bench_service", None),
    ("clients.commands.bench_suite", None),
    ("clients.commands.bench_turns", None),
    ("clients.commands.inspection", None),
    ("clients.commands.serve", None),
    ("clients.commands.tokens", "tokens"),
    ("clients.commands.intents", "intents"),
    ("clients.commands.glasses", None),
    ("clients.commands.demo", None),
    ("clients.commands.learn", None),
]

app = typer.Typer(
    name="inspect-assist",
    help="INSPECT smart-glasses assembly assistant and robot inspection tools.",
    epilog=EXIT_CODES_HELP,
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
    context_settings=CONTEXT_SETTINGS,
)


def _version() -> str:
    try:
        return version("inspect-assist")
    except PackageNotFoundError:
        return "unknown (not installed)"


def _print_version(value: bool) -> None:
    if value:
        typer.echo(f"inspect-assist {_version()}")
        raise typer.Exit(0)


@app.callback()
def _root(
    show_version: bool = typer.Option(
        False, "--version", callback=_print_version, is_eager=True, help="Print the version and exit."
    ),
) -> None:
    """INSPECT smart-glasses assembly assistant and robot inspection tools."""


def _register(root: typer.Typer) -> None:
    for module_name, group in _COMMAND_MODULES:
        try:
            module = importlib.import_module(module_name)
        except ModuleNotFoundError as exc:
            if exc.name == module_name:  # that command group is not part of this build
                continue
            raise
        if group is None:
            module.register(root)
        else:
            root.add_typer(module.app, name=group)


_register(app)


def main() -> None:
    app()


if __name__ == "__main__":
    main()
