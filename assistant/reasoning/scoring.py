"""Support g+(c) and contradiction g-(c) of a claim from its role evidence.

Role evidence is ``(e_q, s_q)``: e_q how strongly the role's cue is observed, s_q how much the observed
cue favours the claim (``protocols.RoleEvidence``). Roles inside a clause are alternative cues and the
clauses of a claim are all required (KB schema), so we aggregate like Eq. decidability:

* per clause j with role weights a_jq (summing to one):
  ``sigma+_j = 1 - prod_q max(eps, 1 - e_q s_q)^a_jq`` and
  ``sigma-_j = 1 - prod_q max(eps, 1 - e_q (1 - s_q))^a_jq`` (weighted complement: any observed
  alternative cue can carry the clause);
* ``g+ = exp(sum_j b̄_j log max(eps, sigma+_j))`` with b̄_j = b_j / sum b: a weighted geometric mean,
  so support needs *every* clause (one unobserved clause drives g+ towards zero);
* ``g- = max_j sigma-_j``.

Choice for g-: a conjunction is refuted by refuting any one conjunct, so contradiction is the
strongest clause contradiction. We take the max rather than the noisy-OR
``1 - prod_j (1 - sigma-_j)^b_j`` because (i) clause weights b_j say how much a clause matters for
*deciding* support, not how believable its refutation is — with the noisy-OR a clearly wrong cover
identity (clause weight 0.3) would only reach g- = 1 - (1 - 0.9)^0.3 = 0.50; and (ii) the noisy-OR
adds weak hints from several clauses into a confident contradiction, while a false contradiction
blocks the procedure. With the max, g- never exceeds what one clause shows, and is independent of
b_j (tested).

M_t(c,q) = clip_[0,1](1 - e_tq / role_threshold) with role threshold 0.65 (Eq. view_score).

Clauses a counterfactual claim stands for (``counterfactual_clauses_refute=False``, the live preset):
when the KB gives a counterfactual family *as a claim* (the look-alike's claim, "the type-6 housing
is on the fixture"), the refutation that family describes is already in C^-(c): the twin's g+ enters
the counterfactual margin m_t (Eq. counterfactual_margin), which withholds support. A clause all of
whose roles belong to such families (an identity clause) is then left out of g-, so "the slot holds
something that reads as the look-alike" makes the claim insufficient (it may be the twin), never
contradicted on its own. Why: the detector's twin identity is the least reliable cue (measured on
simulated sessions: the placed type-5 housing read as type 6 on 39% of its frames, in streaks of
seconds), and a false contradiction sends the operator back a step; the operator is asked instead.
With the flag on (the default, the robot-evaluation point) every clause counts in g- as above.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import MappingProxyType

from assistant.reasoning.states import ClaimScores
from kb import TaskKB
from protocols import Evidence

__all__ = ["ClaimScorer", "counterfactual_claim_roles", "missing_role_weight"]


def missing_role_weight(score: float, role_threshold: float = 0.65) -> float:
    """M_t(c,q) = clip_[0,1](1 - e_tq / 0.65)  # Eq. view_score"""
    return min(1.0, max(0.0, 1.0 - score / role_threshold))


@dataclass(frozen=True, slots=True)
class _Clause:
    weight: float  # b̄_j, normalised over the claim's clauses
    roles: tuple[tuple[str, float], ...]  # (role, a_jq)


@dataclass(frozen=True, slots=True)
class _CompiledClaim:
    clauses: tuple[_Clause, ...]
    roles: tuple[str, ...]
    refuting: tuple[bool, ...]  # per clause: does it count in g-


def counterfactual_claim_roles(kb: TaskKB, claim_id: str) -> frozenset[str]:
    """Roles of the counterfactual families the KB gives as claims for ``claim_id`` (module docstring)."""
    roles: set[str] = set()
    for cf in kb.claim(claim_id).counterfactuals:
        if cf.claim:
            roles.update(r for r, w in kb.counterfactual_families.get(cf.family, {}).items() if w > 0)
    return frozenset(roles)


class ClaimScorer:
    """Pre-compiles every KB claim's clauses once, then scores claims from evidence in microseconds."""

    def __init__(
        self,
        kb: TaskKB,
        *,
        epsilon: float = 1e-4,
        role_threshold: float = 0.65,
        counterfactual_clauses_refute: bool = True,
    ) -> None:
        self._eps = epsilon
        self._log_eps = math.log(epsilon)
        self._role_threshold = role_threshold
        self._claims: dict[str, _CompiledClaim] = {}
        for claim in kb.claims:
            total = sum(cl.weight for cl in claim.clauses)
            clauses = tuple(
                _Clause(cl.weight / total, tuple((role, a) for role, a in cl.roles.items() if a > 0))
                for cl in claim.clauses
            )
            by_claim = () if counterfactual_clauses_refute else counterfactual_claim_roles(kb, claim.id)
            refuting = tuple(not (by_claim and all(r in by_claim for r, _ in cl.roles)) for cl in clauses)
            if not any(refuting):  # a claim of identity clauses only keeps them all
                refuting = tuple(True for _ in clauses)
            self._claims[claim.id] = _CompiledClaim(clauses, tuple(claim.roles()), refuting)

    def roles(self, claim_id: str) -> tuple[str, ...]:
        return self._claims[claim_id].roles

    def score(self, claim_id: str, evidence: Evidence | None) -> ClaimScores:
        """g+ and g- of ``claim_id``; an absent claim or role counts as unobserved (e = 0)."""
        compiled = self._claims[claim_id]
        ce = evidence.claims.get(claim_id) if evidence is not None else None
        observed = ce.roles if ce is not None else {}
        eps, log_eps = self._eps, self._log_eps
        scores: dict[str, float] = {}
        supports: dict[str, float] = {}
        for role in compiled.roles:
            re = observed.get(role)
            if re is None:
                scores[role], supports[role] = 0.0, 0.5
            else:
                scores[role], supports[role] = re.score, re.support
        log_g_plus = 0.0
        g_minus = 0.0
        clause_plus: list[float] = []
        clause_minus: list[float] = []
        for clause, refutes in zip(compiled.clauses, compiled.refuting, strict=True):
            log_keep_plus = 0.0  # log prod_q (1 - e s)^a
            log_keep_minus = 0.0
            for role, a in clause.roles:
                e = scores[role]
                s = supports[role]
                log_keep_plus += a * math.log(max(eps, 1.0 - e * s))
                log_keep_minus += a * math.log(max(eps, 1.0 - e * (1.0 - s)))
            sigma_plus = 1.0 - math.exp(log_keep_plus)
            sigma_minus = 1.0 - math.exp(log_keep_minus)
            clause_plus.append(sigma_plus)
            clause_minus.append(sigma_minus)
            log_g_plus += clause.weight * (math.log(sigma_plus) if sigma_plus > eps else log_eps)
            if refutes and sigma_minus > g_minus:
                g_minus = sigma_minus
        threshold = self._role_threshold
        missing = {role: min(1.0, max(0.0, 1.0 - e / threshold)) for role, e in scores.items()}
        return ClaimScores(
            claim=claim_id,
            g_plus=min(1.0, math.exp(log_g_plus)),
            g_minus=min(1.0, max(0.0, g_minus)),
            clause_support=tuple(clause_plus),
            clause_contradiction=tuple(clause_minus),
            role_scores=MappingProxyType(scores),
            role_supports=MappingProxyType(supports),
            missing_roles=MappingProxyType(missing),
        )
