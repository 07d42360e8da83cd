"""The learned second opinion on the intent name: head files, the override rule, the shipped model.

The stub-encoder tests pin the override rule exactly (a head whose winner and probability are set by
hand); the shipped-model tests run the real all-MiniLM-L6-v2 encoder and the shipped head on
utterances the rules alone get wrong, and check the slots still come from the KB's words.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pytest

from assistant.speech.intents import (
    IntentClassifier,
    IntentClassifierError,
    IntentHead,
    IntentParser,
    IntentParserConfig,
    shipped_head_path,
)
from assistant.speech.intents.classifier import CUE_NAMES, EMBEDDING_MODEL, cue_vector
from kb import load_kb, shipped_task

KB = load_kb(shipped_task("gearbox"))
DIM = 8


class StubEncoder:
    """Every text embeds to the same unit vector: the head alone decides."""

    name = EMBEDDING_MODEL

    def encode(self, texts: Sequence[str]) -> np.ndarray:
        v = np.zeros((len(texts), DIM), dtype=np.float32)
        v[:, 0] = 1.0
        return v


def head_for(winner: str, probability: float, other: str = "unknown") -> IntentHead:
    """Two classes; ``winner`` gets ``probability`` for the stub's embedding (no cue weight)."""
    logit = float(np.log(probability / (1.0 - probability)))
    classes = tuple(sorted((winner, other)))
    weights = np.zeros((2, DIM + len(CUE_NAMES)), dtype=np.float32)
    weights[classes.index(winner), 0] = logit
    return IntentHead(classes, weights, np.zeros(2, dtype=np.float32), cue_weight=0.0)


def test_head_round_trips_through_its_file(tmp_path: Path) -> None:
    head = head_for("next_step", 0.8)
    head = IntentHead(head.classes, head.weights, head.bias, 0.3, info={"utterances": 12})
    path = tmp_path / "head.npz"
    head.save(path)
    again = IntentHead.load(path)
    assert again.classes == head.classes and again.cue_weight == pytest.approx(0.3)
    assert np.allclose(again.weights, head.weights) and again.info == {"utterances": 12}
    assert again.encoder == EMBEDDING_MODEL


def test_bad_head_files_are_typed_errors(tmp_path: Path) -> None:
    path = tmp_path / "head.npz"
    head_for("next_step", 0.8).save(path)
    path.with_suffix(".json").write_text('{"format": "something-else"}')
    with pytest.raises(IntentClassifierError, match="not an intent head sidecar"):
        IntentHead.load(path)
    head_for("next_step", 0.8).save(path)
    path.write_bytes(path.read_bytes()[:40])
    with pytest.raises(IntentClassifierError, match="not a readable intent head"):
        IntentHead.load(path)
    with pytest.raises(IntentClassifierError, match="not a readable intent head"):
        IntentHead.load(tmp_path / "missing.npz")
    with pytest.raises(IntentClassifierError, match="shapes do not agree"):
        IntentHead(("a", "b"), np.zeros((3, DIM + 5)), np.zeros(2), 0.0)


def test_head_for_another_encoder_is_refused() -> None:
    head = head_for("next_step", 0.8)
    other = IntentHead(head.classes, head.weights, head.bias, 0.0, encoder="some-other-encoder")
    with pytest.raises(IntentClassifierError, match="trained on 'some-other-encoder'"):
        IntentClassifier(StubEncoder(), other)


def test_cues_say_question_and_polarity() -> None:
    parser = IntentParser(KB)
    assert (
        parser.sentence_cues("is the housing on the fixture?").tolist()
        == cue_vector(True, "positive").tolist()
    )
    assert parser.sentence_cues("I took the cover off again")[CUE_NAMES.index("removal")] == 1.0
    assert parser.sentence_cues("the cover is not seated right")[CUE_NAMES.index("negative")] == 1.0
    assert parser.sentence_cues("").tolist() == cue_vector(False, "positive").tolist()


def test_classifier_overrides_the_name_from_its_threshold_and_the_rules_fill_the_slots() -> None:
    text = "where does the cover go"  # the rules: where_part, part cover
    assert IntentParser(KB).parse(text).name == "where_part"
    classifier = IntentClassifier(StubEncoder(), head_for("part_query", 0.6))
    below = IntentParser(KB, IntentParserConfig(classifier_min_probability=0.7), classifier)
    assert below.parse(text).name == "where_part"  # 0.6 < 0.7: the rules stand
    above = IntentParser(KB, IntentParserConfig(classifier_min_probability=0.5), classifier)
    intent = above.parse(text)
    assert (
        intent.name == "part_query"
        and intent.slots.part == KB.parts[[p.name for p in KB.parts].index("cover")].id
    )
    assert intent.confidence == pytest.approx(0.9 * 0.6, abs=1e-3)


def test_a_removal_from_the_classifier_is_a_correction_with_the_claim() -> None:
    classifier = IntentClassifier(StubEncoder(), head_for("removal", 0.9))
    intent = IntentParser(KB, classifier=classifier).parse("the cover, hmm")
    assert intent.name == "correct" and intent.removal
    assert intent.slots.claim == "cover_seated"


