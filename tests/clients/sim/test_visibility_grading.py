"""Role visibility from real renders and the 0/1/2 grade rule built on it."""

from __future__ import annotations

import numpy as np
import pytest

from clients.sim import AssemblyState, CameraSpec, GradingConfig, Nuisance, grade_claim, observable_state
from clients.sim.nuisance import occluder_between

S2 = {"housing_t5": "placed", "small_gear_t2": "inserted"}
S4 = {"housing_t5": "placed", "small_gear_t2": "inserted", "large_gear_t3": "inserted", "cover_t5": "seated"}
SEAM = ("gap_visibility", "boundary_alignment", "contact")


def test_grade_rule_on_clauses(world) -> None:
    claim = world.kb.claim("cover_seated")  # clauses: identity (2 roles), seating (3 roles)
    full = dict.fromkeys(claim.roles(), 1.0)
    assert grade_claim(claim, full).grade == 2
    only_identity = {**full, **dict.fromkeys(SEAM, 0.6)}
    g = grade_claim(claim, only_identity)
    assert g.grade == 1 and g.decidable_clauses == ("cover_identity",)
    one_seam_role = {**dict.fromkeys(claim.roles(), 0.0), "contact": 1.0, "claim_disambiguation": 1.0}
    assert grade_claim(claim, one_seam_role).grade == 2  # roles inside a clause are alternatives
    assert grade_claim(claim, dict.fromkeys(claim.roles(), 0.99)).grade == 0
    assert grade_claim(claim, dict.fromkeys(claim.roles(), 0.99), GradingConfig(visible_at=0.9)).grade == 2
    with pytest.raises(ValueError):
        GradingConfig(visible_at=0.0)


def test_a_false_claim_is_observable_through_the_clause_that_is_false(world) -> None:
    claim = world.kb.claim("cover_seated")
    full = dict.fromkeys(claim.roles(), 1.0)
    identity_only = grade_claim(claim, {**full, **dict.fromkeys(SEAM, 0.4)})  # the rim mostly hidden
    twin_seated = {"housing_t5": "placed", "cover_t5": "on_table", "cover_t6": "seated"}
    refuting = world.refuting_clauses("cover_seated", twin_seated)
    assert refuting == ("cover_identity",)
    assert observable_state(identity_only, "contradicted", refuting) == "contradicted"
    # a gap is read from the seating clause: with only the identity decidable nobody can tell
    gap = world.refuting_clauses("cover_seated", {"housing_t5": "placed", "cover_t5": "gap"})
    assert gap == ("cover_seating",)
    assert observable_state(identity_only, "contradicted", gap) == "insufficient"
    # a true claim still needs every clause; a frame that decides every clause shows the truth
    assert observable_state(identity_only, "supported", ()) == "insufficient"
    assert world.refuting_clauses("cover_seated", S4) == ()
    assert observable_state(grade_claim(claim, full), "supported", ()) == "supported"
    assert observable_state(grade_claim(claim, full), "contradicted", ()) == "contradicted"
    with pytest.raises(ValueError, match="truth"):
        observable_state(identity_only, "insufficient", ())


def test_the_look_alike_in_place_refutes_identity_only(world) -> None:
    swapped = {"housing_t5": "placed", "small_gear_t2": "on_table", "small_gear_t8": "inserted"}
    assert world.refuting_clauses("small_gear_inserted", swapped) == ("gear_identity",)
    raised = {"housing_t5": "placed", "small_gear_t2": "partial"}
    assert world.refuting_clauses("small_gear_inserted", raised) == ("gear_relation",)
    assert world.refuting_clauses("housing_placed", {"housing_t5": "on_table"}) == ("housing_presence",)
    assert world.refuting_clauses("housing_placed", {"housing_t6": "placed"}) == ("housing_identity",)


def test_visible_region_points_lie_on_their_parts(world, renderer) -> None:
    state = AssemblyState(parts=S2)
    cam = CameraSpec.orbit(-20, 60, 0.45)
    res = renderer.render(state, cam)
    scorer = renderer.scorer
    checked = 0
    for _, owner, name in scorer.active_regions("small_gear_inserted", res.layout):
        uv, seen, _ = scorer.point_visibility(owner, name, res.layout, cam, res.depth)
        inst = 1 + world.part_ids.index(owner)
        for (u, v), ok in zip(uv, seen, strict=True):
            if ok:
                patch = res.seg[max(0, int(v) - 1) : int(v) + 2, max(0, int(u) - 1) : int(u) + 2]
                assert np.any(patch == inst), (owner, name)
                checked += 1
    assert checked > 20


def test_hidden_gap_band_is_never_grade_2(world, renderer) -> None:
    claim = world.kb.claim("cover_seated")
    state = AssemblyState(parts=S4)
    cam = CameraSpec.orbit(-45, 30, 0.45)
    clear = renderer.render(state, cam)
    assert grade_claim(claim, clear.role_visibility["cover_seated"]).grade == 2
    # a hand between the camera and the rim seam hides the gap band
    seam = renderer.scorer.world_points("housing_t5", "top_band", clear.layout).mean(axis=0)
    hand = occluder_between(seam, cam.eye, np.random.default_rng(0), kind="hand", fraction=(0.5, 0.5))
    hidden = renderer.render(state, cam, Nuisance(props=[hand]))
    vis = hidden.role_visibility["cover_seated"]
    assert vis["gap_visibility"] < 1.0
    assert grade_claim(claim, vis).grade < 2
    # looking down steeply foreshortens the band below the detail threshold: no grade 2 either
    steep = renderer.render(state, CameraSpec.orbit(0, 60, 0.45)).role_visibility["cover_seated"]
    assert steep["gap_visibility"] < 1.0 and grade_claim(claim, steep).grade < 2


def test_identity_detail_needs_resolution(renderer) -> None:
    state = AssemblyState(parts=S2)
    near = renderer.render(state, CameraSpec.orbit(0, 60, 0.35)).role_strength["small_gear_inserted"]
    far = renderer.render(state, CameraSpec.orbit(0, 60, 1.2)).role_strength["small_gear_inserted"]
    assert near["identity_disambiguation"] >= 1.0 > far["identity_disambiguation"]


def test_twin_in_the_slot_is_scored_and_contradicts(world, renderer) -> None:
    parts = {"housing_t5": "placed", "small_gear_t8": "inserted"}
    res = renderer.render(AssemblyState(parts=parts), CameraSpec.orbit(0, 60, 0.4))
    regions = renderer.scorer.active_regions("small_gear_inserted", res.layout)
    assert ("identity_disambiguation", "small_gear_t8", "identity") in regions
    assert res.role_visibility["small_gear_inserted"]["identity_disambiguation"] == 1.0
    assert not world.claim_holds("small_gear_inserted", parts)
    assert world.claim_holds("small_gear_inserted", S2)


def test_cover_hides_the_gears(renderer) -> None:
    res = renderer.render(AssemblyState(parts=S4), CameraSpec.orbit(0, 60, 0.45))
    assert max(res.role_visibility["small_gear_inserted"].values()) == 0.0
