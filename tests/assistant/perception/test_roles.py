"""Role scores from the KB on hand-made detections: task-agnostic cues move the right way."""

from __future__ import annotations

import pytest

from assistant.perception import claim_role_evidence, part_family
from assistant.perception.roles import TARGET_FULL, Absence, claim_slot, slot_occupied
from kb import load_kb, shipped_task
from protocols import Detection

KB = load_kb(shipped_task("gearbox"))
HOUSING = Detection(label="housing_t5", class_id=0, box=(100, 100, 220, 170), confidence=0.9)


def _gear(label: str, box, p_right: float, conf: float = 0.8) -> Detection:
    probs = dict.fromkeys((p.id for p in KB.parts), 0.0)
    probs["large_gear_t3"], probs["large_gear_t7"] = p_right, 1.0 - p_right
    return Detection(label=label, class_id=4, box=box, confidence=conf, class_probs=probs)


def test_family_is_part_and_twins() -> None:
    assert part_family(KB, "large_gear_t3") == ["large_gear_t3", "large_gear_t7"]


def test_identity_support_and_margin_follow_the_class_distribution() -> None:
    inside = (150, 110, 200, 140)
    right = claim_role_evidence(KB, "large_gear_inserted", [HOUSING, _gear("large_gear_t3", inside, 0.9)])
    twin = claim_role_evidence(KB, "large_gear_inserted", [HOUSING, _gear("large_gear_t7", inside, 0.2)])
    ident = "identity_disambiguation"
    assert right.roles[ident].support > 0.8 > 0.3 > twin.roles[ident].support
    assert right.roles[ident].score == twin.roles[ident].score  # equally observed, different support
    # the twin's own claim reads the same slot the other way round
    other = claim_role_evidence(KB, "large_gear_t7_inserted", [HOUSING, _gear("large_gear_t7", inside, 0.2)])
    assert other.roles[ident].support > 0.7
    assert KB.role_cues["claim_disambiguation"] == "identity_margin"
    housing_claim = claim_role_evidence(KB, "housing_placed", [HOUSING])
    assert housing_claim.roles["claim_disambiguation"].score > 0.5  # no twin probability: decidable


def test_relation_roles_follow_the_state() -> None:
    inserted = claim_role_evidence(
        KB, "large_gear_inserted", [HOUSING, _gear("large_gear_t3", (150, 110, 200, 140), 0.9)]
    )
    on_table = claim_role_evidence(
        KB, "large_gear_inserted", [HOUSING, _gear("large_gear_t3", (250, 180, 290, 200), 0.9)]
    )
    for role in ("insertion", "containment"):
        assert inserted.roles[role].support > on_table.roles[role].support
        assert inserted.roles[role].score > 0.5 and on_table.roles[role].score > 0.5  # both observed


def test_a_target_detected_from_target_full_on_counts_as_surely_seen() -> None:
    """The relation cues' score is capped by how surely the target is seen: its confidence over
    TARGET_FULL, at most 1 (``target_full=1``: the raw confidence, the earlier rule)."""
    gear = _gear("large_gear_t3", (150, 110, 200, 140), 0.9, conf=0.9)
    for conf in (0.3, 0.45, 0.9):
        housing = HOUSING.model_copy(update={"confidence": conf})
        ev = claim_role_evidence(KB, "large_gear_inserted", [housing, gear])
        raw = claim_role_evidence(KB, "large_gear_inserted", [housing, gear], target_full=1.0)
        for role in ("insertion", "containment"):
            assert ev.roles[role].score == pytest.approx(min(0.9, conf / TARGET_FULL))
            assert raw.roles[role].score == pytest.approx(min(0.9, conf))
            assert ev.roles[role].support == raw.roles[role].support  # how much it favours: unchanged


def test_gap_role_speaks_against_seating_when_a_gap_is_visible() -> None:
    cover = Detection(label="cover_t5", class_id=6, box=(100, 60, 220, 90), confidence=0.9)
    raised = Detection(label="cover_t5", class_id=6, box=(100, 50, 220, 80), confidence=0.9)
    base = Detection(label="housing_t5", class_id=0, box=(100, 90, 220, 140), confidence=0.9)
    seated = claim_role_evidence(KB, "cover_seated", [cover, base]).roles["gap_visibility"]
    gap = claim_role_evidence(KB, "cover_seated", [raised, base]).roles["gap_visibility"]
    assert seated.support > gap.support
    assert seated.score == gap.score > 0.5


