"""The session engine end to end: evidence frames, dialogue, annotations, on three task KBs."""

from __future__ import annotations

import itertools

import pytest

from assistant.reasoning import (
    ClaimState,
    ReasoningConfig,
    ReasoningEngine,
    UnknownClaimError,
    VerdictReason,
    VerifierConfig,
)
from assistant.speech.intents import IntentParser
from tests.assistant.reasoning.helpers import all_roles, bearing, bracket, evidence, gearbox, holding, refuted

S, C, INS = ClaimState.SUPPORTED, ClaimState.CONTRADICTED, ClaimState.INSUFFICIENT


def say(engine: ReasoningEngine, text: str, t: float):
    intent = IntentParser(engine.kb).parse(text, engine.intent_context())
    return intent, engine.on_intent(intent, t)


def test_frames_complete_a_step_and_guide_to_the_next() -> None:
    kb = gearbox()
    engine = ReasoningEngine(kb)
    update = None
    for i in range(4):
        update = engine.on_evidence(evidence(i * 0.2, holding(kb, "housing_placed"), embedding=[1.0, 0.0]))
        if update.changes:
            break
    assert update is not None and update.changes[0].after == S
    (response,) = update.responses
    assert response.kind == "guidance" and "Step 1 (place the housing) is done" in response.text
    assert kb.step("S2").guidance in response.text
    assert engine.snapshot().current_step == "S2" and engine.snapshot().completed_steps == ("S1",)
    assert len(engine.proposer.index) == 1  # the frame is remembered for retrieval


def test_insufficient_claim_asks_once_after_the_dwell_and_a_yes_resolves_it() -> None:
    kb = gearbox()
    engine = ReasoningEngine(kb)
    engine.memory.apply_label("housing_placed", S, 1.0, 0.0)
    weak = {"small_gear_inserted": {"identity_disambiguation": (0.9, 0.9), "insertion": (0.1, 0.5)}}
    requests = []
    for i in range(15):
        update = engine.on_evidence(evidence(i * 0.25, weak))
        requests += [r for r in update.responses if r.kind == "confirm_request"]
    assert len(requests) == 1 and requests[0].claim == "small_gear_inserted"
    assert engine.intent_context()["asked_claim"] == "small_gear_inserted"
    intent, response = say(engine, "Yes, it is.", 4.0)
    assert intent.name == "confirm"
    assert engine.memory.state("small_gear_inserted") == S and response.kind == "guidance"
    assert "insert the large gear" in response.text.lower()
    label = engine.memory.validity_labels[-1]
    assert label.claim == "small_gear_inserted" and label.rho == pytest.approx(intent.confidence)
    res = engine.memory.resolutions[-1]
    assert res.reason == "confirmation" and res.before is not None and res.after is not None
    assert res.before.role_scores["identity_disambiguation"] == pytest.approx(0.9)


def test_spoken_correction_overrides_a_visual_support() -> None:
    kb = gearbox()
    engine = ReasoningEngine(kb, ReasoningConfig.robot_evaluation())
    engine.on_evidence(evidence(0.0, holding(kb, "housing_placed")))
    assert engine.memory.state("housing_placed") == S
    intent, response = say(engine, "No, that is wrong.", 1.0)
    assert intent.name == "correct"
    assert engine.memory.state("housing_placed") == C
    assert "not true yet" in response.text
    engine.on_evidence(evidence(1.5, holding(kb, "housing_placed")))  # same wrong view
    assert engine.memory.state("housing_placed") == C


def test_a_contradicted_prerequisite_blocks_the_next_step() -> None:
    kb = gearbox()
    engine = ReasoningEngine(kb, ReasoningConfig.robot_evaluation())
    engine.memory.apply_label("housing_placed", C, 1.0, 0.0)
    ev = evidence(1.0, holding(kb, "housing_placed") | holding(kb, "small_gear_inserted"))
    update = engine.on_evidence(ev)
    # the housing is re-verified (and the label holds), the gear claim is blocked procedurally
    assert engine.memory.state("housing_placed") == C
    assert update.verdicts["small_gear_inserted"].state == C
    assert not update.verdicts["small_gear_inserted"].admissible
    assert any(r.kind == "warning" for r in update.responses)


def test_live_preset_smooths_a_single_contradicting_frame() -> None:
    kb = gearbox()
    outcomes = {}
    for name, config in (("live", ReasoningConfig.live()), ("robot", ReasoningConfig.robot_evaluation())):
        engine = ReasoningEngine(kb, config)
        engine.memory.apply_label("housing_placed", S, 1.0, 0.0)
        for i in range(3):
            engine.on_evidence(evidence(i * 0.1, {"small_gear_inserted": {"insertion": (0.3, 0.5)}}))
        engine.on_evidence(evidence(0.4, refuted(kb, "small_gear_inserted", 0.7, 0.2)))
        outcomes[name] = engine.memory.state("small_gear_inserted")
    assert outcomes == {"live": INS, "robot": C}


def test_repeat_clarify_and_unknown() -> None:
    kb = gearbox()
    engine = ReasoningEngine(kb)
    _, first = say(engine, "What is the next step?", 0.0)
    _, again = say(engine, "Can you repeat that?", 1.0)
    assert again.text == first.text
    intent, response = say(engine, "What is the weather like today?", 2.0)
    assert intent.name == "unknown" and response.clarify
    engine.memory.apply_label("housing_placed", S, 1.0, 2.5)
    engine.on_evidence(evidence(3.0))
    intent, response = say(engine, "Yes, the type eight gear is in.", 3.5)
    assert response.clarify and "not part of this build" in response.text
    assert engine.memory.state("small_gear_inserted") == INS


