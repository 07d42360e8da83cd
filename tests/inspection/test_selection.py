"""Lattice selection on hand-computed cases (Eqs. view_score, role_projection, decidability).

A two-role test KB keeps the arithmetic checkable by hand: clause j1 = {a}, clause j2 = {b}, equal
clause weights, R_0 = (1, 0.5), one counterfactual family f1 with chi(f1) = (1, 0.5). Lattice:
V0 (0, 30), V1 (45, 30) one step right, V2 (0, 60) one step up.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
import pytest

from inspection.preferences import PreferenceSwitches, PriorPreferences, ViewPreferences, ablate
from inspection.selection import (
    CandidateViews,
    SelectionConfig,
    SelectionRequest,
    ViewSelector,
    kappa,
    motion_cost,
)
from kb import TaskKB, load_kb, parse_kb, shipped_task
from protocols import LatticeSpec, LatticeViewSpec

KB_DATA = {
    "task": "toy",
    "title": "Toy task",
    "roles": ["a", "b"],
    "parts": [{"id": "p", "name": "part"}],
    "steps": [{"id": "S1", "name": "Place", "guidance": "Place it.", "claims": ["c"]}],
    "claims": [
        {
            "id": "c",
            "kind": "installation",
            "entities": {"part": "p"},
            "clauses": [
                {"name": "j1", "weight": 0.5, "roles": {"a": 1.0}},
                {"name": "j2", "weight": 0.5, "roles": {"b": 1.0}},
            ],
            "requirement_prior": {"a": 1.0, "b": 0.5},
            "counterfactuals": [{"family": "f1", "description": "something else"}],
        }
    ],
    "counterfactual_families": {"f1": {"a": 1.0, "b": 0.5}},
}
LATTICE = LatticeSpec(
    views=[
        LatticeViewSpec(id="V0", yaw_deg=0.0, elevation_deg=30.0),
        LatticeViewSpec(id="V1", yaw_deg=45.0, elevation_deg=30.0),
        LatticeViewSpec(id="V2", yaw_deg=0.0, elevation_deg=60.0),
    ]
)


class OneHot(PriorPreferences):
    """pi(a) = right, pi(b) = up."""

    def action_policy(self, claim: str, role: str) -> Mapping[str, float]:
        return {"right": 1.0} if role == "a" else {"up": 1.0}


@pytest.fixture(scope="module")
def toy() -> TaskKB:
    return parse_kb(KB_DATA)


def _req(**kw) -> SelectionRequest:
    base = {"claim": "c", "role_scores": {"a": 0.13, "b": 0.325}, "current_view": "V0"}
    return SelectionRequest(**(base | kw))


def test_kappa_and_cost_constants() -> None:
    k = kappa(np.array([45.0]), np.array([0.0]))[0]  # one step right
    tokens = dict(
        zip(["left", "right", "up", "down", "up_left", "up_right", "down_left", "down_right"], k, strict=True)
    )
    assert tokens["right"] == pytest.approx(1.0)
    assert tokens["up_right"] == pytest.approx(0.25) and tokens["down_right"] == pytest.approx(0.25)
    assert tokens["left"] == tokens["up"] == 0.0
    assert motion_cost(np.array([45.0]), np.array([30.0]))[0] == pytest.approx(2.0)
    assert kappa(np.array([0.0]), np.array([0.0])).sum() == 0.0  # staying reveals nothing


def test_view_score_and_decidability_by_hand(toy: TaskKB) -> None:
    sel = ViewSelector(toy, OneHot(toy), LATTICE).select(_req())
    # v = (0.2, 0.5), M = (0.8, 0.5); H = J = (1, 0.5); Z = (1*1 + 0.5*0.5) / 1.5; Hbar = (1.2, 0.6)
    # B = (0.96, 0.15); S(V1) = 0.96 - 0.05, S(V2) = 0.15 - 0.05
    assert sel.scores[1] == pytest.approx(0.91)
    assert sel.scores[2] == pytest.approx(0.10)
    assert math.isnan(sel.scores[0])
    # nu(V1) = (1, 0.5), nu(V2) = (0.2, 0.5 + 0.5*1*0.5*1) ; D = sqrt(sigma1 sigma2)
    assert sel.current_decidability == pytest.approx(math.sqrt(0.2 * 0.5))
    assert sel.decidability[1] == pytest.approx(math.sqrt(0.5), rel=1e-5)
    assert sel.decidability[2] == pytest.approx(math.sqrt(0.2 * 0.75))
    assert sel.action == "acquire" and sel.view_id == "V1"


def test_clause_screening_skips_a_view_that_leaves_a_clause_open(toy: TaskKB) -> None:
    req = _req(role_scores={"a": 0.13, "b": 0.0})
    screened = ViewSelector(toy, OneHot(toy), LATTICE).select(req)
    # B = (0.96, 0.3): S(V1) = 0.91 > S(V2) = 0.25, but V1 leaves clause j2 at nu_b = 0
    assert screened.scores[1] == pytest.approx(0.91) and screened.scores[2] == pytest.approx(0.25)
    assert screened.decidability[1] == pytest.approx(math.sqrt(1e-6), rel=1e-3)
    assert screened.decidability[2] == pytest.approx(math.sqrt(0.2 * 0.5))
    assert screened.view_id == "V2"
    plain = ViewSelector(toy, OneHot(toy), LATTICE, SelectionConfig(clause_screening=False)).select(req)
    assert plain.view_id == "V1"


def test_known_family_and_requirement_switch(toy: TaskKB) -> None:
    sel = ViewSelector(toy, OneHot(toy), LATTICE).select(_req(family="f1"))
    # H = chi(f1) J = (1, 0.25); Z = (1 + 0.5*0.25) / 1.5 = 0.75; B = (0.8*4/3, 0.5*0.5*1/3)
    assert sel.scores[1] == pytest.approx(0.8 * 4 / 3 - 0.05)
    assert sel.scores[2] == pytest.approx(0.25 / 3 - 0.05)
    ablated = ablate(OneHot(toy), PreferenceSwitches(requirement_weighting=False, conditional_counts=False))
    assert isinstance(ablated, OneHot)  # a KB-only policy is at every switch's "off" value already
    np.testing.assert_allclose(ViewSelector(toy, ablated, LATTICE).select(_req()).scores[1:], [0.91, 0.10])

    class Flat(OneHot):  # R = 1: Z = (1 + 0.5)/2, Hbar = (4/3, 2/3), B = (0.8*4/3, 0.5*2/3)
        def requirement(self, claim: str, role: str) -> float:
            return 1.0

    sel = ViewSelector(toy, Flat(toy), LATTICE).select(_req())
    assert sel.scores[1] == pytest.approx(0.8 * 4 / 3 - 0.05)
    assert sel.scores[2] == pytest.approx(0.5 * 2 / 3 - 0.05)


def test_uniform_policy_never_predicts_a_decidability_gain(toy: TaskKB) -> None:
    prior = PriorPreferences(toy)
    assert isinstance(prior, ViewPreferences)
    sel = ViewSelector(toy, prior, LATTICE).select(_req())
    assert sel.action == "defer"  # zeta = 0: no concentrated preference, nothing predicted
    np.testing.assert_allclose(sel.decidability[1:], sel.current_decidability)
    done = ViewSelector(toy, prior, LATTICE).select(_req(role_scores={"a": 0.9, "b": 0.7}))
    assert done.action == "stay"


def test_reveal_correction_scales_gain(toy: TaskKB) -> None:
    class Doubling(OneHot):
        def reveal_correction(self, claim, role, family_weights, d_azimuth_rad, d_elevation_rad, quality=1.0):
            assert family_weights == {"f1": 1.0} and quality == 1.0
            a = np.where(np.isclose(d_azimuth_rad, math.radians(45.0)), 2.0, 1.0)
            return a, np.ones_like(a)

    sel = ViewSelector(toy, Doubling(toy), LATTICE).select(_req())
    assert sel.scores[1] == pytest.approx(2 * 0.96 - 0.05)  # A = 2 on the V1 displacement


def test_camera_angles_instead_of_a_view_and_snapping(toy: TaskKB) -> None:
    sel = ViewSelector(toy, OneHot(toy), LATTICE).select(
        _req(current_view=None, current_yaw_deg=0.4, current_elevation_deg=30.2)
    )
    assert math.isnan(sel.scores[0]) and sel.view_id == "V1"  # within 1 degree of V0: at V0
    off = ViewSelector(toy, OneHot(toy), LATTICE).select(
        _req(current_view=None, current_yaw_deg=-45.0, current_elevation_deg=30.0)
    )
    assert np.isfinite(off.scores).all()  # off the lattice: every view is a candidate
    with pytest.raises(ValueError):
        ViewSelector(toy, OneHot(toy), LATTICE).select(SelectionRequest(claim="c"))


def test_azimuth_wraps_around() -> None:
    cand = CandidateViews(("a", "b"), np.array([170.0, -170.0]), np.array([30.0, 30.0]))
    kb = parse_kb(KB_DATA)
    sel = ViewSelector(kb, OneHot(kb), cand).select(_req(current_view="a"))
    assert sel.cost[1] == pytest.approx(20.0 / 45.0)  # 20 degrees, not 340


def test_dense_candidates_and_reference_lattice() -> None:
    kb = load_kb(shipped_task("gearbox"))
    lattice = LatticeSpec.grid()
    assert lattice.ids == ["V0", "V1", "V2", "V3", "V4", "V5"] and lattice.view("V4").elevation_deg == 60.0
    rng = np.random.default_rng(0)
    n = 2000
    cand = CandidateViews(tuple(f"c{i}" for i in range(n)), rng.uniform(-90, 90, n), rng.uniform(10, 80, n))
    req = SelectionRequest(
        claim="small_gear_inserted",
        role_scores={"insertion": 0.1},
        current_yaw_deg=0.0,
        current_elevation_deg=30.0,
    )
    sel = ViewSelector(kb, OneHot(kb), cand).select(req)
    assert sel.scores.shape == (n,) and sel.decidability.shape == (n,)
    d = sel.decidability[np.isfinite(sel.decidability)]
    assert len(d) >= n - 1 and np.all((d >= 0) & (d <= 1))


def test_lattice_spec_rejects_duplicates() -> None:
    with pytest.raises(ValueError):
        LatticeSpec(views=[LatticeViewSpec(id="V0", yaw_deg=0, elevation_deg=30)] * 2)
    with pytest.raises(ValueError):
        LatticeSpec(
            views=[
                LatticeViewSpec(id="A", yaw_deg=0, elevation_deg=30),
                LatticeViewSpec(id="B", yaw_deg=0, elevation_deg=30),
            ]
        )


def test_line_of_sight_steers_away_from_a_blocked_view(toy: TaskKB) -> None:
    blocked = _req(view_visibility=np.array([1.0, 0.7, 1.0]), current_visibility=1.0)
    sel = ViewSelector(toy, OneHot(toy), LATTICE).select(blocked)
    # 70 % of the region seen from V1 reads as rho = (0.7 - 0.5) / 0.5 = 0.4, which scales the
    # reveal as rho^2 = 0.16 (one-hot pi: pi' = pi, and each role's reach is 1 at its one view).
    # B = (0.96, 0.15); G(V1) = 1 x 0.16: S(V1) = 0.1536 - 0.05 still ranks first, S(V2) = 0.10.
    # F(V1) = rho = 0.4 costs 0.6 of the seen evidence v = (0.2, 0.5), and the reveal of a is
    # 0.8 x 0.16: nu(V1) = (0.2 + 0.128 - 0.12, 0.5 - 0.3) = (0.208, 0.2): D falls below sqrt(0.1),
    # screened out; nu(V2) = (0.2, 0.75): D gain sqrt(0.15) - sqrt(0.1) - 0.05 = 0.021 > tau^V
    assert sel.scores[1] == pytest.approx(0.1036) and sel.scores[2] == pytest.approx(0.10)
    assert sel.decidability[1] == pytest.approx(math.sqrt(0.208 * 0.2), rel=1e-5)
    assert sel.decidability[2] == pytest.approx(math.sqrt(0.2 * 0.75))
    assert sel.view_id == "V2"
    # the paper's F_kq = rho_k / rho_t alone: nu(V1) = (0.2 + 0.8 - 0.12, 0.2), D gain 0.053 > tau^V: V1
    paper = ViewSelector(toy, OneHot(toy), LATTICE, SelectionConfig(line_of_sight=False)).select(blocked)
    assert paper.scores[1] == pytest.approx(0.91)
    assert paper.decidability[1] == pytest.approx(math.sqrt(0.88 * 0.2), rel=1e-5)
    assert paper.view_id == "V1"
    # a clear line of sight everywhere changes nothing
    clear = _req(view_visibility=np.ones(3), current_visibility=1.0)
    same = ViewSelector(toy, OneHot(toy), LATTICE).select(clear)
    np.testing.assert_allclose(same.scores[1:], [0.91, 0.10])
    assert same.view_id == "V1"


class Diffuse(PriorPreferences):
    """pi uniform over the eight orbit tokens for every role: zeta = 0, the traces taught nothing."""

    def action_policy(self, claim: str, role: str) -> Mapping[str, float]:
        return dict.fromkeys(
            ("left", "right", "up", "down", "up_left", "up_right", "down_left", "down_right"), 1.0
        )


def test_the_action_policy_conditioned_on_geometry() -> None:
    """pi'(dv) ~ pi(dv) x the kappa-weighted readable share of the views in direction dv; a
    direction without candidates keeps weight 1; a role whose every direction is ruled out keeps pi."""
    from inspection.selection import _conditioned_policy

    kap = kappa(np.array([0.0, 45.0, 0.0]), np.array([0.0, 0.0, 30.0]))  # V0 here, V1 right, V2 up
    uniform = np.full((1, 8), 1 / 8)
    pi, sqrt_zeta = _conditioned_policy(uniform, kap, np.array([1.0, 0.0, 1.0]))  # V1 blocked
    # token order left, right, up, down, up_left, up_right, down_left, down_right: right and
    # down_right see only V1 (0); up_right sees V1 and V2 with kappa 0.25 each (0.5); the rest 1
    weights = np.array([1.0, 0.0, 1.0, 1.0, 1.0, 0.5, 1.0, 0.0])
    np.testing.assert_allclose(pi[0], weights / weights.sum())
    p = weights[weights > 0] / weights.sum()
    assert sqrt_zeta[0] == pytest.approx(math.sqrt(1 + (p * np.log(p)).sum() / math.log(8)))
    same, _ = _conditioned_policy(uniform, kap, np.ones(3))
    np.testing.assert_allclose(same, uniform)  # every view clear: pi' = pi
    only_right = np.eye(8)[[1]]
    kept, z = _conditioned_policy(only_right, kap, np.array([1.0, 0.0, 1.0]))
    np.testing.assert_allclose(kept, only_right)  # every direction of its mass is ruled out: pi kept
    np.testing.assert_allclose(z, [1.0])


@pytest.mark.parametrize(("visibility", "expected"), [([1.0, 0.0, 1.0], "V2"), ([1.0, 1.0, 0.0], "V1")])
def test_a_diffuse_policy_acquires_the_view_geometry_leaves_open(
    toy: TaskKB, visibility: list[float], expected: str
) -> None:
    """A diffuse learned policy (zeta = 0) predicts no reveal, so the paper's screen defers; with
    one of the two views blocked, the conditioned policy concentrates on the other, which passes."""
    req = _req(view_visibility=np.array(visibility), current_visibility=1.0)
    ours = ViewSelector(toy, Diffuse(toy), LATTICE).select(req)
    assert ours.action == "acquire" and ours.view_id == expected
    assert ours.decidability[LATTICE.ids.index(expected)] > ours.current_decidability + 0.02 + 0.05
    for cfg in (SelectionConfig(geometric_policy=False), SelectionConfig(line_of_sight=False)):
        assert ViewSelector(toy, Diffuse(toy), LATTICE, cfg).select(req).action == "defer"
    clear = _req(view_visibility=np.ones(3), current_visibility=1.0)
    assert ViewSelector(toy, Diffuse(toy), LATTICE).select(clear).action == "defer"  # nothing to tell apart


def test_readable_share_maps_visible_shares() -> None:
    sel = ViewSelector(parse_kb(KB_DATA), OneHot(parse_kb(KB_DATA)), LATTICE)
    np.testing.assert_allclose(sel._readable(np.array([0.0, 0.5, 0.75, 1.0, 1.2]), 5), [0, 0, 0.5, 1, 1])
    with pytest.raises(ValueError):
        SelectionConfig(readable_share=1.0)


def test_the_reach_relative_to_the_best_reached_view_lets_a_clear_far_view_beat_a_near_one(
    toy: TaskKB,
) -> None:
    """Diffuse pi: every one-step and two-step view along an orbit token gets the reach
    sum_dv pi kappa = (1 + 0.25 + 0.25) / 8 = 0.1875. V1 (one step right) is partly blocked
    (95 % seen: rho = 0.9, rho^2 = 0.81), V3 (two steps right) clear, V2 (up) blocked.
    Screening and pi' off to keep the sums by hand; B = (0.96, 0.15), sum 1.11.
    Paper reach: S(V1) = 1.11 x 0.1875 x 0.81 - 0.05 = 0.1186 > S(V3) = 1.11 x 0.1875 - 0.10 = 0.1081.
    Relative reach (1 for all three): S(V1) = 1.11 x 0.81 - 0.05 = 0.8491 < S(V3) = 1.11 - 0.10 = 1.01."""
    lattice = LatticeSpec(
        views=[
            LatticeViewSpec(id="V0", yaw_deg=0.0, elevation_deg=30.0),
            LatticeViewSpec(id="V1", yaw_deg=45.0, elevation_deg=30.0),
            LatticeViewSpec(id="V2", yaw_deg=0.0, elevation_deg=60.0),
            LatticeViewSpec(id="V3", yaw_deg=90.0, elevation_deg=30.0),
        ]
    )
    req = _req(view_visibility=np.array([1.0, 0.95, 0.0, 1.0]), current_visibility=1.0)
    base = SelectionConfig(clause_screening=False, geometric_policy=False)
    ours = ViewSelector(toy, Diffuse(toy), lattice, base).select(req)
    np.testing.assert_allclose(ours.scores[1:], [0.8491, -0.05, 1.01], rtol=1e-9)
    assert ours.view_id == "V3"
    paper = ViewSelector(toy, Diffuse(toy), lattice, base.model_copy(update={"normalised_reach": False}))
    picked = paper.select(req)
    np.testing.assert_allclose(picked.scores[1:], [0.1186, -0.05, 0.108125], rtol=1e-3)
    assert picked.view_id == "V1"
    # without a line-of-sight prediction the paper's reach is used whatever the setting
    blind = ViewSelector(toy, Diffuse(toy), lattice, base).select(_req())
    np.testing.assert_allclose(blind.scores[[1, 3]], [1.11 * 0.1875 - 0.05, 1.11 * 0.1875 - 0.10])
