"""Live scoring rules on hand-made timelines (one rule per test)."""

from __future__ import annotations

import pytest

from clients.evaluation.live_scoring import (
    ClaimTruth,
    ProposalEvent,
    ShownState,
    TruthFrame,
    Utterance,
    pool_scores,
    score_session,
    shown_at,
    true_step,
)

STEPS = [("S1", ["a"]), ("S2", ["b"])]
SUP, CON, INS = "supported", "contradicted", "insufficient"


def frames(rows: list[tuple[str, str, str, str]], dt: float = 1.0, **extra) -> list[TruthFrame]:
    """rows: (truth a, observable a, truth b, observable b) per frame."""
    return [
        TruthFrame(i * dt, {"a": ClaimTruth(ta, oa), "b": ClaimTruth(tb, ob)}, **extra)
        for i, (ta, oa, tb, ob) in enumerate(rows)
    ]


def score(fr, shown=(), proposals=(), utterances=()):
    return score_session("s", fr, list(shown), list(proposals), list(utterances), STEPS)


def test_a_claim_never_shown_is_insufficient() -> None:
    assert shown_at([ShownState(1.0, "a", SUP)], ["a", "b"], [0.0, 1.0, 2.0]) == {
        "a": [INS, SUP, SUP],
        "b": [INS, INS, INS],
    }


def test_false_support_counts_supported_frames_of_claims_not_true() -> None:
    fr = frames([(CON, CON, SUP, SUP)] * 4)
    m = score(fr, [ShownState(2.0, "a", SUP), ShownState(0.0, "b", SUP)]).metrics()
    assert m["false_support"] == pytest.approx(2 / 4)  # frames 2, 3 of claim a; b is true
    assert m["false_contradiction"] == 0.0


def test_false_contradiction_counts_contradicted_frames_of_true_claims() -> None:
    fr = frames([(SUP, INS, SUP, SUP)] * 4)
    m = score(fr, [ShownState(0.0, "a", CON)]).metrics()
    assert m["false_contradiction"] == pytest.approx(4 / 8)
    assert m["false_support"] is None  # no claim-frame is not true


def test_observable_agreement_treats_hidden_claims_as_insufficient() -> None:
    fr = frames([(SUP, SUP, CON, INS), (SUP, INS, CON, INS)])
    # a shown supported on both frames: agrees on frame 0 only; b never shown: agrees on both
    m = score(fr, [ShownState(0.0, "a", SUP)]).metrics()
    assert m["observable_agreement"] == pytest.approx(3 / 4)


def test_confusion_counts_claim_frames_by_observable_and_shown_state() -> None:
    fr = frames([(SUP, SUP, CON, CON), (SUP, INS, CON, CON), (SUP, SUP, CON, INS)])
    s = score(fr, [ShownState(1.0, "a", SUP)])
    # a: insufficient on frame 0 while observable supported, then supported; b never shown
    assert s.confusion["a"] == {(SUP, INS): 1, (INS, SUP): 1, (SUP, SUP): 1}
    assert s.confusion["b"] == {(CON, INS): 2, (INS, INS): 1}
    agreeing = sum(n for (o, sh), n in s.confusion_pooled().items() if o == sh)
    assert agreeing == s.agreeing_frames == 2
    assert s.confusion_json()["all"]["contradicted>insufficient"] == 2
    pooled = pool_scores([s, s])
    assert pooled.confusion["b"][(CON, INS)] == 4
    assert s.confusion["b"][(CON, INS)] == 2  # pooling does not change the sessions it sums


def test_true_step_is_the_first_step_with_a_claim_not_true() -> None:
    fr = frames([(CON, CON, CON, CON), (SUP, SUP, CON, CON), (SUP, SUP, SUP, SUP)])
    assert [true_step(f, STEPS) for f in fr] == ["S1", "S2", None]


def test_step_changes_per_minute_count_changes_not_proposals() -> None:
    fr = frames([(CON, CON, CON, CON)] * 30 + [(SUP, SUP, CON, CON)] * 30)  # 60 s, one true change
    props = [ProposalEvent(0.0, "S1"), ProposalEvent(5.0, "S1"), ProposalEvent(10.0, "S2"),
             ProposalEvent(11.0, "S1"), ProposalEvent(31.0, "S2")]  # fmt: skip
    m = score(fr, proposals=props).metrics()
    assert m["true_step_changes_per_min"] == pytest.approx(1.0)
    assert m["proposal_changes_per_min"] == pytest.approx(3.0)


