"""When an insufficient claim becomes a claim deficit, and what the deficit says.

A deficit asks the robot for evidence, so it goes out only when the robot can help (DESIGN.md §6,
Responder): the claim is **insufficient**, it is insufficient **because roles are missing** (some
missing-role weight M_t(c,q) = clip(1 - e_tq/0.65) is above ``DeficitRules.min_missing_weight``,
Eq. counterfactual_margin's role terms) and its **prerequisites are verified** (every claim of the
preconditions of its step is supported). A next-step claim whose prerequisite is unverified, or a
claim that lacks no evidence (all weights 0, e.g. withheld by the margin with every role seen), is
not published: the robot would be sent to look for nothing. :func:`eligibility` says which rule
holds or fails; :class:`DeficitTracker` applies it when the caller passes ``missing_roles`` and
``prerequisites_verified`` to :meth:`DeficitTracker.observe`.

Timing: a deficit is raised when an eligible claim has stayed insufficient for
``insufficient_after_s`` (the operator kept working and nothing revealed the missing evidence), and
again only after ``republish_after_s`` if it still is, so a robot is not flooded while it works on the
first one. An operator's request for a check goes out at once whatever the rules say, with reason
``operator_request`` (the operator may know something the verifier does not).

The deficit names the missing roles with their weights (only those above the threshold) and the
counterfactual family whose role weights chi(f, q) best cover them: argmax_f sum_q M(c,q) chi(f,q)
over the families of the claim's KB counterfactuals (the compatibility the robot uses in
Eq. view_score's H_t); when none of those covers a missing role, over all of the KB's
counterfactual_families. Ties keep KB order.

The evidence summary also carries the claim's region in the frame (:func:`claim_region`), so a robot
with a depth camera can predict which of its views have a clear line of sight to it.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from enum import StrEnum

from pydantic import BaseModel, ConfigDict, Field

from assistant.config import DeficitConfig
from assistant.perception.roles import claim_slot
from kb import TaskKB
from protocols import CameraGeometry, ClaimDeficit, ClaimVerdict, Evidence, EvidenceSummary, TraceRef

__all__ = [
    "DeficitRules",
    "DeficitTracker",
    "Eligibility",
    "build_deficit",
    "claim_region",
    "dominant_family",
    "eligibility",
    "missing_roles",
    "prerequisites_verified",
]


class DeficitRules(BaseModel):
    """Which insufficient claims the robot can help with."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    # a role is missing when its weight M_t(c,q) is above this (0: any positive weight)
    min_missing_weight: float = Field(default=0.0, ge=0.0, lt=1.0)


class Eligibility(StrEnum):
    """Why a claim may or may not be published as a deficit."""

    ELIGIBLE = "eligible"
    NOT_INSUFFICIENT = "not_insufficient"
    NO_MISSING_ROLES = "no_missing_roles"
    PREREQUISITES_UNVERIFIED = "prerequisites_unverified"


def missing_roles(weights: Mapping[str, float], rules: DeficitRules | None = None) -> dict[str, float]:
    """The roles that are actually missing, with their weights M_t(c,q)."""
    floor = (rules or DeficitRules()).min_missing_weight
    return {role: float(w) for role, w in weights.items() if w > floor}


def prerequisites_verified(kb: TaskKB, claim: str, states: Mapping[str, str]) -> bool:
    """True when every claim of the preconditions of the claim's step is supported."""
    step = kb.step_of_claim(claim)
    if step is None:
        return True
    return all(
        str(states.get(c, "insufficient")) == "supported"
        for pre in step.preconditions
        for c in kb.step(pre).claims
    )


def eligibility(
    state: str, weights: Mapping[str, float], prerequisites_ok: bool, rules: DeficitRules | None = None
) -> Eligibility:
    """The publication rule of the module docstring, first failing condition first."""
    if str(state) != "insufficient":
        return Eligibility.NOT_INSUFFICIENT
    if not prerequisites_ok:
        return Eligibility.PREREQUISITES_UNVERIFIED
    if not missing_roles(weights, rules):
        return Eligibility.NO_MISSING_ROLES
    return Eligibility.ELIGIBLE


@dataclass
class _ClaimTimer:
    insufficient_since: float | None = None
    last_published: float | None = None


