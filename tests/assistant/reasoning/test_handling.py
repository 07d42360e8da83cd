"""Which part the operator has in hand: parts lifted out of view (assistant.reasoning.handling)."""

from __future__ import annotations

import pytest

from assistant.reasoning.config import HandlingConfig
from assistant.reasoning.handling import HeldParts
from protocols import ClaimEvidence, Detection, Evidence
from tests.assistant.reasoning.helpers import gearbox

SIZE = (480, 360)
Box = tuple[float, float, float, float]
COVER: Box = (300.0, 100.0, 420.0, 170.0)
GEAR: Box = (320.0, 240.0, 370.0, 290.0)
TWIN: Box = (380.0, 240.0, 430.0, 290.0)  # a look-alike lying beside it
HOUSING: Box = (150.0, 100.0, 290.0, 200.0)


def _det(label: str, box: Box, track: int, conf: float = 0.9, margin: float = 0.5) -> Detection:
    return Detection(
        label=label, class_id=0, box=box, confidence=conf, identity_margin=margin, track_id=track
    )


def _gear(box: Box = GEAR, track: int = 1, **kw: float) -> Detection:
    return _det("small_gear_t2", box, track, **kw)


def _cover(box: Box = COVER, track: int = 2) -> Detection:
    return _det("cover_t5", box, track)


def _shift(box: Box, dx: float, dy: float = 0.0) -> Box:
    return (box[0] + dx, box[1] + dy, box[2] + dx, box[3] + dy)


def _frame(dets: list[Detection], occupied: dict[str, bool] | None = None) -> Evidence:
    claims = {c: ClaimEvidence(slot_occupied=o) for c, o in (occupied or {}).items()}
    return Evidence(t_ns=0, image_size=SIZE, detections=dets, claims=claims)


def _run(frames: list[Evidence], config: HandlingConfig | None = None) -> HeldParts:
    held = HeldParts(gearbox(), config)
    for i, ev in enumerate(frames):
        held.update(ev, 0.1 * i)
    return held


AT_REST = [_frame([_gear(), _cover()])] * 6
GONE = [_frame([_cover()])] * 4


def test_a_part_that_vanishes_under_the_hand_is_held_while_the_rest_stays_in_view() -> None:
    held = _run(AT_REST + GONE)
    (h,) = held.held(1.0)
    assert h.label == "small_gear_t2"
    assert h.since == pytest.approx(0.6)  # the first frame it was not seen
    assert held.held(0.6 + HandlingConfig().hold_s + 0.1) == ()  # remembered for hold_s only
    assert _run(AT_REST + GONE + [_frame([_gear(), _cover()])]).held(1.1) == ()  # seen again


def test_a_part_seen_again_where_it_lay_under_a_new_track_was_not_lifted() -> None:
    # the camera moved 20 px meanwhile; the tracker gives the gear seen again a new id
    back = [_frame([_gear(_shift(GEAR, 20), track=7), _cover(_shift(COVER, 20))])]
    assert _run(AT_REST + GONE + back).held(1.1) == ()
    elsewhere = [_frame([_gear(_shift(GEAR, -120), track=7), _cover(_shift(COVER, 20))])]
    assert [h.label for h in _run(AT_REST + GONE + elsewhere).held(1.1)] == ["small_gear_t2"]


def test_of_two_twins_the_hand_covered_the_one_not_seen_again() -> None:
    # both gears vanish under the hand; the twin reappears where it lay, the gear does not
    rest = [_frame([_gear(), _det("small_gear_t8", TWIN, 3), _cover()])] * 6
    covered = [_frame([_cover()])] * 4
    twin_back = [_frame([_det("small_gear_t8", TWIN, 9), _cover()])] * 2
    held = _run(rest + covered + twin_back)
    assert [h.label for h in held.held(1.2)] == ["small_gear_t2"]


def test_a_lifted_part_whose_slot_fills_is_placed() -> None:
    placed = [_frame([_cover()], occupied={"small_gear_inserted": True})]
    assert _run(AT_REST + GONE + placed).held(1.1) == ()
    # its twin already in the slot (on the housing): the slot was full before the gear on the table
    # vanished, so that one is in hand, not put in place
    full = {"small_gear_inserted": True}
    in_slot: Box = (190.0, 120.0, 240.0, 170.0)
    table = [_det("housing_t5", HOUSING, 4), _det("small_gear_t8", in_slot, 5), _cover()]
    twin_in = [_frame([_gear(), *table], occupied=full)] * 6
    gone = [_frame(table, occupied=full)] * 4
    assert [h.label for h in _run(twin_in + gone).held(1.0)] == ["small_gear_t2"]


