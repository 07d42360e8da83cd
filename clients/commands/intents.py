"""``inspect-assist intents train [--out FILE] [--task KB]...``: fit the intent classifier's head.

Trains on the dev paraphrases of the given KBs (default: both shipped KBs; never the held-out split)
and writes the ``.npz`` head and its ``.json`` sidecar (default: the shipped head, where the service
looks). Exit 2 for a bad argument, 1 when the head cannot be written.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import NoReturn

import typer

app = typer.Typer(help="The intent classifier beside the rule parser.", no_args_is_help=True)

_SHIPPED = ("gearbox", "bearing_block")


def _fail(message: str, code: int) -> NoReturn:
    print(f"error: {message}", file=sys.stderr)
    raise typer.Exit(code)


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
    from clients.commands.evaluate_intents import _load
    from clients.intents_eval.training import HeadTrainingConfig, train_head

    try:
        seed_list = tuple(int(s) for s in seeds.split(",") if s.strip())
        config = HeadTrainingConfig(seeds=seed_list)
    except ValueError as exc:
        _fail(f"bad --seeds {seeds!r}: {exc}", 2)
    target = out or shipped_head_path()
    if target.suffix != ".npz":
        _fail(f"{target}: the head file must end in .npz", 2)
    kbs = [_load(t) for t in (task or _SHIPPED)]
    try:
        head = train_head(kbs, MiniLMEncoder(), config)
    except IntentClassifierError as exc:
        _fail(str(exc).splitlines()[0], 2)
    try:
        head.save(target)
    except OSError as exc:
        _fail(f"{target}: cannot write: {exc.strerror or exc}", 1)
    info = head.info or {}
    print(
        f"wrote {target}: {len(head.classes)} intents, {info.get('utterances')} dev utterances, "
        f"train accuracy {info.get('train_accuracy')}"
    )