def test_the_rules_asking_back_keep_the_question() -> None:
    text, context = "Yes, it is seated.", {"pending": ["small_gear_inserted"], "current_step": "S2"}
    rules = IntentParser(KB).parse(text, context)  # "seated" and the context point at two claims
    assert rules.clarify
    classifier = IntentClassifier(StubEncoder(), head_for("history", 0.99))
    intent = IntentParser(KB, classifier=classifier).parse(text, context)
    assert intent.clarify and intent.name == rules.name and intent.question == rules.question


@pytest.fixture(scope="module")
def shipped() -> IntentClassifier:
    return IntentClassifier.shipped()


def test_shipped_head_is_the_one_the_service_loads(shipped: IntentClassifier) -> None:
    assert shipped_head_path().is_file() and shipped.head.encoder == EMBEDDING_MODEL
    assert {"confirm", "correct", "removal", "claim_status", "unknown"} <= set(shipped.head.classes)
    assert (shipped.head.info or {}).get("trained_on", "").startswith("dev paraphrases")


@pytest.mark.parametrize(
    ("text", "context", "name", "part", "claim"),
    [
        # a question the rules took for a confirmation: never tick a claim off on it
        ("ey up did i place the base right", {"current_step": "S3"}, "claim_status", "housing_t5", "housing_placed"),
        # a leading "yeah" read as a yes by the rules
        ("Yeah, double check the big wheel for me", {"current_step": "S2"}, "request_check", "large_gear_t3", None),
        ("Remind me what the main gear looks like", {"current_step": "S3"}, "part_query", "large_gear_t3", None),
        ("Go on then, the gear two is not in all the way", {"current_step": "S1"}, "correct", "small_gear_t2",
         "small_gear_inserted"),
    ],
)  # fmt: skip
def test_shipped_classifier_fixes_what_the_rules_miss(
    shipped: IntentClassifier, text: str, context: dict, name: str, part: str, claim: str | None
) -> None:
    assert IntentParser(KB).parse(text, context).name != name  # the rules alone get it wrong
    intent = IntentParser(KB, classifier=shipped).parse(text, context)
    assert (intent.name, intent.slots.part) == (name, part)
    if claim is not None:
        assert intent.slots.claim == claim and not intent.removal


def test_shipped_classifier_keeps_what_the_rules_get_right(shipped: IntentClassifier) -> None:
    parser = IntentParser(KB, classifier=shipped)
    assert parser.parse("what is the next step?").name == "next_step"
    got = parser.parse("I removed the housing")
    assert got.name == "correct" and got.removal and got.slots.claim == "housing_placed"
    assert parser.parse("the cover is seated", {"current_step": "S4"}).name == "confirm"
    assert parser.parse("has anyone seen my phone charger").name == "unknown"


def test_service_refuses_to_start_with_a_bad_head(tmp_path: Path) -> None:
    from assistant.config import load_service_config
    from assistant.services import Services, ServiceStartupError

    bad = tmp_path / "head.npz"
    bad.write_bytes(b"not a head")
    overrides = {
        "task": shipped_task("gearbox"),
        "trace_dir": tmp_path / "traces",
        "speech.enabled": False,
        "vision.enabled": False,
        "zenoh_enabled": False,
        "intents.head": str(bad),
    }
    with pytest.raises(ServiceStartupError, match="not a readable intent head"):
        Services.build(load_service_config(env={}, overrides=overrides))
    off = Services.build(load_service_config(env={}, overrides=overrides | {"intents.classifier": False}))
    try:
        assert off.intent_classifier is None
    finally:
        off.close()


def test_the_classifier_never_makes_a_confirmation_the_rules_did_not_find() -> None:
    asked = {"asked_claim": "housing_placed", "pending": ["housing_placed"], "current_step": "S1"}
    classifier = IntentClassifier(StubEncoder(), head_for("confirm", 0.99))
    parser = IntentParser(KB, classifier=classifier)
    for text in ("work to step in my arm", "thank you"):  # a garbled transcript, a courtesy
        assert IntentParser(KB).parse(text, asked).name != "confirm"
        assert parser.parse(text, asked).name != "confirm"
    assert parser.parse("yes, done", asked).name == "confirm"  # the rules' own yes stands


def test_shipped_classifier_reads_courtesies_as_nothing(shipped: IntentClassifier) -> None:
    asked = {"asked_claim": "housing_placed", "pending": ["housing_placed"], "current_step": "S1"}
    parser = IntentParser(KB, classifier=shipped)
    for text in ("thank you", "great, thanks", "work to step in my arm"):
        assert parser.parse(text, asked).name not in ("confirm", "correct")


def test_the_classifier_never_reads_an_operators_no_as_nothing() -> None:
    asked = {"asked_claim": "small_gear_inserted", "pending": ["small_gear_inserted"], "current_step": "S2"}
    text = "No, nothing wrong"  # "No, that is wrong." as the recogniser heard it in a live session
    rules = IntentParser(KB).parse(text, asked)
    assert rules.name == "correct"
    classifier = IntentClassifier(StubEncoder(), head_for("unknown", 0.99, other="history"))
    got = IntentParser(KB, classifier=classifier).parse(text, asked)
    assert got.name == "correct" and got.slots.claim == "small_gear_inserted"
    # off-topic talk the rules mistook for a question is still the classifier's to fix
    assert IntentParser(KB, classifier=classifier).parse("has anyone seen my phone?").name == "unknown"
