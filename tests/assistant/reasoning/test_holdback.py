"""VerdictHoldBack: which verifier contradictions a frame cannot settle (module docstring rules)."""

from __future__ import annotations

from types import MappingProxyType

import pytest

from assistant.reasoning import ClaimState, ReasoningConfig, VerdictReason
from assistant.reasoning.holdback import VerdictHoldBack
from assistant.reasoning.memory import Memory
from assistant.reasoning.states import ClaimScores, Verdict
from protocols import ClaimEvidence, Evidence, RoleEvidence
from tests.assistant.reasoning.helpers import gearbox

CLAIM = "small_gear_inserted"


class _Hands:
    """The two questions the rules ask of ``HeldParts``, answered as the test sets them."""

    def __init__(self, holding: bool = False, faint: bool = False) -> None:
        self.holding, self.faint = holding, faint

    def holds_part_of(self, claim: str, t: float) -> bool:
        return self.holding

    def faint_on_target(self) -> frozenset[str]:
        return frozenset({CLAIM}) if self.faint else frozenset()


def _verdict(state: ClaimState, reason: VerdictReason) -> Verdict:
    return Verdict(claim=CLAIM, state=state, reason=reason, g_plus=0.1, g_minus=0.8, margin=-0.7)


def _scores(e: float) -> ClaimScores:
    roles = gearbox().claim(CLAIM).roles()
    return ClaimScores(
        claim=CLAIM, g_plus=0.1, g_minus=0.8, role_scores=MappingProxyType(dict.fromkeys(roles, e))
    )


def _frame(slot_occupied: bool | None) -> Evidence:
    roles = gearbox().claim(CLAIM).roles()
    ev = ClaimEvidence(
        roles={r: RoleEvidence(score=0.7, support=0.0) for r in roles}, slot_occupied=slot_occupied
    )
    return Evidence(t_ns=1_000_000_000, claims={CLAIM: ev})


def _holdback(hands: _Hands, supported_before: bool = False, **update: bool | int) -> VerdictHoldBack:
    kb = gearbox()
    config = ReasoningConfig.live().model_copy(update={"regression_frames": 1, **update})
    memory = Memory(kb)
    if supported_before:
        memory.apply_label(CLAIM, ClaimState.SUPPORTED, 1.0, 0.0)
    return VerdictHoldBack(config, memory, hands)  # type: ignore[arg-type]


CONTRA = _verdict(ClaimState.CONTRADICTED, VerdictReason.CONTRADICTED)


def test_a_frame_that_observes_no_role_settles_nothing() -> None:
    held = _holdback(_Hands()).apply(CONTRA, _scores(0.0), _frame(False), 1.0)
    assert held.state == ClaimState.INSUFFICIENT and held.reason == VerdictReason.WEAK
    decided = _holdback(_Hands(), decide_unobserved=True).apply(CONTRA, _scores(0.0), _frame(False), 1.0)
    assert decided == CONTRA


@pytest.mark.parametrize(("hold", "holding", "expected"), [(True, True, "insufficient"), (False, True, "contradicted"),
                                                           (True, False, "contradicted")])  # fmt: skip
def test_an_empty_slot_does_not_contradict_while_its_part_is_in_hand(
    hold: bool, holding: bool, expected: str
) -> None:
    holdback = _holdback(_Hands(holding=holding), hold_while_in_hand=hold)
    assert holdback.apply(CONTRA, _scores(0.7), _frame(False), 1.0).state == ClaimState(expected)


@pytest.mark.parametrize(("supported_before", "faint", "expected"), [(True, True, "insufficient"),
                                                                     (False, True, "contradicted"),
                                                                     (True, False, "contradicted")])  # fmt: skip
def test_verified_work_is_held_while_a_faint_box_sits_on_the_target(
    supported_before: bool, faint: bool, expected: str
) -> None:
    holdback = _holdback(_Hands(faint=faint), supported_before, hold_while_in_hand=False)
    assert holdback.apply(CONTRA, _scores(0.7), _frame(False), 1.0).state == ClaimState(expected)
    # a slot seen filled is no empty-slot reading: the contradiction is the frame's own
    assert holdback.apply(CONTRA, _scores(0.7), _frame(True), 1.0).state == ClaimState.CONTRADICTED


def test_only_the_verifiers_own_contradiction_is_held_back() -> None:
    blocked = _verdict(ClaimState.CONTRADICTED, VerdictReason.BLOCKED)
    holdback = _holdback(_Hands(holding=True, faint=True), supported_before=True)
    assert holdback.apply(blocked, _scores(0.7), _frame(False), 1.0) == blocked
    supported = _verdict(ClaimState.SUPPORTED, VerdictReason.SUPPORTED)
    assert holdback.apply(supported, _scores(0.7), _frame(False), 1.0) == supported


def test_verified_work_is_contradicted_only_after_regression_frames_in_a_row() -> None:
    """A hand over verified work reads its slot empty for a moment: the contradiction counts only
    from the ``regression_frames``-th frame in a row; a frame that does not contradict restarts it,
    and a claim never verified is contradicted at once."""
    holdback = _holdback(_Hands(), supported_before=True, hold_while_in_hand=False, hold_verified_in_slot=False,
                         regression_frames=4)  # fmt: skip
    states = [holdback.apply(CONTRA, _scores(0.7), _frame(False), 1.0).state for _ in range(3)]
    assert states == [ClaimState.INSUFFICIENT] * 3
    weak = _verdict(ClaimState.INSUFFICIENT, VerdictReason.WEAK)
    assert holdback.apply(weak, _scores(0.7), _frame(None), 1.0) == weak  # the count restarts
    states = [holdback.apply(CONTRA, _scores(0.7), _frame(False), 1.0).state for _ in range(4)]
    assert states == [ClaimState.INSUFFICIENT] * 3 + [ClaimState.CONTRADICTED]
    fresh = _holdback(_Hands(), hold_while_in_hand=False, regression_frames=4)
    assert fresh.apply(CONTRA, _scores(0.7), _frame(False), 1.0) == CONTRA
