"""How far the slot-identity classifier's state head can be trusted from the camera's elevation.

Why: the state head reads, from a crop, whether a part in its slot is in the state its claims assert
(``slot_identity.py``: a lid seated or resting with a gap, a gear pushed down or sitting high).
Whether a crop *can* show that depends on where the camera is: a gap along a rim shows from a low
view and hides from above, where the crop still reports a confident "seated" (on the simulated cell
a lid resting with a gap, placed while the glasses looked down at 61 degrees, read 0.73-0.98
seated for two seconds and the operator heard that every step was done). A reading the view cannot
support must not count as evidence.

So each family with a state head carries a reliability r per band of camera elevation (object
centred, ``protocols.geometry``), measured on rendered sessions with simulator truth
(``inspect-assist detector state-reliability``, ``clients.evaluation.state_reliability``): over the
crops of a family's parts in a slot whose elevation falls in the band, the balanced accuracy BA of
"belief >= 0.5 exactly when the part is in its asserted state" (mean of the accuracy on parts in that
state and on parts in any other slot state), and r = clip((BA - 1/2) / (1 - 1/2), 0, 1). The belief
is shrunk toward 1/2 by the r of the frame's band, the form of the identity reliability
(``identity_reliability.py``) for two outcomes: ``belief' = 1/2 + r (belief - 1/2)``. ``roles.py``
then treats the shrunk belief as before: at 0.8 or more it lets the boxes' support through, below
it withholds support, so a band the head cannot read stops supporting the claim without ever
contradicting it.

Choices: bands of fixed width (10 degrees by default) from 0 to 90 degrees. A band with fewer than
``min_samples`` crops of either outcome is not measured and keeps its beliefs (r = 1), as does a
frame without a camera elevation and a family without an entry: nothing measured, nothing changed.
The family's pooled r (all bands together) is kept in the file as a figure, not applied: a pooled
fallback also withheld the small gear's reading in bands where it was never measured wrong, and
cost 0.03 observable agreement with no false support removed (seeds 1200-1209, replayed).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from protocols import Detection
from protocols.datafile import DataFileError, load_model

__all__ = [
    "FamilyStateReliability",
    "StateReliability",
    "StateReliabilityError",
    "load_state_reliability",
    "resolve_state_reliability",
    "shipped_state_reliability",
    "shrink_states",
]

_SHIPPED = Path(__file__).resolve().parent / "weights" / "state_reliability.json"


class StateReliabilityError(ValueError):
    """A state reliability file that is missing, not JSON, or not the schema (one line, with the path)."""


class FamilyStateReliability(BaseModel):
    """One family's r per elevation band (None: too few crops in that band, not measured)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    parts: tuple[str, ...] = Field(min_length=1)
    state: str  # the asserted state the head reads
    pooled: float = Field(ge=0.0, le=1.0)  # all bands together: a figure, not applied
    bands: tuple[float | None, ...]
    balanced_accuracy: tuple[float | None, ...] = ()
    crops: tuple[tuple[int, int], ...] = ()  # per band: (in the asserted state, in another state)


class StateReliability(BaseModel):
    """Per family with a state head, the reliability r of its reading by camera elevation."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    format: str = "inspect.state_reliability"
    version: int = 1
    classifier: str = ""  # which slot-identity file was measured
    source: str = ""  # which sessions (simulated cell, seeds)
    band_deg: float = Field(default=10.0, gt=0.0, le=90.0)
    families: tuple[FamilyStateReliability, ...] = ()

    @model_validator(mode="after")
    def _bands_cover_the_range(self) -> StateReliability:
        n = self.n_bands
        for fam in self.families:
            if len(fam.bands) != n:
                raise ValueError(f"family {fam.parts}: {len(fam.bands)} bands, {n} expected")
        return self

    @property
    def n_bands(self) -> int:
        return math.ceil(90.0 / self.band_deg - 1e-9)

    def band(self, elevation_deg: float) -> int:
        """The band index of an elevation (clipped to [0, 90] degrees)."""
        e = min(max(elevation_deg, 0.0), 90.0)
        return min(int(e // self.band_deg), self.n_bands - 1)

    def of(self, part: str, elevation_deg: float | None) -> float:
        """r of the part's family from this elevation (1.0 when not measured: no entry, no elevation
        or too few crops in the band)."""
        if elevation_deg is None or not math.isfinite(elevation_deg):
            return 1.0
        for fam in self.families:
            if part in fam.parts:
                r = fam.bands[self.band(elevation_deg)]
                return 1.0 if r is None else r
        return 1.0

    def shrink(self, part: str, belief: float, elevation_deg: float | None) -> float:
        """The belief shrunk toward 1/2 by the part's r from this elevation (module docstring)."""
        r = self.of(part, elevation_deg)
        return belief if r >= 1.0 else 0.5 + r * (belief - 0.5)


def load_state_reliability(path: str | Path) -> StateReliability:
    """The file at ``path``; a missing, unreadable or invalid one is one line naming it and the field."""
    try:
        return load_model(path, StateReliability)
    except DataFileError as exc:
        raise StateReliabilityError(str(exc.errors[0])) from None


def shipped_state_reliability() -> StateReliability | None:
    """The reliability measured for the shipped slot-identity classifier (None when none is shipped)."""
    return load_state_reliability(_SHIPPED) if _SHIPPED.exists() else None


def resolve_state_reliability(
    setting: Path | Literal[False] | None, classifier_shipped: bool | None
) -> StateReliability | None:
    """The state reliability to apply (``PerceptionConfig.state_reliability``): False off; a path
    that file; None the file measured for the shipped classifier when it runs, nothing for another
    classifier (the file does not describe it). ``classifier_shipped`` None: no classifier runs."""
    if setting is False or classifier_shipped is None:
        return None
    if setting is not None:
        return load_state_reliability(setting)
    return shipped_state_reliability() if classifier_shipped else None


def shrink_states(
    dets: list[Detection], reliability: StateReliability, elevation_deg: float | None
) -> list[Detection]:
    """The detections with each crop's state belief shrunk by its family's r from this elevation."""
    return [
        d if d.slot_state is None
        else d.model_copy(update={"slot_state": reliability.shrink(d.label, d.slot_state, elevation_deg)})
        for d in dets
    ]  # fmt: skip
