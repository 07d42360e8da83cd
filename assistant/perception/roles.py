"""Per-role scores e_tq and supports for a claim's roles, computed from the KB only (DESIGN.md §6).

Each claim names ``entities: {part, target?}``; each role's cue comes from ``kb.role_cues``. The
*slot* of a claim is the best detection of its part or of any of the part's confusable twins (one
slot, whatever identity the detector assigns it); the target is the best detection of the target's
family likewise. Then, with conf the detector confidence:

* ``identity``: score = conf (halved when the box was not seen by the detector), support = the
  part's share of the class probability within its confusable family.
* ``identity_margin``: score = conf x |p(part) - max p(twin)| (within-family, decidability),
  support = 0.5 + 0.5 (p(part) - max p(twin)). With an ``IdentityReliability`` both shares are
  first shrunk toward 1/n by the family's measured reliability (``identity_reliability``).
* ``presence``: score = support = conf of the slot (a part not seen is unobserved, score 0).
* ``inside`` / ``aligned_with`` / ``contacting``: score = min(conf_slot, conf_target), support = the
  scene-graph relation belief; ``gap``: same score, support = 1 - gap belief (a visible gap band
  speaks against seating). Claims without a target are about the part that defines the workpiece
  frame (the base on its fixture): given the pixel of the workpiece origin (``anchor``: the camera's
  pose projects it), their relation roles read whether the part's box holds it, support = 1 inside
  the box grown by ``ANCHOR_MARGIN`` of its size, else exp(-d / (0.1 diag)) for the distance d to
  that box - a housing seen on the table is not on the fixture; no anchor is given when the origin
  projects outside the image (the fixture out of view: in random_1503 of the simulated cell a
  distractor read as the look-alike housing while the camera looked away had the operator told
  "it looks like no housing on the fixture") - and, with ``slot_near_target``,
  the family detection standing for the part is the one with the highest
  ``conf * (0.25 + 0.75 holds)``, as near a target (a look-alike elsewhere is not the one on the
  fixture). Without a pose they read presence (support = conf).

A role whose cue is unobserved gets score 0 and support 0.5 (no evidence either way).

Slot state (``Detection.slot_state``, read from a crop of the frame by ``slot_identity.py``): the
relation roles' support is held back by the belief that the part is in the state its claims assert,
so a gear sitting high on its shaft, whose box lies inside the housing's like an inserted one's, does
not support "inserted". A trusted belief (>= ``STATE_TRUSTED``) caps the support; a lower one only
withholds it (the role is unobserved unless the boxes themselves speak against the claim): the crop
can stop a false "done" but never makes a contradiction of its own. A part far from its target is
not capped (its relation cues already count only as much as it is the claim's part), nor one whose
target carries a later part (a seated lid over the gears: the crop of a gear under it cannot show
how the gear sits, and read it as not inserted).

Slot choice near the target (``slot_near_target=True``; a look-alike lying on the table must not
stand for the part in the slot): the slot is the family detection with the highest
``conf * (0.25 + 0.75 near x inside)``, near being the scene-graph belief that it is close to the
target and inside the share of its box within the target's. The overlap counts because centre
distance alone is loose: a cover lying just beside the housing is about as "near" as the one
seated on it, and a confident reading of the one on the table stood for the seated one (box contact
was not enough either: a corner of the table cover's box touched the housing's).
When even that detection is far from the target (near < ``FAR_NEAR``) or beside it (less than
``SLOT_OVERLAP`` of its box on the target's) it is not in the slot - the same rule says whether a
slot is occupied (``slot_occupied``) and which detection a deficit names (``claim_slot``): its
identity says nothing about the slot (identity roles unobserved), and its relation cues count only
as much as it is the claim's own part (score x the part's share of the family probability). Near the
target, once a crop has read it (``slot_identity.py``: an identity worth acting on), they count as
much as it is the claim's part *or* in the slot (score x max(share, support)): a look-alike lying
beside the housing, read as the other twin, says nothing about a gear hidden in the slot, while the
claim's own part beside it is observed out of its slot. The detector's own shares are too unsure
for that (replayed, it lost agreement and changed no false assertion).

Another slot (``slot_place`` given, from the camera pose: ``slot_geometry.py``): the slot
detection lies on its target but in another of the target's slots (a small gear on the large
gear's shaft): its relation roles are observed against the claim (support 0, score as above); the
boxes cannot see it. Undecided (no allowed yaw says which slot): they are unobserved.

Absence (``absence`` given, claims with a target): a target seen (confidence >=
``Absence.min_target``, default ``ABSENCE_MIN_TARGET``) with no detection of the part's family
in its slot is evidence that the part is not there - the housing with no cover on it shows the
cover is not seated, which the frame decides as surely as a cover seen on the table. Unless the
caller says the part was in its slot a moment ago (``Absence.recent``: it may be hidden behind a
hand, not gone - occlusion must give insufficient, never contradicted), the relation roles are observed against the claim: score =
``Absence.weight`` x how surely the target is seen (below), support 0 (a gap role: the rim shows no
seated part).
Identity roles stay unobserved: nothing in the slot says nothing about who would be in it. A part
that a later step puts on the same target, seen near it, may hide the slot (a seated cover hides the
gears under it): then there is no absence cue, nor while the caller says such a part was seen on
the target a moment ago (``Absence.recent``: a seated cover misread as the housing on one frame had
shown the housing "empty" and "it looks like gear on the wrong shaft" followed about a large gear
inserted under it - random_1208 of the simulated cell). Near is enough here, without the overlap:
a cover held in front of the housing hides the gears from the camera while its box lies mostly
beside the housing's (tried with the overlap rule on seeds 500-509: "it does not look like the
small gear is fully inserted" about an inserted gear).

The target's confidence: how surely the target is seen is its detection confidence over
``TARGET_FULL`` (0.5), at most 1; it caps the score of the part's relation cues and is the absence
cue's score. The detector's confidence in the housing is low on many clear views (0.3-0.5 on a third
of the frames that decide an absent part), and with the raw confidence as the score the empty
housing, or the inserted gear in it, stayed "can't tell" (g+ and g- below 0.35 / 0.45) on views that
decide it. The cue is reliable there: replayed, with its score at 0.3-0.4 the claim was true on
3.0 % of the cover's frames and 0.7 % / 0 % of the small / large gear's, from 0.4 on at most 1.7 %.
Chosen on replays of seeds 1000-1009 and 1100-1109 with the crops on: observable agreement
0.782 -> 0.806 and 0.766 -> 0.783, state latency p50 1.5 -> 0.85 s and 0.6 -> 0.55 s, false support
and false assertions unchanged (0), false contradiction 0.005 -> 0.005 and 0.0046 -> 0.0054. The
absence cue alone (the relation cues on the raw confidence) gave 0.801 and 0.779. A slot seen
filled before (``Absence.filled_before``: its part was seen in it, and not seen away from its
target since) reads its emptiness at the raw confidence: there a missed detection is likelier than
a part taken out. Without that, in random_708 (seeds 700-709 replayed) the inserted large gear went
undetected for 3 s while the camera orbited, the empty slot read at full strength, and the operator
heard "it looks like gear on the wrong shaft"; proposal changes rose 1.57x -> 1.84x the true ones.
With it: no false assertion, 1.57x, agreement 0.794 -> 0.793 (1000 / 1100: 0.806 -> 0.804, 0.783). Tried and dropped:
letting a part's detection below 0.2 leave its slot empty (0.804 / 0.782, but the operator heard
"it does not look like the small gear is fully inserted" about an inserted gear seen at 0.1).

A slot is seen empty (``slot_occupied`` False) only on a target seen from ``ABSENCE_MIN_TARGET``,
as the absence cue: below it, with nothing on it, the slot is not seen (None). A housing glimpsed
at 0.11-0.25 past the hand that carried the large gear had shown the small gear's slot empty; both
slots then "filled" on one frame, which is no arrival, and the operator's bare "no, not in line"
about the large gear went to the small gear (random_1002 of seeds 1000-1009, crops off: false
contradiction 0.207 and a false assertion; replayed with the rule: 0 and none, pooled false
contradiction 0.020 -> 0.005, agreement 0.660 -> 0.662; with the crops on nothing changed).

Why the overlap rule everywhere else (replays with the crops on, ``evaluate live --rescore``): a
part lying beside its target had counted as in its slot, so it blocked the absence cue and refreshed
``Absence.recent``; with the rule, observable agreement on tuning seeds 110-119 rose 0.779 -> 0.790,
on every other replayed set by 0.006-0.032, with false support and false assertions unchanged.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass

import numpy as np

from assistant.perception.identity_reliability import IdentityReliability
from assistant.perception.metrics import box_iou
from assistant.perception.scene_graph import relation_scores
from assistant.perception.slot_geometry import SlotPlace
from kb import TaskKB
from protocols import ClaimEvidence, Detection, RoleEvidence, TrackState

__all__ = [
    "ABSENCE_MIN_TARGET",
    "TARGET_FULL",
    "Absence",
    "claim_role_evidence",
    "claim_slot",
    "covered_by_later_part",
    "part_family",
    "slot_occupied",
]

_UNOBSERVED = RoleEvidence(score=0.0, support=0.5)
ANCHOR_MARGIN = 0.1  # the part's box grown by this share of its size still holds the workpiece origin
FAR_NEAR = 0.35  # near-belief below which a detection is not in the target's slot
FRAGMENT_INSIDE = 0.8  # share of a target-family box inside the target's that makes it a fragment of it
SLOT_OVERLAP = 0.25  # share of a detection's box within the target's below which it is beside it, not on it
# default target confidence from which an empty slot counts as seen empty (tuning seeds 110-119:
# observable agreement 0.678 at 0.6, 0.695 at 0.45, 0.700 at 0.3, false support and contradiction
# unchanged; a faint target gives a faint cue, score = weight x confidence)
ABSENCE_MIN_TARGET = 0.3
# target confidence from which the target counts as surely seen (module docstring: the target's
# confidence; chosen on replays of seeds 1000-1109)
TARGET_FULL = 0.5


@dataclass(frozen=True, slots=True)
class Absence:
    """How much a clearly seen, empty slot counts (module docstring: absence)."""

    weight: float = 1.0
    recent: bool = False  # the part was near the target a moment ago: hidden, not known absent
    min_target: float = ABSENCE_MIN_TARGET  # target confidence from which the slot counts as seen
    # the slot was seen filled before and its part not seen elsewhere since: the cue reads the
    # target's raw confidence (a missed detection is likelier than a part taken out)
    filled_before: bool = False


def _seen(target: Detection, full: float) -> float:
    """How surely the target is seen: its confidence over ``full``, at most 1."""
    return min(1.0, target.confidence / full)


def part_family(kb: TaskKB, part_id: str) -> list[str]:
    """A part and its confusable twins (the labels that may occupy its slot)."""
    try:
        return [part_id, *kb.part(part_id).confusable_with]
    except KeyError:
        return [part_id]


def _best(
    dets: list[Detection], labels: Iterable[str], key: Callable[[Detection], float] | None = None
) -> Detection | None:
    """The family detection with the highest ``key`` (default: confidence)."""
    allowed = set(labels)
    cands = [d for d in dets if d.label in allowed]
    return max(cands, key=key or (lambda d: d.confidence)) if cands else None


def _looks_placed(d: Detection) -> float:
    """The crop's belief that the part is in its asserted state; 1 when no crop was read."""
    return 1.0 if d.slot_state is None else d.slot_state


