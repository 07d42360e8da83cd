"""Intent-understanding evaluation: a paraphrase generator (templates kept apart from the parser) and
its scoring. ``inspect-assist evaluate intents --out DIR`` runs :func:`evaluate_intents`."""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from assistant.speech.intents import IntentClassifier, IntentParser
from clients.intents_eval.paraphrases import Case, GeneratorConfig, generate
from clients.intents_eval.scoring import SplitReport, render_markdown, score
from kb import TaskKB

__all__ = [
    "DEV_SEED",
    "HELDOUT_SEED",
    "TARGET",
    "Case",
    "GeneratorConfig",
    "SplitReport",
    "evaluate_intents",
    "generate",
    "score",
]

DEV_SEED = 0  # the split the parser is tuned on
HELDOUT_SEED = 1  # the reported split: templates and seed not used while tuning
TARGET = 0.97


def evaluate_intents(
    kbs: Sequence[TaskKB],
    out: Path,
    config: GeneratorConfig | None = None,
    classifier: IntentClassifier | None = None,
) -> dict[str, Any]:
    """Generate and score both splits for every KB; write ``intents.json`` and ``intents.md``.

    With ``classifier`` the scored parser is the service's (rules with the learned second opinion)
    and the rules alone are scored beside it (``rules_only``); without, the rules alone.
    """
    reports: list[SplitReport] = []
    rules_only: dict[str, dict[str, dict[str, float]]] = {}
    for kb in kbs:
        for split, seed in (("heldout", HELDOUT_SEED), ("dev", DEV_SEED)):
            cases = generate(kb, split, seed, config)
            reports.append(score(kb, cases, split, seed, IntentParser(kb, classifier=classifier)))
            if classifier is not None:
                rules = score(kb, cases, split, seed)
                rules_only.setdefault(kb.task, {})[split] = {
                    "intent_accuracy": round(rules.intent_accuracy(), 4),
                    "slot_accuracy": round(rules.slot_accuracy(), 4),
                }
    heldout = [r for r in reports if r.split == "heldout"]
    summary: dict[str, Any] = {
        "reported_split": "heldout",
        "parser": "rules" if classifier is None else "rules+classifier",
        "target": TARGET,
        "meets_target": all(r.intent_accuracy() >= TARGET and r.slot_accuracy() >= TARGET for r in heldout),
        "tasks": {kb.task: {r.split: r.to_dict() for r in reports if r.task == kb.task} for kb in kbs},
    }
    if classifier is not None:
        summary["classifier"] = {"encoder": classifier.head.encoder, **(classifier.head.info or {})}
        summary["rules_only"] = rules_only
    out.mkdir(parents=True, exist_ok=True)
    (out / "intents.json").write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
    (out / "intents.md").write_text(
        render_markdown(reports, TARGET, parser=summary["parser"], rules_only=rules_only or None),
        encoding="utf-8",
    )
    return summary
