"""The perception pipeline: one RGB frame -> the evidence object z_t = phi(o_t) (DESIGN.md §6).

detect -> track -> geometry -> scene-graph relations -> per-role scores for the KB's claims, in one
pass, filling :class:`protocols.Evidence` (the schema stored in traces and read back by learning).

``embedding`` is a deterministic layout vector for the visual-retrieval expert: for each detector
class in order, (best confidence, box centre x, centre y, width, height) normalised by image size,
then L2-normalised (all zeros when nothing is detected).
"""

from __future__ import annotations

import time
from collections.abc import Iterable
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from assistant.perception._errors import PerceptionError
from assistant.perception.detector import DEFAULT_WEIGHTS, Detector, DetectorConfig
from assistant.perception.geometry import GeometryProvider, project_point
from assistant.perception.identity_reliability import (
    IdentityReliability,
    load_identity_reliability,
    shipped_identity_reliability,
)
from assistant.perception.roles import (
    ABSENCE_MIN_TARGET,
    TARGET_FULL,
    Absence,
    claim_role_evidence,
    covered_by_later_part,
    part_family,
    slot_occupied,
)
from assistant.perception.scene_graph import scene_relations
from assistant.perception.slot_geometry import SlotPlaces
from assistant.perception.slot_identity import SlotIdentityClassifier, SlotIdentityConfig
from assistant.perception.state_reliability import resolve_state_reliability, shrink_states
from assistant.perception.tracking import (
    IdentityAccumulator,
    PresenceAccumulator,
    Tracker,
    TrackerConfig,
)
from kb import TaskKB
from protocols import CameraGeometry, Detection, Evidence

__all__ = ["PerceptionConfig", "PerceptionPipeline", "layout_embedding", "slot_places"]


