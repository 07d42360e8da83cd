"""Context-gated step proposal (Eq. proposal_to_claim): experts -> gate -> P_t(s) -> TopK -> claims.

Each expert scores every step of the KB with a logit l_{t,x}(s):

* **rules** — KB rules over memory and evidence: ``rules_ready * [preconditions complete] * open +
  rules_evidence * e(s) * open - rules_done * (1 - open)``, where ``open`` is the fraction of the
  step's claims not yet supported and e(s) the strongest evidence of the step (best detector
  confidence of its parts, or the mean role score e_tq of its claims);
* **retrieval** — ``retrieval_scale`` times the best cosine similarity of ``z_t.embedding`` to the
  stored embeddings of frames where the step was active (an in-memory index, bounded per step); an
  empty index or a frame without embedding gives 0 for every step (uniform after the softmax);
* **continuity** — ``continuity_bonus`` for the previous top step;
* **procedural** — ``procedural_bonus`` for the first step in KB order whose claims are not all
  supported; once every step is (the workpiece assembled), for the last step, and retrieval scores
  every step 0 (no step is being worked on, so where a frame like this one was seen says nothing).
  Our choice where the paper is silent: with nothing open, the rules score every step alike and
  the proposal followed retrieval - in the replayed stream random_2602 it went from the finished
  step 4 back to step 1 two seconds after "All 4 steps are done".

The gate (``gate.py``) weights the experts from context, P_t = softmax over steps, TopK keeps
``top_k`` steps, and ``expand`` returns their claims plus the counterfactual claims those need for
the margin (scored, not decided).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from assistant.reasoning.config import GateConfig, ProposalConfig
from assistant.reasoning.gate import EXPERTS, ContextGate, GateRecord
from assistant.reasoning.memory import Memory
from assistant.reasoning.states import ClaimState
from kb import TaskKB
from protocols import Evidence

__all__ = ["EmbeddingIndex", "Proposal", "StepProposer", "expand_steps"]


@dataclass(frozen=True, slots=True)
class Proposal:
    """One frame's step proposal, with the inputs that produced it (a gate training record source)."""

    t: float
    steps: tuple[str, ...]  # TopK, best first
    probabilities: MappingProxyType[str, float]  # P_t(s) for every step
    expert_weights: MappingProxyType[str, float]  # alpha_t
    expert_logits: tuple[tuple[float, ...], ...]  # l_{t,x}(s): rows EXPERTS, columns step_ids
    context: tuple[float, ...]  # gamma_t
    step_ids: tuple[str, ...]  # column order of expert_logits (KB step order)
    active_claims: tuple[str, ...]
    counterfactual_claims: tuple[str, ...]
    settled: bool = True  # False while the proposal hysteresis has not shown any step yet

    @property
    def current_step(self) -> str:
        return self.steps[0]

    def gate_record(self, true_step: str) -> GateRecord:
        """A :class:`GateRecord` for fitting the gate, given the step that was really active."""
        return GateRecord(self.context, self.expert_logits, self.step_ids.index(true_step))


def expand_steps(kb: TaskKB, steps: Sequence[str]) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """expand(TopK; K): the steps' claims, and the KB counterfactual claims of those claims."""
    active = list(dict.fromkeys(c for sid in steps for c in kb.step(sid).claims))
    cfs: dict[str, None] = {}
    for cid in active:
        for cf in kb.claim(cid).counterfactuals:
            if cf.claim and cf.claim not in active:
                cfs[cf.claim] = None
    return tuple(active), tuple(cfs)


class EmbeddingIndex:
    """Unit-normalised frame embeddings per step, at most ``capacity`` each (oldest dropped)."""

    def __init__(self, capacity: int = 64) -> None:
        self.capacity = capacity
        self._items: dict[str, deque[np.ndarray]] = {}

    def __len__(self) -> int:
        return sum(len(v) for v in self._items.values())

    def add(self, step: str, embedding: Sequence[float]) -> bool:
        v = np.asarray(embedding, dtype=float)
        norm = float(np.linalg.norm(v)) if v.size else 0.0
        if v.ndim != 1 or norm == 0.0 or not math.isfinite(norm):
            return False
        self._items.setdefault(step, deque(maxlen=self.capacity)).append(v / norm)
        return True

    def similarities(self, embedding: Sequence[float]) -> dict[str, float]:
        """Best cosine similarity per step that has stored embeddings of the same dimension."""
        v = np.asarray(embedding, dtype=float)
        norm = float(np.linalg.norm(v)) if v.size else 0.0
        if v.ndim != 1 or norm == 0.0 or not math.isfinite(norm):
            return {}
        v = v / norm
        out: dict[str, float] = {}
        for step, items in self._items.items():
            same = [u for u in items if u.shape == v.shape]
            if same:
                out[step] = float(np.max(np.stack(same) @ v))
        return out