def test_missing_part_is_unobserved() -> None:
    ev = claim_role_evidence(KB, "cover_seated", [HOUSING])
    assert all(r.score == 0.0 and r.support == 0.5 for r in ev.roles.values())


def test_slot_near_target_ignores_a_look_alike_lying_elsewhere() -> None:
    in_slot = _gear("large_gear_t3", (150, 110, 200, 140), 0.55, conf=0.5)
    twin_on_table = _gear("large_gear_t7", (600, 400, 650, 440), 0.1, conf=0.95)
    dets = [HOUSING, in_slot, twin_on_table]
    plain = claim_role_evidence(KB, "large_gear_inserted", dets)
    near = claim_role_evidence(KB, "large_gear_inserted", dets, slot_near_target=True)
    # by confidence the far twin stands for the slot, and says "not inserted"
    assert plain.roles["insertion"].support < 0.2
    # near the target the part in the slot is read: inserted
    assert near.roles["insertion"].support > 0.8


def test_slot_near_target_prefers_the_part_overlapping_it_over_a_confident_one_just_beside() -> None:
    # boxes of a seated cover read faintly and its twin lying on the table just left of the housing
    # (seen on the simulated cell): by centre distance both are near, only one overlaps the housing
    housing = Detection(label="housing_t5", class_id=0, box=(157, 148, 316, 244), confidence=0.7)
    probs = dict.fromkeys((p.id for p in KB.parts), 0.0)
    seated = Detection(
        label="cover_t5", class_id=6, box=(181, 113, 320, 219), confidence=0.5,
        class_probs={**probs, "cover_t5": 0.6, "cover_t6": 0.4},
    )  # fmt: skip
    beside = Detection(
        label="cover_t6", class_id=7, box=(2, 123, 138, 222), confidence=0.97,
        class_probs={**probs, "cover_t5": 0.0005, "cover_t6": 0.9995},
    )  # fmt: skip
    ev = claim_role_evidence(KB, "cover_seated", [housing, seated, beside], slot_near_target=True)
    assert ev.roles["identity_disambiguation"].support == pytest.approx(0.6)  # the seated one is read
    assert ev.roles["contact"].support == 1.0
    alone = claim_role_evidence(KB, "cover_seated", [housing, beside], slot_near_target=True)
    assert alone.roles["gap_visibility"].support == 0.0  # beside the housing: a gap, not a seat


def test_slot_near_target_far_part_says_nothing_about_identity() -> None:
    far_twin = _gear("large_gear_t7", (600, 400, 650, 440), 0.1, conf=0.95)
    ev = claim_role_evidence(KB, "large_gear_inserted", [HOUSING, far_twin], slot_near_target=True)
    assert ev.roles["identity_disambiguation"].score == 0.0
    # its relation cues count only as much as it is the claim's own part (p = 0.1)
    assert ev.roles["insertion"].score < 0.1


def test_a_clearly_seen_empty_slot_observes_the_relation_roles_against_the_claim() -> None:
    from assistant.perception import Absence

    claim = KB.claim("large_gear_inserted")
    empty = claim_role_evidence(KB, claim.id, [HOUSING], slot_near_target=True, absence=Absence())
    for role in claim.roles():
        ev = empty.roles[role]
        if KB.role_cues[role] in ("identity", "identity_margin"):
            assert ev.score == 0.0  # nothing in the slot says nothing about who would be in it
        else:  # a housing seen at 0.9 is seen surely (from TARGET_FULL on)
            assert ev.score == 1.0 and ev.support == 0.0
    # the same frame without the cue, or with the part seen in its slot a moment ago (hidden, not
    # gone), or with a faint target: nothing is observed
    for absence, target in ((None, HOUSING), (Absence(recent=True), HOUSING),
                            (Absence(), HOUSING.model_copy(update={"confidence": 0.25}))):  # fmt: skip
        ev = claim_role_evidence(KB, claim.id, [target], slot_near_target=True, absence=absence)
        assert all(r.score == 0.0 for r in ev.roles.values())
    # a target seen at 0.4 counts from the default 0.3 on, not from a stricter 0.6; its cue is
    # 0.4 / TARGET_FULL, or the raw confidence with target_full 1
    dim = HOUSING.model_copy(update={"confidence": 0.4})
    ev = claim_role_evidence(KB, claim.id, [dim], slot_near_target=True, absence=Absence())
    assert max(r.score for r in ev.roles.values()) == pytest.approx(0.4 / TARGET_FULL)
    raw = claim_role_evidence(KB, claim.id, [dim], slot_near_target=True, absence=Absence(), target_full=1.0)
    assert max(r.score for r in raw.roles.values()) == pytest.approx(0.4)
    strict = claim_role_evidence(KB, claim.id, [dim], slot_near_target=True, absence=Absence(min_target=0.6))
    assert all(r.score == 0.0 for r in strict.roles.values())