def test_annotations_drive_memory_like_feedback() -> None:
    kb = gearbox()
    engine = ReasoningEngine(kb)
    update = engine.on_annotation(1.0, "housing_placed", "insufficient")
    assert [r.kind for r in update.responses] == ["confirm_request"]
    update = engine.on_annotation(2.0, "housing_placed", "supported")
    assert update.changes[0].source == "annotation" and update.responses[0].kind == "guidance"
    engine.on_annotation(3.0, "housing_placed", "insufficient")
    assert engine.memory.state("housing_placed") == S  # an annotated abstention erases nothing
    update = engine.on_annotation(4.0, "small_gear_inserted", "contradicted")
    assert update.responses[0].kind == "warning"
    with pytest.raises(UnknownClaimError):
        engine.on_annotation(5.0, "small_gear_t8_inserted", "supported")


@pytest.mark.parametrize("kb_factory", [bracket, bearing])
def test_engine_runs_any_task_from_its_kb(kb_factory) -> None:
    kb = kb_factory()
    engine = ReasoningEngine(kb, ReasoningConfig.robot_evaluation())
    t = 0.0
    for sid in kb.step_order():
        claims = {}
        for cid in kb.step(sid).claims:
            claims |= holding(kb, cid)
        for _ in range(3):
            t += 0.2
            engine.on_evidence(evidence(t, claims))
        assert engine.memory.step_complete(sid), sid
    assert engine.snapshot().current_step is None
    _, response = say(engine, "What is the next step?", t + 1)
    assert response.text == f"All {len(kb.steps)} steps are done."
    _, response = say(engine, "What have I done so far?", t + 2)
    assert all(kb.step(s).name.lower() in response.text for s in kb.step_order())


def test_feedback_button_uses_explicit_confidence() -> None:
    kb = bracket()
    engine = ReasoningEngine(kb)
    response = engine.on_feedback(None, "confirm", 1.0)
    assert engine.memory.state("bracket_bolted") == S and response.claim == "bracket_bolted"
    assert engine.memory.validity_labels[-1].rho == 1.0
    all_roles(kb, "cap_nut_fitted", 0.9, 0.9)


def test_live_smoothing_restarts_for_a_claim_that_left_the_active_set() -> None:
    kb = gearbox()
    engine = ReasoningEngine(kb, ReasoningConfig(verifier=VerifierConfig.live()))  # no step hysteresis
    engine.on_evidence(evidence(0.0, refuted(kb, "housing_placed", 0.9, 0.3)))
    assert engine.smoother.tracks("housing_placed")
    engine.memory.apply_label("housing_placed", S, 1.0, 0.1)
    engine.memory.apply_label("small_gear_inserted", S, 1.0, 0.1)
    engine.on_evidence(evidence(0.2))  # now S3 and S4 are active
    assert not engine.smoother.tracks("housing_placed")


def _frames(engine: ReasoningEngine, t: float, n: int, claims: dict | None = None) -> float:
    for _ in range(n):
        t += 0.1
        engine.on_evidence(evidence(t, claims))
    return t


def test_live_preset_occluded_part_turns_insufficient_never_stays_contradicted() -> None:
    kb = gearbox()
    engine = ReasoningEngine(kb, ReasoningConfig.live())
    t = _frames(engine, 0.0, 8, holding(kb, "housing_placed"))
    assert engine.memory.state("housing_placed") == ClaimState.SUPPORTED
    seen_wrong = holding(kb, "housing_placed") | refuted(kb, "small_gear_inserted")
    t = _frames(engine, t, 8, seen_wrong)
    assert engine.memory.state("small_gear_inserted") == ClaimState.CONTRADICTED
    states = []
    for _ in range(15):  # a hand covers the gear: no evidence for it any more
        t = _frames(engine, t, 1, holding(kb, "housing_placed"))
        states.append(engine.memory.state("small_gear_inserted"))
    # the smoothed contradiction fades, then the 3-frame hysteresis releases it: about 1 s
    first = states.index(ClaimState.INSUFFICIENT)
    assert first <= 10 and set(states[first:]) == {ClaimState.INSUFFICIENT}
    assert engine.memory.state("housing_placed") == ClaimState.SUPPORTED  # done work stays done


def test_live_preset_one_frame_contradiction_is_not_shown() -> None:
    kb = gearbox()
    engine = ReasoningEngine(kb, ReasoningConfig.live())
    t = _frames(engine, 0.0, 8, holding(kb, "housing_placed"))
    ok = holding(kb, "housing_placed")
    flicker = holding(kb, "housing_placed") | refuted(kb, "small_gear_inserted", 0.95, 0.0)
    for claims in (flicker, ok, flicker, ok):
        t = _frames(engine, t, 1, claims)
        assert engine.memory.state("small_gear_inserted") == ClaimState.INSUFFICIENT


def test_warn_once_per_contradiction_episode() -> None:
    kb = gearbox()
    engine = ReasoningEngine(kb, ReasoningConfig.live())
    t = _frames(engine, 0.0, 8, holding(kb, "housing_placed"))
    wrong = holding(kb, "housing_placed") | refuted(kb, "small_gear_inserted")

    def warnings(claims: dict, n: int) -> int:
        nonlocal t
        count = 0
        for _ in range(n):
            t += 0.1
            update = engine.on_evidence(evidence(t, claims))
            count += sum(r.kind == "warning" and r.claim == "small_gear_inserted" for r in update.responses)
        return count

    assert warnings(wrong, 10) == 1
    assert warnings(holding(kb, "housing_placed"), 15) == 0  # hidden: released to insufficient
    assert engine.memory.state("small_gear_inserted") == ClaimState.INSUFFICIENT
    assert warnings(wrong, 10) == 0  # the same problem again: not repeated
    assert engine.memory.state("small_gear_inserted") == ClaimState.CONTRADICTED
    engine.on_feedback("small_gear_inserted", "confirm", t)  # resolved by the operator
    engine.on_feedback("small_gear_inserted", "correct", t + 0.1)
    assert warnings(holding(kb, "housing_placed"), 6) == 0