class DeficitTracker:
    """Per-session timers: one per claim, driven by the verifier's states."""

    def __init__(self, config: DeficitConfig, rules: DeficitRules | None = None) -> None:
        self.config = config
        self.rules = rules or DeficitRules()
        self._timers: dict[str, _ClaimTimer] = {}
        self.last_eligibility: dict[str, Eligibility] = {}

    def observe(
        self,
        claim: str,
        state: str,
        now_s: float,
        *,
        missing_roles: Mapping[str, float] | None = None,
        prerequisites_verified: bool | None = None,
    ) -> bool:
        """Record the claim's state; True when a deficit is due now.

        With ``missing_roles`` (the verdict's M_t(c,q)) and ``prerequisites_verified`` the
        publication rules apply: a claim the robot cannot help with is never due, and its timer
        restarts. Without them only the timing applies (callers that predate the rules).
        """
        timer = self._timers.setdefault(claim, _ClaimTimer())
        if missing_roles is not None or prerequisites_verified is not None:
            verdict = eligibility(state, missing_roles or {}, prerequisites_verified is not False, self.rules)
            self.last_eligibility[claim] = verdict
            if verdict != Eligibility.ELIGIBLE:
                timer.insufficient_since = None
                timer.last_published = None
                return False
        if state != "insufficient":
            timer.insufficient_since = None
            timer.last_published = None
            return False
        if timer.insufficient_since is None:
            timer.insufficient_since = now_s
        if now_s - timer.insufficient_since < self.config.insufficient_after_s:
            return False
        if timer.last_published is not None and now_s - timer.last_published < self.config.republish_after_s:
            return False
        timer.last_published = now_s
        return True

    def requested(self, claim: str, now_s: float) -> None:
        """The operator asked for a check: mark it published now (the caller publishes)."""
        self._timers.setdefault(claim, _ClaimTimer()).last_published = now_s


def dominant_family(kb: TaskKB, claim_id: str, missing: Mapping[str, float]) -> str | None:
    """argmax_f sum_q M(c,q) chi(f,q): the claim's own families first, then all of the KB's."""

    def best_of(families: list[str]) -> str | None:
        best, best_score = None, 0.0
        for family in dict.fromkeys(families):
            chi = kb.counterfactual_families.get(family, {})
            score = sum(w * chi.get(role, 0.0) for role, w in missing.items())
            if score > best_score:
                best, best_score = family, score
        return best

    own = best_of([cf.family for cf in kb.claim(claim_id).counterfactuals])
    return own if own is not None else best_of(list(kb.counterfactual_families))


def claim_region(kb: TaskKB, claim_id: str, evidence: Evidence) -> tuple[float, float, float, float] | None:
    """The claim's box in the frame: the detection in its part's slot (near the target; a look-alike
    on the table is not the slot), else its target's best detection; None when neither is seen."""
    slot, target = claim_slot(kb, claim_id, list(evidence.detections))
    best = slot or target
    return None if best is None else best.box


def build_deficit(
    kb: TaskKB,
    *,
    session: str,
    verdict: ClaimVerdict,
    evidence: Evidence | None,
    step: str | None,
    reason: str,
    prerequisites_verified: bool,
    created_ns: int,
    trace: TraceRef | None = None,
    rules: DeficitRules | None = None,
) -> ClaimDeficit:
    """The deficit message: the missing roles (weights above the rules' floor), their dominant
    counterfactual family, the role scores e_tq, the camera and an evidence summary."""
    claim = kb.claim(verdict.claim)
    missing = missing_roles(verdict.missing_roles, rules)
    roles = claim.roles()
    scores = {r: evidence.role(claim.id, r).score for r in roles} if evidence is not None else {}
    camera: CameraGeometry | None = None
    summary = EvidenceSummary()
    if evidence is not None:
        camera = evidence.geometry if evidence.geometry.source != "none" else None
        labels: dict[str, float] = {}
        for det in evidence.detections:
            labels[det.label] = max(labels.get(det.label, 0.0), det.confidence)
        weak = sorted(scores.items(), key=lambda kv: kv[1])[:2]
        summary = EvidenceSummary(
            t_ns=evidence.t_ns,
            frame_index=evidence.frame_index,
            labels=labels,
            roles=scores,
            occlusion=evidence.occlusion,
            geometry_source=evidence.geometry.source,
            text="weakest cues: " + ", ".join(f"{r} {s:.2f}" for r, s in weak) if weak else "",
            region=claim_region(kb, claim.id, evidence),
        )
    return ClaimDeficit(
        task=kb.task,
        session=session,
        step=step,
        claim=claim.id,
        reason=reason,  # type: ignore[arg-type]
        missing_roles=missing,
        role_scores=scores,
        counterfactual_family=dominant_family(kb, claim.id, missing),
        camera=camera,
        prerequisites_verified=prerequisites_verified,
        evidence=summary,
        trace=trace,
        created_ns=created_ns,
    )
