"""Grounded responses: KB wording, missing evidence in words, never stating unsupported claims."""

from __future__ import annotations

from dataclasses import replace

from hypothesis import given, settings
from hypothesis import strategies as st

from assistant.reasoning import (
    ClaimState,
    Memory,
    Responder,
    SessionView,
    StepProposer,
    Verdict,
    VerdictReason,
    Verifier,
)
from assistant.reasoning.handling import HeldPart
from assistant.speech.intents import Intent, IntentSlots
from tests.assistant.reasoning.helpers import all_roles, bracket, detection, evidence, gearbox, holding

S, C, INS = ClaimState.SUPPORTED, ClaimState.CONTRADICTED, ClaimState.INSUFFICIENT
ASKABLE = [
    "part_query",
    "where_part",
    "next_step",
    "current_step",
    "why_not",
    "history",
    "tools",
    "safety",
    "troubleshooting",
    "unknown",
]


def ask(name: str, **slots: str) -> Intent:
    return Intent(name, IntentSlots(**slots), 0.9, name)


def view_of(kb, memory: Memory, ev=None, verdicts=None, t: float = 10.0) -> SessionView:
    proposal = StepProposer(kb).propose(ev, memory, t)
    return SessionView(memory, proposal, verdicts or {}, ev, t, 0.0)


def check_grounding(kb, memory: Memory, text: str, asserted) -> None:
    assert set(asserted) <= set(memory.supported())
    for cid in kb.step_claims():
        if memory.state(cid) != S:
            assert f"{kb.claim(cid).description} (" not in text, (cid, text)
    for sid in kb.step_order():
        if not memory.step_complete(sid):
            assert f"({kb.step(sid).name.lower()}) is done" not in text, (sid, text)
    if memory.first_open_step() is not None:
        assert "steps are done" not in text


def test_next_step_uses_kb_guidance_and_preconditions() -> None:
    kb = gearbox()
    m = Memory(kb)
    m.apply_label("housing_placed", S, 1.0, 1.0)
    r = Responder(kb).respond(ask("next_step"), view_of(kb, m))
    assert r.kind == "guidance"
    assert r.text.startswith("Step 2 of 4: Insert the small gear.") and kb.step("S2").guidance in r.text
    assert "housing_placed" in r.grounded_on


def test_why_not_names_the_missing_prerequisite() -> None:
    kb = gearbox()
    m = Memory(kb)
    v = view_of(kb, m)
    r = Responder(kb).respond(ask("why_not", step="S2"), v)
    assert "Place the housing is not verified yet" in r.text
    assert "housing_placed" in r.grounded_on


def test_why_not_names_missing_evidence_in_kb_words() -> None:
    kb = gearbox()
    m = Memory(kb)
    m.apply_label("housing_placed", S, 1.0, 0.0)
    ev = evidence(claims={"small_gear_inserted": {"identity_disambiguation": (0.9, 0.9)}})
    verdicts = Verifier(kb).verify_all(["small_gear_inserted"], ev, m.states)
    r = Responder(kb).respond(ask("why_not"), view_of(kb, m, ev, verdicts))
    assert kb.role_descriptions["insertion"] in r.text  # the most needed missing cue
    assert r.kind == "answer"


def test_why_not_explains_a_contradiction_with_the_counterfactual() -> None:
    kb = gearbox()
    m = Memory(kb)
    m.apply_label("housing_placed", S, 1.0, 0.0)
    ev = evidence(claims={"small_gear_inserted": all_roles(kb, "small_gear_inserted", 0.9, 0.05)})
    verdicts = Verifier(kb).verify_all(["small_gear_inserted"], ev, m.states)
    m.apply_verdict(verdicts["small_gear_inserted"], 1.0)
    r = Responder(kb).respond(ask("why_not"), view_of(kb, m, ev, verdicts))
    assert r.kind == "warning"
    assert "it looks like" in r.text
    assert any(
        cf.description in r.text for cf in kb.claim("small_gear_inserted").counterfactuals if cf.description
    )