def test_a_later_part_on_the_target_hides_the_slot() -> None:
    """A seated cover (a later step's part on the same target) may hide the gears: no absence cue."""
    from assistant.perception import Absence

    cover = Detection(label="cover_t5", class_id=6, box=(100, 95, 220, 130), confidence=0.9)
    ev = claim_role_evidence(
        KB, "large_gear_inserted", [HOUSING, cover], slot_near_target=True, absence=Absence()
    )
    assert all(r.score == 0.0 for r in ev.roles.values())
    # the cover itself (the last step) has nothing after it: its empty slot is seen
    ev = claim_role_evidence(KB, "cover_seated", [HOUSING], slot_near_target=True, absence=Absence())
    assert ev.roles["gap_visibility"].score > 0.5 and ev.roles["gap_visibility"].support == 0.0


def test_a_part_far_from_its_target_with_absence_reads_as_not_in_the_slot() -> None:
    from assistant.perception import Absence

    far = _gear("large_gear_t3", (280, 200, 310, 220), 0.9)
    ev = claim_role_evidence(
        KB, "large_gear_inserted", [HOUSING, far], slot_near_target=True, absence=Absence()
    )
    assert ev.roles["insertion"].support == 0.0 and ev.roles["insertion"].score > 0.5
    assert ev.roles["identity_disambiguation"].score == 0.0


def test_a_claim_without_a_target_reads_the_workpiece_origin_when_the_camera_is_posed() -> None:
    # the housing's box holds the projected workpiece origin only when it is on the fixture
    on_fixture = Detection(label="housing_t5", class_id=0, box=(160, 135, 320, 260), confidence=0.7)
    on_table = Detection(label="housing_t5", class_id=0, box=(185, 55, 300, 140), confidence=0.7)
    origin = (240.0, 194.0)
    placed = claim_role_evidence(KB, "housing_placed", [on_fixture], slot_near_target=True, anchor=origin)
    away = claim_role_evidence(KB, "housing_placed", [on_table], slot_near_target=True, anchor=origin)
    blind = claim_role_evidence(KB, "housing_placed", [on_table], slot_near_target=True)
    assert placed.roles["containment"].support == 1.0 == placed.roles["contact"].support
    assert away.roles["containment"].support < 0.1 and away.roles["contact"].support < 0.1
    assert blind.roles["containment"].support == pytest.approx(0.7)  # no pose: presence, as before
    # a confident look-alike elsewhere does not stand for the housing on the fixture
    twin = Detection(label="housing_t6", class_id=1, box=(145, 33, 277, 140), confidence=0.6)
    faint = on_fixture.model_copy(update={"confidence": 0.25})
    both = claim_role_evidence(KB, "housing_placed", [twin, faint], slot_near_target=True, anchor=origin)
    assert both.roles["containment"].support == 1.0


