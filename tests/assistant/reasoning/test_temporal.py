"""Three-state posterior, the past-only filter of Eq. conditional_rule and live score smoothing."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from assistant.reasoning import ClaimState, PosteriorFilter, ScoreSmoother, decide_posterior, posterior
from assistant.reasoning.temporal import decide_posteriors, filter_posteriors, posteriors

unit = st.floats(0.0, 1.0)


@settings(deadline=None)
@given(unit, unit)
def test_posterior_is_a_distribution(g_plus: float, g_minus: float) -> None:
    p = posterior(g_plus, g_minus)
    assert all(0.0 <= x <= 1.0 for x in p)
    assert sum(p) == pytest.approx(1.0)


def test_posterior_definition() -> None:
    assert posterior(0.8, 0.1) == pytest.approx((0.72, 0.02, 0.26))
    assert posterior(0.0, 0.0) == pytest.approx((0.0, 0.0, 1.0))  # nothing visible: abstain
    assert posterior(1.0, 1.0)[2] == pytest.approx(1.0)  # total conflict: abstain


def test_filter_is_initialised_by_the_first_observation_of_each_key() -> None:
    f = PosteriorFilter(0.5)
    assert f.update(("v1", "c"), (1.0, 0.0, 0.0)) == (1.0, 0.0, 0.0)
    assert f.update(("v1", "c"), (0.0, 1.0, 0.0)) == pytest.approx((0.5, 0.5, 0.0))
    assert f.update(("v2", "c"), (0.0, 0.0, 1.0)) == (0.0, 0.0, 1.0)  # another video starts fresh


def test_xi_zero_is_frame_wise() -> None:
    f = PosteriorFilter(0.0)
    f.update("k", (1.0, 0.0, 0.0))
    assert f.update("k", (0.1, 0.2, 0.7)) == pytest.approx((0.1, 0.2, 0.7))


@pytest.mark.parametrize(
    ("p", "state"),
    [
        ((0.7, 0.1, 0.2), ClaimState.SUPPORTED),
        ((0.1, 0.7, 0.2), ClaimState.CONTRADICTED),
        ((0.45, 0.1, 0.45), ClaimState.INSUFFICIENT),  # below theta
        ((0.55, 0.0, 0.45), ClaimState.INSUFFICIENT),  # above theta but not delta clear of p_ins
        ((0.6, 0.0, 0.4), ClaimState.SUPPORTED),
    ],
)
def test_conditional_rule(p: tuple[float, float, float], state: ClaimState) -> None:
    assert decide_posterior(p, 0.5, 0.5, 0.15) == state


def test_contradiction_is_checked_first() -> None:
    # with negative delta both rules hold; contradiction wins
    assert decide_posterior((0.5, 0.5, 0.0), 0.4, 0.4, -0.1) == ClaimState.CONTRADICTED


@settings(deadline=None)
@given(
    st.lists(st.tuples(unit, unit, st.sampled_from(["a", "b"])), min_size=1, max_size=30),
    st.floats(0.0, 0.95),
)
def test_vectorised_filter_and_rule_match_the_streaming_ones(rows, xi: float) -> None:
    g_plus = np.array([r[0] for r in rows])
    g_minus = np.array([r[1] for r in rows])
    keys = np.array([r[2] for r in rows])
    filtered = filter_posteriors(posteriors(g_plus, g_minus), keys, xi)
    codes = decide_posteriors(filtered, 0.5, 0.4, 0.1)
    f = PosteriorFilter(xi)
    code_of = {ClaimState.SUPPORTED: 0, ClaimState.CONTRADICTED: 1, ClaimState.INSUFFICIENT: 2}
    for i, (gp, gm, key) in enumerate(rows):
        p = f.update(key, posterior(gp, gm))
        assert filtered[i] == pytest.approx(p)
        assert codes[i] == code_of[decide_posterior(p, 0.5, 0.4, 0.1)]


def test_filter_damps_a_single_contradicting_frame() -> None:
    f = PosteriorFilter(0.7)
    for _ in range(5):
        p = f.update("k", posterior(0.9, 0.05))
    p = f.update("k", posterior(0.05, 0.9))
    assert decide_posterior(posterior(0.05, 0.9), 0.5, 0.5, 0.1) == ClaimState.CONTRADICTED
    assert decide_posterior(p, 0.5, 0.5, 0.1) != ClaimState.CONTRADICTED


def test_score_smoother() -> None:
    s = ScoreSmoother(0.55)
    assert s.update("c", 1.0, 0.0) == (1.0, 0.0)
    assert s.update("c", 0.0, 1.0) == pytest.approx((0.55, 0.45))
    assert ScoreSmoother(0.0).update("c", 0.3, 0.2) == (0.3, 0.2)
    with pytest.raises(ValueError):
        ScoreSmoother(1.0)


def test_debouncer_shows_a_new_state_only_after_its_frame_count() -> None:
    from assistant.reasoning.temporal import StateDebouncer

    d = StateDebouncer(support_frames=1, contradiction_frames=3, insufficient_frames=2)
    S, C, INS = ClaimState.SUPPORTED, ClaimState.CONTRADICTED, ClaimState.INSUFFICIENT
    assert d.shown("a") == INS
    assert [d.update("a", x) for x in (C, C, C)] == [INS, INS, C]  # contradiction needs 3 frames
    assert [d.update("a", x) for x in (INS, C, INS, INS)] == [C, C, C, INS]  # a break restarts the count
    assert d.update("a", S) == S  # support: one frame
    assert d.shown("b") == INS  # claims are independent


def test_debouncer_without_hysteresis_passes_every_decision() -> None:
    from assistant.reasoning.temporal import StateDebouncer

    d = StateDebouncer(1, 1, 1)
    seq = [ClaimState.CONTRADICTED, ClaimState.SUPPORTED, ClaimState.INSUFFICIENT]
    assert [d.update("a", x) for x in seq] == seq
    with pytest.raises(ValueError):
        StateDebouncer(0, 1, 1)


def test_switch_hysteresis_turns_on_and_off_after_its_frame_counts() -> None:
    from assistant.reasoning.temporal import SwitchHysteresis

    h = SwitchHysteresis(on_frames=3, off_frames=1)
    assert h.value("a") is False
    assert [h.update("a", x) for x in (True, True, False, True, True, True)] == [
        False, False, False, False, False, True,
    ]  # fmt: skip  # a break restarts the count; on after 3 in a row
    assert h.update("a", False) is False  # off at once
    assert h.value("b") is False  # keys are independent
    h.reset()
    assert [SwitchHysteresis(1, 1).update("a", x) for x in (True, False)] == [True, False]
    with pytest.raises(ValueError):
        SwitchHysteresis(0, 1)


def test_step_hysteresis_ignores_a_flicker_and_follows_a_lasting_change() -> None:
    from assistant.reasoning.temporal import StepHysteresis

    h = StepHysteresis(3)
    assert h.update("S1") == "S1"  # the first step is shown at once
    assert [h.update(s) for s in ("S2", "S1", "S2", "S2")] == ["S1", "S1", "S1", "S1"]
    assert h.update("S2") == "S2"  # third consecutive frame
    h.force("S4")
    assert h.shown == "S4" and h.update("S4") == "S4"


def test_step_hysteresis_dwell_needs_the_leader_for_seconds_not_frames() -> None:
    from assistant.reasoning.temporal import StepHysteresis

    h = StepHysteresis(1, dwell_s=1.0)
    # the first step waits for the dwell too: nothing is shown while the proposal catches up
    assert h.update("S1", 0.0) == "S1" and not h.settled
    assert h.update("S2", 0.3) == "S2" and not h.settled  # passing through S1 restarted the count
    assert h.update("S2", 1.2) == "S2" and not h.settled  # 0.9 s of S2
    assert h.update("S2", 1.3) == "S2" and h.settled and h.shown == "S2"
    # a later change: S3 for 0.5 s, a flicker back to S2, then S3 for a full second
    assert [h.update("S3", t) for t in (2.0, 2.5)] == ["S2", "S2"]
    assert h.update("S2", 2.6) == "S2"
    assert h.update("S3", 2.7) == "S2"
    assert h.update("S3", 3.7) == "S3"
    with pytest.raises(ValueError):
        StepHysteresis(1, dwell_s=-1.0)


def test_withheld_visual_support_counts_towards_the_support_dwell_but_is_never_shown() -> None:
    from assistant.reasoning.temporal import StateDebouncer

    d = StateDebouncer(3, 1, 1)
    withheld = [d.update("gear", ClaimState.INSUFFICIENT, visual_support=True) for _ in range(5)]
    assert withheld == [ClaimState.INSUFFICIENT] * 5  # the prerequisite is not verified yet
    assert d.update("gear", ClaimState.SUPPORTED) == ClaimState.SUPPORTED  # verified: shown at once
    fresh = StateDebouncer(3, 1, 1)
    assert fresh.update("gear", ClaimState.SUPPORTED) == ClaimState.INSUFFICIENT  # no head start