@pytest.mark.parametrize(("rewarn_after_s", "news"), [(5.0, 1), (60.0, 0)])
def test_a_part_put_in_its_slot_again_and_still_wrong_is_warned_about_again(
    rewarn_after_s: float, news: int
) -> None:
    """random_1607 of the simulated cell: the empty slot was warned about at the start, the small
    gear then went onto the wrong shaft, and nothing was said. A part in its slot again is news; a
    slot read empty again is not (random_1105: a cover just lowered, missed by the detector), nor
    a placement within ``rewarn_after_s`` of the last warning. (With ``quiet_until_placed`` off: the
    live preset says nothing about the empty slot, next test.)"""
    kb = gearbox()
    config = ReasoningConfig.live().model_copy(
        update={"rewarn_after_s": rewarn_after_s, "quiet_until_placed": False}
    )
    engine = ReasoningEngine(kb, config)
    t = _frames(engine, 0.0, 8, holding(kb, "housing_placed"))
    claim = "small_gear_inserted"

    def warnings(slot: bool | list[bool], n: int = 0) -> int:
        nonlocal t
        count = 0
        for occupied in [slot] * n if isinstance(slot, bool) else slot:
            t += 0.1
            ev = evidence(t, holding(kb, "housing_placed") | refuted(kb, claim))
            ev.claims[claim] = ev.claims[claim].model_copy(update={"slot_occupied": occupied})
            update = engine.on_evidence(ev)
            count += sum(r.kind == "warning" and r.claim == claim for r in update.responses)
        return count

    def hidden(n: int) -> None:  # a hand over the slot: nothing seen of the claim
        nonlocal t
        t = _frames(engine, t, n, holding(kb, "housing_placed"))

    assert warnings(False, 10) == 1  # the empty slot
    hidden(15)
    assert engine.memory.state(claim) == ClaimState.INSUFFICIENT
    assert warnings(False, 10) == 0  # empty again: said already
    hidden(15)
    assert warnings([True] + [False] * 9) == 0  # a glimpse of a part, then empty: the same problem
    hidden(15)
    assert warnings(True, 10) == news  # the gear put in, and wrong: news (some 7 s after the warning)
    hidden(15)
    assert warnings(True, 10) == 0  # the same placement seen again


def test_live_an_empty_slot_is_work_not_done_yet_and_the_part_put_in_wrong_is_warned_about() -> None:
    """``quiet_until_placed`` (the live preset): the small gear's slot seen empty contradicts its
    claim but is a step not done yet - no "Check this" -; the gear put in and still wrong is warned
    about at once, whatever ``rewarn_after_s``. A claim that was supported and then reads its slot
    empty (the gear taken out again) is warned about, and so are a slot not seen (no target) and a
    gear boxed on the housing outside its slot (random_2001: on the other shaft)."""
    kb = gearbox()
    engine = ReasoningEngine(kb, ReasoningConfig.live().model_copy(update={"rewarn_after_s": 60.0}))
    t = _frames(engine, 0.0, 8, holding(kb, "housing_placed"))
    claim = "small_gear_inserted"

    def warnings(claims: dict, occupied: bool | None, n: int = 10) -> int:
        nonlocal t
        count = 0
        for _ in range(n):
            t += 0.1
            ev = evidence(t, holding(kb, "housing_placed") | claims)
            ev.claims[claim] = ev.claims[claim].model_copy(update={"slot_occupied": occupied})
            update = engine.on_evidence(ev)
            count += sum(r.kind == "warning" and r.claim == claim for r in update.responses)
        return count

    assert warnings(refuted(kb, claim), False) == 0  # not done yet
    assert engine.memory.state(claim) == ClaimState.CONTRADICTED
    t = _frames(engine, t, 15, holding(kb, "housing_placed"))  # the hand over the slot
    assert warnings(refuted(kb, claim), True) == 1  # put in, and wrong
    t = _frames(engine, t, 15, holding(kb, "housing_placed"))
    assert warnings(holding(kb, claim), True) == 0  # put right
    assert engine.memory.state(claim) == ClaimState.SUPPORTED
    # taken out again: a regression is news (once it held ``regression_frames``, then the hysteresis)
    assert warnings(refuted(kb, claim), False, n=20) == 1

    from protocols import Detection

    shaft = ReasoningEngine(kb, ReasoningConfig.live())  # on the other shaft: on the housing, wrong
    t = _frames(shaft, 0.0, 8, holding(kb, "housing_placed"))
    boxes = [
        Detection(label="housing_t5", class_id=0, box=(150, 100, 290, 200), confidence=0.9, track_id=1),
        Detection(label="small_gear_t2", class_id=1, box=(250, 130, 280, 160), confidence=0.8, track_id=2),
    ]
    warned = []
    for _ in range(10):
        t += 0.1
        ev = evidence(t, holding(kb, "housing_placed") | refuted(kb, claim)).model_copy(
            update={"detections": boxes}
        )
        ev.claims[claim] = ev.claims[claim].model_copy(update={"slot_occupied": False})
        warned += [r for r in shaft.on_evidence(ev).responses if r.kind == "warning" and r.claim == claim]
    assert claim in shaft.view().on_target and not shaft.view().not_placed_yet(claim)
    assert len(warned) == 1

    fresh = ReasoningEngine(kb, ReasoningConfig.live())
    t = _frames(fresh, 0.0, 8, holding(kb, "housing_placed"))
    said = []
    for _ in range(10):
        t += 0.1
        ev = evidence(t, holding(kb, "housing_placed") | refuted(kb, claim))
        ev.claims[claim] = ev.claims[claim].model_copy(update={"slot_occupied": None})  # not seen
        said += [r for r in fresh.on_evidence(ev).responses if r.kind == "warning" and r.claim == claim]
    assert len(said) == 1


