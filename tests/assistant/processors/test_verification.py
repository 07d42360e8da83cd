"""VerificationProcessor on evidence from rendered frames: proposals, verdict records, claim states."""

from __future__ import annotations

import asyncio
from collections import Counter
from pathlib import Path

from protocols import Pose, Topic
from tests.assistant.processors.harness import DeficitOutbox, Harness, wire


def _evidence(analyzer, rendered, view: str, n: int, session: str) -> list:
    jpeg, pose = rendered[view]
    try:
        return [
            analyzer.analyze(session, jpeg, 10**9 + i * 100_000_000, Pose.model_validate(pose))
            for i in range(n)
        ]
    finally:
        analyzer.forget(session)


def test_every_frame_gets_a_verdict_record_per_verified_claim(tmp_path: Path, analyzer, rendered) -> None:
    frames = _evidence(analyzer, rendered, "housing", 6, "verif-a")

    async def scenario():
        h = Harness(tmp_path)
        w = wire(h)
        updates = [await w.verification.process_evidence(z) for z in frames]
        unsettled = len(h.events("step.proposal"))
        later = frames[-1].model_copy(update={"t_ns": frames[-1].t_ns + 2 * 10**9})
        updates.append(await w.verification.process_evidence(later))  # the step has led for 2 s
        frames.append(later)
        await h.finish()
        return h, updates, unsettled

    h, updates, unsettled = asyncio.run(scenario())
    assert unsettled == 0  # the live proposal dwell (1.5 s): no step shown during the first 0.5 s
    verdicts = h.records(Topic.REASONING_VERDICTS)
    per_frame = Counter(r.message.t_ns for r in verdicts)
    # the live preset verifies every step claim on every frame, not only the proposal's
    assert per_frame == {z.t_ns: len(u.verdicts) for z, u in zip(frames, updates, strict=True)}
    assert all(len(u.verdicts) == len(h.kb.step_claims()) for u in updates)
    assert all(r.publish_time_ns == r.message.t_ns for r in verdicts)
    for r in verdicts:  # the evidence snapshot carries the missing weights M_t(c,q) and the camera angles
        m = r.message
        assert m.evidence.frame_index is not None and m.evidence.azimuth_deg is not None
        assert m.evidence.role_scores and set(m.evidence.missing) <= set(m.evidence.role_scores)
        assert m.reason
    first = {}
    for r in verdicts:
        first.setdefault(r.message.claim, r.message)
    assert all(m.previous_shown is None for m in first.values())  # a first verdict changes nothing shown
    # the claim.state events are exactly the changes of the shown state the verdict records saw
    changes = [
        (r.message.claim, r.message.shown)
        for r in verdicts
        if r.message.changed or r.message.previous_shown is None
    ]
    shown = [(e.claim, e.state) for e in h.events("claim.state")]
    assert shown == changes
    # the housing is placed in the render: verified from this view (live tau+ 0.30), so the step
    # shown once the proposal has settled is the next one
    assert [e.state for e in h.events("claim.state") if e.claim == "housing_placed"][-1] == "supported"
    proposals = h.events("step.proposal")
    assert proposals and proposals[0].step == "S2" and "small_gear_inserted" in proposals[0].active_claims
    assert len(h.records(Topic.REASONING_PROPOSAL)) == len(proposals)


def test_a_visual_resolution_is_recorded_with_its_vision_source(tmp_path: Path, analyzer, rendered) -> None:
    away = _evidence(analyzer, rendered, "away", 3, "verif-b")
    # the live EMA (0.8) starts from the look-away frames: on this view it passes tau+ after ~2.5 s
    seen = _evidence(analyzer, rendered, "left", 30, "verif-c")
    for i, z in enumerate(seen):  # the housing comes into view after the operator looked away
        seen[i] = z.model_copy(update={"t_ns": 2 * 10**9 + i * 100_000_000})

    async def scenario():
        h = Harness(tmp_path)
        w = wire(h)
        for z in away + seen:
            await w.verification.process_evidence(z)
        await h.finish()
        return h

    h = asyncio.run(scenario())
    housing = [r.message for r in h.records(Topic.REASONING_VERDICTS) if r.message.claim == "housing_placed"]
    assert housing[0].shown == "insufficient" and housing[0].source == "initial"
    resolved = [m for m in housing if m.shown == "supported"]
    assert resolved, "the view from the left supports the placed housing"
    assert resolved[0].source == "vision" and resolved[0].previous_shown == "insufficient"
    (resolution,) = [
        r.message for r in h.records(Topic.REASONING_RESOLUTION) if r.message.claim == "housing_placed"
    ]
    assert (
        resolution.reason == "visual"
        and resolution.resolved_to == "supported"
        and resolution.label_source is None
    )
    assert resolution.t_ns == resolved[0].t_ns and resolution.insufficient_since_ns == housing[0].t_ns
    assert h.records(Topic.REASONING_VALIDITY) == []  # the verifier is not an operator


def test_a_claim_that_stays_insufficient_becomes_a_deficit(tmp_path: Path, analyzer, rendered) -> None:
    away = _evidence(analyzer, rendered, "away", 3, "verif-d")

    async def scenario():
        h = Harness(tmp_path)
        w = wire(h, DeficitOutbox(accept=True), insufficient_after_s=0.0)
        for z in away:
            await w.verification.process_evidence(z)
        await h.finish()
        return h, w

    h, w = asyncio.run(scenario())
    assert w.sink.published and w.sink.published[0].claim == "housing_placed"
    assert w.sink.published[0].reason == "timeout" and w.sink.published[0].trace.file == h.trace.path.name
    events = h.events("deficit")
    assert [e.deficit for e in events] == w.sink.published and all(e.published for e in events)
    assert [r.message for r in h.records(Topic.INSPECTION_DEFICIT)] == w.sink.published


def test_no_deficit_for_a_claim_whose_prerequisites_are_unverified(
    tmp_path: Path, analyzer, rendered
) -> None:
    """On the rendered housing alone the small gear's empty slot is seen: its claim is contradicted,
    no deficit either. With the slot hidden (its roles unobserved) the claim stays insufficient while
    its prerequisite (the housing, not yet verified on 2 frames: support is shown after 3) is
    unverified: still no deficit."""
    from protocols import ClaimEvidence, RoleEvidence

    seen = _evidence(analyzer, rendered, "housing", 4, "verif-e")
    hidden_roles = {
        r: RoleEvidence(score=0.0, support=0.5) for r in seen[0].claims["small_gear_inserted"].roles
    }
    hidden = [
        z.model_copy(
            update={"claims": {**z.claims, "small_gear_inserted": ClaimEvidence(roles=hidden_roles)}}
        )
        for z in seen[:2]
    ]

    async def scenario(frames, folder: Path):
        folder.mkdir()
        h = Harness(folder)
        w = wire(h, DeficitOutbox(accept=True), insufficient_after_s=0.0)
        updates = [await w.verification.process_evidence(z) for z in frames]
        await h.finish()
        return w, updates

    for frames, reason in ((seen, "not_insufficient"), (hidden, "prerequisites_unverified")):
        w, updates = asyncio.run(scenario(frames, tmp_path / reason))
        assert all("small_gear_inserted" in u.verdicts for u in updates)  # verified on every frame
        assert "small_gear_inserted" not in {d.claim for d in w.sink.published}
        assert w.deficits.tracker.last_eligibility["small_gear_inserted"] == reason
