"""What operators say: polarity, removal, hedges, questions inside statements, KB synonyms."""

from __future__ import annotations

import pytest

from assistant.speech.intents import IntentContext, IntentParser, polarity
from kb import load_kb, shipped_task

GEARBOX = load_kb(shipped_task("gearbox"))
BEARING = load_kb(shipped_task("bearing_block"))
PARSER = IntentParser(GEARBOX)
IN_S2 = IntentContext(pending=("small_gear_inserted",), current_step="S2", asked_claim="small_gear_inserted")


@pytest.mark.parametrize(
    ("text", "claim"),
    [
        ("The cover is installed wrong.", "cover_seated"),
        ("The cover is not seated right.", "cover_seated"),
        ("I put it in incorrectly.", "small_gear_inserted"),
        ("I think I put the small gear in incorrectly.", "small_gear_inserted"),
        ("The large gear is sitting crooked", "large_gear_inserted"),
        ("the cover is sitting too high", "cover_seated"),
        ("It did not go in properly", "small_gear_inserted"),
        ("no housing on the fixture", "housing_placed"),
    ],
)
def test_negative_statements_are_corrections(text: str, claim: str) -> None:
    intent = PARSER.parse(text, IN_S2)
    assert (intent.name, intent.slots.claim, intent.removal) == ("correct", claim, False), intent


def test_the_issue_lever_sentence_is_a_correction_in_a_task_with_a_lever() -> None:
    data = GEARBOX.model_dump()
    for part in data["parts"]:
        if part["id"] == "small_gear_t2":
            part["synonyms"] = [*part["synonyms"], "lever"]
    parser = IntentParser(type(GEARBOX).model_validate(data))
    intent = parser.parse("I think I put the lever in incorrectly", IN_S2)
    assert intent.name == "correct" and intent.slots.claim == "small_gear_inserted" and intent.hedged


@pytest.mark.parametrize(
    ("text", "claim"),
    [
        ("I removed the housing.", "housing_placed"),
        ("Took the large gear out again.", "large_gear_inserted"),
        ("The cover is off again", "cover_seated"),
        ("I had to take the lid off", "cover_seated"),
        ("Yes, I took it out.", "small_gear_inserted"),
        ("the pinion fell off", "small_gear_inserted"),
    ],
)
def test_removals_leave_the_claim_not_true(text: str, claim: str) -> None:
    intent = PARSER.parse(text, IN_S2)
    assert (intent.name, intent.slots.claim, intent.removal) == ("correct", claim, True), intent


@pytest.mark.parametrize(
    "text",
    [
        "Is it seated?",
        "Is the small gear in properly?",
        "I put the gear on, is it in?",
        "Did I seat the cover right?",
    ],
)
def test_questions_are_never_labels(text: str) -> None:
    intent = PARSER.parse(text, IN_S2)
    assert intent.name == "claim_status", intent


def test_a_question_about_the_state_keeps_the_claim_it_names() -> None:
    intent = PARSER.parse("Is the cover seated?", IN_S2)
    assert intent.slots.claim == "cover_seated" and intent.slots.part == "cover_t5"


def test_uncertainty_is_a_question_not_a_label() -> None:
    intent = PARSER.parse("I'm not sure the small gear is in", IN_S2)
    assert intent.name == "claim_status" and intent.slots.claim == "small_gear_inserted"


def test_hedges_keep_the_polarity_and_lower_the_confidence() -> None:
    plain = PARSER.parse("The small gear is inserted.", IN_S2)
    hedged = PARSER.parse("I think the small gear is inserted.", IN_S2)
    assert plain.name == hedged.name == "confirm" and hedged.hedged and not plain.hedged
    assert hedged.confidence < plain.confidence
    assert PARSER.parse("Probably the cover is not seated", IN_S2).name == "correct"


def test_positive_statements_stay_confirmations() -> None:
    for text in (
        "The type-5 cover is seated on the housing with no gap along the rim",
        "Nothing wrong, the cover is seated",
    ):
        intent = PARSER.parse(text, IN_S2)
        assert (intent.name, intent.slots.claim) == ("confirm", "cover_seated"), (text, intent)


def test_a_negated_modal_is_a_problem_not_a_state() -> None:
    assert PARSER.parse("The gear will not slide on.", IN_S2).name == "troubleshooting"
    assert PARSER.parse("It doesn't look right", IN_S2).name == "correct"


def test_statement_with_a_question_after_it_is_a_label() -> None:
    intent = PARSER.parse("The housing is on the fixture, what's next?", IN_S2)
    assert (intent.name, intent.slots.claim) == ("confirm", "housing_placed")


def test_steps_by_number() -> None:
    intent = PARSER.parse("Step 2 is done", IntentContext())
    assert (intent.name, intent.slots.step, intent.slots.claim) == ("confirm", "S2", "small_gear_inserted")
    assert PARSER.parse("Is step three done?").name == "claim_status"


def test_leading_fillers_do_not_read_as_yes() -> None:
    assert PARSER.parse("Okay, the cover isn't seated properly", IN_S2).name == "correct"
    assert PARSER.parse("Okay, what's next?", IN_S2).name == "next_step"
    assert PARSER.parse("Um, so, where does the pinion go?", IN_S2).slots.part == "small_gear_t2"
    assert PARSER.parse("Okay.", IN_S2).name == "confirm"  # alone it answers the open question


def test_the_subject_wins_over_its_target() -> None:
    intent = PARSER.parse("I put the cover on the housing", IN_S2)
    assert (intent.name, intent.slots.part) == ("confirm", "cover_t5")


def test_misheard_polarity_words_still_count() -> None:
    assert PARSER.parse("the cover is croked", IN_S2).name == "correct"
    assert PARSER.parse("I remved the cover", IN_S2).removal


