"""What a response is and what the responder reads: value types shared by the responder and engine.

Kept apart from :mod:`assistant.reasoning.responder` (the templates) so the processors that only
carry responses do not import the wording.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal, Protocol

from assistant.reasoning.handling import HeldPart
from assistant.reasoning.memory import Memory
from assistant.reasoning.proposal import Proposal
from assistant.reasoning.states import ClaimState, Verdict
from protocols import Evidence

__all__ = ["IntentLike", "Phraser", "Response", "ResponseKind", "SessionView"]

ResponseKind = Literal["answer", "guidance", "confirm_request", "warning"]


class _SlotsLike(Protocol):
    part: str | None
    claim: str | None
    step: str | None
    problem: str | None


class IntentLike(Protocol):
    """What the responder needs of a parsed intent (``assistant.speech.intents.Intent`` fits)."""

    name: str
    slots: _SlotsLike
    confidence: float
    text: str


@dataclass(frozen=True, slots=True)
class Response:
    text: str
    kind: ResponseKind
    intent: str | None = None
    grounded_on: tuple[str, ...] = ()
    asserted: tuple[str, ...] = ()  # claims the text states to hold (all supported)
    clarify: bool = False
    claim: str | None = None  # the claim a confirm request / acknowledgement is about
    options: tuple[str, ...] = ()  # part ids offered in a clarifying question
    evidence: Mapping[str, dict[str, Any]] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return {
            "text": self.text,
            "kind": self.kind,
            "intent": self.intent,
            "grounded_on": list(self.grounded_on),
            "asserted": list(self.asserted),
            "clarify": self.clarify,
            "claim": self.claim,
            "options": list(self.options),
        }


class Phraser(Protocol):
    def __call__(self, response: Response, facts: Mapping[str, Any]) -> str | None: ...


@dataclass(frozen=True, slots=True)
class SessionView:
    """Read-only inputs of one response: memory, the latest proposal, verdicts and evidence."""

    memory: Memory
    proposal: Proposal | None = None
    verdicts: Mapping[str, Verdict] = field(default_factory=dict)
    evidence: Evidence | None = None
    t: float = 0.0
    t0: float = 0.0  # session start, for "at 1:05" times
    held: tuple[HeldPart, ...] = ()  # parts lifted out of view a moment ago, the latest first (``handling``)
    out_of_sight: tuple[HeldPart, ...] = ()  # parts seen a moment ago and not since, the latest first
    on_target: frozenset[str] = frozenset()  # claims whose part family is boxed on the target now

    def not_placed_yet(self, claim_id: str) -> bool:
        """A contradicted claim never supported whose slot the latest frame sees empty and whose
        part is nowhere on the target: a step not done yet rather than one done wrong (no "Check
        this", no "First fix this"). A slot not seen (``slot_occupied`` None: no target in view, or
        a claim without one) says nothing; a part on the target outside its slot (another shaft,
        ``on_target``) is work done wrong."""
        if self.memory.state(claim_id) != ClaimState.CONTRADICTED or self.evidence is None:
            return False
        if claim_id in self.on_target:
            return False
        seen = self.evidence.claims.get(claim_id)
        if seen is None or seen.slot_occupied is not False:
            return False
        return not self.memory.was_supported(claim_id)

    def current_step(self) -> str | None:
        """Top proposal unless it is already complete; None when every step is complete."""
        memory = self.memory
        first_open = memory.first_open_step()
        if first_open is None:
            return None
        top = self.proposal.current_step if self.proposal is not None else None
        if top is None or memory.step_complete(top):
            return first_open
        return top
