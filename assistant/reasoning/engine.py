"""The reasoning engine of one session: proposal -> verifier -> memory -> responder.

The live service and the annotation replay drive this same object; it does no I/O.

* ``on_evidence(z_t)`` proposes steps, verifies the active claims (optionally smoothing g+ / g- with
  the live preset's EMA, restarted for a claim that left the active set), updates memory and returns the changes with any proactive responses:
  guidance when a step completes, a warning on a contradiction, and a confirmation request when a
  claim of the current step has stayed insufficient for ``confirm_dwell_s`` (once per episode).
* ``on_intent(intent, t)`` answers a parsed utterance; confirmations and corrections become validity
  labels in memory (label confidence rho = the intent's confidence), on the claim the dialogue
  points at when none is named (``assistant.reasoning.dialogue``).
* ``on_feedback(claim, value, t)`` is a button press (rho = ``explicit_label_confidence``).
* ``on_inspection_result(claim, state, rho, t)`` is a robot's re-verification: it goes through
  memory exactly as an operator label does (the step may move on, the proposal is recomputed), is
  recorded with source ``robot`` (so it never counts as an operator validity label), and is answered
  like a change the verifier made (``Responder.on_change``), or not at all when nothing changed.
* ``on_annotation(t, claim, state)`` replays an annotated claim state as simulated operator feedback:
  supported / contradicted enter memory as labels (source ``annotation``); insufficient marks the
  claim unresolved without erasing a resolved state. Choice: an annotated state is already settled
  (the annotator saw the interval), so an annotated insufficient claim of the current step asks for
  confirmation at once, without the live dwell.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from types import MappingProxyType
from typing import Literal

from assistant.reasoning.arrivals import SlotArrivals, claim_slots
from assistant.reasoning.config import ReasoningConfig
from assistant.reasoning.dialogue import DialogueMemory
from assistant.reasoning.gate import ContextGate
from assistant.reasoning.handling import HeldParts
from assistant.reasoning.holdback import VerdictHoldBack
from assistant.reasoning.memory import ClaimChange, Memory
from assistant.reasoning.proposal import Proposal, StepProposer, expand_steps
from assistant.reasoning.responder import IntentLike, Phraser, Responder, Response, SessionView
from assistant.reasoning.states import ClaimScores, ClaimState, EvidenceSnapshot, Verdict, VerdictReason
from assistant.reasoning.temporal import ScoreSmoother, StateDebouncer, StepHysteresis, SwitchHysteresis
from assistant.reasoning.verifier import Verifier
from assistant.reasoning.warning_log import WarningLog
from kb import TaskKB
from protocols import Evidence

__all__ = ["EngineSnapshot", "FrameUpdate", "ReasoningEngine", "UnknownClaimError"]

_HELD_REASON = {
    ClaimState.SUPPORTED: VerdictReason.SUPPORTED,
    ClaimState.CONTRADICTED: VerdictReason.CONTRADICTED,
    ClaimState.INSUFFICIENT: VerdictReason.WEAK,
}
_LABEL_SOURCES = ("confirmation", "correction", "annotation", "robot")


class UnknownClaimError(KeyError):
    """A claim id that is not a step claim of the session's task."""

    def __init__(self, claim: str, task: str) -> None:
        self.claim = claim
        super().__init__(f"claim {claim!r} is not a step claim of task {task!r}")

    def __str__(self) -> str:
        return str(self.args[0])


@dataclass(frozen=True, slots=True)
class FrameUpdate:
    t: float
    proposal: Proposal
    verdicts: Mapping[str, Verdict]
    changes: tuple[ClaimChange, ...]
    responses: tuple[Response, ...]


@dataclass(frozen=True, slots=True)
class EngineSnapshot:
    t: float
    current_step: str | None
    supported: tuple[str, ...]
    contradicted: tuple[str, ...]
    pending: tuple[str, ...]
    completed_steps: tuple[str, ...]


