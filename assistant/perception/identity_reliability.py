"""How far the detector's identity between look-alike parts can be trusted in a slot.

Why: the identity roles read the within-family class share of the slot's detection (``roles.py``).
On the simulated cell the shipped student tells the two large gears apart in their slot (balanced
accuracy ~0.98), but not the two small gears (~0.54, chance) nor the two covers (below chance: a
seated type-6 cover reads as type 5), while it reports shares of 0.8-0.9 for either. Taken at face
value, a wrong twin inserted in the slot was shown supported and "Step 2 is done" was said. A
detector that cannot tell two parts apart must not be believed when it says which one it sees.

So each part carries a reliability r in [0, 1], measured on scored sessions with simulator truth
(``inspect-assist detector reliability``, ``clients.evaluation.identity_reliability``): over the
detections matched to a part of a look-alike family in its slot, the balanced accuracy BA of "the
true part has the largest share" (mean over the family's members that were seen in a slot), and
r = clip((BA - 1/n) / (1 - 1/n), 0, 1) for a family of n parts - 0 at chance, 1 when always right.
The identity shares are shrunk toward the uniform 1/n by r:
``share' = 1/n + r (share - 1/n)``; the identity roles' support (and the margin role's score)
follow the shrunk shares. A part without an entry keeps its shares (r = 1: nothing measured, nothing
changed).

Choices: one r per family (the members share it: the confusion is between them); balanced accuracy,
not plain accuracy, so that which part happens to sit in the slot more often in the measured
sessions does not become a prior (a wrong twin inserted is exactly the case to catch).
"""

from __future__ import annotations

import json
from pathlib import Path

from pydantic import BaseModel, ConfigDict, Field, ValidationError

__all__ = [
    "FamilyReliability",
    "IdentityReliability",
    "IdentityReliabilityError",
    "load_identity_reliability",
    "shipped_identity_reliability",
]

_WEIGHTS = Path(__file__).resolve().parent / "weights"
_SHIPPED = _WEIGHTS / "identity_reliability.json"  # the student with the slot-identity classifier
_SHIPPED_DETECTOR_ONLY = _WEIGHTS / "identity_reliability_detector_only.json"


class IdentityReliabilityError(ValueError):
    """A reliability file that is missing, not JSON, or not the schema (one line, with the path)."""


class FamilyReliability(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    parts: tuple[str, ...] = Field(min_length=2)
    reliability: float = Field(ge=0.0, le=1.0)
    balanced_accuracy: float | None = Field(default=None, ge=0.0, le=1.0)
    accuracy: dict[str, float] = Field(default_factory=dict)  # per member seen in a slot
    detections: int = Field(default=0, ge=0)


class IdentityReliability(BaseModel):
    """Per look-alike family, the reliability r of the detector's identity in a slot."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    format: str = "inspect.identity_reliability"
    version: int = 1
    detector: str = ""  # which weights were measured
    source: str = ""  # which sessions (simulated cell, seeds)
    families: tuple[FamilyReliability, ...] = ()

    def of(self, part: str) -> float:
        """r of the part's family (1.0: not measured)."""
        for fam in self.families:
            if part in fam.parts:
                return fam.reliability
        return 1.0

    def shrink(self, part: str, own: float, twin: float, n: int) -> tuple[float, float]:
        """(own, max twin) shares shrunk toward 1/n by the part's reliability (module docstring)."""
        r = self.of(part)
        if r >= 1.0 or n < 2:
            return own, twin
        u = 1.0 / n
        return u + r * (own - u), u + r * (twin - u)


def load_identity_reliability(path: str | Path) -> IdentityReliability:
    p = Path(path)
    try:
        return IdentityReliability.model_validate(json.loads(p.read_text()))
    except FileNotFoundError:
        raise IdentityReliabilityError(f"{p}: no such identity reliability file") from None
    except json.JSONDecodeError as exc:
        raise IdentityReliabilityError(f"{p}: not JSON ({exc.msg}, line {exc.lineno})") from None
    except ValidationError as exc:
        first = exc.errors()[0]
        where = ".".join(str(x) for x in first["loc"]) or "top level"
        raise IdentityReliabilityError(f"{p}: {where}: {first['msg']}") from None


def shipped_identity_reliability(slot_identity: bool = True) -> IdentityReliability | None:
    """The reliability measured for the shipped student, with the shipped slot-identity classifier
    or without it (None when none is shipped)."""
    path = _SHIPPED if slot_identity else _SHIPPED_DETECTOR_ONLY
    return load_identity_reliability(path) if path.exists() else None
