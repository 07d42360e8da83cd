"""DialogueMemory on its own: what the operator heard, and which claim a bare answer is about."""

from __future__ import annotations

from assistant.reasoning import ClaimState, Memory, ReasoningConfig, Response
from assistant.reasoning.arrivals import SlotArrivals
from assistant.reasoning.dialogue import DialogueMemory
from tests.assistant.reasoning.helpers import gearbox

ASK = Response("Is the small gear fully inserted?", "confirm_request", claim="small_gear_inserted")
WARN = Response("Hold on: the large gear ...", "warning", claim="large_gear_inserted")


def _dialogue(config: ReasoningConfig | None = None) -> tuple[DialogueMemory, Memory]:
    kb = gearbox()
    memory = Memory(kb)
    return DialogueMemory(kb, config or ReasoningConfig(), memory, SlotArrivals()), memory


def test_a_question_counts_only_once_heard_and_within_the_answer_window() -> None:
    cfg = ReasoningConfig(reaction_s=1.0, answer_window_s=10.0)
    dialogue, _ = _dialogue(cfg)
    dialogue.said(5.0, ASK)
    assert dialogue.open_question(now=5.2, started=5.2) is None  # begun before it could be heard
    assert dialogue.open_question(now=7.0, started=6.5) == "small_gear_inserted"
    assert dialogue.open_question(now=7.0) == "small_gear_inserted"  # typed: no start time
    assert dialogue.open_question(now=20.0, started=16.0) is None  # too long ago


def test_an_answered_question_is_closed_and_a_later_response_supersedes_it() -> None:
    dialogue, memory = _dialogue()
    dialogue.said(1.0, ASK)
    dialogue.said(2.0, WARN)
    assert dialogue.open_question(now=4.0, started=4.0) is None
    assert dialogue.last_heard_claim(now=4.0, started=4.0) == "large_gear_inserted"
    assert dialogue.last_heard_claim(now=9.0, started=9.0) is None  # beyond reply_window_s
    dialogue, memory = _dialogue()
    dialogue.said(1.0, ASK)
    memory.apply_label("small_gear_inserted", ClaimState.SUPPORTED, 1.0, 2.0)
    assert dialogue.open_question(now=4.0, started=4.0) is None  # no longer insufficient


def test_resolve_claim_falls_back_from_the_named_part_to_the_only_pending_claim() -> None:
    dialogue, _ = _dialogue()
    pending = ("small_gear_inserted", "large_gear_inserted")
    assert (
        dialogue.resolve_claim("large_gear_t3", now=1.0, pending=pending, current="S2")
        == "large_gear_inserted"
    )
    # the only pending claim of the current step (S2 inserts the small gear)
    assert dialogue.resolve_claim(None, now=1.0, pending=pending, current="S2") == "small_gear_inserted"
    assert dialogue.resolve_claim(None, now=1.0, pending=pending, current=None) is None  # two pending
    dialogue.said(0.5, WARN)
    assert (
        dialogue.resolve_claim(None, now=1.0, pending=pending, current="S2", correcting=True)
        == "large_gear_inserted"
    )