class ReasoningEngine:
    def __init__(
        self,
        kb: TaskKB,
        config: ReasoningConfig | None = None,
        *,
        gate: ContextGate | None = None,
        phraser: Phraser | None = None,
        t0: float | None = None,
    ) -> None:
        self.kb = kb
        self.config = config or ReasoningConfig()
        self.memory = Memory(kb, release_contradictions=self.config.release_contradictions)
        self.verifier = Verifier(kb, self.config.verifier)
        self.proposer = StepProposer(kb, self.config.proposal, gate, self.config.gate)
        self.responder = Responder(kb, self.config.responder, phraser)
        self.smoother = ScoreSmoother(self.config.verifier.score_ema)
        hyst = self.config.hysteresis
        self.debouncer = StateDebouncer(
            hyst.support_frames, hyst.contradiction_frames, hyst.insufficient_frames
        )
        self.step_hysteresis = StepHysteresis(hyst.step_frames, hyst.step_dwell_s)
        self.hidden = SwitchHysteresis(hyst.hidden_frames, hyst.visible_frames)  # memory_in_view
        self._step_claims: tuple[str, ...] = tuple(c for sid in kb.step_order() for c in kb.step(sid).claims)
        self.verdicts: dict[str, Verdict] = {}
        self.scores: dict[str, ClaimScores] = {}
        self.evidence: Evidence | None = None
        self.last_response: Response | None = None
        self.asked_claim: str | None = None
        self._pending_since: dict[str, float] = {}
        self._asked: set[str] = set()
        self._smoothed: set[str] = set()
        self.arrivals = SlotArrivals(slots=claim_slots(kb))  # which claim's part was just put in place
        self.handling = HeldParts(kb, self.config.handling)  # which part is in the operator's hand
        # what a frame cannot settle, and what the operator has been warned about
        self.holdback = VerdictHoldBack(self.config, self.memory, self.handling)
        self.warnings = WarningLog(self.config, self.arrivals, self.verdicts)
        self.dialogue = DialogueMemory(kb, self.config, self.memory, self.arrivals)  # what was heard
        self.t0: float | None = t0  # session start; None = the first event's time
        self.t = t0 or 0.0
        self.proposal: Proposal = self.proposer.propose(None, self.memory, self.t)  # before any frame

    # -- views -------------------------------------------------------------------------------------
    def _clock(self, t: float) -> None:
        if self.t0 is None:
            self.t0 = t
        self.t = t

    def view(self) -> SessionView:
        return SessionView(
            memory=self.memory,
            proposal=self.proposal,
            verdicts=MappingProxyType(self.verdicts),
            evidence=self.evidence,
            t=self.t,
            t0=self.t0 or 0.0,
            held=self.handling.held(self.t),
            out_of_sight=self.handling.out_of_sight(self.t),
            on_target=self.handling.on_target(),
        )

    def current_step(self) -> str | None:
        return self.view().current_step()

    def active_claims(self) -> tuple[str, ...]:
        return self.proposal.active_claims

    def pending(self) -> tuple[str, ...]:
        """Insufficient active claims."""
        return tuple(c for c in self.active_claims() if self.memory.state(c) == ClaimState.INSUFFICIENT)

    def snapshot(self) -> EngineSnapshot:
        m = self.memory
        return EngineSnapshot(
            t=self.t,
            current_step=self.current_step(),
            supported=tuple(m.supported()),
            contradicted=tuple(m.contradicted()),
            pending=self.pending(),
            completed_steps=tuple(m.completed_steps()),
        )

    def intent_context(self, started: float | None = None) -> dict[str, object]:
        """What the intent parser needs to resolve "yes, it is" against the dialogue.

        ``started``: when the operator began speaking (session clock); the dialogue is what had been
        said by then (``DialogueMemory``)."""
        return {
            "pending": self.pending(),
            "asked_claim": self.dialogue.open_question(self.t, started),
            "last_claim": self.dialogue.last_heard_claim(self.t, started),
            "current_step": self.current_step(),
            "acted_claim": self.dialogue.acted_claim(self.t, started),
        }

    # -- evidence ----------------------------------------------------------------------------------
    def on_evidence(self, evidence: Evidence) -> FrameUpdate:
        t = evidence.t_ns / 1e9
        self._clock(t)
        self.evidence = evidence
        self.arrivals.update(evidence.claims, t)
        self.handling.update(evidence, t)
        verifier = self.verifier
        proposal: Proposal | None = None
        if self.config.verify_all_claims:
            checked = self._step_claims
        else:
            proposal = self._steady(self.proposer.propose(evidence, self.memory, t), t)
            checked = proposal.active_claims
        scores: dict[str, ClaimScores] = {}
        to_score = verifier.claims_to_score(checked)
        for cid in self._smoothed - set(to_score):  # a claim back in view later starts a fresh filter
            self.smoother.reset(cid)
        self._smoothed = set(to_score)
        for cid in to_score:
            raw = verifier.score(cid, evidence)
            g_plus, g_minus = self.smoother.update(cid, raw.g_plus, raw.g_minus)
            scores[cid] = (
                raw if (g_plus, g_minus) == (raw.g_plus, raw.g_minus) else _with_scores(raw, g_plus, g_minus)
            )
        support = {cid: s.g_plus for cid, s in scores.items()}
        verdicts: dict[str, Verdict] = {}
        changed: list[ClaimChange] = []
        for cid in checked:  # KB order: a prerequisite settled on this frame counts for the next claim
            decided = verifier.decide(scores[cid], support, self.memory.states)
            decided = self.holdback.apply(decided, scores[cid], evidence, t)
            verdict = self._debounced(decided)
            verdicts[cid] = verdict
            change = self.memory.apply_verdict(verdict, t, EvidenceSnapshot.of(t, scores[cid], evidence))
            if change is not None:
                changed.append(change)
        self.scores.update(scores)
        self.verdicts.update(verdicts)
        if self.config.shown == "memory_in_view":
            floor = self.config.hidden_role_score
            for cid, sc in scores.items():
                self.hidden.update(cid, all(e < floor for e in sc.role_scores.values()))
        if proposal is None:  # proposed after verification, on the memory this frame produced
            proposal = self._steady(self.proposer.propose(evidence, self.memory, t), t)
        self.proposal = proposal
        active = set(proposal.active_claims)
        changes: list[ClaimChange] = []
        responses: list[Response] = []
        for change in changed:
            changes.append(change)
            if change.after == ClaimState.SUPPORTED and change.step is not None:
                self.proposer.remember(change.step, evidence)
            # a claim outside the work at hand is news only when it regresses from supported
            if change.claim not in active and change.before != ClaimState.SUPPORTED:
                continue
            if change.after == ClaimState.SUPPORTED:
                self.warnings.clear(change.claim)
            elif change.after == ClaimState.CONTRADICTED and self.warnings.repeats(change.claim, evidence):
                continue  # warned once already: a contradiction seen again is not news until resolved
            elif change.after == ClaimState.CONTRADICTED and self._not_placed_yet(change):
                continue  # the part is not in its slot yet: the step is not done, not done wrong
            response = self.responder.on_change(change.claim, change.before, change.after, self.view())
            if response is not None:
                if change.after == ClaimState.CONTRADICTED and self.config.warn_once:
                    self.warnings.note(change.claim, t)
                if response.kind == "warning" and self.warnings.said_already(change.claim, responses, t):
                    continue
                responses.append(response)
        request = self._dwell_requests(t)
        if request is not None:
            responses.append(request)
        if responses:
            self._said(responses[-1])
        return FrameUpdate(t, proposal, MappingProxyType(verdicts), tuple(changes), tuple(responses))

    def _not_placed_yet(self, change: ClaimChange) -> bool:
        """``quiet_until_placed``: a claim turning contradicted that is a step not done yet rather
        than one done wrong (``SessionView.not_placed_yet``)."""
        return self.config.quiet_until_placed and self.view().not_placed_yet(change.claim)

    def _debounced(self, verdict: Verdict) -> Verdict:
        """The verdict with the state the claim-state hysteresis lets through (``StateDebouncer``).

        A procedural block (contradicted prerequisite) passes to memory as it is, but is shown as
        insufficient: the claim itself was not seen to be wrong."""
        if verdict.reason == VerdictReason.BLOCKED and not self.config.show_blocked_as_contradicted:
            self.debouncer.update(verdict.claim, ClaimState.INSUFFICIENT)
            return verdict
        withheld = verdict.reason == VerdictReason.PREREQUISITE_UNVERIFIED
        state = self.debouncer.update(verdict.claim, verdict.state, visual_support=withheld)
        if state == verdict.state:
            return verdict
        return replace(verdict, state=state, reason=_HELD_REASON[state])

    def _steady(self, proposal: Proposal, t: float) -> Proposal:
        """The proposal with the current step the proposal hysteresis lets through (``settled`` False
        while no step has been shown yet: it is not published)."""
        step = self.step_hysteresis.update(proposal.steps[0], t)
        if not self.step_hysteresis.settled:
            proposal = replace(proposal, settled=False)
        if step == proposal.steps[0]:
            return proposal
        steps = (step, *(s for s in proposal.steps if s != step))[: len(proposal.steps)]
        active, cfs = expand_steps(self.kb, steps)
        return replace(proposal, steps=steps, active_claims=active, counterfactual_claims=cfs)

    def shown_state(self, claim_id: str) -> ClaimState:
        """The claim state the operator is shown (``ReasoningConfig.shown``): an operator label until
        the verifier has agreed with it - a confirmation, with ``confirmed_shown`` "seen", only once
        the debounced verdict supports it too (insufficient until then); then with ``visual`` the current (filtered, debounced)
        verdict, with ``memory`` the memory state, with ``memory_in_view`` the memory state while
        any role cue of the claim is in view and insufficient while all are hidden (work once done
        stays done in memory, but is not shown as seen when it cannot be seen)."""
        cfg = self.config
        if (
            cfg.verify_all_claims
            and cfg.confirmed_shown == "seen"
            and self.memory.label_held(claim_id)
            and self.memory.state(claim_id) == ClaimState.SUPPORTED
            and self.memory.record(claim_id).source == "confirmation"
            and claim_id in self.verdicts
        ):  # confirmed, not seen yet: done in memory, shown as the frame shows it (a robot saw its own)
            seen = self.debouncer.shown(claim_id) == ClaimState.SUPPORTED
            return ClaimState.SUPPORTED if seen else ClaimState.INSUFFICIENT
        if not cfg.verify_all_claims or cfg.shown == "memory" or self.memory.label_held(claim_id):
            return self.memory.state(claim_id)
        if self.memory.record(claim_id).source in _LABEL_SOURCES and claim_id not in self.verdicts:
            return self.memory.state(claim_id)
        if cfg.shown == "memory_in_view":
            scores = self.scores.get(claim_id)
            state = self.memory.state(claim_id)
            hidden = scores is None or self.hidden.value(claim_id)  # every cue hidden, held (hysteresis)
            return ClaimState.INSUFFICIENT if hidden and state == ClaimState.SUPPORTED else state
        return self.debouncer.shown(claim_id)

    def _dwell_requests(self, t: float, settled_claim: str | None = None) -> Response | None:
        current = self.current_step()
        pending = set(self.pending())
        for cid in list(self._pending_since):
            if cid not in pending:
                self._pending_since.pop(cid)
                self._asked.discard(cid)
        if current is None:
            return None
        for cid in self.kb.step(current).claims:
            if cid not in pending:
                continue
            since = self._pending_since.setdefault(cid, t)
            if cid in self._asked:
                continue
            if cid == settled_claim or t - since >= self.config.confirm_dwell_s:
                self._asked.add(cid)
                self.asked_claim = cid
                return self.responder.confirm_request(cid, self.view())
        return None

    def resolve_claim(
        self, part: str | None, *, correcting: bool = False, started: float | None = None
    ) -> str | None:
        """The step claim a confirmation or correction is about (``DialogueMemory.resolve_claim``)."""
        return self.dialogue.resolve_claim(
            part, now=self.t, pending=self.pending(), current=self.current_step(), correcting=correcting,
            started=started,
        )  # fmt: skip

    def on_intent(self, intent: IntentLike, t: float, started: float | None = None) -> Response:
        """Answer an utterance that ended at ``t`` and began at ``started`` (session clock)."""
        self._clock(t)
        name = intent.name
        if name == "repeat":
            if self.last_response is None:
                return Response("I have not said anything yet.", "answer", intent="repeat")
            return self.last_response
        if getattr(intent, "clarify", False):
            question = getattr(intent, "question", None) or "Sorry, which part do you mean?"
            response = self.responder.clarify(question, tuple(getattr(intent, "options", ()) or ()), name)
        elif name == "request_check":
            claim = intent.slots.claim or self.resolve_claim(intent.slots.part, started=started)
            response = self.responder.check_request(claim, self.view())
        elif name in ("confirm", "correct"):
            claim = intent.slots.claim or self.resolve_claim(
                intent.slots.part, correcting=name == "correct", started=started
            )
            response = self._label(
                claim, name == "confirm", max(0.05, min(1.0, intent.confidence)), t, name, intent
            )
        else:
            response = self.responder.respond(intent, self.view())
        self._said(response)
        return response

    def on_feedback(self, claim: str | None, value: Literal["confirm", "correct"], t: float) -> Response:
        self._clock(t)
        claim = claim or self.resolve_claim(None, correcting=value == "correct")
        response = self._label(
            claim, value == "confirm", self.config.explicit_label_confidence, t, value, None
        )
        self._said(response)
        return response

    def on_inspection_result(
        self, claim: str, state: ClaimState | str, rho: float, t: float, direction: str | None = None
    ) -> Response | None:
        """A robot re-verified ``claim`` as supported or contradicted (rho: the result's confidence).

        ``direction`` is where the robot looked from, in words (``Wording.view_direction``).
        """
        self._clock(t)
        state = ClaimState(state)
        if not self.memory.tracks(claim):
            raise UnknownClaimError(claim, self.kb.task)
        before = self.memory.state(claim)
        self._label(claim, state == ClaimState.SUPPORTED, rho, t, "inspection_result", None, source="robot")
        after = self.memory.state(claim)
        if after == before:
            return None
        response = self.responder.robot_checked(claim, before, after, direction, self.view())
        if response is not None:
            self._said(response)
        return response

    def _said(self, response: Response) -> None:
        self.last_response = response
        self.dialogue.said(self.t, response)

    def _label(
        self,
        claim: str | None,
        confirm: bool,
        rho: float,
        t: float,
        name: str,
        intent: IntentLike | None,
        source: str = "",
    ) -> Response:
        part = intent.slots.part if intent is not None else None
        if claim is None and part is not None:
            return self.responder.clarify(
                f"The {self.kb.part(part).name} is not part of this build. Which part do you mean?", (), name
            )
        finished = self.memory.first_open_step() is None
        if claim is None and confirm and finished:
            return self.responder.all_done(self.view(), name, thanks=True)  # nothing left to confirm
        if claim is None:
            among = self.pending() or (self.kb.step_claims() if finished else ())
            options = tuple(p for c in among if (p := self.kb.claim(c).entities.get("part")) is not None)
            return self.responder.clarify("Which part do you mean?", options, name)
        if not self.memory.tracks(claim):
            return self.responder.clarify(
                "That is not a step of this build. Which part do you mean?", (), name
            )
        state = ClaimState.SUPPORTED if confirm else ClaimState.CONTRADICTED
        self.warnings.clear(claim)
        snapshot = EvidenceSnapshot.of(t, self.scores.get(claim), self.evidence)
        change = self.memory.apply_label(claim, state, rho, t, snapshot, source=source)
        if change is not None:
            if confirm and change.step is not None:
                self.proposer.remember(change.step, self.evidence)
            self.proposal = self.proposer.propose(self.evidence, self.memory, t)  # the step may have moved on
            self.step_hysteresis.force(self.proposal.steps[0])  # a label moves the step at once
        if claim == self.asked_claim:
            self.asked_claim = None
        return self.responder.acknowledge(claim, state, self.view(), name)

    # -- annotation replay -------------------------------------------------------------------------
    def on_annotation(self, t: float, claim: str, state: ClaimState | str) -> FrameUpdate:
        self._clock(t)
        state = ClaimState(state)
        if not self.memory.tracks(claim):
            raise UnknownClaimError(claim, self.kb.task)
        snapshot = EvidenceSnapshot(t=t)
        changes: list[ClaimChange] = []
        responses: list[Response] = []
        if state == ClaimState.INSUFFICIENT:
            self.memory.mark_insufficient(claim, t, snapshot)
        else:
            change = self.memory.apply_label(
                claim, state, self.config.explicit_label_confidence, t, snapshot, source="annotation"
            )
            if change is not None:
                changes.append(change)
        self.proposal = self.proposer.propose(None, self.memory, t)
        self.step_hysteresis.force(self.proposal.steps[0])
        active = set(self.proposal.active_claims)
        for change in changes:
            # a later step's claim that does not hold yet is not news; a regression or the work at hand is
            if (
                change.after == ClaimState.CONTRADICTED
                and change.claim not in active
                and change.before != ClaimState.SUPPORTED
            ):
                continue
            response = self.responder.on_change(change.claim, change.before, change.after, self.view())
            if response is not None:
                responses.append(response)
        if state == ClaimState.INSUFFICIENT:
            self._asked.discard(claim)
            self._pending_since.pop(claim, None)
        request = self._dwell_requests(t, claim if state == ClaimState.INSUFFICIENT else None)
        if request is not None:
            responses.append(request)
        if responses:
            self._said(responses[-1])
        return FrameUpdate(t, self.proposal, MappingProxyType({}), tuple(changes), tuple(responses))


def _with_scores(raw: ClaimScores, g_plus: float, g_minus: float) -> ClaimScores:
    return ClaimScores(
        claim=raw.claim,
        g_plus=g_plus,
        g_minus=g_minus,
        clause_support=raw.clause_support,
        clause_contradiction=raw.clause_contradiction,
        role_scores=raw.role_scores,
        role_supports=raw.role_supports,
        missing_roles=raw.missing_roles,
    )
