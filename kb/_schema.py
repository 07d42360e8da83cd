"""Pydantic schema of a task knowledge base (DESIGN.md §5).

The schema holds only *shape* checks (types, ranges, required fields). Cross-reference rules
(unknown ids, cycles, weights that must sum to one, roles outside the vocabulary) live in
``kb._validate`` so that every problem of a file is reported at once, each with its field path,
instead of stopping at the first one.

Additions to the DESIGN.md shape, all optional:

* ``Part.kind``/``description``/``location`` give the responder words for part queries.
* ``Step.parts`` names the parts a step handles (next-step answers and part queries use it).
* ``Claim.description`` and ``TaskKB.role_descriptions`` give the words used when the responder
  explains which evidence is missing.
* ``TaskKB.role_cues`` maps each role to the perception cue that scores it, so perception stays
  task-agnostic: the KB, not the code, says that ``gap_visibility`` is read off a ``gap`` relation.
"""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

__all__ = [
    "Claim",
    "Clause",
    "Counterfactual",
    "Part",
    "RoleCue",
    "Step",
    "TaskKB",
    "Troubleshooting",
]

RoleCue = Literal[
    "identity",  # detector class distribution and identity margin of the claim's part
    "identity_margin",  # margin of the claim's part against its counterfactual claims
    "presence",  # the part is detected at all (presence energy)
    "inside",  # scene-graph relation part inside target
    "aligned_with",  # part aligned with its slot / target boundary
    "contacting",  # part touching its target
    "gap",  # visible gap band between part and target (absence of a gap supports seating)
]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Part(_Model):
    id: str = Field(min_length=1)
    name: str = Field(min_length=1)
    synonyms: list[str] = Field(default_factory=list)
    confusable_with: list[str] = Field(default_factory=list)
    kind: str = ""
    description: str = ""
    location: str = ""


class Troubleshooting(_Model):
    problem: str = Field(min_length=1)
    fix: str = Field(min_length=1)


class Step(_Model):
    id: str = Field(min_length=1)
    name: str = Field(min_length=1)
    guidance: str = Field(min_length=1)
    preconditions: list[str] = Field(default_factory=list)
    claims: list[str] = Field(default_factory=list)
    parts: list[str] = Field(default_factory=list)
    tools: list[str] = Field(default_factory=list)
    safety: str | None = None
    troubleshooting: list[Troubleshooting] = Field(default_factory=list)


class Clause(_Model):
    """A required clause of a claim; its roles are alternative cues (paper Eq. decidability)."""

    name: str = Field(min_length=1)
    weight: float = Field(gt=0.0, le=1.0)
    roles: dict[str, float] = Field(min_length=1)


class Counterfactual(_Model):
    """A specialised counterfactual C^-(c) (Eq. counterfactual_margin): a KB claim or a description."""

    family: str = Field(min_length=1)
    claim: str | None = None
    description: str | None = None


class Claim(_Model):
    id: str = Field(min_length=1)
    kind: Literal["identity", "installation"]
    entities: dict[str, str] = Field(default_factory=dict)
    clauses: list[Clause] = Field(min_length=1)
    requirement_prior: dict[str, float] = Field(default_factory=dict)
    counterfactuals: list[Counterfactual] = Field(default_factory=list)
    parent_schema: str | None = None
    description: str = ""
    # where the claim's part sits when the claim holds: its centre in the workpiece frame (m), the
    # frame whose origin the fixture holds; lets a posed camera tell one slot of a target from
    # another (assistant/perception/slot_geometry.py). Needs a target entity.
    slot: tuple[float, float, float] | None = None

    def roles(self) -> list[str]:
        """Roles used by any clause, in first-seen order."""
        seen: dict[str, None] = {}
        for clause in self.clauses:
            for role in clause.roles:
                seen.setdefault(role, None)
        return list(seen)


class TaskKB(_Model):
    task: str = Field(min_length=1)
    title: str = Field(min_length=1)
    version: int = 1
    roles: list[str] = Field(min_length=1)
    role_descriptions: dict[str, str] = Field(default_factory=dict)
    role_cues: dict[str, RoleCue] = Field(default_factory=dict)
    parts: list[Part] = Field(min_length=1)
    steps: list[Step] = Field(min_length=1)
    claims: list[Claim] = Field(min_length=1)
    counterfactual_families: dict[str, dict[str, float]] = Field(default_factory=dict)
    safety: list[str] = Field(default_factory=list)

    # -- lookups (the KB is validated, so ids resolve) -------------------------------------------
    def part(self, part_id: str) -> Part:
        return _index(self.parts)[part_id]

    def step(self, step_id: str) -> Step:
        return _index(self.steps)[step_id]

    def claim(self, claim_id: str) -> Claim:
        return _index(self.claims)[claim_id]

    def has_claim(self, claim_id: str) -> bool:
        return any(c.id == claim_id for c in self.claims)

    def step_of_claim(self, claim_id: str) -> Step | None:
        for step in self.steps:
            if claim_id in step.claims:
                return step
        return None

    def step_order(self) -> list[str]:
        """Step ids in a precondition-respecting order (file order breaks ties)."""
        done: list[str] = []
        pending = [s.id for s in self.steps]
        while pending:
            for sid in pending:
                if all(p in done for p in self.step(sid).preconditions):
                    done.append(sid)
                    pending.remove(sid)
                    break
            else:  # cycle: validation rejects it, but never loop forever
                done.extend(pending)
                break
        return done

    def step_claims(self) -> list[str]:
        """Claims that belong to some step, in step order."""
        out: list[str] = []
        for sid in self.step_order():
            out.extend(c for c in self.step(sid).claims if c not in out)
        return out


def _index(items: list) -> dict:
    return {item.id: item for item in items}