class StepProposer:
    """Holds the retrieval index, the gate and the previous proposal of one session."""

    def __init__(
        self,
        kb: TaskKB,
        config: ProposalConfig | None = None,
        gate: ContextGate | None = None,
        gate_config: GateConfig | None = None,
    ) -> None:
        self.kb = kb
        self.config = config or ProposalConfig()
        self.gate = gate or ContextGate()
        self.gate_config = gate_config or GateConfig()
        self.index = EmbeddingIndex(self.config.index_capacity)
        self.step_ids: tuple[str, ...] = tuple(kb.step_order())
        self.previous: str | None = None

    # -- experts -----------------------------------------------------------------------------------
    def _step_evidence(self, step_id: str, evidence: Evidence | None) -> float:
        if evidence is None:
            return 0.0
        step = self.kb.step(step_id)
        parts = set(step.parts)
        best = max((d.confidence for d in evidence.detections if d.label in parts), default=0.0)
        for cid in step.claims:
            ce = evidence.claims.get(cid)
            if ce is not None and ce.roles:
                best = max(best, sum(r.score for r in ce.roles.values()) / len(ce.roles))
        return best

    def expert_logits(
        self, evidence: Evidence | None, memory: Memory, similarities: dict[str, float]
    ) -> np.ndarray:
        cfg = self.config
        n = len(self.step_ids)
        logits = np.zeros((len(EXPERTS), n))
        first_open = memory.first_open_step()
        done = first_open is None
        # the step the procedural expert points at; all done: the assembly stays at its last step
        procedural = self.step_ids[-1] if done and self.step_ids else first_open
        for j, sid in enumerate(self.step_ids):
            claims = self.kb.step(sid).claims
            open_frac = sum(memory.state(c) != ClaimState.SUPPORTED for c in claims) / len(claims)
            ready = 1.0 if memory.step_ready(sid) else 0.0
            ev = self._step_evidence(sid, evidence)
            logits[0, j] = (
                cfg.rules_ready * ready * open_frac
                + cfg.rules_evidence * ev * open_frac
                - cfg.rules_done * (1.0 - open_frac)
            )
            logits[1, j] = 0.0 if done else cfg.retrieval_scale * similarities.get(sid, 0.0)
            logits[2, j] = cfg.continuity_bonus if sid == self.previous else 0.0
            logits[3, j] = cfg.procedural_bonus if sid == procedural else 0.0
        return logits

    def context(
        self, evidence: Evidence | None, memory: Memory, similarities: dict[str, float], t: float
    ) -> tuple[float, ...]:
        ranked = sorted(similarities.values(), reverse=True)
        if not ranked:
            index_conf = 0.0
        elif len(ranked) == 1:
            index_conf = max(0.0, ranked[0])
        else:
            index_conf = max(0.0, ranked[0] - ranked[1])
        last_change = memory.history[-1].t if memory.history else None
        recency = (
            0.0 if last_change is None else math.exp(-max(0.0, t - last_change) / self.gate_config.recency_s)
        )
        if evidence is None:
            quality, has = 0.0, 0.0
        else:
            confs = [d.confidence for d in evidence.detections]
            mean_conf = sum(confs) / len(confs) if confs else 0.0
            quality = (1.0 - evidence.occlusion) * mean_conf
            has = 1.0 if (evidence.detections or evidence.claims) else 0.0
        return (1.0, min(1.0, index_conf), recency, quality, has)

    # -- proposal ----------------------------------------------------------------------------------
    def propose(self, evidence: Evidence | None, memory: Memory, t: float) -> Proposal:
        sims = (
            self.index.similarities(evidence.embedding) if evidence is not None and evidence.embedding else {}
        )
        logits = self.expert_logits(evidence, memory, sims)
        gamma = self.context(evidence, memory, sims, t)
        alpha, p = self.gate.combine(gamma, logits)
        k = min(self.config.top_k, len(self.step_ids))
        # TopK, ties broken by KB order (stable sort on -p)
        order = sorted(range(len(self.step_ids)), key=lambda j: -p[j])[:k]
        steps = tuple(self.step_ids[j] for j in order)
        active, cfs = expand_steps(self.kb, steps)
        self.previous = steps[0]
        return Proposal(
            t=t,
            steps=steps,
            probabilities=MappingProxyType({sid: float(p[j]) for j, sid in enumerate(self.step_ids)}),
            expert_weights=MappingProxyType({x: float(a) for x, a in zip(EXPERTS, alpha, strict=True)}),
            expert_logits=tuple(tuple(float(v) for v in row) for row in logits),
            context=gamma,
            step_ids=self.step_ids,
            active_claims=active,
            counterfactual_claims=cfs,
        )

    def remember(self, step: str, evidence: Evidence | None) -> bool:
        """Store the frame's embedding as an example of ``step`` being active."""
        if evidence is None or not evidence.embedding:
            return False
        return self.index.add(step, evidence.embedding)
