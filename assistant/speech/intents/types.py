"""What the intent parser returns and what it is told about the dialogue."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from pydantic import BaseModel, ConfigDict, Field

__all__ = ["INTENT_NAMES", "Intent", "IntentContext", "IntentParserConfig", "IntentSlots", "as_context"]

INTENT_NAMES = (
    "part_query",
    "where_part",
    "next_step",
    "current_step",
    "claim_status",  # "is the cover seated?": a question about a claim, never a label
    "confirm",
    "correct",  # includes removals ("I took the gear out again"): Intent.removal
    "why_not",
    "history",
    "tools",
    "safety",
    "troubleshooting",
    "repeat",
    "request_check",
    "unknown",
)


class IntentParserConfig(BaseModel):
    """Fuzzy-matching thresholds (rapidfuzz scores, 0-100) and confidence factors."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    part_threshold: float = Field(default=80.0, ge=50.0, le=100.0)
    keyword_threshold: float = Field(default=85.0, ge=50.0, le=100.0)
    problem_threshold: float = Field(default=75.0, ge=50.0, le=100.0)
    strong_problem: float = Field(default=88.0, ge=50.0, le=100.0)  # beats a "why" question
    ambiguity_gap: float = Field(default=6.0, ge=0.0, le=50.0)
    short_word: int = Field(default=4, ge=1)  # phrases this short must match exactly
    # "I think it is in": still a label, but a weaker one (the engine uses confidence as rho).
    hedge_factor: float = Field(default=0.75, gt=0.0, le=1.0)
    # With a learned classifier: it overrides the rules' intent name from this probability on
    # (assistant.speech.intents.classifier; chosen on the fifth list of phrasings, now dev).
    classifier_min_probability: float = Field(default=0.3, ge=0.0, le=1.0)


@dataclass(frozen=True, slots=True)
class IntentSlots:
    part: str | None = None
    claim: str | None = None
    step: str | None = None
    problem: str | None = None  # the KB troubleshooting problem text matched


@dataclass(frozen=True, slots=True)
class Intent:
    name: str
    slots: IntentSlots = field(default_factory=IntentSlots)
    confidence: float = 0.0
    text: str = ""
    clarify: bool = False  # the parser is unsure: ask ``question`` instead of acting
    question: str | None = None
    options: tuple[str, ...] = ()  # candidate part ids
    removal: bool = False  # a correction that says the part was taken off or out
    hedged: bool = False  # "I think ...": the confidence is lowered by ``hedge_factor``


@dataclass(frozen=True, slots=True)
class IntentContext:
    """Dialogue context: what the assistant asked last and which claims are pending."""

    pending: tuple[str, ...] = ()
    asked_claim: str | None = None  # the claim of an open confirmation request
    current_step: str | None = None
    last_claim: str | None = None  # the claim the assistant's last response was about
    acted_claim: str | None = None  # the claim whose part the operator has just put in place


def as_context(context: IntentContext | Mapping[str, Any] | None) -> IntentContext:
    """An :class:`IntentContext` from itself, the engine's ``intent_context()`` dict, or nothing."""
    if context is None:
        return IntentContext()
    if isinstance(context, IntentContext):
        return context
    pending = context.get("pending") or ()
    asked = context.get("asked_claim")
    current = context.get("current_step")
    last = context.get("last_claim")
    acted = context.get("acted_claim")
    return IntentContext(
        pending=tuple(str(c) for c in pending),
        asked_claim=str(asked) if asked else None,
        current_step=str(current) if current else None,
        last_claim=str(last) if last else None,
        acted_claim=str(acted) if acted else None,
    )
