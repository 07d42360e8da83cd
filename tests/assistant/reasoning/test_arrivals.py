"""Slot arrivals: which claim's part the operator has just put in place (assistant.reasoning.arrivals)."""

from __future__ import annotations

import pytest

from assistant.reasoning.arrivals import SlotArrivals
from protocols import ClaimEvidence


def _feed(arrivals: SlotArrivals, states: list[bool | None], claim: str = "c", t0: float = 0.0) -> None:
    for i, occupied in enumerate(states):
        arrivals.update({claim: ClaimEvidence(slot_occupied=occupied)}, t0 + 0.1 * i)


def test_an_arrival_is_the_first_occupied_frame_after_an_empty_slot() -> None:
    a = SlotArrivals(empty_frames=3)
    _feed(a, [False, False, False, True, True])  # arrives at 0.3 s
    assert a.latest(1.0, 6.0) == "c"
    assert a.latest(0.25, 6.0) is None  # not after the reference time
    assert a.latest(7.0, 6.0) is None  # too long ago


def test_no_arrival_without_a_slot_seen_empty_long_enough() -> None:
    a = SlotArrivals(empty_frames=3)
    _feed(a, [True, True, False, True])  # occupied from the start, one missed detection
    assert a.latest(1.0, 6.0) is None
    b = SlotArrivals(empty_frames=3)
    _feed(b, [False, False, None, None, False, True])  # an unseen target neither empties nor fills
    assert b.latest(1.0, 6.0) == "c"


def test_the_latest_arrival_among_the_allowed_claims() -> None:
    a = SlotArrivals(empty_frames=1)
    _feed(a, [False, True], claim="early")
    _feed(a, [False, True], claim="late", t0=1.0)
    assert a.latest(2.0, 6.0) == "late"
    assert a.latest(2.0, 6.0, among={"early"}) == "early"
    assert a.latest(2.0, 0.5) is None  # "late" arrived at 1.1 s, 0.9 s before
    a.reset()
    assert a.latest(2.0, 6.0) is None
    with pytest.raises(ValueError, match="empty_frames"):
        SlotArrivals(empty_frames=0)


def test_two_slots_filling_on_one_frame_are_the_camera_coming_back_not_a_placement() -> None:
    slots = {"small": "housing:small", "small_twin": "housing:small", "large": "housing:large"}
    a = SlotArrivals(empty_frames=2, slots=slots)
    frames = [(False, False), (False, False), (True, True)]  # both slots reappear together
    for i, (small, large) in enumerate(frames):
        a.update({"small": ClaimEvidence(slot_occupied=small), "small_twin": ClaimEvidence(slot_occupied=small),
                  "large": ClaimEvidence(slot_occupied=large)}, 0.1 * i)  # fmt: skip
    assert a.latest(1.0, 6.0) is None
    b = SlotArrivals(empty_frames=2, slots=slots)  # one slot (a part and its look-alike's claim) fills
    for i, occupied in enumerate([False, False, True]):
        b.update({"small": ClaimEvidence(slot_occupied=occupied), "small_twin": ClaimEvidence(slot_occupied=occupied),
                  "large": ClaimEvidence(slot_occupied=True)}, 0.1 * i)  # fmt: skip
    assert b.latest(1.0, 6.0) in {"small", "small_twin"}
    # without slot information every claim is its own slot: the twins' claims would cancel out
    c = SlotArrivals(empty_frames=2)
    for i, occupied in enumerate([False, False, True]):
        c.update({"small": ClaimEvidence(slot_occupied=occupied)}, 0.1 * i)
    assert c.latest(1.0, 6.0) == "small"


def test_of_two_slots_filling_together_the_one_never_filled_before_is_the_arrival() -> None:
    """The small gear sat in its slot from the start; a hand carrying the large gear hid it, and both
    slots read filled on one frame: the small gear came back into view, the large gear arrived."""
    slots = {"small": "housing:small", "large": "housing:large"}
    a = SlotArrivals(empty_frames=2, slots=slots)
    frames = [(True, False), (True, False), (False, False), (False, False), (False, False), (True, True)]
    for i, (small, large) in enumerate(frames):
        a.update(
            {"small": ClaimEvidence(slot_occupied=small), "large": ClaimEvidence(slot_occupied=large)},
            0.1 * i,
        )
    assert a.latest(1.0, 6.0) == "large"
    b = SlotArrivals(empty_frames=2, slots=slots)  # both seen filled before: no arrival
    frames = [(True, True), (False, False), (False, False), (True, True)]
    for i, (small, large) in enumerate(frames):
        b.update(
            {"small": ClaimEvidence(slot_occupied=small), "large": ClaimEvidence(slot_occupied=large)},
            0.1 * i,
        )
    assert b.latest(1.0, 6.0) is None


def test_an_arrival_after_the_words_began_does_not_hide_the_one_before() -> None:
    # the words are resolved when their transcript is final; the gear read out of its slot and
    # back in the meantime must not hide the arrival before they began (random_1300)
    a = SlotArrivals(empty_frames=2)
    _feed(a, [False, False, True, True, False, False, True])  # arrivals at 0.2 s and 0.6 s
    assert a.latest(0.4, 6.0) == "c"  # the operator began at 0.4 s: the first one
    assert a.latest(0.5, 0.1) is None  # 0.3 s before: outside a 0.1 s window
    b = SlotArrivals(empty_frames=1, history=1)  # keeping only the latest, as before
    _feed(b, [False, True, False, True])
    assert b.latest(0.2, 6.0) is None
    with pytest.raises(ValueError, match="history"):
        SlotArrivals(history=0)


def test_claim_slots_give_look_alike_claims_one_slot_and_each_position_its_own() -> None:
    from assistant.reasoning.arrivals import claim_slots
    from tests.assistant.reasoning.helpers import gearbox

    slots = claim_slots(gearbox())
    assert slots["small_gear_inserted"] == slots["small_gear_t8_inserted"]  # twins: one slot
    assert slots["small_gear_inserted"] != slots["large_gear_inserted"]  # another shaft
    assert slots["cover_seated"] == slots["cover_t6_seated"]