def test_latency_starts_when_the_change_becomes_observable() -> None:
    # a becomes true at t=2 but is hidden until t=4; the assistant shows it at t=5
    rows = [(CON, CON, CON, INS)] * 2 + [(SUP, INS, CON, INS)] * 2 + [(SUP, SUP, CON, INS)] * 4
    m = score(frames(rows), [ShownState(5.0, "a", SUP)]).metrics()
    assert m["state_latency_p50_s"] == pytest.approx(1.0)
    assert m["latency_samples"] == 1 and m["missed_changes"] == 0


def test_a_change_never_observable_or_never_shown_is_counted_not_timed() -> None:
    rows = [(CON, CON, CON, CON)] * 2 + [(SUP, INS, SUP, SUP)] * 3
    m = score(frames(rows)).metrics()  # a: never observable; b: observable, never shown
    assert m["unobservable_changes"] == 1
    assert m["missed_changes"] == 1
    assert m["latency_samples"] == 0 and m["state_latency_p50_s"] is None


def test_false_assertions_compare_stated_states_with_truth_at_that_moment() -> None:
    fr = frames([(CON, CON, SUP, SUP)] * 2 + [(SUP, SUP, SUP, SUP)] * 2)
    utts = [
        Utterance(0.5, "a is done", "guidance", stated={"a": SUP}),  # false: a not true yet
        Utterance(2.5, "a is done", "guidance", stated={"a": SUP}),  # true by then
        Utterance(0.5, "b is not in", "warning", stated={"b": CON}),  # false: b is true
        Utterance(0.5, "is a done?", "confirm_request", stated={"a": SUP}),  # a question: not counted
        Utterance(0.5, "a pending", "answer", stated={"a": INS}),  # insufficient asserts nothing
    ]
    m = score(fr, utterances=utts).metrics()
    assert (m["false_assertions"], m["assertions"]) == (2, 3)


def test_identity_accuracy_scores_named_parts_against_the_held_part() -> None:
    fr = [
        TruthFrame(0.0, {"a": ClaimTruth(CON, CON), "b": ClaimTruth(CON, CON)}, carrying=("gear",)),
        TruthFrame(1.0, {"a": ClaimTruth(CON, CON), "b": ClaimTruth(CON, CON)}, loose_in_view=("cover",)),
        TruthFrame(2.0, {"a": ClaimTruth(CON, CON), "b": ClaimTruth(CON, CON)}),
    ]
    utts = [
        Utterance(0.1, "the gear", "answer", intent="part_query", named_part="gear"),  # right
        Utterance(1.1, "the gear", "answer", intent="part_query", named_part="gear"),  # wrong: cover
        Utterance(1.2, "can't tell", "answer", intent="part_query", named_part=None),  # hedged
        Utterance(2.1, "the cover", "answer", intent="part_query", named_part="cover"),  # no truth
    ]
    m = score(fr, utterances=utts).metrics()
    assert (m["identity_accuracy"], m["identity_named"], m["identity_hedged"]) == (0.5, 2, 1)


def test_pooling_sums_frames_and_concatenates_latencies() -> None:
    rows = [(CON, CON, CON, CON)] * 2 + [(SUP, SUP, CON, CON)] * 3
    one = score(frames(rows), [ShownState(0.0, "a", SUP)])
    two = score(frames(rows), [ShownState(3.0, "a", SUP)])
    pooled = pool_scores([one, two])
    assert pooled.claim_frames == one.claim_frames + two.claim_frames
    assert sorted(pooled.latencies_s) == [0.0, 1.0]
    fs = (one.false_support_frames + two.false_support_frames) / (one.not_true_frames + two.not_true_frames)
    assert pooled.metrics()["false_support"] == pytest.approx(fs)


def test_scoring_needs_frames() -> None:
    with pytest.raises(ValueError, match="no truth frames"):
        score([])
