"""``inspect-assist intents train [--out FILE] [--task KB]...``: fit the intent classifier's head.

Trains on the dev paraphrases of the given KBs (default: both shipped KBs; never the held-out split)
and writes the ``.npz`` head and its ``.json`` sidecar (default: the shipped head, where the service
looks). Exit 2 for a bad argument, 1 when the head cannot be written.
"""

from __future__ import annotations

from pathlib import Path

import typer

from clients.commands._output import EXIT_USAGE, fail
from clients.commands._task import task_file

app = typer.Typer(help="The intent classifier beside the rule parser.", no_args_is_help=True)

# The shipped KBs, in the order the shipped head was trained on (the fit follows the row order).
_DEFAULT_TASKS = ("gearbox", "bearing_block")


@app.command("train")
def train(
    out: Path | None = typer.Option(None, "--out", help="Head file (.npz); default: the shipped head."),
    task: list[str] = typer.Option(
        [], "--task", help="Task id or KB file (repeatable); default: both shipped."
    ),
    seeds: str = typer.Option("0,1,2", "--seeds", help="Dev paraphrase seeds, comma-separated."),
) -> None:
    """Fit the head on dev paraphrases and write it (and its sidecar)."""
    from assistant.speech.intents import IntentClassifierError, MiniLMEncoder, shipped_head_path
    from clients.intents_eval.training import HeadTrainingConfig, train_head
    from kb import KBValidationError, load_kb

    try:
        seed_list = tuple(int(s) for s in seeds.split(",") if s.strip())
        config = HeadTrainingConfig(seeds=seed_list)
    except ValueError as exc:
        fail(f"bad --seeds {seeds!r}: {exc}", EXIT_USAGE)
    target = out or shipped_head_path()
    if target.suffix != ".npz":
        fail(f"{target}: the head file must end in .npz", EXIT_USAGE)
    try:
        kbs = [load_kb(task_file(t)) for t in (task or _DEFAULT_TASKS)]
    except (KBValidationError, OSError) as exc:
        fail(exc, EXIT_USAGE)
    try:
        head = train_head(kbs, MiniLMEncoder(), config)
    except IntentClassifierError as exc:
        fail(exc, EXIT_USAGE)
    try:
        head.save(target)
    except OSError as exc:
        fail(f"{target}: cannot write: {exc.strerror or exc}")
    info = head.info or {}
    print(
        f"wrote {target}: {len(head.classes)} intents, {info.get('utterances')} dev utterances, "
        f"train accuracy {info.get('train_accuracy')}"
    )