def test_second_kb_synonyms_and_removal() -> None:
    parser = IntentParser(BEARING)
    ctx = IntentContext(pending=("bearing_seated",), current_step="B1")
    intent = parser.parse("I pulled the ball bearing back out", ctx)
    assert (intent.name, intent.slots.claim, intent.removal) == ("correct", "bearing_seated", True)
    intent = parser.parse("the lid isn't fitted right", ctx)
    assert (intent.name, intent.slots.claim) == ("correct", "cap_fitted")
    intent = parser.parse("where does the unsealed bearing go", ctx)
    assert (intent.name, intent.slots.part, intent.removal) == ("where_part", "bearing_open", False)


@pytest.mark.parametrize(
    ("norm", "expected"),
    [
        ("the cover is seated", "positive"),
        ("the cover is not seated", "negative"),
        ("i took the gear out of the box", "positive"),
        ("i took the gear out", "removal"),
        ("i am not sure it is in", "uncertain"),
        ("there is nothing wrong", "positive"),
    ],
)
def test_polarity(norm: str, expected: str) -> None:
    assert polarity(norm) == expected


def test_through_the_engine_removal_leaves_the_claim_not_true_and_questions_change_nothing() -> None:
    from assistant.reasoning import ClaimState, ReasoningEngine

    engine = ReasoningEngine(GEARBOX)
    engine.memory.apply_label("housing_placed", ClaimState.SUPPORTED, 1.0, 0.0)
    ask = PARSER.parse("Is the housing on the fixture?", engine.intent_context())
    response = engine.on_intent(ask, 1.0)
    assert engine.memory.state("housing_placed") == ClaimState.SUPPORTED and response.text.startswith("Yes")
    removed = PARSER.parse("I removed the housing again", engine.intent_context())
    response = engine.on_intent(removed, 2.0)
    assert engine.memory.state("housing_placed") == ClaimState.CONTRADICTED
    assert "not true yet that the type-5 housing is on the fixture" in response.text
    wrong = PARSER.parse("I think I put the cover on wrong", engine.intent_context())
    engine.on_intent(wrong, 3.0)
    assert engine.memory.state("cover_seated") == ClaimState.CONTRADICTED


def test_a_letter_match_across_words_does_not_swallow_an_exact_name() -> None:
    # "of the housing" spelt together is close to "other housing" (a synonym of the type-6 housing)
    assert PARSER.parse("what is the purpose of the housing").slots.part == "housing_t5"
    assert PARSER.parse("where does the other housing go").slots.part == "housing_t6"


@pytest.mark.parametrize(
    ("text", "name"),
    [
        ("hang on, tell me where the cover goes", "where_part"),  # "on" is not the state "on" here
        ("hold on, what is the small gear exactly?", "part_query"),
        ("hang on yeah", "confirm"),
        ("what part am I holding up?", "part_query"),  # the operator holds it up
        ("what's holding me up?", "why_not"),  # something holds the operator up
        ("what is holding things up", "why_not"),
        ("what am I doing next?", "next_step"),
        ("what am I doing right now?", "current_step"),
        ("where are we in the steps?", "current_step"),
        ("so then, can you see what I'm holding?", "part_query"),  # "so then" is a lead-in, not "then what"
        ("can you see wheter the cover is seated?", "claim_status"),  # a slip of "whether"
    ],
)
def test_lead_ins_and_look_alike_phrases(text: str, name: str) -> None:
    assert PARSER.parse(text, IN_S2).name == name


def test_a_slip_nearer_a_positive_manner_word_stays_positive() -> None:
    assert polarity("the cover is seated correectly") == "positive"  # one letter from "correctly"
    assert polarity("the cover is seated incorectly") == "negative"  # one letter from "incorrectly"
    assert PARSER.parse("The cover is seated correectly", IN_S2).name == "confirm"


def test_a_described_problem_with_a_plea_for_help_is_that_problem() -> None:
    parser = IntentParser(BEARING)
    intent = parser.parse("erm the bearring tilts in the bore what should i do")
    assert intent.name == "troubleshooting" and intent.slots.problem == "the bearing tilts in the bore"
    assert parser.parse("what should I do now?").name == "next_step"  # no problem named: the next step


@pytest.mark.parametrize(
    ("text", "name"),
    [
        ("what's this bit then?", "part_query"),  # a closing "then" is not "what then"
        ("and then?", "next_step"),
        ("no clue what this one is, help me out", "part_query"),  # the embedded question is the request
        ("got the cover here, where to?", "where_part"),
        ("what's coming up?", "next_step"),
        ("which bit of the job am I on?", "current_step"),
        ("how come it won't go forward?", "why_not"),
        ("how many steps have I got through?", "history"),
        ("do I want a spanner for this?", "tools"),
        ("do I need gloves on for this?", "safety"),
        ("run that by me again", "repeat"),
        ("can you get that checked?", "request_check"),
        ("that's step one sorted", "confirm"),
        ("yeah so the cover's not seated right", "correct"),  # "yeah so" opens, it does not answer
        ("yeah so book me a day off next week", "unknown"),  # "next week" is a date
        ("I think the cover is seated, is it?", "claim_status"),  # a tag question asks
        ("i think the cover is seated is it", "claim_status"),  # the same without the comma
        ("I can't tell if the cover is seated, can you?", "claim_status"),
    ],
)
def test_shop_floor_phrasings(text: str, name: str) -> None:
    assert PARSER.parse(text, IN_S2).name == name


def test_come_out_again_is_a_removal_not_a_repeat() -> None:
    intent = PARSER.parse("the small gear's come out again", IN_S2)
    assert intent.name == "correct" and intent.removal and intent.slots.claim == "small_gear_inserted"
    assert PARSER.parse("come again?", IN_S2).name == "repeat"