def test_a_slot_state_read_from_the_crop_withholds_the_relation_roles_not_the_identity() -> None:
    inside = (150, 110, 200, 140)
    seated = _gear("large_gear_t3", inside, 0.9)
    high = seated.model_copy(update={"slot_state": 0.1})  # the crop sees it sitting high on its shaft
    sure = seated.model_copy(update={"slot_state": 0.95})
    base = claim_role_evidence(KB, "large_gear_inserted", [HOUSING, seated], slot_near_target=True)
    held = claim_role_evidence(KB, "large_gear_inserted", [HOUSING, high], slot_near_target=True)
    kept = claim_role_evidence(KB, "large_gear_inserted", [HOUSING, sure], slot_near_target=True)
    assert base.roles["insertion"].support > 0.9
    for role, ev in held.roles.items():
        if KB.role_cues[role] in ("identity", "identity_margin"):
            assert ev == base.roles[role]  # who is in the slot: not the state's business
        else:  # the boxes say yes, the crop doubts it: no support, and no contradiction either
            assert ev.score == 0.0 and ev.support == 0.5
    assert kept.roles["insertion"].support == pytest.approx(min(base.roles["insertion"].support, 0.95))


def test_a_doubting_crop_keeps_what_the_boxes_say_against_the_claim() -> None:
    beside = (225, 110, 275, 140)  # just right of the housing, not in it
    gear = _gear("large_gear_t3", beside, 0.9).model_copy(update={"slot_state": 0.1})
    plain = _gear("large_gear_t3", beside, 0.9)
    ev = claim_role_evidence(KB, "large_gear_inserted", [HOUSING, gear], slot_near_target=True)
    base = claim_role_evidence(KB, "large_gear_inserted", [HOUSING, plain], slot_near_target=True)
    assert base.roles["containment"].support < 0.5 and base.roles["containment"].score > 0.5
    kept = ev.roles["containment"]  # observed against the claim, as the boxes read it
    assert kept.support == base.roles["containment"].support and kept.score > 0.5


def test_a_look_alike_beside_the_target_says_nothing_about_the_slot() -> None:
    beside = (225, 110, 275, 140)  # near the housing, not in it
    read = {"slot_state": 0.1}  # a crop read them (and, beside the slot, doubts they are inserted)
    twin = _gear("large_gear_t7", beside, 0.02, conf=0.9).model_copy(update=read)  # the other gear
    own = _gear("large_gear_t3", beside, 0.98, conf=0.9).model_copy(update=read)  # the claim's own
    ev_twin = claim_role_evidence(KB, "large_gear_inserted", [HOUSING, twin], slot_near_target=True)
    ev_own = claim_role_evidence(KB, "large_gear_inserted", [HOUSING, own], slot_near_target=True)
    assert ev_twin.roles["containment"].score < 0.1  # the claim's gear may be hidden in the slot
    assert ev_own.roles["containment"].score > 0.5  # the claim's gear is out of its slot: observed
    assert ev_own.roles["containment"].support < 0.5
    unread = claim_role_evidence(
        KB,
        "large_gear_inserted",
        [HOUSING, twin.model_copy(update={"slot_state": None})],
        slot_near_target=True,
    )
    assert unread.roles["containment"].score < 0.1  # beside it, not on it: not in the slot either way


def test_a_faint_box_on_the_target_fills_the_slot_only_from_min_part() -> None:
    from protocols import TrackState

    faint = _gear("large_gear_t3", (150, 110, 200, 140), 0.9, conf=0.15)
    assert slot_occupied(KB, "large_gear_inserted", [HOUSING, faint]) is True  # default: any box
    assert slot_occupied(KB, "large_gear_inserted", [HOUSING, faint], min_part=0.3) is False
    sure = faint.model_copy(update={"confidence": 0.35})
    assert slot_occupied(KB, "large_gear_inserted", [HOUSING, sure], min_part=0.3) is True
    # a track hidden a moment ago on the target still fills it: hidden, not gone
    lost = TrackState(track_id=4, label="large_gear_t3", box=faint.box, age=9, hits=9, lost=2)
    assert slot_occupied(KB, "large_gear_inserted", [HOUSING, lost], min_part=0.3) is True


