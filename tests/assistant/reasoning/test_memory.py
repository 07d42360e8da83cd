"""Memory h_t: states, stickiness, operator labels, completion history and supervision records."""

from __future__ import annotations

import json

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from assistant.reasoning import ClaimState, EvidenceSnapshot, Memory, Verdict, VerdictReason
from tests.assistant.reasoning.helpers import bracket, gearbox

S, C, INS = ClaimState.SUPPORTED, ClaimState.CONTRADICTED, ClaimState.INSUFFICIENT
REASON = {S: VerdictReason.SUPPORTED, C: VerdictReason.CONTRADICTED, INS: VerdictReason.WEAK}


def verdict(claim: str, state: ClaimState, reason: VerdictReason | None = None) -> Verdict:
    return Verdict(
        claim, state, reason or REASON[state], 0.8 if state == S else 0.1, 0.8 if state == C else 0.1, 0.5
    )


def snap(t: float, **roles: float) -> EvidenceSnapshot:
    return EvidenceSnapshot(t=t, role_scores=dict(roles))


def test_initial_states_and_step_queries() -> None:
    m = Memory(gearbox())
    assert m.insufficient() == gearbox().step_claims()
    assert not m.tracks("small_gear_t8_inserted")
    assert m.first_open_step() == "S1" and m.step_ready("S1") and not m.step_ready("S2")


def test_visual_support_is_sticky_and_completes_the_step() -> None:
    m = Memory(gearbox())
    change = m.apply_verdict(verdict("housing_placed", S), 1.0)
    assert change is not None and (change.before, change.after, change.source) == (INS, S, "visual")
    assert m.apply_verdict(verdict("housing_placed", INS), 2.0) is None  # looking away does not undo work
    assert m.state("housing_placed") == S
    assert [(c.step, c.t) for c in m.completions] == [("S1", 1.0)]
    assert m.first_open_step() == "S2"


def test_visual_contradiction_replaces_support() -> None:
    m = Memory(gearbox())
    m.apply_verdict(verdict("housing_placed", S), 1.0)
    m.apply_verdict(verdict("housing_placed", C), 2.0)
    assert m.state("housing_placed") == C and m.first_open_step() == "S1"


def test_was_supported_remembers_support_that_was_later_replaced() -> None:
    m = Memory(gearbox())
    m.apply_verdict(verdict("housing_placed", C), 1.0)
    assert not m.was_supported("housing_placed")
    m.apply_verdict(verdict("housing_placed", S), 2.0)
    m.apply_verdict(verdict("housing_placed", C), 3.0)
    assert m.state("housing_placed") == C and m.was_supported("housing_placed")
    assert not m.was_supported("small_gear_inserted")


def test_procedural_block_falls_back_when_the_gate_opens() -> None:
    m = Memory(gearbox())
    m.apply_verdict(verdict("small_gear_inserted", C, VerdictReason.BLOCKED), 1.0)
    assert m.record("small_gear_inserted").source == "procedural"
    m.apply_verdict(verdict("small_gear_inserted", INS), 2.0)
    assert m.state("small_gear_inserted") == INS
    # a visual contradiction, by contrast, stays
    m.apply_verdict(verdict("small_gear_inserted", C), 3.0)
    m.apply_verdict(verdict("small_gear_inserted", INS), 4.0)
    assert m.state("small_gear_inserted") == C


def test_correction_overrides_visual_support_and_holds_until_the_verifier_agrees() -> None:
    m = Memory(gearbox())
    m.apply_verdict(verdict("housing_placed", S), 1.0)
    change = m.apply_label("housing_placed", C, 0.8, 2.0)
    assert change is not None and change.after == C and change.source == "correction"
    assert m.apply_verdict(verdict("housing_placed", S), 3.0) is None  # the same wrong view again
    assert m.state("housing_placed") == C and m.label_held("housing_placed")
    m.apply_verdict(verdict("housing_placed", C), 4.0)  # the verifier now sees it too
    assert not m.label_held("housing_placed")
    m.apply_verdict(verdict("housing_placed", S), 5.0)  # a later, changed view is followed again
    assert m.state("housing_placed") == S


