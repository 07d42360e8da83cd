"""Score the intent parser on a paraphrase set: intent accuracy, slot accuracy, confusion, failures.

* **intent accuracy** - the predicted label equals the expected one; a correction that says the
  part was taken off counts as ``removal`` (``Intent.removal``), anything else by its name;
* **slot accuracy** - over the cases that expect slots: every expected slot (part, claim, step,
  problem) has exactly the expected value, and the parser did not ask back instead;
* ``asked_back`` - cases where the parser asked a question instead of acting (counted wrong for
  slots, since the operator has to answer again).

The reported split is ``heldout`` (templates and seed the parser was not tuned on); ``dev`` is the
split used while tuning, reported beside it for comparison.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from assistant.speech.intents import Intent, IntentParser
from clients.intents_eval.paraphrases import Case
from kb import TaskKB

__all__ = ["CaseResult", "SplitReport", "label_of", "render_markdown", "score"]


def label_of(intent: Intent) -> str:
    return "removal" if intent.name == "correct" and intent.removal else intent.name


@dataclass(frozen=True, slots=True)
class CaseResult:
    case: Case
    predicted: str
    slots: dict[str, str | None]
    asked_back: bool
    intent_ok: bool
    slots_ok: bool | None  # None: the case expects no slots


@dataclass
class SplitReport:
    task: str
    split: str
    seed: int
    results: list[CaseResult] = field(default_factory=list)

    @property
    def n(self) -> int:
        return len(self.results)

    def intent_accuracy(self) -> float:
        return sum(r.intent_ok for r in self.results) / max(1, self.n)

    def slot_cases(self) -> list[CaseResult]:
        return [r for r in self.results if r.slots_ok is not None]

    def slot_accuracy(self) -> float:
        cases = self.slot_cases()
        return sum(bool(r.slots_ok) for r in cases) / max(1, len(cases))

    def confusion(self) -> dict[str, dict[str, int]]:
        table: dict[str, Counter[str]] = {}
        for r in self.results:
            table.setdefault(r.case.intent, Counter())[r.predicted] += 1
        return {k: dict(sorted(v.items())) for k, v in sorted(table.items())}

    def per_intent(self) -> dict[str, dict[str, float | int]]:
        out: dict[str, dict[str, float | int]] = {}
        for label in sorted({r.case.intent for r in self.results}):
            rows = [r for r in self.results if r.case.intent == label]
            out[label] = {"n": len(rows), "accuracy": round(sum(r.intent_ok for r in rows) / len(rows), 4)}
        return out

    def failures(self) -> list[CaseResult]:
        return [r for r in self.results if not r.intent_ok or r.slots_ok is False]

    def to_dict(self) -> dict[str, Any]:
        noisy = [r for r in self.results if r.case.noisy]
        return {
            "task": self.task,
            "split": self.split,
            "seed": self.seed,
            "n": self.n,
            "n_slot_cases": len(self.slot_cases()),
            "intent_accuracy": round(self.intent_accuracy(), 4),
            "slot_accuracy": round(self.slot_accuracy(), 4),
            "asked_back": sum(r.asked_back for r in self.results),
            "noisy": {
                "n": len(noisy),
                "intent_accuracy": round(sum(r.intent_ok for r in noisy) / max(1, len(noisy)), 4),
            },
            "per_intent": self.per_intent(),
            "confusion": self.confusion(),
            "failures": [
                {
                    "text": r.case.text,
                    "template": r.case.template,
                    "expected": r.case.intent,
                    "predicted": r.predicted,
                    "expected_slots": r.case.slots,
                    "slots": r.slots,
                    "asked_back": r.asked_back,
                    "context": r.case.context,
                }
                for r in self.failures()
            ],
        }


def score(
    kb: TaskKB, cases: Sequence[Case], split: str, seed: int, parser: IntentParser | None = None
) -> SplitReport:
    parser = parser or IntentParser(kb)
    report = SplitReport(kb.task, split, seed)
    intents = parser.parse_many([(case.text, case.context) for case in cases])  # one encoder batch
    for case, intent in zip(cases, intents, strict=True):
        got = {
            "part": intent.slots.part,
            "claim": intent.slots.claim,
            "step": intent.slots.step,
            "problem": intent.slots.problem,
        }
        predicted = label_of(intent)
        slots_ok: bool | None = None
        if case.slots:
            slots_ok = not intent.clarify and all(got[k] == v for k, v in case.slots.items())
        report.results.append(
            CaseResult(
                case,
                predicted,
                {k: got[k] for k in case.slots},
                intent.clarify,
                predicted == case.intent,
                slots_ok,
            )
        )
    return report


def _pct(x: float) -> str:
    return f"{100 * x:.1f}%"


def render_markdown(
    reports: Sequence[SplitReport],
    target: float,
    max_failures: int = 40,
    parser: str = "rules",
    rules_only: dict[str, dict[str, dict[str, float]]] | None = None,
) -> str:
    lines = [
        "# Intent understanding on generated paraphrases",
        "",
        "Utterances generated from each KB's names, synonyms, step titles, claim text and problems with",
        "templates kept apart from the parser (`clients/intents_eval/templates.py`). The **heldout** split",
        "(templates and seed not used while tuning the parser) is the reported figure; **dev** is the",
        f"split the parser was tuned on. Target: >= {target:.2f} intent and slot accuracy on heldout.",
        "",
        "| task | split | seed | N | intent acc. | slot acc. (N) | asked back | noisy N | noisy intent acc. |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in reports:
        d = r.to_dict()
        lines.append(
            f"| {r.task} | {r.split} | {r.seed} | {r.n} | {_pct(d['intent_accuracy'])} | "
            f"{_pct(d['slot_accuracy'])} ({d['n_slot_cases']}) | {d['asked_back']} | {d['noisy']['n']} | "
            f"{_pct(d['noisy']['intent_accuracy'])} |"
        )
    lines += ["", f"Parser scored: **{parser}**."]
    if rules_only:
        lines += [
            "",
            "The rules alone on the same utterances, for comparison:",
            "",
            "| task | split | intent acc. | slot acc. |",
            "|---|---|---|---|",
        ]
        for task, splits in rules_only.items():
            for split, d in splits.items():
                lines.append(
                    f"| {task} | {split} | {_pct(d['intent_accuracy'])} | {_pct(d['slot_accuracy'])} |"
                )
    for r in reports:
        confusion = r.confusion()
        labels = sorted({k for row in confusion.values() for k in row} | set(confusion))
        lines += ["", f"## {r.task} / {r.split}: confusion (rows expected, columns predicted)", ""]
        lines.append("| expected \\ predicted | " + " | ".join(labels) + " |")
        lines.append("|---|" + "---|" * len(labels))
        for exp, row in confusion.items():
            lines.append(f"| {exp} | " + " | ".join(str(row.get(lab, "")) for lab in labels) + " |")
        failures = r.failures()
        lines += ["", f"### Failures ({len(failures)})", ""]
        if not failures:
            lines.append("None.")
        for f in failures[:max_failures]:
            lines.append(
                f"- `{f.case.text}` - expected {f.case.intent} {f.case.slots}, got {f.predicted} {f.slots}"
                + (" (asked back)" if f.asked_back else "")
            )
        if len(failures) > max_failures:
            lines.append(f"- ... and {len(failures) - max_failures} more (all in intents.json)")
    return "\n".join(lines) + "\n"
