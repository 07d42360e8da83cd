"""View grades from role visibility: 2 decidable, 1 partially informative, 0 non-informative.

The paper's annotators graded each (setup, view) as non-informative (0), partially informative (1)
or decidable from that image alone (2). Here the grade is computed from the rendered segmentation
(role visibility, ``clients.sim._visibility``) and the KB's clause structure:

* a role is **visible** when its visibility reaches ``visible_at`` (default 1.0: at least the
  region's ``required`` fraction of reveal points is seen, resolution-weighted);
* a clause is **decidable** when any of its roles is visible (roles inside a clause are alternative
  cues, paper Eq. decidability);
* grade **2** when every clause of the claim is decidable, **1** when some role is visible but not
  every clause is decidable, **0** when no role is visible.

The *observable state* of a claim on a frame (what a person could tell from that image alone, the
live evaluation's reference, ``observable_state``) is the truth when the frame grades 2; and for a
false claim it is also "contradicted" when a clause that is false in the current state (world file
``refuted_by``) is decidable: a claim is a conjunction of its clauses, so one visibly false clause
decides it, whatever the frame shows of the others (the wrong look-alike cover seated, its identity
in full view, decides "the type-5 cover is seated" however little of the rim shows). Otherwise it is
insufficient. The lattice's grade keeps the annotators' definition (every clause decidable).

Example: a cover whose gap band is hidden (gap_visibility, boundary_alignment and contact all below
``visible_at``) leaves the seating clause undecidable, so that view cannot be grade 2 for
``cover_seated`` however well the cover's holes are seen.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from kb import Claim

__all__ = ["VISIBLE_AT", "ClaimGrade", "GradingConfig", "grade_claim", "observable_state"]

VISIBLE_AT = 1.0
_EPS = 1e-9


@dataclass(frozen=True)
class GradingConfig:
    visible_at: float = VISIBLE_AT

    def __post_init__(self) -> None:
        if not 0.0 < self.visible_at <= 1.0:
            raise ValueError(f"visible_at must lie in (0, 1], got {self.visible_at}")


@dataclass(frozen=True)
class ClaimGrade:
    grade: int  # 0, 1 or 2
    decidable_clauses: tuple[str, ...]
    visible_roles: tuple[str, ...]
    score: float  # mean visibility over the claim's roles, for tie-breaking between views


def grade_claim(
    claim: Claim, visibility: Mapping[str, float], config: GradingConfig = GradingConfig()
) -> ClaimGrade:
    visible = tuple(r for r in claim.roles() if visibility.get(r, 0.0) >= config.visible_at - _EPS)
    decidable = tuple(c.name for c in claim.clauses if any(r in visible for r in c.roles))
    if len(decidable) == len(claim.clauses):
        grade = 2
    elif visible:
        grade = 1
    else:
        grade = 0
    roles = claim.roles()
    score = sum(min(1.0, visibility.get(r, 0.0)) for r in roles) / max(1, len(roles))
    return ClaimGrade(grade=grade, decidable_clauses=decidable, visible_roles=visible, score=score)


def observable_state(grade: ClaimGrade, truth: str, refuting_clauses: Sequence[str] = ()) -> str:
    """The state a person could tell from the frame (module docstring): ``truth`` when every clause
    is decidable, "contradicted" when a false clause (``refuting_clauses``) is decidable, else
    "insufficient"."""
    if truth not in ("supported", "contradicted"):
        raise ValueError(f"truth must be supported or contradicted, got {truth!r}")
    if grade.grade == 2:
        return truth
    if truth == "contradicted" and any(c in grade.decidable_clauses for c in refuting_clauses):
        return "contradicted"
    return "insufficient"