def test_no_lift_when_the_camera_looks_away_or_the_part_leaves_the_view() -> None:
    assert _run(AT_REST + [_frame([])] * 4).held(1.0) == ()  # everything went out of view
    edge: Box = (440.0, 240.0, 479.0, 290.0)  # its box touches the image border
    assert _run([_frame([_gear(edge), _cover()])] * 6 + GONE).held(1.0) == ()
    flicker = [_frame([_gear(), _cover()])] * 2
    assert _run(flicker + GONE).held(0.6) == ()  # never seen long enough
    assert _run(AT_REST + GONE[:2]).held(0.8) == ()  # one missed detection is no lift
    untracked = [_frame([g.model_copy(update={"track_id": None}) for g in (_gear(), _cover())])] * 6
    assert _run(untracked + GONE).held(1.0) == ()  # only tracks are followed


def test_a_part_hidden_in_its_slot_by_the_next_part_is_not_held() -> None:
    gear_in: Box = (190.0, 120.0, 240.0, 170.0)
    seated = [
        _frame([_gear(gear_in), _det("housing_t5", HOUSING, 4)], occupied={"small_gear_inserted": True})
    ] * 6
    covered = [_frame([_det("housing_t5", HOUSING, 4), _det("cover_t5", HOUSING, 5)])] * 4
    assert _run(seated + covered).held(1.0) == ()


def test_two_twins_side_by_side_are_two_parts() -> None:
    # the family's best detection jumping between two twins is no part moving or vanishing
    twins = [_frame([_gear(), _det("small_gear_t8", TWIN, 3), _cover()])] * 10
    assert _run(twins).held(0.9) == ()
    one_gone = [_frame([_det("small_gear_t8", TWIN, 3), _cover()])] * 4
    assert [h.label for h in _run(twins + one_gone).held(1.4)] == ["small_gear_t2"]


def test_the_reading_of_a_lifted_part_is_its_most_confident_recent_detection() -> None:
    # the detector's top label flips between twins on one track; the best reading is kept
    frames = [
        _frame([_det("small_gear_t8" if i % 2 else "small_gear_t2", GEAR, 1,
                     0.5 if i % 2 else 0.8 + 0.02 * i, 0.1 * i), _cover()])
        for i in range(6)
    ] + GONE  # fmt: skip
    (h,) = _run(frames).held(1.0)
    assert h.label == "small_gear_t2"
    assert (h.confidence, h.identity_margin) == pytest.approx((0.88, 0.4))


def test_a_part_seen_a_moment_ago_and_not_since_is_out_of_sight_for_a_while() -> None:
    """``out_of_sight`` lists every part seen within ``out_of_sight_s`` and not on the latest frame,
    lift or no lift, the latest seen first, each as its last detection read it."""
    frames = [_frame([_gear(conf=0.7), _cover()])] * 2 + [_frame([_cover()])] + [_frame([])]
    held = _run(frames)  # gear last seen at 0.1, cover at 0.2, nothing at 0.3
    gone = held.out_of_sight(0.3)
    assert [(g.label, g.since) for g in gone] == [
        ("cover_t5", pytest.approx(0.2)),
        ("small_gear_t2", pytest.approx(0.1)),
    ]
    assert gone[1].confidence == pytest.approx(0.7)
    window = HandlingConfig().out_of_sight_s
    assert [g.label for g in held.out_of_sight(0.1 + window + 0.05)] == ["cover_t5"]  # the gear expired
    assert held.out_of_sight(0.2 + window + 0.05) == ()
    assert _run(frames[:2]).out_of_sight(0.1) == ()  # seen on the latest frame: in view, not out of sight
    assert _run(frames, HandlingConfig(out_of_sight_s=0.0)).out_of_sight(0.3) == ()  # off
    assert _run([_frame([_gear(conf=0.2)]), _frame([])]).out_of_sight(0.1) == ()  # below min_confidence
    held.reset()
    assert held.out_of_sight(0.3) == ()


def test_a_part_boxed_on_its_target_is_on_target_wherever_it_sits() -> None:
    """``on_target``: the claims whose part family has a box centred inside a box of the target's
    family on the latest frame (a gear on either shaft of the housing, a look-alike too); a gear
    beside the housing, or a box below ``min_confidence``, is not."""
    on = _det("small_gear_t8", (200.0, 130.0, 240.0, 170.0), 1)  # a look-alike inside the housing
    beside = _gear((300.0, 130.0, 340.0, 170.0))
    assert "small_gear_inserted" in _run([_frame([_det("housing_t5", HOUSING, 3), on])]).on_target()
    assert _run([_frame([_det("housing_t5", HOUSING, 3), beside])]).on_target() == frozenset()
    faint = _det("small_gear_t2", (200.0, 130.0, 240.0, 170.0), 1, conf=0.2)
    assert _run([_frame([_det("housing_t5", HOUSING, 3), faint])]).on_target() == frozenset()
    assert _run([_frame([on])]).on_target() == frozenset()  # no target seen
    held = _run([_frame([_det("housing_t5", HOUSING, 3), on]), _frame([])])
    assert held.on_target() == frozenset()  # the latest frame counts
