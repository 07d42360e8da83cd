"""One test per rule of the decision procedure, plus properties."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from assistant.reasoning import (
    ClaimScores,
    ClaimState,
    VerdictReason,
    Verifier,
    VerifierConfig,
    prerequisite_claims,
    verify_claim,
)
from tests.assistant.reasoning.helpers import all_roles, evidence, gearbox, holding

S, C, INS = ClaimState.SUPPORTED, ClaimState.CONTRADICTED, ClaimState.INSUFFICIENT
DONE = {"housing_placed": S, "small_gear_inserted": S, "large_gear_inserted": S, "cover_seated": INS}


def verifier(**overrides: float) -> Verifier:
    return Verifier(gearbox(), VerifierConfig.robot_evaluation(**overrides))


def scores(claim: str, g_plus: float, g_minus: float) -> ClaimScores:
    return ClaimScores(claim=claim, g_plus=g_plus, g_minus=g_minus)


def test_presets_hold_the_reference_operating_points() -> None:
    robot, live = VerifierConfig.robot_evaluation(), VerifierConfig.reference_live()
    assert (robot.tau_support, robot.tau_contradiction, robot.tau_margin, robot.score_ema) == (
        0.35,
        0.45,
        0.05,
        0.0,
    )
    assert (live.tau_support, live.tau_contradiction, live.tau_margin, live.score_ema) == (
        0.35,
        0.35,
        0.0,
        0.55,
    )
    assert robot.role_threshold == live.role_threshold == 0.65
    assert VerifierConfig() == robot


def test_tuned_live_point_asks_more_to_contradict_and_a_margin_to_support() -> None:
    """The live point contradicts later than the reference live point and needs a margin over g-
    to support; its support threshold is lower (0.30: the crops' state cap and the 6-frame support
    hysteresis hold support back already, ``VerifierConfig.live``)."""
    tuned, reference = VerifierConfig.live(), VerifierConfig.reference_live()
    assert (tuned.tau_support, tuned.tau_contradiction, tuned.tau_margin, tuned.score_ema) == (
        0.30,
        0.45,
        0.05,
        0.5,
    )
    assert tuned.tau_contradiction > reference.tau_contradiction
    assert tuned.tau_margin > reference.tau_margin
    assert tuned.tau_support < VerifierConfig.robot_evaluation().tau_support  # the robot stays at 0.35


def test_prerequisites_are_transitive() -> None:
    assert prerequisite_claims(gearbox(), "cover_seated") == (
        "housing_placed",
        "small_gear_inserted",
        "large_gear_inserted",
    )
    assert prerequisite_claims(gearbox(), "housing_placed") == ()
    assert prerequisite_claims(gearbox(), "small_gear_t8_inserted") == ()  # not a step claim


def test_support_when_every_condition_holds() -> None:
    v = verifier().verify("cover_seated", evidence(claims=holding(gearbox(), "cover_seated")), DONE)
    assert v.state == S and v.reason == VerdictReason.SUPPORTED and v.admissible
    assert v.margin >= 0.05


def test_unverified_prerequisite_withholds_support() -> None:
    states = DONE | {"large_gear_inserted": INS}
    v = verifier().verify("cover_seated", evidence(claims=holding(gearbox(), "cover_seated")), states)
    assert v.state == INS and v.reason == VerdictReason.PREREQUISITE_UNVERIFIED
    assert v.blocking == ("large_gear_inserted",)
    assert v.admissible


def test_contradicted_prerequisite_blocks_as_procedural_contradiction() -> None:
    states = DONE | {"small_gear_inserted": C}
    v = verifier().verify("cover_seated", evidence(claims=holding(gearbox(), "cover_seated")), states)
    assert v.state == C and v.reason == VerdictReason.BLOCKED
    assert not v.admissible and v.blocking == ("small_gear_inserted",)


def test_block_goes_through_the_whole_precondition_chain() -> None:
    states = DONE | {"housing_placed": C}
    v = verifier().verify("cover_seated", evidence(claims=holding(gearbox(), "cover_seated")), states)
    assert v.reason == VerdictReason.BLOCKED and v.blocking == ("housing_placed",)


def test_counterfactual_claim_margin_failing_keeps_claim_insufficient() -> None:
    kb = gearbox()
    twin_also = {
        "small_gear_inserted": all_roles(kb, "small_gear_inserted", 0.9, 0.9),
        "small_gear_t8_inserted": all_roles(kb, "small_gear_t8_inserted", 0.9, 0.88),
    }
    v = verifier().verify("small_gear_inserted", evidence(claims=twin_also), {"housing_placed": S})
    assert v.g_plus >= 0.35 and v.g_plus >= v.g_minus + 0.05  # the visual conditions hold ...
    assert v.margin < 0.05  # ... but the twin explains the image as well
    assert v.state == INS and v.reason == VerdictReason.MARGIN
    assert v.strongest_counterfactual == "small_gear_t8_inserted"


def test_negated_claim_stands_in_for_described_counterfactuals() -> None:
    v = verifier()
    assert v.uses_negation("cover_seated")  # seating_contact is only described
    assert not v.uses_negation("small_gear_t8_inserted")  # only a claim counterfactual
    verdict = v.decide(scores("cover_seated", 0.6, 0.3), {"cover_t6_seated": 0.1}, DONE)
    assert verdict.margin == pytest.approx(0.6 - 0.3)
    assert verdict.strongest_counterfactual is None
    verdict = v.decide(scores("cover_seated", 0.6, 0.1), {"cover_t6_seated": 0.4}, DONE)
    assert verdict.margin == pytest.approx(0.2) and verdict.strongest_counterfactual == "cover_t6_seated"


@pytest.mark.parametrize(
    ("g_plus", "g_minus", "state", "reason"),
    [
        (0.36, 0.0, S, VerdictReason.SUPPORTED),  # just above tau+
        (0.34, 0.0, INS, VerdictReason.WEAK),  # just below tau+
        (0.50, 0.46, INS, VerdictReason.CONFLICT),  # g+ passes but g+ < g- + tau_m
        (0.43, 0.46, INS, VerdictReason.CONFLICT),  # g- passes but g- < g+ + tau_m
        (0.10, 0.46, C, VerdictReason.CONTRADICTED),  # just above tau-
        (0.10, 0.44, INS, VerdictReason.WEAK),  # just below tau-
        (0.60, 0.60, INS, VerdictReason.CONFLICT),
    ],
)
def test_thresholds(g_plus: float, g_minus: float, state: ClaimState, reason: VerdictReason) -> None:
    v = verifier().decide(scores("housing_placed", g_plus, g_minus), {"housing_t6_placed": 0.0}, {})
    assert (v.state, v.reason) == (state, reason)


def test_contradiction_is_checked_before_support() -> None:
    v = verifier(tau_margin=-0.5).decide(scores("housing_placed", 0.5, 0.6), {}, {})
    assert v.state == C  # both rules would hold with a negative margin threshold


def test_visual_contradiction_needs_no_verified_prerequisite() -> None:
    v = verifier().verify(
        "cover_seated", evidence(claims={"cover_seated": all_roles(gearbox(), "cover_seated", 0.9, 0.05)}), {}
    )
    assert v.state == C and v.reason == VerdictReason.CONTRADICTED and v.admissible


def test_missing_role_weights_follow_role_scores() -> None:
    ev = evidence(claims={"cover_seated": {"gap_visibility": (0.325, 0.9), "contact": (0.9, 0.9)}})
    v = verifier().verify("cover_seated", ev, DONE)
    assert v.missing_roles["gap_visibility"] == pytest.approx(0.5)
    assert v.missing_roles["contact"] == 0.0
    assert v.missing_roles["identity_disambiguation"] == 1.0


def test_verify_all_scores_counterfactuals_once_and_decides_only_the_claims() -> None:
    v = verifier()
    assert v.claims_to_score(["small_gear_inserted", "large_gear_inserted"]) == [
        "small_gear_inserted",
        "large_gear_inserted",
        "small_gear_t8_inserted",
        "large_gear_t7_inserted",
    ]
    verdicts = v.verify_all(["small_gear_inserted", "large_gear_inserted"], evidence(), {})
    assert set(verdicts) == {"small_gear_inserted", "large_gear_inserted"}


unit = st.floats(0.0, 1.0)
state_st = st.sampled_from(list(ClaimState))
step_claims = gearbox().step_claims()


@settings(max_examples=150, deadline=None)
@given(
    st.dictionaries(
        st.sampled_from(gearbox().claim("cover_seated").roles()), st.tuples(unit, unit), min_size=1
    ),
    st.floats(0.0, 0.3),
    st.floats(0.0, 0.5),
    st.dictionaries(st.sampled_from(step_claims), state_st),
)
def test_raising_tau_plus_never_adds_supports(roles, tau: float, bump: float, states) -> None:
    ev = evidence(claims={"cover_seated": roles, "cover_t6_seated": {"gap_visibility": (0.5, 0.5)}})
    low = verifier(tau_support=tau).verify("cover_seated", ev, states)
    high = verifier(tau_support=min(1.0, tau + bump)).verify("cover_seated", ev, states)
    if high.state == S:
        assert low.state == S
    assert high.state == low.state or low.state == S  # only supports can turn into abstentions


@settings(max_examples=150, deadline=None)
@given(unit, unit, unit, st.dictionaries(st.sampled_from(step_claims), state_st))
def test_each_verdict_is_one_state_with_a_matching_reason(g_plus, g_minus, cf, states) -> None:
    v = verifier().decide(
        scores("large_gear_inserted", g_plus, g_minus), {"large_gear_t7_inserted": cf}, states
    )
    expected = {
        VerdictReason.SUPPORTED: S,
        VerdictReason.CONTRADICTED: C,
        VerdictReason.BLOCKED: C,
        VerdictReason.PREREQUISITE_UNVERIFIED: INS,
        VerdictReason.MARGIN: INS,
        VerdictReason.CONFLICT: INS,
        VerdictReason.WEAK: INS,
    }
    assert v.state == expected[v.reason]
    if v.state == S:
        assert all(states.get(p) == S for p in ("housing_placed", "small_gear_inserted"))


def test_one_shot_verification_for_the_robot() -> None:
    ev = evidence(claims=holding(gearbox(), "cover_seated"))
    assert verify_claim(gearbox(), "cover_seated", ev).state == S
    withheld = verify_claim(gearbox(), "cover_seated", ev, prerequisites_verified=False)
    assert withheld.reason == VerdictReason.PREREQUISITE_UNVERIFIED
    with pytest.raises(KeyError):
        verify_claim(gearbox(), "nope", ev)


def _twin_in_slot() -> dict[str, dict[str, tuple[float, float]]]:
    """The housing is on the fixture (presence cues hold) but reads as its look-alike."""
    kb = gearbox()
    roles = all_roles(kb, "housing_placed", 0.8, 0.8)
    roles |= {"identity_disambiguation": (0.8, 0.03), "claim_disambiguation": (0.75, 0.03)}
    twin = all_roles(kb, "housing_t6_placed", 0.8, 0.8)
    twin |= {"identity_disambiguation": (0.8, 0.97), "claim_disambiguation": (0.75, 0.97)}
    return {"housing_placed": roles, "housing_t6_placed": twin}


def test_live_point_lets_a_look_alike_withhold_support_but_not_contradict() -> None:
    ev = evidence(claims=_twin_in_slot())
    robot = Verifier(gearbox(), VerifierConfig.robot_evaluation()).verify("housing_placed", ev, {})
    assert robot.state == C  # the robot-evaluation point: the identity clause refutes
    live = Verifier(gearbox(), VerifierConfig.live()).verify("housing_placed", ev, {})
    assert live.state == INS and live.reason == VerdictReason.MARGIN
    assert live.strongest_counterfactual == "housing_t6_placed"  # "it may be the type six housing"
    assert live.g_minus < 0.45 < robot.g_minus


def test_live_point_still_contradicts_on_the_clauses_no_counterfactual_claim_covers() -> None:
    kb = gearbox()
    roles = all_roles(kb, "housing_placed", 0.8, 0.9)
    roles |= {"containment": (0.9, 0.02), "contact": (0.9, 0.02)}  # the right housing, not on the fixture
    verdict = Verifier(kb, VerifierConfig.live()).verify(
        "housing_placed", evidence(claims={"housing_placed": roles}), {}
    )
    assert verdict.state == C and verdict.reason == VerdictReason.CONTRADICTED
