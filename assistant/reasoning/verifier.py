"""The claim verifier: the decision procedure of the paper's Claim Verification paragraph.

For an active claim c with support g+, contradiction g- (``scoring.py``) and memory h_t:

1. Admissibility gate a(c, h_t): a *contradicted* prerequisite makes c contradicted, as a procedural
   block (reason ``blocked_by_prerequisite``), whatever the image shows.
2. Visual contradiction: g- >= tau- and g- >= g+ + tau_m.
3. Support: g+ >= tau+, g+ >= g- + tau_m, m_t(c) >= tau_m **and** every prerequisite supported. When
   the visual conditions hold but a prerequisite is not yet verified, support is withheld
   (insufficient, reason ``prerequisite_unverified``).
4. Otherwise insufficient (reasons ``counterfactual_margin``, ``conflicting_evidence``,
   ``weak_evidence``), with the missing-role weights M_t(c,q) saying what to look for. The reason is
   ``counterfactual_margin`` also when g+ fails but a counterfactual *claim* reaches tau+ and beats
   the claim (m_t < tau_m): the evidence shows the look-alike, which is what the operator is told.

Counterfactual margin (Eq. counterfactual_margin): m = g+(c) - max_{c' in C^-(c)} g+(c'). C^-(c) holds
the KB's counterfactual *claims*; counterfactuals that the KB gives only as descriptions (and a claim
without any counterfactual) are represented by the negated claim, whose support is g-(c).

Choices: prerequisites are the claims of every step that precedes the claim's step through
preconditions, transitively (a contradicted claim two steps back blocks as well); a prerequisite
absent from memory counts as unverified. A claim that belongs to no step (e.g. a confusable twin's
claim, used only as a counterfactual) has no prerequisites.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

from assistant.reasoning.config import VerifierConfig
from assistant.reasoning.scoring import ClaimScorer
from assistant.reasoning.states import ClaimScores, ClaimState, Verdict, VerdictReason
from kb import TaskKB
from protocols import Evidence

__all__ = ["Verifier", "prerequisite_claims", "verify_claim"]


def prerequisite_claims(kb: TaskKB, claim_id: str) -> tuple[str, ...]:
    """Claims of all steps reachable backwards through preconditions from the claim's step."""
    step = kb.step_of_claim(claim_id)
    if step is None:
        return ()
    seen_steps: list[str] = []
    stack = list(step.preconditions)
    while stack:
        sid = stack.pop()
        if sid in seen_steps or sid == step.id:
            continue
        seen_steps.append(sid)
        stack.extend(kb.step(sid).preconditions)
    out: list[str] = []
    for sid in kb.step_order():
        if sid in seen_steps:
            out.extend(c for c in kb.step(sid).claims if c not in out and c != claim_id)
    return tuple(out)