class PerceptionConfig(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    weights: Path | None = None  # None: the shipped student
    detector: DetectorConfig = Field(default_factory=DetectorConfig)
    tracker: TrackerConfig = Field(default_factory=TrackerConfig)
    track: bool = True
    relations_for_claims_only: bool = True  # relate only the KB claims' (part, target) families
    # roles.py: the slot is the family detection nearest the target, so a look-alike on the table
    # does not stand for the part in the slot (on the tuning sessions, seeds 100-104: false
    # contradiction 0.026 -> 0.000, one false "it looks more like the look-alike" warning gone).
    slot_near_target: bool = True
    # roles.py, absence: a clearly seen target with no part of the claim's family near it observes
    # the claim's relation roles against it (score = weight x target confidence); 0 turns it off.
    # A part seen near its target counts as hidden, not absent, for absence_memory_s after (None:
    # until the part itself is seen away from its target).
    absence_weight: float = Field(default=1.0, ge=0.0, le=1.0)
    absence_memory_s: float | None = Field(default=3.0, ge=0.0)
    absence_min_target: float = Field(default=ABSENCE_MIN_TARGET, ge=0.0, le=1.0)  # a target seen this surely
    # a detection of the part's family on its target fills the slot (and refreshes the memory
    # above) from this confidence on; lost tracks always do
    occupied_min_confidence: float = Field(default=0.0, ge=0.0, le=1.0)
    # roles.py, the target's confidence: a target detected from this confidence on counts as surely
    # seen in its part's relation cues and its absence cue (1.0: the raw confidence)
    target_full: float = Field(default=TARGET_FULL, gt=0.0, le=1.0)
    # identity_reliability.py: shrink the identity shares of look-alikes the detector cannot tell
    # apart in a slot. None: the file measured for the shipped student, when the shipped student
    # runs (other weights are not described by it); a path: that file; False: off.
    identity_reliability: Path | Literal[False] | None = None
    # slot_identity.py: re-read the within-family identity of look-alike detections from crops of
    # the frame as streamed. None: the shipped classifier; a path: that file; False: off (the
    # library's default, kept for the robot-side evaluations measured without it; the service
    # turns it on, ``assistant.config.VisionSettings.slot_identity``)
    slot_identity: Path | Literal[False] | None = False
    # state_reliability.py: shrink the slot-identity state head's belief by its reliability from
    # the frame's camera elevation. None: the file measured for the shipped classifier, when the
    # shipped classifier runs; a path: that file; False: off.
    state_reliability: Path | Literal[False] | None = None
    # roles.py, claims without a target: the workpiece origin (world), projected with the frame's
    # camera pose, is where their part belongs; None: such claims read presence only
    workpiece_origin: tuple[float, float, float] | None = (0.0, 0.0, 0.0)
    # slot_geometry.py: a part on its target but in another of its slots (``Claim.slot``, told from
    # the camera pose and the workpiece origin) observes its claim against it; the decision must
    # hold for every workpiece yaw within this tolerance and the part lie within slot_reach_m of
    # the other slot. None: off.
    slot_yaw_tolerance_deg: float | None = Field(default=45.0, ge=0.0, le=180.0)
    slot_reach_m: float = Field(default=0.02, gt=0.0)


def slot_places(kb: TaskKB, config: PerceptionConfig) -> SlotPlaces | None:
    """The another-slot test the config asks for (``slot_geometry.py``); None when it is off or
    there is no workpiece origin to place slots around."""
    origin, tolerance = config.workpiece_origin, config.slot_yaw_tolerance_deg
    if origin is None or tolerance is None:
        return None
    return SlotPlaces(kb, origin, yaw_tolerance_deg=tolerance, reach_m=config.slot_reach_m)


def _slot_identity(config: PerceptionConfig) -> SlotIdentityClassifier | None:
    if config.slot_identity is False:
        return None
    return SlotIdentityClassifier(SlotIdentityConfig(weights=config.slot_identity))


def _reliability(
    config: PerceptionConfig, detector: object, slot_identity: SlotIdentityClassifier | None
) -> IdentityReliability | None:
    """The identity reliability the pipeline applies (``PerceptionConfig.identity_reliability``):
    by default the file measured for the shipped student, with or without the shipped slot-identity
    classifier, whichever runs; nothing for other weights (the files do not describe them)."""
    if config.identity_reliability is False:
        return None
    if config.identity_reliability is not None:
        return load_identity_reliability(config.identity_reliability)
    weights = getattr(detector, "weights", None)
    shipped = weights is not None and Path(weights).resolve() == DEFAULT_WEIGHTS.resolve()
    if not shipped or (slot_identity is not None and not slot_identity.shipped):
        return None
    return shipped_identity_reliability(slot_identity=slot_identity is not None)


def layout_embedding(
    detections: Iterable[Detection], names: dict[int, str], width: int, height: int
) -> list[float]:
    vec = np.zeros((len(names), 5), dtype=np.float64)
    index = {lab: i for i, lab in enumerate(names[k] for k in sorted(names))}
    for d in detections:
        i = index.get(d.label)
        if i is None or d.confidence <= vec[i, 0]:
            continue
        x1, y1, x2, y2 = d.box
        vec[i] = (
            d.confidence,
            (x1 + x2) / 2 / width,
            (y1 + y2) / 2 / height,
            (x2 - x1) / width,
            (y2 - y1) / height,
        )
    flat = vec.reshape(-1)
    n = float(np.linalg.norm(flat))
    return [float(v) for v in (flat / n if n > 0 else flat)]


def target_labels(kb: TaskKB) -> frozenset[str]:
    """Every part a claim names as its target, with its look-alikes (``PresenceAccumulator``)."""
    return frozenset(
        label
        for c in kb.claims
        if (target := c.entities.get("target")) is not None
        for label in part_family(kb, target)
    )


class PerceptionPipeline:
    """Stateful per-stream perception (the tracker keeps ids across frames)."""

    def __init__(
        self,
        kb: TaskKB,
        config: PerceptionConfig | None = None,
        geometry: GeometryProvider | None = None,
        detector: Detector | None = None,
        slot_identity: SlotIdentityClassifier | None = None,
    ) -> None:
        """``slot_identity``: a classifier to share between pipelines (default: one built from
        ``config.slot_identity``; ignored when that is False)."""
        self.kb = kb
        self.config = config or PerceptionConfig()
        self.detector = detector or Detector(self.config.weights, self.config.detector)
        part_ids = {p.id for p in kb.parts}
        if not part_ids & set(self.detector.names.values()):
            raise PerceptionError(
                "kb_mismatch",
                f"detector classes {sorted(self.detector.names.values())} name no part of task {kb.task!r}",
            )
        self.tracker = Tracker(self.detector.names, self.config.tracker) if self.config.track else None
        self.identity = IdentityAccumulator(self.detector.names, self.config.tracker.identity_keep)
        self.presence = PresenceAccumulator(target_labels(kb), self.config.tracker.presence_keep)
        self._against_target = frozenset(c.id for c in kb.claims if c.entities.get("target") is not None)
        self.geometry = geometry
        self.slot_identity = (
            None if self.config.slot_identity is False else slot_identity or _slot_identity(self.config)
        )
        self.reliability = _reliability(self.config, self.detector, self.slot_identity)
        crops = self.slot_identity
        self.state_reliability = resolve_state_reliability(
            self.config.state_reliability, None if crops is None else crops.shipped
        )
        self.slot_places = slot_places(kb, self.config)
        self._frame = 0
        self._in_slot: dict[str, int] = {}  # claim -> t_ns its part was last seen near its target
        self._covered: dict[str, int] = {}  # claim -> t_ns a later part was last seen on its target
        self._filled: set[str] = set()  # claims whose slot was seen filled (and not emptied since)
        self._pairs: list[tuple[str, str]] = []
        for c in kb.claims:
            part, target = c.entities.get("part"), c.entities.get("target")
            if part and target:
                for a in [part, *kb.part(part).confusable_with]:
                    for b in [target, *kb.part(target).confusable_with]:
                        self._pairs.append((a, b))

    def reset(self) -> None:
        self._frame = 0
        self._in_slot.clear()
        self._covered.clear()
        self._filled.clear()
        if self.tracker is not None:
            self.tracker.reset()
        self.identity.reset()
        self.presence.reset()

    def _absence(
        self, claim_id: str, dets: list[Detection], occupied: bool | None, t_ns: int
    ) -> Absence | None:
        """The absence cue of one claim on this frame (``roles.py``): the part counts as hidden
        while it was seen in its slot (a detection or a lost track near the target) within
        ``absence_memory_s``, or - with no memory limit - until the part itself (not a look-alike)
        is seen away from its target; and while a later part was seen on the target within
        ``absence_memory_s`` (on this frame only, with no limit). A slot once seen filled stays
        ``filled_before`` until the part itself is seen (from 0.5) while the slot reads empty."""
        weight = self.config.absence_weight
        if weight <= 0:
            return None
        part = self.kb.claim(claim_id).entities.get("part")
        # the part itself (not a look-alike) seen while its slot reads empty: moved, not hidden
        moved = occupied is False and any(d.label == part and d.confidence >= 0.5 for d in dets)
        if occupied:
            self._in_slot[claim_id] = t_ns
            self._filled.add(claim_id)
        elif moved:
            self._filled.discard(claim_id)  # taken out, not missed
        if covered_by_later_part(self.kb, claim_id, dets):
            self._covered[claim_id] = t_ns
        memory = self.config.absence_memory_s
        covered = self._covered.get(claim_id)
        covered_recently = covered is not None and (t_ns - covered) / 1e9 <= (memory or 0.0)
        seen = self._in_slot.get(claim_id)
        if seen is not None and memory is None and moved:
            del self._in_slot[claim_id]
            seen = None
        recent = seen is not None and (memory is None or (t_ns - seen) / 1e9 <= memory)
        recent = recent or covered_recently
        return Absence(weight=weight, recent=recent, min_target=self.config.absence_min_target,
                       filled_before=claim_id in self._filled)  # fmt: skip

    def process(
        self,
        rgb: np.ndarray,
        t_ns: int,
        geometry: CameraGeometry | None = None,
        depth: np.ndarray | None = None,
        claims: Iterable[str] | None = None,
        detections: list[Detection] | None = None,
    ) -> Evidence:
        """Evidence of one frame; ``claims`` limits role scoring to those claim ids (default: all).

        ``detections``: this frame's detector output when the caller already ran the detector (a
        batch of frames from several sessions in one call); otherwise the detector runs here.
        """
        t0 = time.perf_counter()
        if t_ns < 0:
            raise PerceptionError("bad_timestamp", f"t_ns must be >= 0, got {t_ns}")
        dets = self.detector.detect(rgb) if detections is None else list(detections)
        if geometry is None:
            geometry = (
                self.geometry.estimate(rgb, t_ns, depth) if self.geometry is not None else CameraGeometry()
            )
        if self.slot_identity is not None:  # look-alikes re-read from crops of the frame
            dets = self.slot_identity.refine(rgb, dets, self.detector.names)
            if self.state_reliability is not None:
                dets = shrink_states(dets, self.state_reliability, geometry.elevation_deg)
        tracks = []
        if self.tracker is not None:
            dets, tracks = self.tracker.update(dets)
            alive = {t.track_id for t in tracks}
            dets = self.identity.update(dets, alive)  # identity along tracks
            # how surely a target is seen, along its track: for the claims measured against it only
            as_target = self.presence.update(dets, alive)
        else:
            as_target = dets
        pairs = self._pairs if self.config.relations_for_claims_only else None
        relations = scene_relations(dets, depth=depth, pairs=pairs)
        wanted = list(claims) if claims is not None else [c.id for c in self.kb.claims]
        unknown = [c for c in wanted if not self.kb.has_claim(c)]
        if unknown:
            raise PerceptionError("unknown_claim", f"claims not in task {self.kb.task!r}: {unknown}")
        near = self.config.slot_near_target
        origin = self.config.workpiece_origin
        h, w = rgb.shape[:2]
        anchor = project_point(geometry, origin) if origin is not None else None
        if anchor is not None and not (0 <= anchor[0] < w and 0 <= anchor[1] < h):
            anchor = None  # the fixture is out of view: a box elsewhere says nothing about what is on it
        hidden = [t for t in tracks if t.lost > 0]
        places = self.slot_places
        claim_ev = {}
        for cid in wanted:
            # the target kept along its track only where the claim is measured against a target: the
            # claim about the target itself must see it where it is now (a housing carried to the
            # fixture, its confidence kept from the table, had been read "placed" before it was)
            seen = as_target if cid in self._against_target else dets
            # a part of the family on the target, seen or hidden a moment ago
            occupied = slot_occupied(
                self.kb, cid, [*seen, *hidden], self.config.absence_min_target,
                self.config.occupied_min_confidence,
            )  # fmt: skip
            ev = claim_role_evidence(
                self.kb, cid, seen, slot_near_target=near, absence=self._absence(cid, seen, occupied, t_ns),
                reliability=self.reliability, anchor=anchor, target_full=self.config.target_full,
                slot_place=None if places is None else places.judge(cid, geometry),
            )  # fmt: skip
            claim_ev[cid] = ev.model_copy(update={"slot_occupied": occupied})
        occlusion = len(hidden) / len(tracks) if tracks else 0.0
        ev = Evidence(
            t_ns=int(t_ns),
            frame_index=self._frame,
            image_size=(int(w), int(h)),
            detections=dets,
            tracks=tracks,
            geometry=geometry,
            relations=relations,
            claims=claim_ev,
            embedding=layout_embedding(dets, self.detector.names, w, h),
            occlusion=float(occlusion),
            latency_ms=0.0,
        )
        self._frame += 1
        return ev.model_copy(update={"latency_ms": (time.perf_counter() - t0) * 1000.0})
