"""Each baseline's averaging (paper: Baselines) on the reference lattice."""

from __future__ import annotations

import numpy as np
import pytest

from inspection.baselines import (
    claim_prior,
    claim_prior_selector,
    current_view,
    minimum_cost,
    most_visible,
    selector_choice,
    uniform_noncurrent,
)
from inspection.preferences import PriorPreferences
from inspection.selection import SelectionRequest, ViewSelector
from kb import load_kb, shipped_task
from protocols import LatticeSpec

LAT = LatticeSpec.grid()
YAW = np.array([v.yaw_deg for v in LAT.views])
EL = np.array([v.elevation_deg for v in LAT.views])


def test_current_and_uniform_noncurrent() -> None:
    np.testing.assert_array_equal(current_view(6, 2), [0, 0, 1, 0, 0, 0])
    p = uniform_noncurrent(6, 2)
    np.testing.assert_allclose(p, [0.2, 0.2, 0.0, 0.2, 0.2, 0.2])  # the five alternatives, averaged
    grades = np.array([0, 2, 1, 2, 0, 1])
    assert p @ grades == pytest.approx((0 + 2 + 2 + 0 + 1) / 5)


def test_minimum_cost_averages_ties() -> None:
    np.testing.assert_allclose(minimum_cost(YAW, EL, 0), [0, 0.5, 0, 0.5, 0, 0])  # V1 and V3, d = 1
    np.testing.assert_allclose(minimum_cost(YAW, EL, 1), [1 / 3, 0, 1 / 3, 0, 1 / 3, 0])  # V0, V2, V4
    np.testing.assert_allclose(minimum_cost(YAW, EL, 4), [0, 1 / 3, 0, 1 / 3, 0, 1 / 3])


def test_claim_prior_is_trigger_gated_and_averages_ties() -> None:
    kb = load_kb(shipped_task("gearbox"))
    sel = claim_prior_selector(ViewSelector(kb, PriorPreferences(kb), LAT))
    req = SelectionRequest(claim="small_gear_inserted", role_scores={"insertion": 0.1}, current_view="V0")
    p = claim_prior(sel, req)
    # uniform pi gives every neighbour the same reveal: the best S_view ties between V1 and V3
    np.testing.assert_allclose(p, [0, 0.5, 0, 0.5, 0, 0])
    done = SelectionRequest(
        claim="small_gear_inserted",
        role_scores=dict.fromkeys(kb.claim("small_gear_inserted").roles(), 0.9)
        | {"claim_disambiguation": 0.9},
        current_view="V0",
    )
    np.testing.assert_array_equal(claim_prior(sel, done), current_view(6, 0))  # nothing missing: stays


def test_most_visible_averages_the_top_views_and_never_stays() -> None:
    # the current view (index 0) is the most visible and is skipped; views 2 and 4 tie
    np.testing.assert_allclose(
        most_visible(6, 0, np.array([1.0, 0.5, 0.9, 0.2, 0.9, 0.1])), [0, 0, 0.5, 0, 0.5, 0]
    )
    np.testing.assert_allclose(most_visible(6, 3, np.ones(6)), [0.2, 0.2, 0.2, 0.0, 0.2, 0.2])
    np.testing.assert_allclose(most_visible(6, 1, None), uniform_noncurrent(6, 1))  # no prediction


def test_selector_choice() -> None:
    kb = load_kb(shipped_task("gearbox"))
    s = ViewSelector(kb, PriorPreferences(kb), LAT).select(
        SelectionRequest(claim="small_gear_inserted", role_scores={"insertion": 0.1}, current_view="V2")
    )
    assert s.action == "defer"
    np.testing.assert_array_equal(selector_choice(s, 6, 2), current_view(6, 2))