def test_a_part_beside_its_target_is_not_in_its_slot() -> None:
    # near the housing (centre distance) but its box does not lie on the housing's
    beside = _gear("large_gear_t3", (225, 110, 275, 140), 0.98, conf=0.9)
    on_edge = _gear("large_gear_t3", (190, 110, 240, 140), 0.98, conf=0.9)  # 60 % of it on the housing
    assert slot_occupied(KB, "large_gear_inserted", [HOUSING, beside]) is False
    assert slot_occupied(KB, "large_gear_inserted", [HOUSING, on_edge]) is True
    assert claim_slot(KB, "large_gear_inserted", [HOUSING, beside]) == (None, HOUSING)
    assert claim_slot(KB, "large_gear_inserted", [HOUSING, on_edge])[0] == on_edge
    # so the housing's empty slot is seen: the relation roles speak against the claim
    absent = claim_role_evidence(
        KB, "large_gear_inserted", [HOUSING, _gear("large_gear_t7", beside.box, 0.02, conf=0.9)],
        slot_near_target=True, absence=Absence(),
    )  # fmt: skip
    assert absent.roles["containment"].support == 0.0
    assert absent.roles["containment"].score == pytest.approx(min(1.0, HOUSING.confidence / TARGET_FULL))
    assert absent.roles["identity_disambiguation"].score == 0.0  # says nothing about who would be in it


def test_a_base_part_read_at_the_origin_is_the_one_whose_crop_looks_placed() -> None:
    # a lid being lowered onto the base, read as the base with high confidence, holds the origin too
    lid_read_as_base = HOUSING.model_copy(
        update={"box": (100, 80, 220, 140), "confidence": 0.95, "slot_state": 0.0}
    )
    base = HOUSING.model_copy(update={"confidence": 0.5, "slot_state": 1.0})
    anchor = (160.0, 130.0)
    ev = claim_role_evidence(
        KB, "housing_placed", [lid_read_as_base, base], slot_near_target=True, anchor=anchor
    )
    relation = [
        r
        for r in KB.claim("housing_placed").roles()
        if KB.role_cues[r] not in ("identity", "identity_margin")
    ]
    assert all(ev.roles[r].support > 0.9 for r in relation)  # the base's reading, not the lid's
    alone = claim_role_evidence(
        KB, "housing_placed", [lid_read_as_base], slot_near_target=True, anchor=anchor
    )
    # the only candidate does not look placed: nothing says the base is placed
    assert all(alone.roles[r].score == 0.0 and alone.roles[r].support == 0.5 for r in relation)


def test_two_boxes_on_one_part_pool_their_state_readings_by_confidence() -> None:
    inside = (150, 110, 200, 140)
    one = _gear("large_gear_t3", inside, 0.9, conf=0.67).model_copy(update={"slot_state": 0.7})
    other = _gear("large_gear_t3", (151, 111, 201, 141), 0.9, conf=0.66).model_copy(
        update={"slot_state": 0.98}
    )
    elsewhere = _gear("large_gear_t7", (10, 10, 40, 40), 0.9, conf=0.9).model_copy(update={"slot_state": 0.0})
    ev = claim_role_evidence(
        KB, "large_gear_inserted", [HOUSING, one, other, elsewhere], slot_near_target=True
    )
    pooled = (0.67 * 0.7 + 0.66 * 0.98) / (0.67 + 0.66)  # the far look-alike does not count
    assert ev.roles["insertion"].support == pytest.approx(pooled)  # trusted (>= 0.8): the cap is the belief


def test_a_part_under_a_later_part_keeps_its_box_reading() -> None:
    inside = (150, 110, 200, 140)
    gear = _gear("large_gear_t3", inside, 0.9).model_copy(
        update={"slot_state": 0.02}
    )  # the crop sees the lid
    lid = Detection(label="cover_t5", class_id=6, box=(95, 95, 225, 160), confidence=0.9)
    beside = Detection(label="cover_t5", class_id=6, box=(230, 95, 330, 160), confidence=0.9)
    under = claim_role_evidence(KB, "large_gear_inserted", [HOUSING, gear, lid], slot_near_target=True)
    assert under.roles["insertion"].support > 0.9  # not capped: the lid hides how the gear sits
    near = claim_role_evidence(KB, "large_gear_inserted", [HOUSING, gear, beside], slot_near_target=True)
    # a lid beside it hides nothing: the crop's doubt withholds the boxes' support
    assert near.roles["insertion"].score == 0.0 and near.roles["insertion"].support == 0.5