def _target(dets: list[Detection], labels: Iterable[str]) -> Detection | None:
    """The target's detection: the most confident of its family, weighed by its crop's belief that
    it is in its own asserted state when a crop was read (``slot_state``): a look-alike housing
    lying on the table, read at 0.56 against the fixture's 0.52, had become the target a gear in
    the fixture's housing was measured against ("it looks like gear on the wrong shaft").

    Its box grows to cover the family's boxes that are fragments of the same object (at least
    ``FRAGMENT_INSIDE`` of the smaller box inside the larger): a box of the housing's lower half,
    read at 0.47 against the whole housing's 0.45, had left the small gear in its slot outside the
    target, and the operator heard "it looks like gear on the wrong shaft" (random_1209)."""
    allowed = set(labels)
    best = _best(dets, allowed, key=lambda d: d.confidence * _looks_placed(d))
    if best is None:
        return None
    box = best.box
    for d in dets:
        if d is not best and d.label in allowed and _fragment_of(d.box, best.box):
            box = (min(box[0], d.box[0]), min(box[1], d.box[1]), max(box[2], d.box[2]), max(box[3], d.box[3]))
    return best if box == best.box else best.model_copy(update={"box": box})


def _fragment_of(a: tuple[float, float, float, float], b: tuple[float, float, float, float]) -> bool:
    """Whether one of two boxes lies mostly inside the other: the scene graph's ``inside`` either
    way round reaches ``FRAGMENT_INSIDE`` (the share of the smaller box within the larger)."""
    return max(relation_scores(a, b)["inside"], relation_scores(b, a)["inside"]) >= FRAGMENT_INSIDE