def test_part_query_hedges_when_identity_is_not_clear() -> None:
    kb = gearbox()
    m = Memory(kb)
    clear = evidence(detections=[detection("small_gear_t2", 0.9, 0.6)])
    r = Responder(kb).respond(ask("part_query"), view_of(kb, m, clear))
    assert r.text.startswith("It looks like the small gear") and not r.clarify
    unclear = evidence(detections=[detection("small_gear_t2", 0.9, 0.05)])
    r = Responder(kb).respond(ask("part_query"), view_of(kb, m, unclear))
    assert r.clarify and set(r.options) == {"small_gear_t2", "small_gear_t8"}
    assert kb.role_descriptions["identity_disambiguation"] in r.text
    r = Responder(kb).respond(ask("part_query"), view_of(kb, m, evidence()))
    assert r.clarify


def test_where_part_tools_safety_troubleshooting_come_from_the_kb() -> None:
    kb = gearbox()
    m = Memory(kb)
    responder = Responder(kb)
    r = responder.respond(ask("where_part", part="small_gear_t2"), view_of(kb, m))
    assert kb.part("small_gear_t2").location in r.text
    r = responder.respond(ask("where_part", part="small_gear_t8"), view_of(kb, m))
    assert "not used in this build" in r.text
    r = responder.respond(ask("tools", step="S4"), view_of(kb, m))
    assert "flat palm" in r.text and "rubber mallet" in r.text
    r = responder.respond(ask("tools", step="S2"), view_of(kb, m))
    assert r.text.startswith("No tools are needed")
    r = responder.respond(ask("safety", step="S2"), view_of(kb, m))
    assert kb.step("S2").safety in r.text and kb.safety[0] in r.text and r.kind == "warning"
    r = responder.respond(ask("troubleshooting", problem="the gears do not mesh"), view_of(kb, m))
    assert kb.step("S3").troubleshooting[0].fix in r.text
    r = responder.respond(ask("troubleshooting"), view_of(kb, m))
    assert r.clarify and kb.step("S1").troubleshooting[0].problem in r.text


def test_history_lists_completed_steps_with_how_and_when() -> None:
    kb = gearbox()
    m = Memory(kb)
    m.apply_verdict(Verdict("housing_placed", S, VerdictReason.SUPPORTED, 0.9, 0.0, 0.8), 5.0)
    m.apply_label("small_gear_inserted", S, 0.9, 65.0)
    r = Responder(kb).respond(ask("history"), view_of(kb, m))
    assert "Step 1 (place the housing) is done (verified at 0:05)" in r.text
    assert "Step 2 (insert the small gear) is done (you confirmed at 1:05)" in r.text
    assert "Still to do: insert the large gear, seat the cover." in r.text
    assert set(r.asserted) == {"housing_placed", "small_gear_inserted"}


def test_confirm_request_names_missing_cues() -> None:
    kb = gearbox()
    m = Memory(kb)
    ev = evidence(claims={"cover_seated": {"identity_disambiguation": (0.9, 0.9)}})
    verdicts = Verifier(kb).verify_all(["cover_seated"], ev, m.states)
    r = Responder(kb).confirm_request("cover_seated", view_of(kb, m, ev, verdicts))
    assert r.kind == "confirm_request" and r.claim == "cover_seated"
    assert kb.role_descriptions["gap_visibility"] in r.text


def test_confirm_request_names_the_look_alike_when_it_explains_the_view_better() -> None:
    from assistant.reasoning import VerifierConfig

    kb = gearbox()
    m = Memory(kb)
    roles = all_roles(kb, "housing_placed", 0.8, 0.8)
    roles |= {"identity_disambiguation": (0.8, 0.03), "claim_disambiguation": (0.75, 0.03)}
    twin = all_roles(kb, "housing_t6_placed", 0.8, 0.8) | {"identity_disambiguation": (0.8, 0.97)}
    ev = evidence(claims={"housing_placed": roles, "housing_t6_placed": twin})
    verdicts = Verifier(kb, VerifierConfig.live()).verify_all(["housing_placed"], ev, m.states)
    assert verdicts["housing_placed"].state == INS
    r = Responder(kb).confirm_request("housing_placed", view_of(kb, m, ev, verdicts))
    assert r.kind == "confirm_request" and "Is it?" in r.text
    assert "tell it apart from the type six housing" in r.text  # the KB's name of the look-alike
    assert kb.role_descriptions["identity_disambiguation"] in r.text