def test_confirmation_resolves_an_insufficient_claim_with_a_resolution_record() -> None:
    m = Memory(gearbox())
    m.apply_verdict(
        verdict("housing_placed", INS), 1.0, snap(1.0, containment=0.2, identity_disambiguation=0.3)
    )
    after = snap(2.0, containment=0.9, identity_disambiguation=0.35)
    m.apply_label("housing_placed", S, 0.7, 2.0, after)
    assert m.state("housing_placed") == S and m.record("housing_placed").confidence == 0.7
    (label,) = m.validity_labels
    assert (label.claim, label.label, label.rho, label.source) == ("housing_placed", 1, 0.7, "confirmation")
    assert label.memory["housing_placed"] == "insufficient" and label.verifier_state == INS
    (res,) = m.resolutions
    assert res.reason == "confirmation" and res.resolved_to == S
    assert res.before is not None and res.before.t == 1.0 and res.after is after
    assert res.revealed_roles == ("containment", "identity_disambiguation")  # biggest gain first
    record = json.loads(json.dumps(res.to_dict()))
    assert record["before"]["role_scores"]["containment"] == 0.2 and record["resolved_to"] == "supported"
    assert json.loads(json.dumps(label.to_dict()))["verifier_state"] == "insufficient"


def test_visual_resolution_is_recorded_too() -> None:
    m = Memory(gearbox())
    m.apply_verdict(verdict("housing_placed", INS), 1.0, snap(1.0, contact=0.1))
    m.apply_verdict(verdict("housing_placed", S), 2.0, snap(2.0, contact=0.8))
    (res,) = m.resolutions
    assert res.reason == "visual" and res.revealed_roles == ("contact",)


def test_labels_validate_their_input() -> None:
    m = Memory(gearbox())
    with pytest.raises(KeyError):
        m.apply_label("small_gear_t8_inserted", S, 1.0, 0.0)
    with pytest.raises(ValueError):
        m.apply_label("housing_placed", INS, 1.0, 0.0)
    with pytest.raises(ValueError):
        m.apply_label("housing_placed", S, 0.0, 0.0)


def test_memory_is_task_agnostic() -> None:
    m = Memory(bracket())
    m.apply_label("bracket_bolted", S, 1.0, 1.0)
    assert m.completed_steps() == ["K1"] and m.first_open_step() == "K2"


claims = st.sampled_from(gearbox().step_claims())
action = st.one_of(
    st.tuples(st.just("verdict"), claims, st.sampled_from(list(ClaimState)), st.booleans()),
    st.tuples(st.just("label"), claims, st.sampled_from([S, C]), st.floats(0.05, 1.0)),
)


@settings(max_examples=200, deadline=None)
@given(st.lists(action, max_size=40))
def test_every_claim_is_in_exactly_one_state(actions) -> None:
    m = Memory(gearbox())
    for t, (kind, claim, state, extra) in enumerate(actions):
        if kind == "verdict":
            reason = VerdictReason.BLOCKED if state == C and extra else None
            m.apply_verdict(verdict(claim, state, reason), float(t))
        else:
            m.apply_label(claim, state, extra, float(t))
        buckets = [m.supported(), m.contradicted(), m.insufficient()]
        assert sorted(c for b in buckets for c in b) == sorted(gearbox().step_claims())
        assert sum(len(b) for b in buckets) == len(gearbox().step_claims())
    for change in m.history:
        assert change.before != change.after


def test_released_visual_contradiction_falls_back_to_insufficient_when_hidden() -> None:
    m = Memory(gearbox(), release_contradictions=True)
    m.apply_verdict(verdict("housing_placed", S), 0.5)
    m.apply_verdict(verdict("small_gear_inserted", C), 1.0)
    change = m.apply_verdict(verdict("small_gear_inserted", INS), 2.0)
    assert change is not None and (change.before, change.after) == (C, INS)  # hidden: not known any more
    assert m.apply_verdict(verdict("housing_placed", INS), 2.0) is None  # support stays sticky
    assert m.state("housing_placed") == S


def test_without_release_a_visual_contradiction_is_sticky() -> None:
    m = Memory(gearbox())
    m.apply_verdict(verdict("housing_placed", C), 1.0)
    assert m.apply_verdict(verdict("housing_placed", INS), 2.0) is None
    assert m.state("housing_placed") == C


def test_release_keeps_an_operator_correction() -> None:
    m = Memory(gearbox(), release_contradictions=True)
    m.apply_label("housing_placed", C, 1.0, 1.0)
    assert m.apply_verdict(verdict("housing_placed", INS), 2.0) is None
    assert m.state("housing_placed") == C