def _slot(
    dets: list[Detection],
    family: list[str],
    target: Detection | None,
    anchor: tuple[float, float] | None = None,
) -> Detection | None:
    """The detection standing for the claim's slot: the family detection with the highest
    ``conf * (0.25 + 0.75 in_place)``, in_place the belief that it is in the target's slot (near and
    overlapping it) or, for a claim without a target, that it holds the workpiece origin ``anchor``
    and, when a crop was read, looks in its asserted state (``slot_state``: a lid lowered onto the
    base, read as the base by the detector, holds the origin too); the most confident one when
    neither is known."""
    allowed = set(family)
    cands = [d for d in dets if d.label in allowed]
    if not cands:
        return None
    if target is not None:

        def in_place(d: Detection) -> float:
            rel = relation_scores(d.box, target.box)
            return rel["near"] * rel["inside"]

    elif anchor is not None:

        def in_place(d: Detection) -> float:
            return _holds(d.box, anchor) * _looks_placed(d)

    else:
        return max(cands, key=lambda d: d.confidence)
    return max(cands, key=lambda d: d.confidence * (0.25 + 0.75 * in_place(d)))


def _holds(box: tuple[float, float, float, float], point: tuple[float, float]) -> float:
    """Belief that ``box`` holds ``point`` (module docstring: claims without a target)."""
    w, h = box[2] - box[0], box[3] - box[1]
    mx, my = ANCHOR_MARGIN * w, ANCHOR_MARGIN * h
    dx = max(box[0] - mx - point[0], 0.0, point[0] - box[2] - mx)
    dy = max(box[1] - my - point[1], 0.0, point[1] - box[3] - my)
    d = (dx * dx + dy * dy) ** 0.5
    return 1.0 if d == 0.0 else float(np.exp(-d / max(0.1 * (w * w + h * h) ** 0.5, 1e-6)))