@pytest.mark.parametrize(("occupied", "fix"), [(False, False), (True, True), (None, True)])
def test_next_step_says_first_fix_this_only_for_work_done_wrong(occupied: bool | None, fix: bool) -> None:
    """ "What is the next step?" with the small gear's claim contradicted: "First fix this" when its
    slot holds a part (done wrong) or is not seen, not when the slot is seen empty (not done yet:
    ``SessionView.not_placed_yet``)."""
    kb = gearbox()
    engine = ReasoningEngine(kb, ReasoningConfig.live())
    t = _frames(engine, 0.0, 8, holding(kb, "housing_placed"))
    claim = "small_gear_inserted"
    for _ in range(8):
        t += 0.1
        ev = evidence(t, holding(kb, "housing_placed") | refuted(kb, claim))
        ev.claims[claim] = ev.claims[claim].model_copy(update={"slot_occupied": occupied})
        engine.on_evidence(ev)
    assert engine.memory.state(claim) == ClaimState.CONTRADICTED
    assert engine.view().not_placed_yet(claim) is (occupied is False)
    _, r = say(engine, "what is the next step?", t + 0.05)
    assert r.text.startswith("First fix this") is fix, r.text
    assert "small gear" in r.text


def test_verify_all_claims_shows_hidden_work_as_insufficient_but_remembers_it() -> None:
    kb = gearbox()
    config = ReasoningConfig.live().model_copy(
        update={"verify_all_claims": True, "show_visual_verdicts": True}
    )
    engine = ReasoningEngine(kb, config)
    both = holding(kb, "housing_placed") | holding(kb, "small_gear_inserted")
    t = _frames(engine, 0.0, 12, both)
    assert engine.memory.step_complete("S2")  # both steps settle on the same frames, in KB order
    t = _frames(engine, t, 15, holding(kb, "housing_placed"))  # the gear is hidden
    assert engine.memory.state("small_gear_inserted") == ClaimState.SUPPORTED
    assert engine.shown_state("small_gear_inserted") == ClaimState.INSUFFICIENT
    assert engine.shown_state("housing_placed") == ClaimState.SUPPORTED


def test_an_inspection_result_is_applied_like_a_label_but_recorded_as_robot() -> None:
    kb = gearbox()
    engine = ReasoningEngine(kb)
    assert engine.current_step() == "S1"
    response = engine.on_inspection_result("housing_placed", "supported", 0.9, 1.0)
    assert (
        engine.memory.state("housing_placed") == S
        and engine.memory.record("housing_placed").source == "robot"
    )
    assert engine.current_step() == "S2"  # re-proposed, as after an operator confirmation
    assert response is not None and response.kind == "guidance" and kb.step("S2").guidance in response.text
    (label,) = engine.memory.validity_labels
    assert (label.source, label.label, label.rho) == ("robot", 1, 0.9)
    (resolution,) = engine.memory.resolutions
    assert resolution.reason == "robot"
    assert engine.on_inspection_result("housing_placed", "supported", 0.9, 2.0) is None  # nothing changed
    with pytest.raises(UnknownClaimError):
        engine.on_inspection_result("no_such_claim", "supported", 0.9, 3.0)


def test_an_inspection_result_is_answered_with_what_the_robot_checked_and_from_where() -> None:
    kb = gearbox()
    engine = ReasoningEngine(kb)
    engine.memory.apply_label("housing_placed", S, 1.0, 0.1)
    response = engine.on_inspection_result("small_gear_inserted", "supported", 0.9, 1.0, "the upper left")
    assert response is not None and response.asserted[0] == "small_gear_inserted"
    part = kb.part(kb.claim("small_gear_inserted").entities["part"]).name
    assert response.text.startswith(f"The robot checked the {part} from the upper left: it ")
    assert "(checked by the robot)" not in response.text.split(".")[0]
    contradicted = engine.on_inspection_result("large_gear_inserted", "contradicted", 0.9, 2.0, None)
    assert contradicted is not None and contradicted.kind == "warning"
    assert (
        contradicted.text.startswith("The robot checked the ")
        and " from " not in contradicted.text.split(":")[0]
    )


@pytest.mark.parametrize(
    ("azimuth", "elevation", "words"),
    [(-45.0, 60.0, "the upper left"), (45.0, 30.0, "the lower right"), (0.0, 60.0, "above"),
     (10.0, 30.0, "the front"), (None, 30.0, None)],
)  # fmt: skip
def test_view_direction_words(azimuth: float | None, elevation: float, words: str | None) -> None:
    from assistant.reasoning.wording import Wording

    assert Wording.view_direction(azimuth, elevation) == words


WEAK_SMALL_GEAR = {"small_gear_inserted": {"identity_disambiguation": (0.9, 0.9), "insertion": (0.1, 0.5)}}


def _asked_about_the_small_gear() -> tuple[ReasoningEngine, float]:
    """Step 1 done, the small gear undecided for 3 s: the operator is asked about it."""
    engine = ReasoningEngine(gearbox())
    engine.memory.apply_label("housing_placed", S, 1.0, 0.0)
    t = 0.0
    for _ in range(12):
        t += 0.25
        engine.on_evidence(evidence(t, WEAK_SMALL_GEAR))
    return engine, t


def test_a_later_warning_supersedes_an_open_question_for_a_bare_correction() -> None:
    engine, t = _asked_about_the_small_gear()
    kb = engine.kb
    weak = WEAK_SMALL_GEAR
    assert engine.intent_context()["asked_claim"] == "small_gear_inserted"
    warnings = []
    for _ in range(8):  # then the large gear is seen on the wrong shaft: "check this: ..."
        t += 0.25
        update = engine.on_evidence(evidence(t, weak | refuted(kb, "large_gear_inserted")))
        warnings += [r for r in update.responses if r.kind == "warning"]
    assert [r.claim for r in warnings] == ["large_gear_inserted"]
    assert engine.intent_context()["asked_claim"] is None
    intent, _ = say(engine, "No, that is wrong.", t + 1.0)
    assert intent.name == "correct" and intent.slots.claim == "large_gear_inserted"
    assert engine.memory.state("large_gear_inserted") == C
    assert engine.memory.state("small_gear_inserted") == INS  # the question's claim is untouched


