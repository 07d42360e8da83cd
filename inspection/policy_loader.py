"""Which view preferences a worker or an evaluation uses: a policy file, the shipped one, or the KB.

``load_preferences(kb, path)``: with a path, the learned policy artifact at that path (loaded by the
learning side's ``inspection.policy.LearnedPolicy``); without one, the shipped
``inspection/policies/<task>.json`` when it exists; otherwise :class:`PriorPreferences` (KB only).
Errors are :class:`PolicyLoadError` with one line naming the file.
"""

from __future__ import annotations

import importlib
from pathlib import Path

from inspection.preferences import PriorPreferences, ViewPreferences
from kb import TaskKB

__all__ = ["PolicyLoadError", "load_preferences", "shipped_policy_path"]


class PolicyLoadError(RuntimeError):
    """A policy file that cannot be used (missing, unreadable, wrong task, no loader)."""


def shipped_policy_path(task: str) -> Path:
    return Path(__file__).resolve().parent / "policies" / f"{task}.json"


def load_preferences(kb: TaskKB, path: Path | None = None) -> tuple[ViewPreferences, str]:
    """(preferences, where they came from: a file path, ``shipped <task> policy`` or ``kb-prior``).

    The shipped policy is named, not located: reports written from it read the same on every
    machine.

    ``path`` None means the shipped policy of the task when there is one; the name ``kb-prior``
    asks for the KB-only preferences explicitly (a baseline, or a cell without a learned policy)."""
    if path is not None and str(path) == "kb-prior":
        return PriorPreferences(kb), "kb-prior"
    name: str | None = None
    if path is None:
        shipped = shipped_policy_path(kb.task)
        if not shipped.is_file():
            return PriorPreferences(kb), "kb-prior"
        path, name = shipped, f"shipped {kb.task} policy"
    if not path.is_file():
        raise PolicyLoadError(f"{path}: no such policy file")
    try:
        module = importlib.import_module("inspection.policy")
    except ModuleNotFoundError as exc:
        raise PolicyLoadError(
            f"{path}: learned policies need inspection.policy ({exc.name} is missing)"
        ) from None
    cls = getattr(module, "LearnedPolicy", None)
    loader = getattr(cls, "load", None)
    if loader is None:
        raise PolicyLoadError(f"{path}: inspection.policy has no LearnedPolicy.load")
    try:
        try:
            prefs = loader(path, kb=kb)
        except TypeError:
            prefs = loader(path)
    except (OSError, ValueError) as exc:
        text = str(exc)  # the learning side's errors already name the file
        raise PolicyLoadError(text if text.startswith(str(path)) else f"{path}: {text}") from None
    if not isinstance(prefs, ViewPreferences):
        raise PolicyLoadError(f"{path}: the loaded policy does not implement ViewPreferences")
    return prefs, name or str(path)