def _clip(x: float) -> float:
    return float(min(1.0, max(0.0, x)))


def _family_probs(det: Detection, family: list[str]) -> tuple[float, float]:
    """(p(part), max p(twin)) renormalised within the family; falls back to the label when no probs."""
    probs = {lab: det.class_probs.get(lab, 0.0) for lab in family}
    if sum(probs.values()) <= 0:
        probs = {lab: (1.0 if lab == det.label else 0.0) for lab in family}
    total = sum(probs.values()) or 1.0
    own = probs[family[0]] / total
    twin = max((probs[lab] / total for lab in family[1:]), default=0.0)
    return own, twin


def _on_target(box: tuple[float, float, float, float], target: tuple[float, float, float, float]) -> bool:
    """A box in (or over) its target's slot: near the target *and* overlapping it. Near alone is
    loose: a cover lying beside the housing is about as near as the seated one, but its box barely
    overlaps the housing's."""
    rel = relation_scores(box, target)
    return rel["near"] >= FAR_NEAR and rel["inside"] >= SLOT_OVERLAP


def _covered(kb: TaskKB, claim_id: str, detections: list[Detection], tgt: Detection) -> bool:
    """A part that a later step puts on the same target is seen on it: it may hide this claim's part
    (a seated cover hides the gears under it), so the empty slot is not seen."""
    later = _later_parts(kb, claim_id)
    return any(d.label in later and relation_scores(d.box, tgt.box)["near"] >= FAR_NEAR for d in detections)


def covered_by_later_part(kb: TaskKB, claim_id: str, detections: list[Detection]) -> bool:
    """A part that a later step puts on this claim's target is seen on its best detection (the
    claim's part may be hidden under it: no absence cue)."""
    target = kb.claim(claim_id).entities.get("target")
    tgt = _target(detections, part_family(kb, target)) if target else None
    return tgt is not None and _covered(kb, claim_id, detections, tgt)


def _under_later_part(kb: TaskKB, claim_id: str, detections: list[Detection], slot: Detection) -> bool:
    """A part that a later step puts on the same target covers most of the slot's box (a lid over
    the gears): the crop of the slot sees the lid."""
    later = _later_parts(kb, claim_id)
    return any(d.label in later and relation_scores(slot.box, d.box)["inside"] >= 0.5 for d in detections)