def test_live_preset_verifies_every_claim_and_shows_memory() -> None:
    kb = gearbox()
    live = ReasoningConfig.live()
    engine = ReasoningEngine(kb, live)
    both = holding(kb, "housing_placed") | holding(kb, "small_gear_inserted")
    t = _frames(engine, 0.0, live.hysteresis.support_frames - 1, both)
    assert engine.memory.state("housing_placed") == INS  # support must hold for support_frames frames
    t = _frames(engine, t, 5, both)
    assert engine.memory.step_complete("S2")  # two steps settle together, whatever was proposed
    t = _frames(engine, t, 15, holding(kb, "housing_placed"))  # the gear is hidden
    assert engine.memory.state("small_gear_inserted") == S  # verified work stays done ...
    assert engine.shown_state("small_gear_inserted") == INS  # ... but is not shown as seen
    assert engine.shown_state("housing_placed") == S
    seen_again = holding(kb, "housing_placed") | {"small_gear_inserted": {"insertion": (0.5, 0.5)}}
    _frames(engine, t, 1, seen_again)  # a cue of the gear in view again: memory is shown
    assert engine.shown_state("small_gear_inserted") == S
    memory_only = ReasoningEngine(kb, ReasoningConfig.live().model_copy(update={"shown": "memory"}))
    t = _frames(memory_only, 0.0, 12, both)
    _frames(memory_only, t, 15, holding(kb, "housing_placed"))
    assert memory_only.shown_state("small_gear_inserted") == S


def _housing_done(engine: ReasoningEngine) -> float:
    """Frames until step 1 is announced done; returns the time of that announcement."""
    kb = engine.kb
    for i in range(40):
        t = i * 0.2
        update = engine.on_evidence(evidence(t, holding(kb, "housing_placed")))
        if any(r.kind == "guidance" for r in update.responses):
            return t
    raise AssertionError("step 1 was never announced done")


@pytest.mark.parametrize(
    ("start_offset", "bound"),
    [(-0.5, "small_gear_inserted"), (0.5, "small_gear_inserted"), (1.5, "housing_placed"),
     (4.5, "small_gear_inserted")],
)  # fmt: skip
def test_a_bare_correction_is_about_what_the_operator_had_heard_when_speaking_began(
    start_offset: float, bound: str
) -> None:
    """Begun before "step 1 is done" was said, or too soon after to have heard it (reaction_s),
    "no, that is wrong" is about the work at hand (the small gear), not the announcement; begun a
    moment after it, it retorts the announcement; begun long after (past reply_window_s), it is about
    the work at hand again."""
    engine = ReasoningEngine(gearbox())
    done = _housing_done(engine)
    started = done + start_offset
    intent = IntentParser(engine.kb).parse("No, that is wrong.", engine.intent_context(started))
    engine.on_intent(intent, started + 1.2, started)
    other = ({"housing_placed", "small_gear_inserted"} - {bound}).pop()
    assert engine.memory.state(bound) == C
    assert engine.memory.state(other) == (S if other == "housing_placed" else INS)


def test_a_confirmation_request_made_after_the_operator_began_is_not_what_they_answer() -> None:
    kb = gearbox()
    engine = ReasoningEngine(kb)
    engine.memory.apply_label("housing_placed", S, 1.0, 0.0)
    weak = {"small_gear_inserted": {"identity_disambiguation": (0.9, 0.9), "insertion": (0.1, 0.5)}}
    asked_at = None
    for i in range(15):
        update = engine.on_evidence(evidence(i * 0.25, weak))
        if any(r.kind == "confirm_request" for r in update.responses):
            asked_at = i * 0.25
    assert asked_at is not None
    assert engine.intent_context(asked_at - 0.5)["asked_claim"] is None
    assert engine.intent_context(asked_at + 0.5)["asked_claim"] is None  # not heard yet (reaction_s)
    assert engine.intent_context(asked_at + 1.5)["asked_claim"] == "small_gear_inserted"
    late = asked_at + engine.config.answer_window_s + 1.0
    assert engine.intent_context(late)["asked_claim"] is None  # too long ago to be answered by a bare yes


def _slot_frames(engine: ReasoningEngine, t: float, n: int, occupied: dict[str, bool]) -> float:
    from protocols import ClaimEvidence, Evidence

    for _ in range(n):
        t += 0.1
        claims = {c: ClaimEvidence(slot_occupied=o) for c, o in occupied.items()}
        engine.on_evidence(Evidence(t_ns=round(t * 1e9), claims=claims))
    return t


@pytest.mark.parametrize("large_gear_arrives", [True, False])
def test_a_bare_correction_is_about_the_part_just_put_in_place(large_gear_arrives: bool) -> None:
    """Step 2 is current (its small gear pending) when the operator puts the large gear on its shaft
    and says "no, that is wrong": the correction is about the large gear, whatever step the
    proposal shows; without that arrival it is about the small gear, by elimination."""
    kb = gearbox()
    engine = ReasoningEngine(kb)
    engine.memory.apply_label("housing_placed", S, 1.0, 0.0)
    t = _slot_frames(engine, 0.0, 5, {"small_gear_inserted": False, "large_gear_inserted": False})
    t = _slot_frames(engine, t, 5, {"small_gear_inserted": False, "large_gear_inserted": large_gear_arrives})
    assert engine.intent_context(t)["asked_claim"] is None
    intent = IntentParser(kb).parse("No, that is wrong.", engine.intent_context(t))
    engine.on_intent(intent, t + 1.0, t)
    bound, other = (
        ("large_gear_inserted", "small_gear_inserted")
        if large_gear_arrives
        else ("small_gear_inserted", "large_gear_inserted")
    )
    assert engine.memory.state(bound) == C and engine.memory.state(other) == INS


