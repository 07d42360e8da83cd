"""Intent parsing: shipped utterances, recogniser errors, dialogue context, other tasks."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from assistant.speech.intents import INTENT_NAMES, IntentContext, IntentParser, normalize
from kb import load_kb, parse_kb, shipped_task

ROOT = Path(__file__).resolve().parents[3]
GEARBOX = load_kb(shipped_task("gearbox"))
BRACKET = load_kb(ROOT / "tests" / "data" / "bracket.yaml")
PARSER = IntentParser(GEARBOX)
COVER_PENDING = IntentContext(pending=("cover_seated",), current_step="S4", asked_claim="cover_seated")
GEAR_PENDING = IntentContext(pending=("small_gear_inserted", "large_gear_inserted"), current_step="S2")


def manifest() -> dict[str, dict]:
    return json.loads((ROOT / "clients" / "sim" / "audio" / "manifest.json").read_text())


@pytest.mark.parametrize("uid", sorted(manifest()))
def test_every_shipped_utterance_parses_to_its_intent(uid: str) -> None:
    entry = manifest()[uid]
    intent = PARSER.parse(entry["text"], COVER_PENDING)
    assert intent.name == entry["intent"], (entry["text"], intent)
    for slot, value in entry.get("slots", {}).items():
        assert getattr(intent.slots, slot) == value
    assert 0.0 <= intent.confidence <= 1.0


@pytest.mark.parametrize(
    ("heard", "name", "part"),
    [
        ("Where does the opinion go?", "where_part", "small_gear_t2"),  # pinion -> opinion
        ("where does the small gears go", "where_part", "small_gear_t2"),
        ("Yes, the large year is in.", "confirm", "large_gear_t3"),
        ("What is the next stop?", "next_step", None),
        ("What tools do unique?", "tools", None),
        ("The gear will not slide in.", "troubleshooting", None),
        ("Why won't the gear slide on?", "troubleshooting", None),
        ("where does the gear eight go", "where_part", "small_gear_t8"),
        ("where does the gear go", "where_part", None),  # which gear: not guessed
        ("is there anything I should be care full about", "safety", None),
        ("what have I done so fa", "history", None),
    ],
)
def test_realistic_misrecognitions(heard: str, name: str, part: str | None) -> None:
    intent = PARSER.parse(heard, GEAR_PENDING)
    assert (intent.name, intent.slots.part) == (name, part), intent


def test_camera_for_cover_resolves_through_the_state_word() -> None:
    intent = PARSER.parse("Yes, the camera is seated.", IntentContext(current_step="S4"))
    assert intent.name == "confirm" and intent.slots.claim == "cover_seated" and not intent.clarify


def test_confirmation_resolves_against_the_pending_claim() -> None:
    intent = PARSER.parse("Yes, it is.", COVER_PENDING)
    assert intent.name == "confirm" and intent.slots.claim == "cover_seated"
    intent = PARSER.parse("Yes, the small gear is inserted.", COVER_PENDING)
    assert intent.slots.claim == "small_gear_inserted"  # the part named wins over context


def test_correction_without_a_part_refers_to_what_was_just_said() -> None:
    intent = PARSER.parse(
        "No, that is wrong.", {"pending": ["small_gear_inserted"], "last_claim": "housing_placed"}
    )
    assert intent.name == "correct" and intent.slots.claim == "housing_placed"


def test_conflicting_state_word_and_context_ask_back() -> None:
    intent = PARSER.parse(
        "Yes, it is seated.", IntentContext(pending=("small_gear_inserted",), current_step="S2")
    )
    assert intent.name == "confirm" and intent.clarify and intent.slots.claim is None
    assert set(intent.options) == {"small_gear_t2", "cover_t5"} and "?" in (intent.question or "")


def test_mixed_yes_and_no_asks_back() -> None:
    intent = PARSER.parse("Yes, it is not in.", COVER_PENDING)
    assert intent.clarify


def test_two_near_equal_part_matches_ask_back() -> None:
    data = BRACKET.model_dump()
    for part in data["parts"]:
        if part["id"] == "bracket_a":
            part.update(name="retainer ring", synonyms=[])
        if part["id"] == "bracket_b":
            part.update(name="retained ring", synonyms=[])
    parser = IntentParser(parse_kb(data))
    intent = parser.parse("Where does the retainex ring go?")
    assert (
        intent.name == "where_part" and intent.clarify and set(intent.options) == {"bracket_a", "bracket_b"}
    )
    assert parser.parse("Where does the retained ring go?").slots.part == "bracket_b"  # exact wins


def test_short_words_must_match_exactly() -> None:
    assert PARSER.parse("where does the top go").slots.part == "cover_t5"
    assert PARSER.parse("where does the stop go").slots.part is None


def test_other_task_vocabulary_comes_from_its_kb() -> None:
    parser = IntentParser(BRACKET)
    assert parser.parse("Where does the acorn nut go?").slots.part == "cap_nut"
    intent = parser.parse("The bolt won't thread.")
    assert intent.name == "troubleshooting" and intent.slots.problem == "the bolt will not thread"
    intent = parser.parse("Yes, the bracket is bolted.")
    assert intent.name == "confirm" and intent.slots.claim == "bracket_bolted"
    assert parser.parse("Where does the pinion go?").slots.part is None  # gearbox words mean nothing here


def test_normalize() -> None:
    assert normalize("It's the Type-5 cover, isn't it?") == "it is the type five cover is not it"


@settings(deadline=None)
@given(st.text(max_size=80))
def test_any_text_gives_a_known_intent(text: str) -> None:
    intent = PARSER.parse(text, GEAR_PENDING)
    assert intent.name in INTENT_NAMES and 0.0 <= intent.confidence <= 1.0


def test_intents_survive_the_real_recogniser(whisper_stt) -> None:
    """Shipped WAVs -> bundled tiny.en (with the KB's part names as hotwords) -> intents."""
    import wave

    import numpy as np

    wrong = []
    entries = manifest()
    for entry in entries.values():
        with wave.open(str(ROOT / "clients" / "sim" / "audio" / entry["file"]), "rb") as w:
            pcm = np.frombuffer(w.readframes(w.getnframes()), dtype="<i2")
        heard = whisper_stt.transcribe(pcm, vocabulary=PARSER.vocabulary()).text
        intent = PARSER.parse(heard, COVER_PENDING)
        slots_ok = all(getattr(intent.slots, k) == v for k, v in entry.get("slots", {}).items())
        if intent.name != entry["intent"] or not slots_ok:
            wrong.append((entry["text"], heard, intent.name))
    assert len(wrong) <= 2, wrong  # measured here: 1 of 18 ("pinion" heard as "billion")


@pytest.mark.parametrize(
    ("text", "part"),
    [
        ("Can the robot check the cover?", "cover_t5"),
        ("robot, have a look at the small gear", "small_gear_t2"),
        ("please double check it", None),
    ],
)
def test_request_check(text: str, part: str | None) -> None:
    intent = IntentParser(load_kb(shipped_task("gearbox"))).parse(text)
    assert intent.name == "request_check"
    assert intent.slots.part == part
