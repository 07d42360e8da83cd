"""Which part the operator has in hand: parts lifted out of view, seen in the evidence stream.

"Which part am I holding?" is about the part in the operator's hand, and a hand that grips a part
hides most of it. In the simulated cell's demo session the small gear vanished under the hand 3 s
before the question while the cover lay in plain view on the table, and the answer named the cover
(the most confident loose detection). There is no hand detector; what says a part is in hand is
that it was *lifted*, read from the tracker's tracks (``Detection.track_id``), not from labels: the
top label of a look-alike flips between twins, and two twins often lie side by side.

A track seen on at least ``rest_frames`` frames in a row stops being seen for ``lost_frames``
frames while another track stays in view (the camera did not look away), its last box clear of the
image border by ``border`` of the image size (it did not leave the view). It counts as in hand for
``hold_s`` after it vanished, until it is accounted for: its track comes back; a detection of its
family appears where it lay (its last centre moved by the median shift of the tracks seen then and
now, within ``back_within`` of its box diagonal - the tracker gives a part seen again after a while
a new id); a part at least its size now lies over that place (the cover lowered onto the housing
hides it); or its family's slot fills that was empty when it vanished (it was put in place).

The engine also reads it for the claims (``ReasoningConfig.hold_while_in_hand``): while a part of a
claim's family is in hand, an empty slot does not contradict that claim (``holds_part_of``).

Choices: a lifted track is read as the most confident of its last ``rest_frames`` detections, and
the responder hedges that reading like any other. A detection counts from ``min_confidence``. A
track last seen in its slot (a claim of its part reads ``slot_occupied`` and the track's centre lies
on that claim's target) that vanishes is hidden by the next part (a seated cover hides the gears),
not lifted. The latest lift comes first; the responder takes the first whose step is not complete,
before the most confident loose part in view.

Asked on every frame of the replayed streams of seeds 1000-1009 (crops on; the tuning set of this
module; ``evaluate live`` reports it as ``identity_probe``), the answer named the carried part on
0 of 345 named answers while a part was carried without this memory, 60 % of 411 with it; with no
carry, 85 % and 84 % named a loose part in view.
**Out of sight** (``out_of_sight``): most lifts go unseen - the part was seen too briefly to be at
rest, near the border, or the whole view changed - and then the answer fell to the most confident
loose part in view, which is never the one in hand (the simulated hand hides what it grips). So a
part seen within ``out_of_sight_s`` (4 s) and not since is kept; the responder takes it only when
it is a part of the step at hand (the one the operator needs next), after any lifted part and
before the table, and says it as an inference ("most likely holding ... it left my view"). Tuning
replays of seeds 1000-1009: named answers right while a part was carried 0.60 (236 of 396) ->
0.88 (404 of 459), with nothing carried 0.84 -> 0.85 (window 2 s: 0.82 / 0.85; 6 s: 0.88 / 0.85).
Any out-of-sight part rather than the step's: with nothing carried 0.78 (a part flickering out of
view is not in hand).

**On target** (``on_target``): the claims whose part's family has a box centred on a box of the
target's family on the latest frame - the part is on the workpiece, in its slot or not. The engine
reads it to tell a step not done yet from one done wrong (``SessionView.not_placed_yet``): a gear on
the other shaft reads its own slot empty, but it has been put in.

Tried and dropped: every rest frame read from 0.5 (carries 0.45: a part whose reading wavers was
never lifted; a base part half hidden by the work on it is accounted for by the part over it
instead); ``back_within`` 0.8 (0.48); a *carried* cue (a track moving against the median shift of
the scene), which fired on 4 frames, none of them a carry - the simulated hand hides what it grips.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import numpy as np

from assistant.reasoning.config import HandlingConfig
from kb import TaskKB
from protocols import Detection, Evidence

__all__ = ["HeldPart", "HeldParts"]

_Point = tuple[float, float]


@dataclass(frozen=True, slots=True)
class HeldPart:
    """The part most likely in the operator's hand, as the detector read it."""

    label: str
    confidence: float
    identity_margin: float
    since: float  # session clock: when the part vanished


@dataclass
class _Track:
    family: str
    rest: int = 0  # consecutive frames seen
    missing: int = 0  # consecutive frames not seen
    recent: deque[Detection] = field(default_factory=deque)  # its last detections
    centre: _Point = (0.0, 0.0)  # on the last frame it was seen
    diagonal: float = 1.0
    clear: bool = False  # its last box lay clear of the image border
    in_slot: bool = False  # last seen on the target of a claim of its part that read its slot occupied
    gone_at: float = 0.0  # the first frame it was not seen
    scene: dict[int, _Point] = field(default_factory=dict)  # other tracks' centres when it vanished
    slot_was_filled: bool = False  # its family's slot was occupied when it vanished
    lifted_at: float | None = None