def test_a_part_put_in_place_after_a_question_supersedes_it() -> None:
    engine, t = _asked_about_the_small_gear()
    kb = engine.kb
    assert engine.intent_context(t + 1.5)["asked_claim"] == "small_gear_inserted"
    t = _slot_frames(engine, t, 4, {"large_gear_inserted": False})
    t = _slot_frames(engine, t, 3, {"large_gear_inserted": True})  # then the large gear goes on
    ctx = engine.intent_context(t)
    assert ctx["asked_claim"] is None and ctx["acted_claim"] == "large_gear_inserted"
    intent = IntentParser(kb).parse("No, that is wrong.", ctx)
    engine.on_intent(intent, t + 1.0, t)
    assert engine.memory.state("large_gear_inserted") == C
    assert engine.memory.state("small_gear_inserted") == INS


def test_a_part_of_a_step_two_ahead_does_not_capture_the_answer() -> None:
    """A cover read near the housing while step 2 is open (a misread carried part) is not what the
    operator speaks of: only the first open step and the one after it count."""
    kb = gearbox()
    engine = ReasoningEngine(kb)
    engine.memory.apply_label("housing_placed", S, 1.0, 0.0)
    t = _slot_frames(engine, 0.0, 4, {"cover_seated": False})
    t = _slot_frames(engine, t, 3, {"cover_seated": True})
    assert engine.intent_context(t)["acted_claim"] is None
    intent = IntentParser(kb).parse("No, that is wrong.", engine.intent_context(t))
    engine.on_intent(intent, t + 1.0, t)
    assert engine.memory.state("small_gear_inserted") == C and engine.memory.state("cover_seated") == INS


@pytest.mark.parametrize("decide_unobserved", [True, False])
def test_a_frame_that_sees_nothing_of_a_claim_does_not_settle_it(decide_unobserved: bool) -> None:
    """A part carried past its slot and out of view: the support that the smoothed scores still
    carry settles the claim only when unobserved frames may decide (the live preset says no)."""
    kb = gearbox()
    live = ReasoningConfig.live()
    config = live.model_copy(
        update={
            "decide_unobserved": decide_unobserved,
            # a long support count and a slow filter, so that the smoothed scores still carry support
            # after the claim left the view
            "hysteresis": live.hysteresis.model_copy(update={"support_frames": 8}),
            "verifier": live.verifier.model_copy(update={"score_ema": 0.8}),
        }
    )
    engine = ReasoningEngine(kb, config)
    t = _frames(engine, 0.0, 8, holding(kb, "housing_placed"))
    passing = holding(kb, "housing_placed") | holding(kb, "small_gear_inserted")
    t = _frames(engine, t, 8, passing)  # seen long enough to decide support on 6 frames of the 8
    assert engine.memory.state("small_gear_inserted") == INS
    states = []
    for _ in range(8):  # then gone: no role of the claim is observed
        t = _frames(engine, t, 1, holding(kb, "housing_placed"))
        states.append(engine.memory.state("small_gear_inserted"))
    if decide_unobserved:
        assert S in states  # the smoothed scores alone completed the count
    else:
        assert set(states) == {INS}
        assert engine.verdicts["small_gear_inserted"].reason == VerdictReason.WEAK


def _housing_placed_cover_and_gear():
    """An engine with the housing placed (step 2 at hand), and boxes of the cover on the table and
    of the small gear."""
    from protocols import Detection

    kb = gearbox()
    engine = ReasoningEngine(kb)
    engine.memory.apply_label("housing_placed", S, 1.0, 0.0)
    cover, gear = (
        Detection(label=label, class_id=k, box=box, confidence=conf, identity_margin=0.7, track_id=k)
        for k, (label, box, conf) in enumerate(
            [("cover_t5", (300, 100, 420, 170), 0.95), ("small_gear_t2", (320, 240, 370, 290), 0.8)]
        )
    )
    return kb, engine, cover, gear


def test_which_part_am_i_holding_names_the_part_the_hand_took_not_one_on_the_table() -> None:
    """The hand that picks up the small gear hides it; the cover stays in view on the table, read more
    surely: the engine follows the lift, so the answer is the small gear (``handling.py``)."""
    from protocols import Evidence

    _, engine, cover, gear = _housing_placed_cover_and_gear()
    t = 0.0
    for dets in [[cover, gear]] * 8 + [[cover]] * 10:
        t += 0.1
        engine.on_evidence(Evidence(t_ns=round(t * 1e9), image_size=(480, 360), detections=dets))
    intent, r = say(engine, "which part am I holding?", t + 1.0)
    assert intent.name == "part_query" and r.text.startswith("It looks like the small gear"), r.text


@pytest.mark.parametrize("preset", ["live", "default"])
def test_a_missing_prerequisite_is_warned_about_once_not_again_for_each_step_it_blocks(preset: str) -> None:
    """The demo's start: no housing on the fixture, so the housing claim is contradicted and the
    gear claims, blocked by it, are contradicted too on the same frame. The operator hears "Check
    this: it does not look like the type-5 housing is on the fixture" once, not a second "Hold on:
    it does not look like the type-5 housing is on the fixture. Place the housing first." as well
    (``WarningLog.said_already``); the blocked claims count as warned."""
    kb = gearbox()
    engine = ReasoningEngine(kb, ReasoningConfig.live() if preset == "live" else ReasoningConfig())
    claims = refuted(kb, "housing_placed") | refuted(kb, "small_gear_inserted")
    said = []
    t = 0.0
    for _ in range(10):
        t += 0.1
        said += [r for r in engine.on_evidence(evidence(t, claims)).responses if r.kind == "warning"]
    assert engine.memory.state("housing_placed") == ClaimState.CONTRADICTED
    assert engine.memory.state("small_gear_inserted") == ClaimState.CONTRADICTED
    blocked = engine.verdicts["small_gear_inserted"]
    assert not blocked.admissible and blocked.blocking[0] == "housing_placed"  # the "Hold on" case
    assert [r.text.split(":")[0] for r in said] == ["Check this"], [r.text for r in said]
    assert "housing is on the fixture" in said[0].text