def _later_parts(kb: TaskKB, claim_id: str) -> set[str]:
    """The parts (and their look-alikes) that later steps put on this claim's target."""
    step = kb.step_of_claim(claim_id)
    target = kb.claim(claim_id).entities.get("target")
    if step is None or target is None:
        return set()
    order = kb.step_order()
    later: set[str] = set()
    for sid in order[order.index(step.id) + 1 :]:
        for cid in kb.step(sid).claims:
            entities = kb.claim(cid).entities
            if entities.get("target") == target and entities.get("part"):
                later.update(part_family(kb, entities["part"]))
    return later


def claim_slot(
    kb: TaskKB, claim_id: str, detections: list[Detection]
) -> tuple[Detection | None, Detection | None]:
    """(slot, target): the detection standing for the claim's part - the family detection nearest
    its target (module docstring: slot choice near the target), None when it lies far from the
    target - and the target's best detection (None for a claim without a target or not seen)."""
    entities = kb.claim(claim_id).entities
    part, target = entities.get("part"), entities.get("target")
    tgt = _target(detections, part_family(kb, target)) if target else None
    if part is None:
        return None, tgt
    slot = _slot(detections, part_family(kb, part), tgt)
    if slot is not None and tgt is not None and not _on_target(slot.box, tgt.box):
        slot = None
    return slot, tgt


def slot_occupied(
    kb: TaskKB,
    claim_id: str,
    boxes: Iterable[Detection | TrackState],
    min_target: float = ABSENCE_MIN_TARGET,
    min_part: float = 0.0,
) -> bool | None:
    """Whether a box of the claim's part family lies on its target's best detection (None: the
    claim has no target, or the target is not seen, or seen below ``min_target`` with nothing on
    it - a housing glimpsed past the hand that carries a part does not show its slots empty). A
    detection of the family below ``min_part`` does not fill the slot (tracks always do)."""
    claim = kb.claim(claim_id)
    part, target = claim.entities.get("part"), claim.entities.get("target")
    if part is None or target is None:
        return None
    boxes = list(boxes)
    tgt = _target([b for b in boxes if isinstance(b, Detection)], part_family(kb, target))
    if tgt is None:
        return None
    family = set(part_family(kb, part))
    if any(
        b.label in family
        and (not isinstance(b, Detection) or b.confidence >= min_part)
        and _on_target(b.box, tgt.box)
        for b in boxes
    ):
        return True
    return False if tgt.confidence >= min_target else None


