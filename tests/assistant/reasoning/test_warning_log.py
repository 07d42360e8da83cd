"""WarningLog: one warning per contradiction episode, and none that repeats one just heard."""

from __future__ import annotations

from assistant.reasoning import ClaimState, ReasoningConfig, VerdictReason
from assistant.reasoning.arrivals import SlotArrivals
from assistant.reasoning.responses import Response
from assistant.reasoning.states import Verdict
from assistant.reasoning.warning_log import WarningLog
from protocols import ClaimEvidence, Evidence

GEAR, HOUSING = "small_gear_inserted", "housing_placed"


def _frame(t: float, slot_occupied: bool | None) -> Evidence:
    return Evidence(t_ns=round(t * 1e9), claims={GEAR: ClaimEvidence(roles={}, slot_occupied=slot_occupied)})


def _log(rewarn_after_s: float = 5.0) -> tuple[WarningLog, SlotArrivals, dict[str, Verdict]]:
    arrivals = SlotArrivals()
    verdicts: dict[str, Verdict] = {}
    config = ReasoningConfig.live().model_copy(update={"rewarn_after_s": rewarn_after_s})
    return WarningLog(config, arrivals, verdicts), arrivals, verdicts


def test_a_contradiction_warned_about_repeats_until_its_part_is_put_back() -> None:
    log, arrivals, _ = _log()
    assert not log.repeats(GEAR, _frame(1.0, False))  # never warned: news
    log.note(GEAR, 1.0)
    assert log.repeats(GEAR, _frame(3.0, True))  # a moment ago: not news, whatever the slot shows
    assert log.repeats(GEAR, _frame(9.0, False))  # the slot still reads empty: the same problem
    for i in range(4):  # the gear put back in its slot after the warning (empty, then filled)
        arrivals.update({GEAR: ClaimEvidence(roles={}, slot_occupied=False)}, 9.0 + 0.1 * i)
    arrivals.update({GEAR: ClaimEvidence(roles={}, slot_occupied=True)}, 9.5)
    assert not log.repeats(GEAR, _frame(10.0, True))  # put back, and wrong again: news
    assert log.repeats(GEAR, _frame(10.0, False))  # read empty again: not news
    log.clear(GEAR)  # supported or labelled since: a new episode
    assert not log.repeats(GEAR, _frame(10.0, False))


def test_a_blocked_claim_is_warned_about_as_its_prerequisite_once() -> None:
    log, _, verdicts = _log()
    verdicts[GEAR] = Verdict(
        claim=GEAR, state=ClaimState.CONTRADICTED, reason=VerdictReason.BLOCKED, g_plus=0.0, g_minus=0.0,
        margin=0.0, admissible=False, blocking=(HOUSING,),
    )  # fmt: skip
    assert log.subject(GEAR) == HOUSING and log.subject(HOUSING) == HOUSING
    heard = [Response(text="Hold on: the housing", kind="warning", claim=HOUSING)]
    assert log.said_already(GEAR, heard, 2.0)  # said on this frame
    assert not log.said_already(GEAR, [], 2.0)
    log.note(HOUSING, 1.0)
    assert log.said_already(GEAR, [], 2.0)  # said a moment ago
    assert not log.said_already(GEAR, [], 7.0)  # rewarn_after_s later it is news again
    assert not log.said_already(HOUSING, [], 2.0)  # the claim's own warning: repeats() decides that