@pytest.mark.parametrize(
    ("wait_s", "named"),
    [
        (1.0, "You are most likely holding the small gear"),  # no lift seen: the step's part, gone
        (6.0, "It looks like the cover"),  # gone longer than out_of_sight_s: the table again
    ],
)
def test_which_part_am_i_holding_names_the_step_part_that_just_left_the_view(
    wait_s: float, named: str
) -> None:
    """The small gear, the part of the step at hand, is seen for two frames only (too briefly to be
    read as lifted) and then not again, while the cover lies on the table: the hand took it out of
    view, so the answer is the small gear, said as an inference; once out_of_sight_s has passed,
    the most confident loose part in view again (``handling.HeldParts.out_of_sight``)."""
    from protocols import Evidence

    kb, engine, cover, gear = _housing_placed_cover_and_gear()
    assert "small_gear_t2" in kb.step(engine.current_step() or "").parts
    t = 0.0
    for dets in [[cover]] * 8 + [[cover, gear]] * 2 + [[cover]] * 3:
        t += 0.1
        engine.on_evidence(Evidence(t_ns=round(t * 1e9), image_size=(480, 360), detections=dets))
    assert engine.view().held == ()  # no lift was seen
    t += wait_s
    engine.on_evidence(Evidence(t_ns=round(t * 1e9), image_size=(480, 360), detections=[cover]))
    intent, r = say(engine, "which part am I holding?", t + 0.05)
    assert intent.name == "part_query" and r.text.startswith(named), r.text


def test_a_part_of_another_step_out_of_sight_is_not_taken_for_the_one_in_hand() -> None:
    """Only the step at hand's parts are inferred: the cover (step 4) flickering out of view while
    the small gear's step is at hand leaves the answer to what is in view."""
    from protocols import Evidence

    _, engine, cover, gear = _housing_placed_cover_and_gear()
    other = gear.model_copy(update={"label": "large_gear_t3", "confidence": 0.9})  # step 3's part
    t = 0.0
    for dets in [[other, cover]] * 2 + [[other]] * 2:
        t += 0.1
        engine.on_evidence(Evidence(t_ns=round(t * 1e9), image_size=(480, 360), detections=dets))
    assert [h.label for h in engine.view().out_of_sight] == ["cover_t5"]
    _, r = say(engine, "which part am I holding?", t + 0.05)
    assert r.text.startswith("It looks like the large gear"), r.text
    assert "most likely holding" not in r.text


@pytest.mark.parametrize("hold", [True, False])
def test_an_empty_slot_does_not_contradict_a_claim_while_its_part_is_in_hand(hold: bool) -> None:
    """The small gear lifted out of view (``handling.py``), then its slot read empty: the hand that
    puts it in hides it, so with ``hold_while_in_hand`` (the live point) the claim is not shown
    contradicted and the operator hears no "it does not look like" while doing the step."""
    from protocols import ClaimEvidence, Detection, Evidence, RoleEvidence

    kb = gearbox()
    config = ReasoningConfig.live().model_copy(update={"hold_while_in_hand": hold})
    engine = ReasoningEngine(kb, config)
    engine.memory.apply_label("housing_placed", S, 1.0, 0.0)
    cover, gear = (
        Detection(label=label, class_id=k, box=box, confidence=0.9, identity_margin=0.7, track_id=k)
        for k, (label, box) in enumerate(
            [("cover_t5", (300, 100, 420, 170)), ("small_gear_t2", (320, 240, 370, 290))]
        )
    )
    empty = {r: RoleEvidence(score=0.9, support=0.0) for r in kb.claim("small_gear_inserted").roles()}
    claims = {"small_gear_inserted": ClaimEvidence(roles=empty, slot_occupied=False)}
    t, states, said = 0.0, [], []
    for dets, ev_claims in [([cover, gear], {})] * 8 + [([cover], claims)] * 12:
        t += 0.1
        update = engine.on_evidence(Evidence(t_ns=round(t * 1e9), image_size=(480, 360), detections=dets,
                                             claims=ev_claims))  # fmt: skip
        states.append(engine.shown_state("small_gear_inserted"))
        said += [r.text for r in update.responses]
    assert engine.handling.holds_part_of("small_gear_inserted", t)
    assert not engine.handling.holds_part_of("cover_seated", t)
    if hold:
        assert C not in states and not any("does not look like" in s for s in said)
    else:
        assert states[-1] == C


@pytest.mark.parametrize(("hidden_frames", "switches"), [(1, 11), (3, 0)])
def test_verified_work_read_near_the_hidden_floor_does_not_flicker(hidden_frames: int, switches: int) -> None:
    """memory_in_view shows verified work insufficient while every cue is hidden. A housing read
    just above and below ``hidden_role_score`` on alternate frames switched the shown state every
    frame; with the live 3 hidden frames it stays supported, and it is shown insufficient once
    hidden for 3 frames in a row, supported again on the first frame a cue is back."""
    kb = gearbox()
    live = ReasoningConfig.live()
    config = live.model_copy(
        update={"hysteresis": live.hysteresis.model_copy(update={"hidden_frames": hidden_frames})}
    )
    engine = ReasoningEngine(kb, config)
    t = 0.0
    for _ in range(10):
        t += 0.1
        engine.on_evidence(evidence(t, holding(kb, "housing_placed")))
    assert engine.shown_state("housing_placed") == S
    floor = config.hidden_role_score
    faint = {"housing_placed": all_roles(kb, "housing_placed", floor + 0.05, 0.9)}
    hidden = {"housing_placed": all_roles(kb, "housing_placed", floor - 0.05, 0.5)}
    shown = []
    for claims in [faint, hidden] * 6:
        t += 0.1
        engine.on_evidence(evidence(t, claims))
        shown.append(engine.shown_state("housing_placed"))
    assert sum(a != b for a, b in itertools.pairwise(shown)) == switches
    assert shown[0] == S
    for _ in range(hidden_frames):
        t += 0.1
        engine.on_evidence(evidence(t, hidden))
    assert engine.shown_state("housing_placed") == ClaimState.INSUFFICIENT
    assert engine.memory.state("housing_placed") == S  # still done in memory
    t += 0.1
    engine.on_evidence(evidence(t, faint))
    assert engine.shown_state("housing_placed") == S


