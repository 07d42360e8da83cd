"""g+ / g- aggregation over clauses and roles, and missing-role weights."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from assistant.reasoning import ClaimScorer, missing_role_weight
from kb import parse_kb
from tests.assistant.reasoning.helpers import evidence, gearbox


def test_hand_computed_support_and_contradiction() -> None:
    scorer = ClaimScorer(gearbox(), epsilon=1e-9)
    ev = evidence(
        claims={"small_gear_inserted": {"identity_disambiguation": (0.8, 1.0), "insertion": (1.0, 0.5)}}
    )
    s = scorer.score("small_gear_inserted", ev)
    # identity clause: sigma+ = 1 - (1 - 0.8)^1 = 0.8, sigma- = 0
    # relation clause: only insertion observed (a = 0.5): sigma+- = 1 - 0.5^0.5
    relation = 1.0 - math.sqrt(0.5)
    assert s.clause_support == pytest.approx((0.8, relation))
    assert s.clause_contradiction == pytest.approx((0.0, relation))
    assert s.g_plus == pytest.approx(math.sqrt(0.8 * relation))  # b = 0.5 / 0.5 geometric mean
    assert s.g_minus == pytest.approx(relation)


def test_every_clause_is_required_for_support() -> None:
    scorer = ClaimScorer(gearbox())
    only_identity = evidence(claims={"small_gear_inserted": {"identity_disambiguation": (1.0, 1.0)}})
    s = scorer.score("small_gear_inserted", only_identity)
    assert s.clause_support[0] > 0.99
    assert s.g_plus < 0.02  # the relation clause is unobserved


def test_roles_inside_a_clause_are_alternatives() -> None:
    scorer = ClaimScorer(gearbox())
    via_insertion = {"identity_disambiguation": (0.9, 1.0), "insertion": (0.9, 1.0)}
    via_slot = {"identity_disambiguation": (0.9, 1.0), "slot_relation": (0.9, 1.0)}
    a = scorer.score("small_gear_inserted", evidence(claims={"small_gear_inserted": via_insertion}))
    b = scorer.score("small_gear_inserted", evidence(claims={"small_gear_inserted": via_slot}))
    assert a.g_plus > 0.5 and b.g_plus > 0.35  # either cue carries the clause
    assert a.g_plus > b.g_plus  # insertion has the larger role weight (0.5 vs 0.3)


def test_unobserved_claim_scores_zero() -> None:
    s = ClaimScorer(gearbox()).score("cover_seated", evidence())
    assert s.g_plus < 1e-3 and s.g_minus == 0.0
    assert set(s.missing_roles.values()) == {1.0}


def test_contradiction_is_the_strongest_clause_and_ignores_clause_weights() -> None:
    data = gearbox().model_dump()
    for claim in data["claims"]:
        if claim["id"] == "cover_seated":
            claim["clauses"][0]["weight"], claim["clauses"][1]["weight"] = 0.7, 0.3
    swapped = parse_kb(data)
    roles = {
        "identity_disambiguation": (0.9, 0.1),
        "gap_visibility": (0.9, 0.9),
        "boundary_alignment": (0.8, 0.9),
    }
    ev = evidence(claims={"cover_seated": roles})
    a = ClaimScorer(gearbox()).score("cover_seated", ev)
    b = ClaimScorer(swapped).score("cover_seated", ev)
    assert a.g_minus == pytest.approx(max(a.clause_contradiction))
    assert a.g_minus == pytest.approx(b.g_minus)
    assert a.g_plus != pytest.approx(b.g_plus)


@pytest.mark.parametrize(("score", "weight"), [(0.0, 1.0), (0.325, 0.5), (0.65, 0.0), (0.9, 0.0)])
def test_missing_role_weight(score: float, weight: float) -> None:
    assert missing_role_weight(score) == pytest.approx(weight)


unit = st.floats(0.0, 1.0)


@settings(deadline=None)
@given(st.dictionaries(st.sampled_from(gearbox().claim("cover_seated").roles()), st.tuples(unit, unit)))
def test_scores_stay_in_unit_interval(roles: dict[str, tuple[float, float]]) -> None:
    s = ClaimScorer(gearbox()).score("cover_seated", evidence(claims={"cover_seated": roles}))
    assert 0.0 <= s.g_plus <= 1.0 and 0.0 <= s.g_minus <= 1.0
    assert all(0.0 <= m <= 1.0 for m in s.missing_roles.values())


@settings(deadline=None)
@given(unit, unit, st.floats(0.0, 0.5))
def test_more_support_never_lowers_g_plus(e: float, s: float, bump: float) -> None:
    scorer = ClaimScorer(gearbox())
    base = {"identity_disambiguation": (e, s), "insertion": (0.8, 0.8)}
    more = {"identity_disambiguation": (e, min(1.0, s + bump)), "insertion": (0.8, 0.8)}
    lo = scorer.score("small_gear_inserted", evidence(claims={"small_gear_inserted": base}))
    hi = scorer.score("small_gear_inserted", evidence(claims={"small_gear_inserted": more}))
    assert hi.g_plus >= lo.g_plus - 1e-12
    assert hi.g_minus <= lo.g_minus + 1e-12


def test_clauses_a_counterfactual_claim_stands_for_can_be_left_out_of_g_minus() -> None:
    from assistant.reasoning.scoring import counterfactual_claim_roles

    kb = gearbox()
    assert counterfactual_claim_roles(kb, "cover_seated") == {
        "identity_disambiguation",
        "claim_disambiguation",
    }
    wrong_identity = {"identity_disambiguation": (0.9, 0.05), "claim_disambiguation": (0.9, 0.05),
                      "gap_visibility": (0.9, 0.9), "boundary_alignment": (0.8, 0.9)}  # fmt: skip
    ev = evidence(claims={"cover_seated": wrong_identity})
    every = ClaimScorer(kb).score("cover_seated", ev)
    seating_only = ClaimScorer(kb, counterfactual_clauses_refute=False).score("cover_seated", ev)
    assert every.g_minus == pytest.approx(every.clause_contradiction[0]) and every.g_minus > 0.8
    assert seating_only.g_minus == pytest.approx(seating_only.clause_contradiction[1])
    assert seating_only.g_minus < 0.2
    assert seating_only.g_plus == pytest.approx(every.g_plus)  # support is unchanged