def test_the_target_is_the_one_whose_crop_looks_placed() -> None:
    fixture = HOUSING.model_copy(update={"confidence": 0.52, "slot_state": 1.0})
    on_table = Detection(
        label="housing_t6", class_id=1, box=(400, 20, 520, 90), confidence=0.56, slot_state=0.04
    )
    gear = _gear("large_gear_t3", (150, 110, 200, 140), 0.95).model_copy(update={"slot_state": 0.95})
    ev = claim_role_evidence(KB, "large_gear_inserted", [on_table, fixture, gear], slot_near_target=True)
    assert ev.roles["insertion"].support > 0.9  # measured against the fixture's housing
    unread = [d.model_copy(update={"slot_state": None}) for d in (on_table, fixture, gear)]
    plain = claim_role_evidence(KB, "large_gear_inserted", unread, slot_near_target=True)
    assert plain.roles["insertion"].support < 0.1  # without crops the confident twin is the target


def test_a_slot_is_seen_empty_only_on_a_target_seen_clearly() -> None:
    # a housing glimpsed past the hand that carries a gear (read at 0.15) does not show its slots
    # empty; with a part on it the slot is occupied whatever the housing's confidence
    glimpsed = HOUSING.model_copy(update={"confidence": 0.15})
    inside = _gear("large_gear_t3", (150, 110, 200, 140), 0.98, conf=0.9)
    assert slot_occupied(KB, "large_gear_inserted", [glimpsed]) is None
    assert slot_occupied(KB, "large_gear_inserted", [glimpsed, inside]) is True
    assert slot_occupied(KB, "large_gear_inserted", [HOUSING]) is False
    assert slot_occupied(KB, "large_gear_inserted", [glimpsed], min_target=0.1) is False


def test_a_fragment_box_of_the_target_does_not_move_the_slot_out_of_it() -> None:
    # the housing's lower half read a little more surely than the whole housing (random_1209)
    lower_half = Detection(label="housing_t5", class_id=0, box=(100, 140, 220, 170), confidence=0.95)
    gear = _gear("large_gear_t3", (150, 105, 190, 135), 0.9)  # in its slot, above the lower half
    whole = claim_role_evidence(KB, "large_gear_inserted", [HOUSING, gear], slot_near_target=True)
    both = claim_role_evidence(KB, "large_gear_inserted", [lower_half, HOUSING, gear], slot_near_target=True)
    alone = claim_role_evidence(KB, "large_gear_inserted", [lower_half, gear], slot_near_target=True)
    assert slot_occupied(KB, "large_gear_inserted", [lower_half, HOUSING, gear]) is True
    for role in ("insertion", "containment"):
        assert both.roles[role].support == pytest.approx(whole.roles[role].support)
        assert both.roles[role].support > alone.roles[role].support  # the half alone misses the slot
    # a look-alike beside the target, overlapping it a little, is not a fragment of it
    beside = Detection(label="housing_t6", class_id=1, box=(200, 100, 320, 170), confidence=0.99)
    far = claim_role_evidence(KB, "large_gear_inserted", [beside, HOUSING, gear], slot_near_target=True)
    assert far.roles["insertion"].support < whole.roles["insertion"].support


@pytest.mark.parametrize("place", ["own", "other", "undecided", None])
def test_the_slot_place_from_the_camera_pose_decides_the_relation_roles(place) -> None:
    """Another slot observes the relation roles against the claim; undecided (the allowed workpiece
    yaws cannot say which shaft) leaves them unobserved - the boxes cannot tell either - and keeps
    the identity roles; own slot or no answer leaves the boxes' reading."""
    dets = [HOUSING, _gear("large_gear_t3", (150, 110, 200, 140), 0.9)]
    boxes = claim_role_evidence(KB, "large_gear_inserted", dets)
    ev = claim_role_evidence(KB, "large_gear_inserted", dets, slot_place=lambda _box: place)
    ident = "identity_disambiguation"
    assert ev.roles[ident] == boxes.roles[ident]
    for role in ("insertion", "containment", "slot_relation"):
        if place == "other":
            assert ev.roles[role].support == 0.0 and ev.roles[role].score == boxes.roles[role].score > 0.5
        elif place == "undecided":
            assert ev.roles[role].score == 0.0
        else:
            assert ev.roles[role] == boxes.roles[role] and boxes.roles[role].support > 0.5
