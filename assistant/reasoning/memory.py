"""Interaction memory h_t: claim states, completion history, validity labels and resolution records.

Memory tracks every claim that belongs to a step; each is in exactly one state at any time
(initially insufficient). It is updated from two sources:

* **Verifier verdicts** (``apply_verdict``). Memory is sticky: an insufficient verdict never erases a
  supported claim (looking away does not undo work). The exception is a *procedural* contradiction
  (admissibility block): once the gate opens again it falls back to insufficient, because the claim
  itself was never seen to be wrong. With ``release_contradictions`` (the live preset) a *visual*
  contradiction falls back to insufficient too: "it is not in" describes what the camera sees, and a
  part that is hidden afterwards (a hand over it, the next part on top) may have been fixed meanwhile,
  so an occluded claim is shown insufficient, never contradicted.
* **Operator labels** (``apply_label``): a confirmation sets supported, a correction contradicted,
  each with label confidence rho, overriding whatever the verifier said. Choice: a label then holds
  against opposite verdicts until the verifier has *agreed* with it once; after that the claim
  follows the verifier again. So a correction of a visual support is not undone by the very view
  that produced the wrong support, and the operator's next confirmation ("it is in now") resolves it.

Supervision (paper: Evidence-Seeking Supervision): every label is kept as a validity record
e^v = (c, z, h, y, rho); every insufficient -> resolved transition (by label or by the verifier) is
kept as a resolution record with the evidence before (last snapshot while insufficient) and after,
the roles whose score rose the most (revealed roles) and the reason.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

from assistant.reasoning.states import ClaimState, EvidenceSnapshot, Verdict, VerdictReason
from kb import TaskKB

__all__ = [
    "ClaimChange",
    "ClaimRecord",
    "Memory",
    "Resolution",
    "StepCompletion",
    "ValidityLabel",
]

SOURCES = ("initial", "visual", "procedural", "confirmation", "correction", "annotation", "robot")


@dataclass(frozen=True, slots=True)
class ClaimRecord:
    state: ClaimState
    source: str = "initial"  # one of SOURCES
    t: float | None = None
    confidence: float = 0.0  # rho for labels, g+ / g- for verdicts


@dataclass(frozen=True, slots=True)
class ClaimChange:
    """One state transition of one claim (also the completion history's entries)."""

    t: float
    claim: str
    step: str | None
    before: ClaimState
    after: ClaimState
    source: str
    reason: str = ""


@dataclass(frozen=True, slots=True)
class StepCompletion:
    step: str
    t: float
    source: str  # how its last claim got supported


@dataclass(frozen=True, slots=True)
class ValidityLabel:
    """e^v = (c, z, h, y, rho): the operator said the claim holds (+1) or not (-1)."""

    t: float
    claim: str
    label: int
    rho: float
    source: str
    evidence: EvidenceSnapshot | None
    memory: dict[str, str]  # claim -> state before the label (h_t)
    verifier_state: ClaimState | None  # the last visual verdict when the label came

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form, e.g. for a trace record."""
        return {
            "t": self.t,
            "claim": self.claim,
            "label": self.label,
            "rho": self.rho,
            "source": self.source,
            "evidence": self.evidence.to_dict() if self.evidence is not None else None,
            "memory": dict(self.memory),
            "verifier_state": str(self.verifier_state) if self.verifier_state is not None else None,
        }


@dataclass(frozen=True, slots=True)
class Resolution:
    """An insufficient claim got resolved: evidence before and after, and what resolved it."""

    t: float
    claim: str
    resolved_to: ClaimState
    reason: str  # confirmation | correction | visual | annotation | robot
    rho: float
    before: EvidenceSnapshot | None
    after: EvidenceSnapshot | None
    revealed_roles: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form, e.g. for a trace record."""
        return {
            "t": self.t,
            "claim": self.claim,
            "resolved_to": str(self.resolved_to),
            "reason": self.reason,
            "rho": self.rho,
            "before": self.before.to_dict() if self.before is not None else None,
            "after": self.after.to_dict() if self.after is not None else None,
            "revealed_roles": list(self.revealed_roles),
        }


@dataclass(slots=True)
class _Hold:
    state: ClaimState  # the labelled state
    released: bool = False


class Memory:
    """h_t for one session. Mutated only through the ``apply_*`` methods."""

    def __init__(self, kb: TaskKB, *, release_contradictions: bool = False) -> None:
        self.kb = kb
        self.release_contradictions = release_contradictions
        self._records = {cid: ClaimRecord(ClaimState.INSUFFICIENT) for cid in kb.step_claims()}
        self._states = {cid: rec.state for cid, rec in self._records.items()}
        self._step_of = {cid: step.id for step in kb.steps for cid in step.claims}
        self._holds: dict[str, _Hold] = {}
        self._last_visual: dict[str, ClaimState] = {}
        self._before: dict[str, EvidenceSnapshot] = {}
        self.history: list[ClaimChange] = []
        self.completions: list[StepCompletion] = []
        self.validity_labels: list[ValidityLabel] = []
        self.resolutions: list[Resolution] = []

    # -- reading -----------------------------------------------------------------------------------
    @property
    def states(self) -> Mapping[str, ClaimState]:
        """Read-only live view claim -> state (what the verifier's gate reads)."""
        return MappingProxyType(self._states)

    def tracks(self, claim_id: str) -> bool:
        return claim_id in self._records

    def state(self, claim_id: str) -> ClaimState:
        return self._states[claim_id]

    def record(self, claim_id: str) -> ClaimRecord:
        return self._records[claim_id]

    def in_state(self, state: ClaimState) -> list[str]:
        return [cid for cid, s in self._states.items() if s == state]

    def supported(self) -> list[str]:
        return self.in_state(ClaimState.SUPPORTED)

    def contradicted(self) -> list[str]:
        return self.in_state(ClaimState.CONTRADICTED)

    def insufficient(self) -> list[str]:
        return self.in_state(ClaimState.INSUFFICIENT)

    def was_supported(self, claim_id: str) -> bool:
        """Whether the claim has been supported at some time in this session (its history)."""
        return any(c.claim == claim_id and c.after == ClaimState.SUPPORTED for c in self.history)

    def label_held(self, claim_id: str) -> bool:
        hold = self._holds.get(claim_id)
        return hold is not None and not hold.released

    def step_complete(self, step_id: str) -> bool:
        return all(self._states[c] == ClaimState.SUPPORTED for c in self.kb.step(step_id).claims)

    def step_ready(self, step_id: str) -> bool:
        """Every precondition step is complete."""
        return all(self.step_complete(p) for p in self.kb.step(step_id).preconditions)

    def completed_steps(self) -> list[str]:
        return [sid for sid in self.kb.step_order() if self.step_complete(sid)]

    def first_open_step(self) -> str | None:
        """The first step in KB order whose claims are not all supported (procedural memory)."""
        for sid in self.kb.step_order():
            if not self.step_complete(sid):
                return sid
        return None

    def completion_time(self, step_id: str) -> StepCompletion | None:
        for done in reversed(self.completions):
            if done.step == step_id:
                return done
        return None

    # -- writing -----------------------------------------------------------------------------------
    def note_insufficient_evidence(self, claim_id: str, snapshot: EvidenceSnapshot) -> None:
        """Remember the latest evidence seen while the claim is unresolved (the 'before' of a record)."""
        if claim_id in self._records and self._states[claim_id] == ClaimState.INSUFFICIENT:
            self._before[claim_id] = snapshot

    def apply_verdict(
        self, verdict: Verdict, t: float, snapshot: EvidenceSnapshot | None = None
    ) -> ClaimChange | None:
        cid = verdict.claim
        if cid not in self._records:
            return None
        self._last_visual[cid] = verdict.state
        current = self._records[cid]
        hold = self._holds.get(cid)
        if hold is not None and not hold.released:
            if verdict.state == hold.state:
                hold.released = True  # the verifier agrees with the operator: follow it again
            return None
        procedural = verdict.reason == VerdictReason.BLOCKED
        if verdict.state == ClaimState.INSUFFICIENT:
            if snapshot is not None:
                self.note_insufficient_evidence(cid, snapshot)
            if current.state == ClaimState.CONTRADICTED and current.source == "procedural":
                return self._set(cid, ClaimState.INSUFFICIENT, "visual", t, 0.0, str(verdict.reason))
            if (
                self.release_contradictions
                and current.state == ClaimState.CONTRADICTED
                and current.source == "visual"
            ):  # a contradiction is about what is seen now: hidden again, it is not known
                return self._set(cid, ClaimState.INSUFFICIENT, "visual", t, 0.0, str(verdict.reason))
            return None
        source = "procedural" if procedural else "visual"
        conf = verdict.g_plus if verdict.state == ClaimState.SUPPORTED else verdict.g_minus
        if verdict.state == current.state:
            if current.source != source and current.source in ("visual", "procedural"):
                self._records[cid] = ClaimRecord(current.state, source, current.t, conf)
            return None
        if current.state == ClaimState.INSUFFICIENT and not procedural:
            self._resolution(cid, verdict.state, "visual", conf, t, snapshot)
        return self._set(cid, verdict.state, source, t, conf, str(verdict.reason))

    def apply_label(
        self,
        claim_id: str,
        state: ClaimState,
        rho: float,
        t: float,
        snapshot: EvidenceSnapshot | None = None,
        source: str = "",
    ) -> ClaimChange | None:
        """An operator (or annotation) says the claim holds (SUPPORTED) or not (CONTRADICTED)."""
        if claim_id not in self._records:
            raise KeyError(f"claim {claim_id!r} is not a step claim of task {self.kb.task!r}")
        if state == ClaimState.INSUFFICIENT:
            raise ValueError("a validity label is supported or contradicted")
        if not 0.0 < rho <= 1.0:
            raise ValueError(f"label confidence must be in (0, 1], got {rho}")
        source = source or ("confirmation" if state == ClaimState.SUPPORTED else "correction")
        self.validity_labels.append(
            ValidityLabel(
                t=t,
                claim=claim_id,
                label=1 if state == ClaimState.SUPPORTED else -1,
                rho=rho,
                source=source,
                evidence=snapshot,
                memory={c: str(s) for c, s in self._states.items()},
                verifier_state=self._last_visual.get(claim_id),
            )
        )
        self._holds[claim_id] = _Hold(state)
        if self._states[claim_id] == ClaimState.INSUFFICIENT:
            self._resolution(claim_id, state, source, rho, t, snapshot)
        if self._states[claim_id] == state:
            self._records[claim_id] = ClaimRecord(state, source, t, rho)
            return None
        return self._set(claim_id, state, source, t, rho, "operator label")

    def mark_insufficient(self, claim_id: str, t: float, snapshot: EvidenceSnapshot | None = None) -> None:
        """An annotated 'insufficient': like an insufficient verdict (never erases a resolved claim)."""
        if claim_id not in self._records:
            raise KeyError(f"claim {claim_id!r} is not a step claim of task {self.kb.task!r}")
        if snapshot is not None:
            self.note_insufficient_evidence(claim_id, snapshot)

    # -- internals ---------------------------------------------------------------------------------
    def _set(
        self, cid: str, state: ClaimState, source: str, t: float, conf: float, reason: str
    ) -> ClaimChange:
        before = self._states[cid]
        step = self._step_of.get(cid)
        was_complete = step is not None and self.step_complete(step)
        self._records[cid] = ClaimRecord(state, source, t, conf)
        self._states[cid] = state
        if state != ClaimState.INSUFFICIENT:
            self._before.pop(cid, None)
        change = ClaimChange(
            t=t, claim=cid, step=step, before=before, after=state, source=source, reason=reason
        )
        self.history.append(change)
        if step is not None and not was_complete and self.step_complete(step):
            self.completions.append(StepCompletion(step, t, source))
        return change

    def _resolution(
        self, cid: str, state: ClaimState, reason: str, rho: float, t: float, after: EvidenceSnapshot | None
    ) -> None:
        before = self._before.get(cid)
        revealed: tuple[str, ...] = ()
        if before is not None and after is not None:
            gains = {
                role: after.role_scores.get(role, 0.0) - before.role_scores.get(role, 0.0)
                for role in after.role_scores
            }
            revealed = tuple(r for r, g in sorted(gains.items(), key=lambda kv: -kv[1]) if g > 0.0)
        self.resolutions.append(
            Resolution(
                t=t,
                claim=cid,
                resolved_to=state,
                reason=reason,
                rho=rho,
                before=before,
                after=after,
                revealed_roles=revealed,
            )
        )