def test_a_blocked_claim_warning_names_the_step_to_do_first() -> None:
    kb = gearbox()
    m = Memory(kb)
    m.apply_label("housing_placed", C, 1.0, 0.0)
    verdicts = Verifier(kb).verify_all(["small_gear_inserted"], evidence(), m.states)
    r = Responder(kb).on_change("small_gear_inserted", INS, C, view_of(kb, m, None, verdicts))
    assert r is not None and r.kind == "warning"
    assert r.text.endswith("Place the housing first.") and "Fix " not in r.text


def test_phraser_hook_rephrases_but_falls_back_on_failure() -> None:
    kb = bracket()
    m = Memory(kb)
    upper = Responder(kb, phraser=lambda response, facts: response.text.upper())
    assert upper.respond(ask("next_step"), view_of(kb, m)).text.startswith("STEP 1 OF 2")

    def broken(response, facts):
        raise TimeoutError

    assert (
        Responder(kb, phraser=broken).respond(ask("next_step"), view_of(kb, m)).text.startswith("Step 1 of 2")
    )


state_st = st.sampled_from(["none", "visual_s", "visual_c", "confirm", "correct"])


@settings(max_examples=60, deadline=None)
@given(
    st.fixed_dictionaries({c: state_st for c in gearbox().step_claims()}),
    st.sampled_from(gearbox().step_claims()),
    st.floats(0.0, 1.0),
    st.floats(0.0, 1.0),
)
def test_no_response_states_an_unsupported_claim(assignment, focus, score, support) -> None:
    kb = gearbox()
    m = Memory(kb)
    for t, (cid, how) in enumerate(assignment.items()):
        if how == "visual_s":
            m.apply_verdict(Verdict(cid, S, VerdictReason.SUPPORTED, 0.9, 0.0, 0.9), float(t))
        elif how == "visual_c":
            m.apply_verdict(Verdict(cid, C, VerdictReason.CONTRADICTED, 0.0, 0.9, -0.9), float(t))
        elif how in ("confirm", "correct"):
            m.apply_label(cid, S if how == "confirm" else C, 0.9, float(t))
    ev = evidence(
        claims=holding(kb, focus, score, support),
        detections=[detection(kb.claim(focus).entities["part"], score, support)],
    )
    verdicts = Verifier(kb).verify_all(kb.step_claims(), ev, m.states)
    view = view_of(kb, m, ev, verdicts)
    responder = Responder(kb)
    responses = [responder.respond(ask(name), view) for name in ASKABLE]
    responses.append(responder.confirm_request(focus, view))
    for before, after in ((INS, S), (INS, C), (S, C)):
        r = responder.on_change(focus, before, after, view)
        if r is not None:
            responses.append(r)
    responses.append(responder.acknowledge(focus, m.state(focus), view))
    for r in responses:
        check_grounding(kb, m, r.text, r.asserted)
        assert r.kind in ("answer", "guidance", "confirm_request", "warning")


def test_part_query_names_the_part_in_hand_over_a_confident_one_on_the_table() -> None:
    # the hand hides the small gear it carries; the cover lies in plain view, read more surely
    kb = gearbox()
    m = Memory(kb)
    table = evidence(detections=[detection("cover_t5", 0.95, 0.6)])
    lifted = HeldPart("small_gear_t2", 0.8, 0.5, 9.0)
    view = view_of(kb, m, table)
    assert Responder(kb).respond(ask("part_query"), view).text.startswith("It looks like the cover")
    r = Responder(kb).respond(ask("part_query"), replace(view, held=(lifted,)))
    assert r.text.startswith("It looks like the small gear") and not r.clarify
    unsure = HeldPart("small_gear_t2", 0.8, 0.05, 9.0)  # the twins are not told apart
    r = Responder(kb).respond(ask("part_query"), replace(view, held=(unsure,)))
    assert r.clarify and set(r.options) == {"small_gear_t2", "small_gear_t8"}
    m.apply_label("housing_placed", S, 1.0, 1.0)
    m.apply_label("small_gear_inserted", S, 1.0, 1.0)  # its step is done: not the part in hand
    r = Responder(kb).respond(ask("part_query"), replace(view_of(kb, m, table), held=(lifted,)))
    assert r.text.startswith("It looks like the cover")
