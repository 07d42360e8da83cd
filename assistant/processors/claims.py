"""The claim states the operator has been shown, and the ``claim.state`` events that change them.

A ``claim.state`` event goes out when the state the operator should be shown (``state_of``: the
engine's ``shown_state``, by default the memory state) differs from the state the client was last
told, or the state memory holds (``held``: work done that the frame does not show) changes: on the
first verdict of a claim (``previous`` is None), and whenever a verdict, an operator label or a
robot result moves either. The same events are traced on
``/reasoning/claims``, each with the ``source`` of the change (``vision``, ``operator``, ``robot``);
the per-frame verdicts, changed or not, are the supervision recorder's.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from types import MappingProxyType
from typing import Any

from assistant.processors.ports import EventSink, TraceSink
from assistant.processors.supervision import shown_source
from assistant.reasoning.memory import Memory
from assistant.reasoning.states import ClaimState, Verdict
from kb import TaskKB
from protocols import ClaimStateEvent, ClaimVerdict, Topic

__all__ = ["ClaimBoard", "verdict_fields", "wire_verdict"]


def verdict_fields(verdict: Verdict | None, state: str, claim: str) -> dict[str, Any]:
    """The ``ClaimVerdict`` fields of a verdict, with the shown ``state``."""
    if verdict is None:
        return {"claim": claim, "state": state}
    return {
        "claim": verdict.claim,
        "state": state,
        "g_plus": float(verdict.g_plus),
        "g_minus": float(verdict.g_minus),
        "margin": float(max(-1.0, min(1.0, verdict.margin))),
        "missing_roles": {k: float(v) for k, v in verdict.missing_roles.items()},
        "admissible": bool(verdict.admissible),
    }


def wire_verdict(verdict: Verdict | None, state: str, claim: str) -> ClaimVerdict:
    return ClaimVerdict(**verdict_fields(verdict, state, claim))


class ClaimBoard:
    def __init__(
        self,
        kb: TaskKB,
        memory: Memory,
        events: EventSink,
        trace: TraceSink,
        state_of: Callable[[str], ClaimState] | None = None,
    ) -> None:
        self.kb = kb
        self.memory = memory
        self.state_of = state_of or memory.state
        self.events = events
        self.trace = trace
        self._shown: dict[str, str] = {}
        self._held: dict[str, str | None] = {}  # claim -> the held state last told, when not the shown

    @property
    def shown(self) -> Mapping[str, str]:
        """claim -> the state the client was last told (claims never shown are absent)."""
        return MappingProxyType(self._shown)

    async def show(self, claim: str, verdict: Verdict | None, t_ns: int) -> bool:
        """Tell the client the claim's shown state if it differs from what it was told; True if sent."""
        state, held = self._now(claim)
        previous = self._shown.get(claim)
        if (state, held) == (previous, self._held.get(claim)):
            return False
        self._shown[claim] = state
        self._held[claim] = held
        step = self.kb.step_of_claim(claim)
        event = await self.events.emit(
            ClaimStateEvent,
            t_ns=t_ns,
            step=step.id if step is not None else None,
            previous=previous,
            source=shown_source(self.memory.record(claim).source),
            held=held,
            **verdict_fields(verdict, state, claim),
        )
        self.trace.record(Topic.REASONING_CLAIMS, event, t_ns)
        return True

    def _now(self, claim: str) -> tuple[str, str | None]:
        """(shown state, held state when it differs from the shown one) of the claim now."""
        state, held = self.state_of(claim).value, self.memory.state(claim).value
        return state, None if held == state else held

    def _moved(self, claim: str) -> bool:
        return self._now(claim) != (self._shown.get(claim), self._held.get(claim))

    async def refresh(
        self, verdicts: Mapping[str, Verdict], t_ns: int, include: Iterable[str] = ()
    ) -> list[str]:
        """After a label or robot result: send every claim whose state moved; the claims sent.

        Claims the client was never told about stay unsent (their first verdict introduces them),
        except those in ``include`` (the claim a label or result was about).
        """
        wanted = set(include)
        moved = [c for c in self.kb.step_claims() if (c in self._shown or c in wanted) and self._moved(c)]
        for claim in moved:
            await self.show(claim, verdicts.get(claim), t_ns)
        return moved