def claim_role_evidence(
    kb: TaskKB,
    claim_id: str,
    detections: list[Detection],
    *,
    slot_near_target: bool = False,
    absence: Absence | None = None,
    reliability: IdentityReliability | None = None,
    anchor: tuple[float, float] | None = None,
    target_full: float = TARGET_FULL,
    slot_place: Callable[[tuple[float, float, float, float]], SlotPlace | None] | None = None,
) -> ClaimEvidence:
    """Role evidence for every role of one claim; ``reliability`` shrinks the identity shares of a
    look-alike family the detector cannot tell apart (``identity_reliability``); a target detected
    from ``target_full`` on counts as surely seen (module docstring: the target's confidence);
    ``slot_place`` says from the camera pose which of the target's slots a box on it lies in
    (module docstring: another slot)."""
    claim = kb.claim(claim_id)
    part = claim.entities.get("part")
    target = claim.entities.get("target")
    roles: dict[str, RoleEvidence] = {}
    if part is None:
        return ClaimEvidence(roles={r: _UNOBSERVED for r in claim.roles()})
    family = part_family(kb, part)
    tgt = _target(detections, part_family(kb, target)) if target else None
    origin = anchor if target is None else None  # the workpiece origin places only claims without a target
    slot = _slot(detections, family, tgt, origin) if slot_near_target else _best(detections, family)
    rel = relation_scores(slot.box, tgt.box) if slot is not None and tgt is not None else None
    far = slot_near_target and slot is not None and tgt is not None and not _on_target(slot.box, tgt.box)
    place = (
        slot_place(slot.box)
        if slot_place is not None and slot is not None and tgt is not None and not far
        else None
    )
    misplaced = place == "other"
    if (
        absence is not None
        and not absence.recent
        and tgt is not None
        and tgt.confidence >= absence.min_target
        and (slot is None or far)
        and not _covered(kb, claim_id, detections, tgt)
    ):
        seen = tgt.confidence if absence.filled_before else _seen(tgt, target_full)
        empty = RoleEvidence(score=_clip(absence.weight * seen), support=0.0)
        for role in claim.roles():
            cue = kb.role_cues.get(role)
            relation = cue is not None and cue not in ("identity", "identity_margin", "presence")
            roles[role] = empty if relation else _UNOBSERVED
        return ClaimEvidence(roles=roles)
    at_origin = (
        _holds(slot.box, anchor) if slot is not None and target is None and anchor is not None else None
    )
    if slot is None:
        state = None
    elif target is None:
        state = slot.slot_state  # the base at the origin was chosen by its own crop (``_slot``)
    else:
        state = _pooled_state(slot, [d for d in detections if d.label in set(family)])
    if state is not None and slot is not None and _under_later_part(kb, claim_id, detections, slot):
        state = None  # a later part over this one hides how it sits
    for role in claim.roles():
        cue = kb.role_cues.get(role)
        if slot is None or cue is None:
            roles[role] = _UNOBSERVED
            continue
        conf = slot.confidence * (1.0 if slot.identity_safe else 0.5)
        own, twin = _family_probs(slot, family)
        if reliability is not None:
            own, twin = reliability.shrink(part, own, twin, len(family))
        if far and cue in ("identity", "identity_margin"):
            roles[role] = _UNOBSERVED  # not in the slot: says nothing about who is in it
        elif cue == "identity":
            roles[role] = RoleEvidence(score=_clip(conf), support=_clip(own))
        elif cue == "identity_margin":
            roles[role] = RoleEvidence(
                score=_clip(conf * abs(own - twin)), support=_clip(0.5 + 0.5 * (own - twin))
            )
        elif target is None and cue != "presence" and at_origin is not None:
            roles[role] = _state_capped(_clip(conf), at_origin, state, far)
        elif cue == "presence" or target is None:
            roles[role] = RoleEvidence(score=_clip(conf), support=_clip(slot.confidence))
        elif tgt is None or rel is None or place == "undecided":
            roles[role] = _UNOBSERVED
        else:
            belief = rel["gap"] if cue == "gap" else rel[cue]
            support = 1.0 - belief if cue == "gap" else belief
            if misplaced:
                support = 0.0  # on its target, but in another of its slots
            # far from the target, or near it but neither the claim's part nor in the slot (a
            # look-alike beside the housing, told apart by its crop): its relation cues count as much
            # as they concern the slot
            weight = own if far else (max(own, support) if slot.slot_state is not None else 1.0)
            score = _clip(min(conf, _seen(tgt, target_full)) * weight)
            roles[role] = _state_capped(score, support, state, far)
    return ClaimEvidence(roles=roles)


SAME_PART_IOU = 0.3  # family detections overlapping the slot this much are boxes of the same part


def _pooled_state(slot: Detection, family_dets: list[Detection]) -> float | None:
    """The slot's state belief: the confidence-weighted mean of ``slot_state`` over the family
    detections that overlap the slot's box by ``SAME_PART_IOU`` (the detector often leaves two boxes
    on one part, and their crops can read it differently: 0.98 and 0.31 for one inserted gear);
    None when no crop was read."""
    same = [
        d for d in family_dets
        if d.slot_state is not None
        and (d is slot or float(box_iou(np.array([d.box]), np.array([slot.box]))[0, 0]) >= SAME_PART_IOU)
    ]  # fmt: skip
    weight = sum(d.confidence for d in same)
    if not same or weight <= 0:
        return slot.slot_state
    return sum(d.confidence * d.slot_state for d in same) / weight


STATE_TRUSTED = 0.8  # a crop's state belief at least this high lets the boxes' support through


def _state_capped(score: float, support: float, state: float | None, far: bool) -> RoleEvidence:
    """A relation role, held back by the slot's state belief when a crop was read
    (``Detection.slot_state``, pooled over the part's boxes): boxes cannot see a part sitting high
    in its slot, the crop can. Below ``STATE_TRUSTED`` the crop only *withholds* support - a role
    whose boxes say yes becomes unobserved, one whose boxes say no keeps the boxes' evidence - and
    never makes a contradiction of its own: crops of views it was not trained on (the front edge of
    a gear under the lid, read "not inserted" at 0.01) had told operators a placed gear was not."""
    if state is None or far:
        return RoleEvidence(score=score, support=_clip(support))
    if state >= STATE_TRUSTED:
        return RoleEvidence(score=score, support=_clip(min(support, state)))
    return RoleEvidence(score=score, support=_clip(support)) if support <= 0.5 else _UNOBSERVED
