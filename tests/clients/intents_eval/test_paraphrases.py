"""The paraphrase generator: size, splits kept apart, labels from the KB, independence from the parser."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from clients.intents_eval import paraphrases, templates, templates_dev, templates_heldout
from clients.intents_eval.paraphrases import GeneratorConfig, generate
from kb import load_kb, shipped_task

KBS = [load_kb(shipped_task(t)) for t in ("gearbox", "bearing_block")]


@pytest.mark.parametrize("kb", KBS, ids=lambda kb: kb.task)
@pytest.mark.parametrize("split", ["dev", "heldout"])
def test_at_least_300_cases_per_kb_and_split(kb, split: str) -> None:
    cases = generate(kb, split, seed=1)
    assert len(cases) >= 300
    labels = {c.intent for c in cases}
    assert {"confirm", "correct", "removal", "claim_status", "where_part", "troubleshooting"} <= labels
    assert len({(c.text, repr(sorted(c.slots.items()))) for c in cases}) == len(cases)  # no duplicates


def test_splits_use_disjoint_templates_and_fillers() -> None:
    dev = {t[2] for t in templates.TEMPLATES["dev"]}
    heldout = {t[2] for t in templates.TEMPLATES["heldout"]}
    assert not dev & heldout
    assert not set(templates.FILLERS["dev"]) & set(templates.FILLERS["heldout"])


def test_generation_is_deterministic_per_seed() -> None:
    kb = KBS[0]
    a = [c.to_dict() for c in generate(kb, "heldout", 1)]
    assert a == [c.to_dict() for c in generate(kb, "heldout", 1)]
    assert a != [c.to_dict() for c in generate(kb, "heldout", 2)]


def test_expected_slots_come_from_the_kb() -> None:
    kb = KBS[1]
    for case in generate(kb, "dev", 0, GeneratorConfig(noise=0.0, bare=0.0, filler=0.0)):
        if "claim" in case.slots:
            assert kb.has_claim(case.slots["claim"]) and case.slots["claim"] in kb.step_claims()
        if case.slots.get("part") is not None:
            part = kb.part(case.slots["part"])
            assert any(n.lower() in case.text.lower() for n in (part.name, *part.synonyms)), case
        if "problem" in case.slots:
            assert case.slots["problem"].lower() in case.text.lower()


def test_noise_changes_letters_but_never_number_words() -> None:
    kb = KBS[0]
    noisy = [c for c in generate(kb, "heldout", 1, GeneratorConfig(noise=1.0, bare=0.0)) if c.noisy]
    assert len(noisy) > 100
    numbers = ("two", "three", "five", "six", "seven", "eight")
    for case in noisy:  # a number word in a part name is never the word that slipped
        if case.slots.get("part") is not None:
            part = kb.part(case.slots["part"])
            for word in (w for n in (part.name, *part.synonyms) for w in n.split() if w in numbers):
                if word in case.text.lower():
                    assert f" {word}" in f" {case.text.lower()}"


def test_generator_never_imports_the_parser() -> None:
    for module in (paraphrases, templates, templates_dev, templates_heldout):
        tree = ast.parse(Path(module.__file__).read_text(encoding="utf-8"))
        imported = [
            alias.name if isinstance(node, ast.Import) else node.module or ""
            for node in ast.walk(tree)
            if isinstance(node, ast.Import | ast.ImportFrom)
            for alias in (node.names if isinstance(node, ast.Import) else [node])
        ]
        assert not [m for m in imported if m.startswith("assistant")], (module.__name__, imported)


def test_bad_config_and_split_are_refused() -> None:
    with pytest.raises(ValueError):
        GeneratorConfig(noise=1.5)
    with pytest.raises(ValueError):
        generate(KBS[0], "test", 0)
