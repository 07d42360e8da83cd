"""Which part the operator holds (``assistant.reasoning.identification``), on hand-made evidence."""

from __future__ import annotations

import pytest

from assistant.reasoning import ClaimState, ReasoningEngine, Responder, guess_held_part
from assistant.speech.intents import IntentParser
from protocols import Detection, Evidence
from tests.assistant.reasoning.helpers import gearbox

_BOXES = {
    "cover_t5": (300, 100, 420, 170),
    "cover_t6": (40, 100, 160, 170),
    "small_gear_t2": (320, 240, 370, 290),
    "small_gear_t8": (200, 240, 250, 290),
}


def _det(label: str, conf: float = 0.9, track: int | None = None) -> Detection:
    k = list(_BOXES).index(label)
    return Detection(
        label=label, class_id=k, box=_BOXES[label], confidence=conf, identity_margin=0.7,
        track_id=k if track is None else track,
    )  # fmt: skip


def _engine_at_small_gear_step(frames: list[list[Detection]]) -> ReasoningEngine:
    """The housing placed (step 2, the small gear, at hand), then ``frames`` of detections."""
    engine = ReasoningEngine(gearbox())
    engine.memory.apply_label("housing_placed", ClaimState.SUPPORTED, 1.0, 0.0)
    for i, dets in enumerate(frames, start=1):
        engine.on_evidence(Evidence(t_ns=round(i * 0.1 * 1e9), image_size=(480, 360), detections=dets))
    return engine


def _ask(engine: ReasoningEngine) -> str:
    intent = IntentParser(gearbox()).parse("which part am I holding?")
    assert intent.name == "part_query"
    return Responder(gearbox()).respond(intent, engine.view()).text


def test_a_lookalike_of_the_steps_part_alone_in_view_is_not_named_as_the_part_in_hand() -> None:
    """Step 2 needs the small gear; only its look-alike (type 8) is in view, read surely: the hand's
    part is not seen, and the one in view most likely lies where it was, so the answer names both
    and asks to be shown instead of naming the look-alike."""
    engine = _engine_at_small_gear_step([[_det("small_gear_t8")]] * 10)
    assert engine.view().current_step() == "S2"
    guess = guess_held_part(gearbox(), engine.view())
    assert guess is not None and guess.label == "small_gear_t8" and guess.lookalike_in_view
    text = _ask(engine)
    assert text.startswith("I see the type eight gear, not the part in your hand"), text
    assert "small gear" in text and "can't tell" in text


def test_with_the_steps_part_in_view_too_the_surest_reading_is_named() -> None:
    """Both gears in view: the look-alike rule does not apply; the most confident one is named."""
    engine = _engine_at_small_gear_step([[_det("small_gear_t8", 0.95), _det("small_gear_t2", 0.85)]] * 10)
    guess = guess_held_part(gearbox(), engine.view())
    assert guess is not None and guess.label == "small_gear_t8" and not guess.lookalike_in_view
    assert _ask(engine).startswith("It looks like the type eight gear"), _ask(engine)


@pytest.mark.parametrize("label", ["cover_t5", "cover_t6"])
def test_a_part_of_another_steps_family_in_view_is_named_as_before(label: str) -> None:
    """The cover or its look-alike while the small gear's step is at hand: no look-alike of the
    step's part, so the part in view is named (the table reading)."""
    engine = _engine_at_small_gear_step([[_det(label)]] * 10)
    guess = guess_held_part(gearbox(), engine.view())
    assert guess is not None and guess.label == label and not guess.lookalike_in_view
    name = "cover" if label == "cover_t5" else "type six cover"
    assert _ask(engine).startswith(f"It looks like the {name}:"), _ask(engine)


def test_the_steps_part_just_out_of_sight_comes_before_its_lookalike_in_view() -> None:
    """The small gear seen briefly and then gone (no lift read), its look-alike still in view: the
    inference from the step at hand answers, said as one."""
    frames = [[_det("small_gear_t8")]] * 6 + [[_det("small_gear_t8"), _det("small_gear_t2")]] * 2
    engine = _engine_at_small_gear_step(frames + [[_det("small_gear_t8")]] * 3)
    guess = guess_held_part(gearbox(), engine.view())
    assert guess is not None and guess.label == "small_gear_t2" and guess.inferred
    assert _ask(engine).startswith("You are most likely holding the small gear"), _ask(engine)


def test_nothing_in_view_and_nothing_remembered_gives_no_guess() -> None:
    engine = _engine_at_small_gear_step([[]] * 3)
    assert guess_held_part(gearbox(), engine.view()) is None
    assert _ask(engine).startswith("I can't see a part clearly")


def test_a_lookalike_that_leaves_the_view_while_the_steps_part_stays_was_taken_instead() -> None:
    """The look-alike (type 8) seen for two frames beside the small gear, the step's part (too
    briefly to be read as lifted), then gone while the small gear still lies there: the one that
    left is the one picked up - the wrong part, and the answer says so as an inference and that it
    is not used in this build."""
    gear = [_det("small_gear_t2", 0.85)]
    engine = _engine_at_small_gear_step([gear] * 4 + [[*gear, _det("small_gear_t8", 0.9)]] * 2 + [gear] * 3)
    assert engine.view().held == ()
    guess = guess_held_part(gearbox(), engine.view())
    assert guess is not None and guess.label == "small_gear_t8" and guess.inferred
    text = _ask(engine)
    assert text.startswith("You are most likely holding the type eight gear"), text
    assert "not used in this build" in text


def test_a_lookalike_gone_while_the_steps_part_is_gone_too_is_not_taken_for_the_one_in_hand() -> None:
    """Both gears leave the view (the camera turned away, or both were moved): the step's part
    out of sight comes first, as before - the look-alike is taken only while the step's part stays."""
    cover = [_det("cover_t5")]
    both = [*cover, _det("small_gear_t8", 0.9), _det("small_gear_t2", 0.85)]
    engine = _engine_at_small_gear_step([cover] * 4 + [both] * 2 + [cover] * 3)
    assert engine.view().held == ()
    guess = guess_held_part(gearbox(), engine.view())
    assert guess is not None and guess.label == "small_gear_t2" and guess.inferred


def test_a_part_of_no_step_named_in_view_is_said_to_be_unused() -> None:
    engine = _engine_at_small_gear_step([[_det("cover_t6")]] * 10)
    assert _ask(engine).endswith("It is not used in this build."), _ask(engine)
