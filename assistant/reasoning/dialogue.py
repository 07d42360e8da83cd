"""What the operator has heard, and which claim a bare "yes" or "no, that is wrong" is about.

Spoken labels are the supervision the robot side learns from, so a bare answer must land on the
claim the operator meant: the confirmation request just heard, the response it retorts, or the part
just put in place. The engine keeps one :class:`DialogueMemory` per session; it reads the engine's
claim memory and slot arrivals and never changes them. The windows (``answer_window_s``,
``reply_window_s``, ``reaction_s``, ``acted_window_s``) are :class:`ReasoningConfig` fields.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

from assistant.reasoning.arrivals import SlotArrivals
from assistant.reasoning.config import ReasoningConfig
from assistant.reasoning.memory import Memory
from assistant.reasoning.responder import Response
from assistant.reasoning.states import ClaimState
from kb import TaskKB

__all__ = ["DialogueMemory"]


@dataclass(frozen=True, slots=True)
class _Said:
    """One response on the session clock: when it was made, its claim, whether it asked to confirm."""

    t: float
    claim: str | None
    request: bool


class DialogueMemory:
    """The session's recent responses, read against when the operator began to speak."""

    def __init__(
        self, kb: TaskKB, config: ReasoningConfig, memory: Memory, arrivals: SlotArrivals, keep: int = 16
    ) -> None:
        self.kb = kb
        self.config = config
        self.memory = memory
        self.arrivals = arrivals
        self._said_log: deque[_Said] = deque(maxlen=keep)

    def said(self, t: float, response: Response) -> None:
        """Record a response made at ``t`` (session clock)."""
        self._said_log.append(_Said(t, response.claim, response.kind == "confirm_request"))

    def _heard(self, now: float, started: float | None) -> tuple[float, list[_Said]]:
        """The responses the operator could have heard before speaking, and the reference time.

        A response made after the operator began speaking - or less than ``reaction_s`` before, too
        soon to have been heard and answered - cannot be what the utterance answers ("no, that is
        wrong" begun before "step 1 is done" was said is not about step 1). Without a start time
        (typed text, an old caller) the reference is ``now`` and every response counts.
        """
        ref = now if started is None else started
        lag = 0.0 if started is None else self.config.reaction_s
        return ref, [s for s in self._said_log if s.t + lag <= ref]

    def open_question(self, now: float, started: float | None = None) -> str | None:
        """The claim of the confirmation request the operator may be answering: heard before the
        operator began, at most ``answer_window_s`` earlier, still insufficient, and not superseded
        by a later heard response about another claim ("check this: the large gear..." after "is
        the small gear in?" makes "no, that is wrong" about the large gear), nor by another claim's
        part put in place since (the operator answers with what they did)."""
        ref, heard = self._heard(now, started)
        for i in range(len(heard) - 1, -1, -1):
            said = heard[i]
            if not said.request:
                continue
            if ref - said.t > self.config.answer_window_s:
                return None
            asked = said.claim
            if asked is None or self.memory.state(asked) != ClaimState.INSUFFICIENT:
                return None
            if any(later.claim is not None and later.claim != asked for later in heard[i + 1 :]):
                return None
            acted = self.acted_claim(now, started, since=said.t)
            if acted is not None and acted != asked:
                return None  # the operator put another part in place after the question
            return asked
        return None

    def last_heard_claim(self, now: float, started: float | None = None) -> str | None:
        """The claim of the last response heard at most ``reply_window_s`` before the operator began
        (a bare "no, that is wrong" retorts what was just said, not something said long before),
        unless the operator has put another claim's part in place since."""
        ref, heard = self._heard(now, started)
        for said in reversed(heard):
            if said.claim is not None:
                if ref - said.t > self.config.reply_window_s:
                    return None
                acted = self.acted_claim(now, started, since=said.t)
                return (
                    said.claim if acted is None or acted == said.claim else None
                )  # a part put in place since
        return None

    def acted_claim(self, now: float, started: float | None = None, since: float | None = None) -> str | None:
        """The claim whose part arrived in its slot last, at most ``acted_window_s`` before the
        operator began (``arrivals``): what a bare yes or no is about when nothing was asked.

        Only claims of the first open step and the step after it count: operators work in order,
        at most a step ahead of what is verified, and a part misread as a later step's part near
        the target must not capture the answer."""
        order = self.kb.step_order()
        first = self.memory.first_open_step()
        if first is None:
            return None
        i = order.index(first)
        among = {c for sid in order[i : i + 2] for c in self.kb.step(sid).claims}
        ref = now if started is None else started
        window = self.config.acted_window_s if since is None else min(self.config.acted_window_s, ref - since)
        return self.arrivals.latest(ref, window, among)

    def resolve_claim(
        self,
        part: str | None,
        *,
        now: float,
        pending: tuple[str, ...],
        current: str | None,
        correcting: bool = False,
        started: float | None = None,
    ) -> str | None:
        """The step claim a confirmation or correction is about: the part named, else the dialogue.

        Without a part: the claim the assistant asked about (``open_question``), then (for a
        correction) the claim of the response just heard ("no, that is wrong", ``last_heard_claim``),
        then the claim whose part the operator has just put in place (``acted_claim``: operators
        speak of what they just did, whichever step the proposal shows), then the only ``pending``
        claim of the ``current`` step, then - when the current step has nothing
        pending (the operator has moved on before the proposal did) - the only claim not yet
        supported of the first open step in KB order, then the current step's only claim.
        """
        if part is not None:
            cands = [c for c in self.kb.step_claims() if self.kb.claim(c).entities.get("part") == part]
            if len(cands) > 1:
                cands = [c for c in cands if c in pending] or cands[:1]
            return cands[0] if cands else None
        asked = self.open_question(now, started)
        if asked is not None:
            return asked
        last = self.last_heard_claim(now, started) if correcting else None
        if last is not None and self.memory.tracks(last):
            return last
        acted = self.acted_claim(now, started)
        if acted is not None:
            return acted
        in_step = [c for c in pending if current is None or c in self.kb.step(current).claims]
        if len(in_step) == 1:
            return in_step[0]
        if (
            not in_step
            and current is not None
            and not any(c in pending for c in self.kb.step(current).claims)
        ):
            open_step = self.memory.first_open_step()  # the work at hand: its claims not yet supported
            if open_step is not None and open_step != current:
                todo = [
                    c for c in self.kb.step(open_step).claims if self.memory.state(c) != ClaimState.SUPPORTED
                ]
                if len(todo) == 1:
                    return todo[0]
        if current is not None and len(self.kb.step(current).claims) == 1:
            return self.kb.step(current).claims[0]
        return None
