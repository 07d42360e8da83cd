"""Verdicts a frame cannot settle, held back to insufficient before they reach memory.

The verifier decides a claim from the smoothed scores; the cases where that decision must not
stand, each a live-preset setting of :class:`~assistant.reasoning.config.ReasoningConfig`:

* ``decide_unobserved`` off: this frame observes none of the claim's roles (every e_tq is 0). The
  smoothed scores still carry earlier frames, but a part carried past its slot and out of view
  cannot settle the claim now.
* ``hold_verified_in_slot``: verified work whose slot reads empty while a faint box of its part
  still sits on the target (``HeldParts.faint_on_target``). The part was not seen leaving, so the
  slot is not known to be empty (random_2300 of the simulated cell: an inserted large gear read at
  0.18 beside its look-alike at 0.89 on the table had the operator told it was on the wrong shaft).
* ``hold_while_in_hand``: an empty slot does not contradict a claim whose part is in the operator's
  hand (``HeldParts.holds_part_of``): it is on its way, not done wrong.
* ``regression_frames``: verified work is contradicted only by a contradiction decided on that many
  frames in a row (then the claim-state hysteresis adds its own). Work once done is rarely undone,
  and a hand placing the next part over it hides it for a moment: in random_2500 of the simulated
  cell the hand inserting the large gear hid the small gear in its slot for 2.5 s, the slot read
  empty once its 3 s of memory ran out, and the operator heard "it does not look like the small
  gear is fully inserted" 0.6 s before it was in view again.

Only the verifier's own contradiction (reason ``CONTRADICTED``) is held back; a procedural block
or an unverified prerequisite passes as it is.
"""

from __future__ import annotations

from dataclasses import replace

from assistant.reasoning.config import ReasoningConfig
from assistant.reasoning.handling import HeldParts
from assistant.reasoning.memory import Memory
from assistant.reasoning.states import ClaimScores, ClaimState, Verdict, VerdictReason
from protocols import Evidence

__all__ = ["VerdictHoldBack"]


class VerdictHoldBack:
    """Applies the rules of the module docstring to one claim's verdict, frame by frame."""

    def __init__(self, config: ReasoningConfig, memory: Memory, handling: HeldParts) -> None:
        self.config = config
        self.memory = memory
        self.handling = handling
        self._regressing: dict[str, int] = {}  # claim -> frames in a row contradicting verified work

    def apply(self, decided: Verdict, scores: ClaimScores, evidence: Evidence, t: float) -> Verdict:
        cid = decided.claim
        unobserved = not any(e > 0.0 for e in scores.role_scores.values())  # this frame's e_tq
        if unobserved and not self.config.decide_unobserved and decided.admissible:
            self._regressing.pop(cid, None)
            return _insufficient(decided)
        if decided.state != ClaimState.CONTRADICTED or decided.reason != VerdictReason.CONTRADICTED:
            self._regressing.pop(cid, None)
            return decided
        if self.memory.state(cid) == ClaimState.SUPPORTED:
            n = self._regressing[cid] = self._regressing.get(cid, 0) + 1
            if n < self.config.regression_frames:
                return _insufficient(decided)
        else:
            self._regressing.pop(cid, None)
        seen = evidence.claims.get(cid)
        if seen is None:
            return decided
        if (
            self.config.hold_verified_in_slot
            and seen.slot_occupied is False
            and self.memory.state(cid) == ClaimState.SUPPORTED
            and cid in self.handling.faint_on_target()
        ):
            return _insufficient(decided)
        if self.config.hold_while_in_hand and not seen.slot_occupied and self.handling.holds_part_of(cid, t):
            return _insufficient(decided)
        return decided


def _insufficient(verdict: Verdict) -> Verdict:
    return replace(verdict, state=ClaimState.INSUFFICIENT, reason=VerdictReason.WEAK)
