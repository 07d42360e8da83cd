"""Which contradictions the operator has been warned about, and which warnings would repeat one.

The engine warns once per contradiction episode (``ReasoningConfig.warn_once``); this log keeps
when each claim was last warned about, until it is supported or labelled, and answers the two
questions that keep a warning from being said twice:

* ``repeats``: the claim was warned about since it was last supported, unless its part has been put
  in its slot again since (``SlotArrivals``) and is in it now - a part put back wrong is news (in
  random_1607 of the simulated cell the empty slot was warned about at the start, and the small gear
  later put on the wrong shaft went unsaid); its slot read empty again is the same problem (a cover
  just lowered and missed by the detector, random_1105). Within ``rewarn_after_s`` it always repeats:
  a part read in and out of its slot is not news.
* ``said_already``: a warning about the same problem is heard on this frame or was heard less than
  ``rewarn_after_s`` ago - a claim blocked by its contradicted prerequisite is warned about as that
  prerequisite, which its own warning has just named (on the streams of seeds 1000-1009, 1800-1909
  and 2000-2009, 9 of 13 "Hold on" warnings followed a warning about the same prerequisite within
  5 s, 5 of them on the same frame).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

from assistant.reasoning.arrivals import SlotArrivals
from assistant.reasoning.config import ReasoningConfig
from assistant.reasoning.responder import Response
from assistant.reasoning.states import Verdict
from protocols import Evidence

__all__ = ["WarningLog"]


class WarningLog:
    """``verdicts`` is the engine's live mapping of the latest verdict per claim (read, not copied)."""

    def __init__(
        self, config: ReasoningConfig, arrivals: SlotArrivals, verdicts: Mapping[str, Verdict]
    ) -> None:
        self.config = config
        self.arrivals = arrivals
        self.verdicts = verdicts
        self._warned: dict[str, float] = {}  # claim -> when it was warned about (not supported since)

    def note(self, claim: str, t: float) -> None:
        self._warned[claim] = t

    def clear(self, claim: str) -> None:
        """The claim was supported or labelled: a later contradiction is a new episode."""
        self._warned.pop(claim, None)

    def subject(self, claim: str) -> str:
        """What a contradiction warning about ``claim`` says is wrong: the contradicted prerequisite
        that blocks it ("Hold on: it does not look like the housing is on the fixture"), else the
        claim itself (``Responder.on_change``)."""
        verdict = self.verdicts.get(claim)
        if verdict is not None and not verdict.admissible and verdict.blocking:
            return verdict.blocking[0]
        return claim

    def repeats(self, claim: str, evidence: Evidence) -> bool:
        """A contradiction of ``claim`` seen again is not news (module docstring)."""
        warned = self._warned.get(claim)
        if warned is None:
            return False
        if evidence.t_ns / 1e9 - warned < self.config.rewarn_after_s:
            return True
        seen = evidence.claims.get(claim)
        in_slot = seen is not None and bool(seen.slot_occupied)
        return not (in_slot and self.arrivals.arrived_since(claim, warned))

    def said_already(self, claim: str, responses: Iterable[Response], t: float) -> bool:
        """A warning about ``claim`` would repeat one heard now or a moment ago (module docstring)."""
        subject = self.subject(claim)
        if any(
            r.kind == "warning" and r.claim is not None and self.subject(r.claim) == subject
            for r in responses
        ):
            return True
        warned = self._warned.get(subject)
        return subject != claim and warned is not None and 0.0 <= t - warned < self.config.rewarn_after_s
