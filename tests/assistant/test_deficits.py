from __future__ import annotations

from assistant.config import DeficitConfig
from assistant.deficits import (
    DeficitRules,
    DeficitTracker,
    Eligibility,
    build_deficit,
    dominant_family,
    eligibility,
    prerequisites_verified,
)
from kb import load_kb, shipped_task
from protocols import ClaimEvidence, ClaimVerdict, Evidence, RoleEvidence


def test_deficit_is_due_after_the_claim_stays_insufficient() -> None:
    t = DeficitTracker(DeficitConfig(insufficient_after_s=2.0, republish_after_s=10.0))
    assert not t.observe("c", "insufficient", 0.0)
    assert not t.observe("c", "insufficient", 1.9)
    assert t.observe("c", "insufficient", 2.1)
    assert not t.observe("c", "insufficient", 5.0)  # not again while the robot works on it
    assert t.observe("c", "insufficient", 12.2)
    assert not t.observe("c", "supported", 12.3)
    assert not t.observe("c", "insufficient", 13.0)  # the timer restarts after a decision


def test_operator_request_counts_as_published() -> None:
    t = DeficitTracker(DeficitConfig(insufficient_after_s=0.0, republish_after_s=10.0))
    t.requested("c", 0.0)
    assert not t.observe("c", "insufficient", 1.0)


def test_deficit_content_and_family() -> None:
    kb = load_kb(shipped_task("gearbox"))
    claim = kb.step("S4").claims[0]
    missing = {"gap_visibility": 1.0, "boundary_alignment": 0.8, "identity_disambiguation": 0.1}
    assert dominant_family(kb, claim, missing) == "seating_contact"
    ev = Evidence(
        t_ns=5,
        claims={
            claim: ClaimEvidence(roles={"identity_disambiguation": RoleEvidence(score=0.9, support=0.9)})
        },
    )
    verdict = ClaimVerdict(claim=claim, state="insufficient", missing_roles=missing)
    d = build_deficit(
        kb,
        session="s1",
        verdict=verdict,
        evidence=ev,
        step="S4",
        reason="timeout",
        prerequisites_verified=True,
        created_ns=10,
    )
    assert d.claim == claim and d.task == kb.task and d.counterfactual_family == "seating_contact"
    assert d.role_scores["identity_disambiguation"] == 0.9 and d.role_scores["gap_visibility"] == 0.0
    assert d.missing_roles == missing and d.evidence.t_ns == 5


# -- when the robot can help (one test per rule) ---------------------------------------------------
GEARBOX = load_kb(shipped_task("gearbox"))
CFG = DeficitConfig(insufficient_after_s=1.0, republish_after_s=10.0)
MISSING = {"insertion": 0.8, "slot_relation": 0.4, "identity_disambiguation": 0.0}


def _due_after_wait(tracker: DeficitTracker, **kwargs) -> bool:
    tracker.observe("small_gear_inserted", "insufficient", 0.0, **kwargs)
    return tracker.observe("small_gear_inserted", "insufficient", 2.0, **kwargs)


def test_rule_missing_roles_and_verified_prerequisites_make_a_deficit_due() -> None:
    assert eligibility("insufficient", MISSING, True) == Eligibility.ELIGIBLE
    tracker = DeficitTracker(CFG)
    assert _due_after_wait(tracker, missing_roles=MISSING, prerequisites_verified=True)


def test_rule_unverified_prerequisites_keep_the_claim_off_the_robot() -> None:
    assert eligibility("insufficient", MISSING, False) == Eligibility.PREREQUISITES_UNVERIFIED
    tracker = DeficitTracker(CFG)
    assert not _due_after_wait(tracker, missing_roles=MISSING, prerequisites_verified=False)
    assert tracker.last_eligibility["small_gear_inserted"] == Eligibility.PREREQUISITES_UNVERIFIED


def test_rule_a_claim_that_lacks_no_evidence_is_not_published() -> None:
    zeros = dict.fromkeys(MISSING, 0.0)
    assert eligibility("insufficient", zeros, True) == Eligibility.NO_MISSING_ROLES
    assert not _due_after_wait(DeficitTracker(CFG), missing_roles=zeros, prerequisites_verified=True)
    assert not _due_after_wait(DeficitTracker(CFG), missing_roles={}, prerequisites_verified=True)
    floor = DeficitTracker(CFG, DeficitRules(min_missing_weight=0.5))
    assert not _due_after_wait(floor, missing_roles={"slot_relation": 0.4}, prerequisites_verified=True)