class Verifier:
    """Stateless per frame: all history comes in through ``states`` (the memory's claim states)."""

    def __init__(self, kb: TaskKB, config: VerifierConfig | None = None) -> None:
        self.kb = kb
        self.config = config or VerifierConfig()
        self.scorer = ClaimScorer(
            kb,
            epsilon=self.config.epsilon,
            role_threshold=self.config.role_threshold,
            counterfactual_clauses_refute=self.config.counterfactual_clauses_refute,
        )
        self._prereq = {c.id: prerequisite_claims(kb, c.id) for c in kb.claims}
        self._cf_claims: dict[str, tuple[str, ...]] = {}
        self._negation: dict[str, bool] = {}
        for claim in kb.claims:
            cfs = tuple(dict.fromkeys(cf.claim for cf in claim.counterfactuals if cf.claim))
            self._cf_claims[claim.id] = cfs
            self._negation[claim.id] = not claim.counterfactuals or any(
                cf.claim is None for cf in claim.counterfactuals
            )

    # -- KB structure ------------------------------------------------------------------------------
    def prerequisites(self, claim_id: str) -> tuple[str, ...]:
        return self._prereq[claim_id]

    def counterfactual_claims(self, claim_id: str) -> tuple[str, ...]:
        """C^-(c) restricted to KB claims (their g+ is needed for the margin)."""
        return self._cf_claims[claim_id]

    def uses_negation(self, claim_id: str) -> bool:
        """True when the negated claim is part of C^-(c) (description-only or no counterfactuals)."""
        return self._negation[claim_id]

    def claims_to_score(self, claim_ids: Iterable[str]) -> list[str]:
        """The claims plus their counterfactual claims, each once, claims first."""
        out = dict.fromkeys(claim_ids)
        for cid in list(out):
            out.update(dict.fromkeys(self._cf_claims[cid]))
        return list(out)

    # -- scoring and decision ----------------------------------------------------------------------
    def score(self, claim_id: str, evidence: Evidence | None) -> ClaimScores:
        return self.scorer.score(claim_id, evidence)

    def margin(self, scores: ClaimScores, cf_support: Mapping[str, float]) -> tuple[float, str | None, float]:
        """m_t(c), the strongest counterfactual (None = negated claim) and its support."""
        best_id: str | None = None
        best = -1.0
        for cf in self._cf_claims[scores.claim]:
            value = cf_support.get(cf, 0.0)
            if value > best:
                best_id, best = cf, value
        if self._negation[scores.claim] and scores.g_minus >= best:
            best_id, best = None, scores.g_minus
        best = max(best, 0.0)
        return scores.g_plus - best, best_id, best  # Eq. counterfactual_margin

    def decide(
        self,
        scores: ClaimScores,
        cf_support: Mapping[str, float],
        states: Mapping[str, ClaimState],
    ) -> Verdict:
        """Apply the decision procedure to already computed (possibly smoothed) scores."""
        cfg = self.config
        cid = scores.claim
        g_plus, g_minus = scores.g_plus, scores.g_minus
        m, cf_id, cf_value = self.margin(scores, cf_support)
        prereqs = self._prereq[cid]
        common = {
            "claim": cid,
            "g_plus": g_plus,
            "g_minus": g_minus,
            "margin": max(-1.0, min(1.0, m)),
            "missing_roles": scores.missing_roles,
            "strongest_counterfactual": cf_id,
            "counterfactual_support": cf_value,
            "scores": scores,
        }
        contradicted = tuple(p for p in prereqs if states.get(p) == ClaimState.CONTRADICTED)
        if contradicted:  # admissibility gate a(c, h_t) = 0: procedural block
            return Verdict(
                state=ClaimState.CONTRADICTED,
                reason=VerdictReason.BLOCKED,
                admissible=False,
                blocking=contradicted,
                **common,
            )
        if g_minus >= cfg.tau_contradiction and g_minus >= g_plus + cfg.tau_margin:
            return Verdict(state=ClaimState.CONTRADICTED, reason=VerdictReason.CONTRADICTED, **common)
        visual = g_plus >= cfg.tau_support and g_plus >= g_minus + cfg.tau_margin
        if visual and m >= cfg.tau_margin:
            unverified = tuple(p for p in prereqs if states.get(p) != ClaimState.SUPPORTED)
            if unverified:  # an unverified prerequisite withholds support
                return Verdict(
                    state=ClaimState.INSUFFICIENT,
                    reason=VerdictReason.PREREQUISITE_UNVERIFIED,
                    blocking=unverified,
                    **common,
                )
            return Verdict(state=ClaimState.SUPPORTED, reason=VerdictReason.SUPPORTED, **common)
        if visual or (cf_id is not None and cf_value >= cfg.tau_support and m < cfg.tau_margin):
            reason = VerdictReason.MARGIN  # a counterfactual claim (the look-alike) explains it better
        elif g_plus >= cfg.tau_support or g_minus >= cfg.tau_contradiction:
            reason = VerdictReason.CONFLICT
        else:
            reason = VerdictReason.WEAK
        return Verdict(state=ClaimState.INSUFFICIENT, reason=reason, **common)

    def verify(self, claim_id: str, evidence: Evidence | None, states: Mapping[str, ClaimState]) -> Verdict:
        """Score and decide one claim (its counterfactual claims are scored on the way)."""
        return self.verify_all([claim_id], evidence, states)[claim_id]

    def verify_all(
        self, claim_ids: Iterable[str], evidence: Evidence | None, states: Mapping[str, ClaimState]
    ) -> dict[str, Verdict]:
        """Verify several claims on one frame, scoring each counterfactual claim only once."""
        claim_ids = list(claim_ids)
        scores = {cid: self.scorer.score(cid, evidence) for cid in self.claims_to_score(claim_ids)}
        support = {cid: s.g_plus for cid, s in scores.items()}
        return {cid: self.decide(scores[cid], support, states) for cid in claim_ids}


def verify_claim(
    kb: TaskKB,
    claim_id: str,
    evidence: Evidence | None,
    *,
    prerequisites_verified: bool = True,
    config: VerifierConfig | None = None,
) -> Verdict:
    """One-shot verification without a session memory (the robot's re-check, the verify queryable).

    ``prerequisites_verified`` stands in for h_t: True treats every prerequisite as supported, False
    as not yet verified (support is then withheld). Raises ``KeyError`` for an unknown claim id.
    """
    if not kb.has_claim(claim_id):
        raise KeyError(f"claim {claim_id!r} is not in task {kb.task!r}")
    verifier = Verifier(kb, config)
    state = ClaimState.SUPPORTED if prerequisites_verified else ClaimState.INSUFFICIENT
    states = dict.fromkeys(verifier.prerequisites(claim_id), state)
    return verifier.verify(claim_id, evidence, states)