def _centre(box: tuple[float, float, float, float]) -> _Point:
    return (box[0] + box[2]) / 2.0, (box[1] + box[3]) / 2.0


def _inside(point: _Point, box: tuple[float, float, float, float]) -> bool:
    return box[0] <= point[0] <= box[2] and box[1] <= point[1] <= box[3]


def _diagonal(box: tuple[float, float, float, float]) -> float:
    return max(1.0, float(np.hypot(box[2] - box[0], box[3] - box[1])))


class HeldParts:
    """Per track: seen, or lifted out of view a moment ago (session clock, s)."""

    def __init__(self, kb: TaskKB, config: HandlingConfig | None = None) -> None:
        self.config = config or HandlingConfig()
        self._family_of = {p.id: min({p.id, *p.confusable_with}) for p in kb.parts}
        self._slot_of_claim = {  # claim -> (its part's family, its target's family)
            c.id: (self._family_of[c.entities["part"]], self._family_of[c.entities["target"]])
            for c in kb.claims
            if c.entities.get("part") in self._family_of and c.entities.get("target") in self._family_of
        }
        self._tracks: dict[int, _Track] = {}
        self._last_seen: dict[str, tuple[float, Detection]] = {}  # label -> its latest sighting
        self._latest = float("-inf")  # the latest frame's time
        self._on_target: frozenset[str] = frozenset()  # claims whose part family lies on the target
        self._faint_on_target: frozenset[str] = frozenset()  # the same at any part confidence

    def update(self, evidence: Evidence, t: float) -> None:
        cfg = self.config
        self._latest = t
        sure = [
            d
            for d in evidence.detections
            if d.label in self._family_of and d.confidence >= cfg.min_confidence
        ]
        for d in sure:
            last = self._last_seen.get(d.label)
            if last is None or last[0] < t or d.confidence > last[1].confidence:
                self._last_seen[d.label] = (t, d)
        known = [d for d in evidence.detections if d.label in self._family_of]
        self._on_target = self._boxed_on_target(sure, sure)
        self._faint_on_target = self._boxed_on_target(known, sure)
        seen: dict[int, Detection] = {}
        for d in sure:
            if d.track_id is None:
                continue
            if d.track_id not in seen or d.confidence > seen[d.track_id].confidence:
                seen[d.track_id] = d
        targets: dict[str, list[Detection]] = {}
        for d in seen.values():
            targets.setdefault(self._family_of[d.label], []).append(d)
        filled: dict[str, list[Detection]] = {}  # part family -> the targets its occupied slots are on
        for cid, ev in evidence.claims.items():
            if ev.slot_occupied and cid in self._slot_of_claim:
                part, target = self._slot_of_claim[cid]
                filled.setdefault(part, []).extend(targets.get(target, []))
        now = {tid: _centre(d.box) for tid, d in seen.items()}
        w, h = evidence.image_size
        for tid, d in seen.items():
            tr = self._tracks.setdefault(tid, _Track(self._family_of[d.label]))
            tr.rest, tr.missing, tr.lifted_at = tr.rest + 1, 0, None
            tr.recent.append(d)
            while len(tr.recent) > cfg.rest_frames:
                tr.recent.popleft()
            tr.centre, tr.diagonal = now[tid], _diagonal(d.box)
            tr.clear = self._clear(d.box, w, h)
            cx, cy = now[tid]
            tr.in_slot = any(
                tgt.box[0] <= cx <= tgt.box[2] and tgt.box[1] <= cy <= tgt.box[3]
                for tgt in filled.get(tr.family, [])
            )
        for tid, tr in list(self._tracks.items()):
            if tid in seen:
                continue
            tr.missing += 1
            if tr.missing == 1:
                at_rest, tr.rest, tr.gone_at = tr.rest >= cfg.rest_frames, 0, t
                tr.scene, tr.slot_was_filled = dict(now), tr.family in filled
                if not (at_rest and tr.clear and not tr.in_slot):
                    tr.recent.clear()  # not a lift: a flicker, a part leaving the view, or hidden in its slot
            if tr.missing == cfg.lost_frames:
                if tr.recent and seen:
                    tr.lifted_at = tr.gone_at
                else:
                    tr.recent.clear()  # everything went out of view: the camera looked away
            placed = tr.family in filled and not tr.slot_was_filled
            if tr.lifted_at is not None and (placed or self._back(tr, seen, now)):
                tr.lifted_at = None
                tr.recent.clear()
            if t - tr.gone_at > cfg.hold_s:
                del self._tracks[tid]

    def _boxed_on_target(self, parts: list[Detection], targets: list[Detection]) -> frozenset[str]:
        """Claims whose part family has a box in ``parts`` centred inside a box of its target's
        family in ``targets``."""
        return frozenset(
            cid
            for cid, (part, target) in self._slot_of_claim.items()
            if any(
                self._family_of[p.label] == part
                and any(
                    self._family_of[g.label] == target and _inside(_centre(p.box), g.box)
                    for g in targets
                    if g is not p
                )
                for p in parts
            )
        )

    def _back(self, tr: _Track, seen: dict[int, Detection], now: dict[int, _Point]) -> bool:
        """Where the lifted track lay (its last centre, the scene's shift since applied), a detection
        of its family is seen again, or a larger part of another family now lies over it (a cover
        lowered onto the housing hides it)."""
        common = [np.subtract(now[o], c) for o, c in tr.scene.items() if o in now]
        shift = np.median(np.array(common), axis=0) if common else np.zeros(2)
        ex, ey = np.add(tr.centre, shift)
        reach = self.config.back_within * tr.diagonal
        for tid, d in seen.items():
            if self._family_of[d.label] == tr.family:
                if np.hypot(now[tid][0] - ex, now[tid][1] - ey) <= reach:
                    return True
            elif (
                _diagonal(d.box) >= tr.diagonal and d.box[0] <= ex <= d.box[2] and d.box[1] <= ey <= d.box[3]
            ):
                return True
        return False

    def _clear(self, box: tuple[float, float, float, float], w: int, h: int) -> bool:
        if w <= 0 or h <= 0:
            return True
        mx, my = self.config.border * w, self.config.border * h
        return box[0] > mx and box[1] > my and box[2] < w - mx and box[3] < h - my

    def held(self, t: float) -> tuple[HeldPart, ...]:
        """Parts lifted within ``hold_s`` and not accounted for since, the latest first."""
        lifted = sorted(
            (
                (tr.lifted_at, tid)
                for tid, tr in self._tracks.items()
                if tr.lifted_at is not None and tr.recent and t - tr.lifted_at <= self.config.hold_s
            ),
            reverse=True,
        )
        out = []
        for when, tid in lifted:
            d = max(self._tracks[tid].recent, key=lambda r: r.confidence)
            out.append(HeldPart(d.label, d.confidence, d.identity_margin, when))
        return tuple(out)

    def on_target(self) -> frozenset[str]:
        """Claims (with a part and a target) whose part's family is boxed on the target on the
        latest frame, the box's centre inside a box of the target's family: the part is on the
        workpiece, maybe in another slot or a look-alike - work done, if perhaps done wrong."""
        return self._on_target

    def faint_on_target(self) -> frozenset[str]:
        """As :meth:`on_target`, with the part's box read at any confidence (the target's from
        ``min_confidence``): a part in its slot read too faintly to fill it may still be there."""
        return self._faint_on_target

    def out_of_sight(self, t: float) -> tuple[HeldPart, ...]:
        """Parts seen within ``out_of_sight_s`` but not on the latest frame, the latest seen first
        (each as its last detection read it). Whether or not a lift was seen: the responder takes
        one only when it belongs to the step at hand (module docstring)."""
        window = self.config.out_of_sight_s
        gone = sorted(
            ((when, label) for label, (when, _) in self._last_seen.items()
             if when < self._latest and t - when <= window),
            reverse=True,
        )  # fmt: skip
        out = []
        for when, label in gone:
            d = self._last_seen[label][1]
            out.append(HeldPart(label, d.confidence, d.identity_margin, when))
        return tuple(out)

    def holds_part_of(self, claim_id: str, t: float) -> bool:
        """A part of the claim's family is in hand (``held``): it may be going into its slot
        behind the hand right now."""
        family = self._slot_of_claim.get(claim_id, (None, None))[0]
        return family is not None and any(self._family_of.get(p.label) == family for p in self.held(t))

    def reset(self) -> None:
        self._tracks.clear()
        self._last_seen.clear()
        self._latest = float("-inf")
        self._on_target = frozenset()
