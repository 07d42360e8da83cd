"""``inspect-assist evaluate intents --out DIR [--task KB]...``.

Generates a paraphrase set per task KB (default: both shipped KBs) from the KB's words and templates
kept apart from the parser, parses every utterance, and writes ``DIR/intents.json`` (per task and
split: intent and slot accuracy, confusion, failures) and ``DIR/intents.md``. The reported split is
``heldout``; ``dev`` is the one the parser was tuned on. Exit 0 whether or not the target is met (the
report says which); 2 for a bad argument, 1 when the output cannot be written.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import NoReturn

import typer

from kb import KBValidationError, TaskKB, load_kb, shipped_task

app = typer.Typer(help="Intent-understanding evaluation.", no_args_is_help=True)

_SHIPPED = ("gearbox", "bearing_block")


def _fail(message: str, code: int) -> NoReturn:
    print(f"error: {message}", file=sys.stderr)
    raise typer.Exit(code)


def _load(task: str) -> TaskKB:
    path = Path(task)
    if path.suffix not in (".yaml", ".yml"):
        path = shipped_task(task)
        if not path.is_file():
            _fail(f"unknown task {task!r}: give a shipped task id or a KB file", 2)
    try:
        return load_kb(path)
    except KBValidationError as exc:
        _fail(str(exc).splitlines()[0], 2)
    except OSError as exc:
        _fail(f"{path}: cannot read: {exc.strerror or exc}", 2)


@app.command("intents")
def intents(
    out: Path = typer.Option(..., "--out", help="Directory for intents.json and intents.md."),
    task: list[str] = typer.Option(
        [], "--task", help="Task id or KB file (repeatable); default: the shipped gearbox and bearing_block."
    ),
    min_cases: int = typer.Option(300, "--min-cases", min=1, help="Utterances per task and split."),
    parser: str = typer.Option(
        "classifier",
        "--parser",
        help="classifier: the service's parser (rules + learned intent); rules: alone.",
    ),
    head: Path | None = typer.Option(
        None, "--head", help="Intent head (.npz) for --parser classifier; default: the shipped one."
    ),
) -> None:
    """Intent and slot accuracy of the parser on generated paraphrases (held-out split reported)."""
    from clients.intents_eval import GeneratorConfig, evaluate_intents

    if parser not in ("classifier", "rules"):
        _fail(f"unknown parser {parser!r}: classifier | rules", 2)
    kbs = [_load(t) for t in (task or _SHIPPED)]
    classifier = None
    if parser == "classifier":
        from assistant.speech.intents import IntentClassifier, IntentClassifierError

        try:
            classifier = IntentClassifier.shipped(head)
        except IntentClassifierError as exc:
            _fail(str(exc).splitlines()[0], 2)
    try:
        summary = evaluate_intents(kbs, out, GeneratorConfig(min_cases=min_cases), classifier)
    except OSError as exc:
        _fail(f"{out}: cannot write: {exc.strerror or exc}", 1)
    for name, splits in summary.get("rules_only", {}).items():
        for split in ("heldout", "dev"):
            d = splits[split]
            typer.echo(
                f"{name:14} {split:8} rules alone: intent {d['intent_accuracy']:.3f}  slots {d['slot_accuracy']:.3f}"
            )
    for name, splits in summary["tasks"].items():
        for split in ("heldout", "dev"):
            d = splits[split]
            typer.echo(
                f"{name:14} {split:8} N={d['n']:4}  intent {d['intent_accuracy']:.3f}  "
                f"slots {d['slot_accuracy']:.3f}  asked back {d['asked_back']}  failures {len(d['failures'])}"
            )
    verdict = "meets" if summary["meets_target"] else "misses"
    typer.echo(f"heldout {verdict} the {summary['target']:.2f} target; wrote {out / 'intents.md'}")