@pytest.mark.parametrize("hold", [True, False])
def test_verified_work_is_not_contradicted_while_a_faint_box_of_its_part_sits_on_the_target(
    hold: bool,
) -> None:
    """The small gear verified in its slot, then read at 0.15 there (too faint to fill the slot)
    while its look-alike lies on the table: the slot reads empty, but the part was not seen leaving,
    so with ``hold_verified_in_slot`` (the live point) the claim is not shown contradicted and no
    "it does not look like" is said; with the gear gone from the target it is."""
    from protocols import ClaimEvidence, Detection, Evidence, RoleEvidence

    kb = gearbox()
    config = ReasoningConfig.live().model_copy(update={"hold_verified_in_slot": hold})
    engine = ReasoningEngine(kb, config)
    engine.memory.apply_label("housing_placed", S, 1.0, 0.0)
    housing = Detection(label="housing_t5", class_id=0, box=(150, 130, 330, 250), confidence=0.7, track_id=0)
    faint = Detection(
        label="small_gear_t2", class_id=1, box=(220, 170, 280, 210), confidence=0.15, track_id=1
    )
    twin = Detection(label="small_gear_t8", class_id=2, box=(30, 150, 90, 190), confidence=0.9, track_id=2)
    roles = kb.claim("small_gear_inserted").roles()
    inserted = {
        "small_gear_inserted": ClaimEvidence(
            roles={r: RoleEvidence(score=0.9, support=0.95) for r in roles}, slot_occupied=True
        )
    }
    empty = {
        "small_gear_inserted": ClaimEvidence(
            roles={r: RoleEvidence(score=0.7, support=0.0) for r in roles}, slot_occupied=False
        )
    }
    t, said = 0.0, []
    frames = [([housing, faint.model_copy(update={"confidence": 0.8}), twin], inserted)] * 10
    frames += [([housing, faint, twin], empty)] * 20  # past ``regression_frames`` and the hysteresis
    for dets, claims in frames:
        t += 0.1
        update = engine.on_evidence(
            Evidence(t_ns=round(t * 1e9), image_size=(480, 360), detections=dets, claims=claims)
        )
        said += [r.text for r in update.responses]
    assert engine.memory.was_supported("small_gear_inserted")
    if hold:
        assert engine.shown_state("small_gear_inserted") != C
        assert not any("does not look like the small gear" in s for s in said)
    else:
        assert engine.shown_state("small_gear_inserted") == C
    for _ in range(10):  # the gear gone from the target: the empty slot contradicts it either way
        t += 0.1
        engine.on_evidence(
            Evidence(t_ns=round(t * 1e9), image_size=(480, 360), detections=[housing, twin], claims=empty)
        )
    assert engine.shown_state("small_gear_inserted") == C


@pytest.mark.parametrize("shown", ["seen", "label"])
def test_a_confirmation_the_frame_does_not_show_is_done_but_shown_insufficient(shown: str) -> None:
    """The operator confirms the small gear while the camera cannot tell (weak roles): memory holds
    it supported and the step moves on either way; with ``confirmed_shown`` "seen" (the live point)
    the operator is shown insufficient until the frame supports it too, with "label" supported."""
    kb = gearbox()
    engine = ReasoningEngine(kb, ReasoningConfig.live().model_copy(update={"confirmed_shown": shown}))
    claim = "small_gear_inserted"
    engine.memory.apply_label("housing_placed", S, 1.0, 0.0)
    weak = {claim: all_roles(kb, claim, 0.1, 0.5)}
    t = 0.0
    for _ in range(5):
        t += 0.1
        engine.on_evidence(evidence(t, weak))
    engine.on_feedback(claim, "confirm", t)
    for _ in range(5):
        t += 0.1
        engine.on_evidence(evidence(t, weak))
    assert engine.memory.state(claim) == S and engine.snapshot().current_step == "S3"
    assert engine.shown_state(claim) == (INS if shown == "seen" else S)
    for _ in range(8):  # the camera sees it inserted: shown supported either way
        t += 0.1
        engine.on_evidence(evidence(t, holding(kb, claim)))
    assert engine.shown_state(claim) == S


def _all_done(t: float = 0.0) -> ReasoningEngine:
    """The gearbox with every step done, a step-1 frame remembered for retrieval."""
    kb = gearbox()
    engine = ReasoningEngine(kb)
    engine.on_evidence(evidence(t, holding(kb, "housing_placed"), embedding=[1.0, 0.0]))
    for cid in kb.step_claims():
        engine.memory.apply_label(cid, S, 1.0, t)
    assert engine.memory.first_open_step() is None
    return engine


def test_a_finished_assembly_stays_at_its_last_step_whatever_retrieval_says() -> None:
    """With nothing open the rules score every step alike; a frame that looks like step 1's must
    not send the proposal back to step 1 (proposal.py: procedural expert)."""
    engine = _all_done()
    steps = []
    for i in range(1, 30):
        engine.on_evidence(evidence(i * 0.1, {}, embedding=[1.0, 0.0]))
        steps.append(engine.proposal.steps[0])
    assert set(steps[-20:]) == {engine.kb.step_order()[-1]}


def test_a_bare_confirmation_after_the_last_step_says_all_is_done() -> None:
    engine = _all_done()
    intent, response = say(engine, "Yes, it is.", 1.0)
    assert intent.name == "confirm" and intent.slots.claim is None and not response.clarify
    assert response.text == "Thanks. All 4 steps are done."
    assert set(response.asserted) == set(engine.kb.step_claims())
    # the correct button long after anything was said: which part is wrong may be any of them
    response = engine.on_feedback(None, "correct", 20.0)
    assert response.clarify and response.text == "Which part do you mean?"
    assert set(response.options) == {engine.kb.claim(c).entities["part"] for c in engine.kb.step_claims()}
    assert engine.memory.first_open_step() is None  # nothing was labelled