def test_rule_only_insufficient_claims_are_published() -> None:
    for state in ("supported", "contradicted"):
        assert eligibility(state, MISSING, True) == Eligibility.NOT_INSUFFICIENT
        tracker = DeficitTracker(CFG)
        tracker.observe("c", state, 0.0, missing_roles=MISSING, prerequisites_verified=True)
        assert not tracker.observe("c", state, 5.0, missing_roles=MISSING, prerequisites_verified=True)


def test_rule_an_ineligible_spell_restarts_the_timer() -> None:
    tracker = DeficitTracker(CFG)
    ok = {"missing_roles": MISSING, "prerequisites_verified": True}
    tracker.observe("c", "insufficient", 0.0, **ok)
    tracker.observe("c", "insufficient", 0.9, missing_roles=MISSING, prerequisites_verified=False)
    assert not tracker.observe("c", "insufficient", 1.5, **ok)  # waiting starts again at 1.5
    assert tracker.observe("c", "insufficient", 2.6, **ok)


def test_prerequisites_verified_reads_the_preceding_steps_claims() -> None:
    assert prerequisites_verified(GEARBOX, "housing_placed", {})  # step 1 has no preconditions
    assert not prerequisites_verified(GEARBOX, "small_gear_inserted", {"housing_placed": "insufficient"})
    assert prerequisites_verified(GEARBOX, "small_gear_inserted", {"housing_placed": "supported"})


def test_operator_request_goes_out_with_its_reason_even_without_missing_roles() -> None:
    tracker = DeficitTracker(CFG)
    tracker.requested("cover_seated", 0.0)  # the caller publishes at once; the timer counts it
    verdict = ClaimVerdict(claim="cover_seated", state="insufficient", missing_roles={})
    d = build_deficit(
        GEARBOX,
        session="s1",
        verdict=verdict,
        evidence=None,
        step="S4",
        reason="operator_request",
        prerequisites_verified=False,
        created_ns=1,
    )
    assert d.reason == "operator_request" and d.claim == "cover_seated" and not d.prerequisites_verified
    assert not tracker.observe("cover_seated", "insufficient", 1.5)  # no second deficit right after


def test_deficit_names_only_missing_roles_with_weights_and_their_family() -> None:
    verdict = ClaimVerdict(claim="small_gear_inserted", state="insufficient", missing_roles=MISSING)
    d = build_deficit(
        GEARBOX,
        session="s1",
        verdict=verdict,
        evidence=None,
        step="S2",
        reason="timeout",
        prerequisites_verified=True,
        created_ns=1,
    )
    assert d.missing_roles == {"insertion": 0.8, "slot_relation": 0.4}
    assert d.counterfactual_family == "spatial_relation"  # 0.8*0.7 + 0.4*1.0 beats state_absence


def test_dominant_family_falls_back_to_the_kbs_families() -> None:
    # housing_placed's counterfactuals are identity and state_absence; neither covers gap_visibility
    assert dominant_family(GEARBOX, "housing_placed", {"gap_visibility": 1.0}) == "seating_contact"
    assert dominant_family(GEARBOX, "housing_placed", {"containment": 1.0}) == "state_absence"
    assert dominant_family(GEARBOX, "housing_placed", {}) is None


def test_the_deficit_says_where_the_claim_sits_in_the_frame() -> None:
    """The region is the part in its slot, not a look-alike on the table; the target when the
    part is not in its slot; nothing when neither is seen."""
    from protocols import Detection

    housing = Detection(label="housing_t5", class_id=0, confidence=0.9, box=(100.0, 100.0, 300.0, 260.0))
    in_slot = Detection(label="small_gear_t2", class_id=1, confidence=0.6, box=(150.0, 140.0, 190.0, 180.0))
    on_table = Detection(label="small_gear_t8", class_id=2, confidence=0.95, box=(500.0, 400.0, 540.0, 440.0))
    verdict = ClaimVerdict(claim="small_gear_inserted", state="insufficient", missing_roles=MISSING)

    def region(*dets: Detection):
        ev = Evidence(t_ns=1, detections=list(dets))
        d = build_deficit(GEARBOX, session="s", verdict=verdict, evidence=ev, step="S2", reason="timeout",
                          prerequisites_verified=True, created_ns=2)  # fmt: skip
        return d.evidence.region

    assert region(housing, in_slot, on_table) == in_slot.box
    assert region(housing, on_table) == housing.box  # the look-alike is far from the slot
    assert region(on_table) == on_table.box  # no target seen: the part's family is all there is
    assert region() is None
