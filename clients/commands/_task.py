"""``--task`` values: a shipped task name (``gearbox``) or a task file, the same in every command.

Names resolve by package location (``kb.resolve_task``), so a command run from any directory finds
the shipped KBs; an unknown name is a usage error (exit 2) naming the shipped tasks. ``task_source``
keeps fsspec URLs (``s3://...``) untouched for commands that read the KB through fsspec.
"""

from __future__ import annotations

from pathlib import Path

from clients.commands._output import EXIT_USAGE, fail

__all__ = ["task_file", "task_source"]


def task_file(value: str | Path | None, default: str = "gearbox") -> Path:
    """The task file of a ``--task`` value (None: the shipped ``default``)."""
    from kb import UnknownTaskError, resolve_task

    try:
        return resolve_task(default if value is None else str(value))
    except UnknownTaskError as exc:
        fail(str(exc), EXIT_USAGE)


def task_source(value: str) -> str:
    """A URL or path as given (``s3://...``, ``dir/kb.yaml``), or the file of a shipped task name."""
    if "://" in value:
        return value
    return str(task_file(value))
