"""The live service with perception on rendered frames: claim states, deficits over Zenoh, robot results."""

from __future__ import annotations

import asyncio
import threading
import time
from pathlib import Path

import cv2
import pytest
from websockets.asyncio.client import connect

from clients.sim import AssemblyState, CameraSpec, Renderer, load_world
from protocols import ClaimDeficit, FrameTag, InspectionResult, KeySpace, encode_frame
from tests.helpers.net import robot_endpoint, wait_for, wait_for_assistant
from tests.helpers.service import RunningService, complete_trace, recv_until, running_service, send_json


def _jpeg(rgb) -> bytes:
    ok, buf = cv2.imencode(".jpg", rgb[:, :, ::-1], [cv2.IMWRITE_JPEG_QUALITY, 90])
    assert ok
    return buf.tobytes()


@pytest.fixture(scope="module")
def frames() -> dict[str, tuple[bytes, dict]]:
    """A few rendered views: the housing alone from the front, and a view away from the workpiece."""
    renderer = Renderer(load_world(), width=320, height=240)
    housing = AssemblyState(parts={"housing_t5": "placed"})
    out = {}
    for name, cam in {
        "housing": CameraSpec.orbit(yaw_deg=0, elevation_deg=45, distance_m=0.4),
        "away": CameraSpec.look_at(eye=(0.0, -0.4, 0.3), target=(0.0, -1.5, 0.3)),
    }.items():
        res = renderer.render(housing, cam)
        out[name] = (_jpeg(res.rgb), res.pose.model_dump())
    return out


@pytest.fixture(scope="module")
def service(tmp_path_factory: pytest.TempPathFactory) -> RunningService:
    overrides = {"speech.enabled": False, "deficits.insufficient_after_s": 0.5}
    with running_service(tmp_path_factory.mktemp("vision_traces"), **overrides) as svc:
        yield svc


async def _send_frames(ws, jpeg: bytes, pose: dict, n: int, t0: int, fps: float = 10.0) -> None:
    for i in range(n):
        t_ns = t0 + int(i * 1e9 / fps)
        await send_json(ws, type="camera.pose", t_ns=t_ns, pose=pose)
        await ws.send(encode_frame(FrameTag.JPEG, t_ns, jpeg))
        await asyncio.sleep(1 / fps)


def test_frames_give_step_proposal_and_claim_states(service: RunningService, frames) -> None:
    jpeg, pose = frames["housing"]

    async def scenario():
        async with connect(service.ws) as ws:
            await recv_until(ws, lambda e: e.type == "session.created")
            # 25 frames at 10 fps: the live proposal dwell (1.5 s) shows the first step after 1.5 s
            sender = asyncio.create_task(_send_frames(ws, jpeg, pose, 25, 10**9))
            events = await recv_until(ws, lambda e: e.type == "step.proposal", timeout=30)
            await sender
            await send_json(ws, type="text.query", text="what step am I on")
            events += await recv_until(
                ws, lambda e: e.type == "response" and e.intent == "current_step", timeout=10
            )
            return events

    events = run(scenario())
    # the rendered housing is placed and verified from this view (live tau+ 0.30): the step shown
    # once the dwell has passed is the next one, the small gear's
    proposal = next(e for e in events if e.type == "step.proposal")
    assert proposal.step == "S2" and "small_gear_inserted" in proposal.active_claims
    probs = [p.p for p in proposal.top_k]
    assert probs and probs == sorted(probs, reverse=True) and proposal.top_k[0].step == "S2"
    states = [e for e in events if e.type == "claim.state"]
    housing = [e for e in states if e.claim == "housing_placed"]
    assert housing and housing[-1].state == "supported"
    sent = {10**9 + int(i * 1e9 / 10.0) for i in range(25)}
    assert proposal.t_ns - min(sent) >= 1.5e9  # not before the dwell
    assert all(e.t_ns in sent for e in states)  # on the frames' capture clock
    assert all(e.g_plus is not None and 0.0 <= e.g_plus <= 1.0 for e in states)
    assert {e.session for e in events} == {events[0].session}
    seqs = [e.seq for e in events]
    assert seqs == sorted(seqs) and len(set(seqs)) == len(seqs)
    answer = events[-1]
    assert answer.type == "response" and answer.kind in ("answer", "guidance")
    assert answer.grounded_on.step == "S2" and "step 2" in answer.text.lower()


def test_undecodable_jpeg_is_an_error_not_a_crash(service: RunningService, frames) -> None:
    jpeg, pose = frames["housing"]

    async def scenario():
        async with connect(service.ws) as ws:
            await recv_until(ws, lambda e: e.type == "session.created")
            await ws.send(encode_frame(FrameTag.JPEG, 5, b"\xff\xd8\xff" + b"\x13" * 400))
            errors = await recv_until(ws, lambda e: e.type == "error", timeout=20)
            await _send_frames(ws, jpeg, pose, 5, 10**9)
            later = await recv_until(ws, lambda e: e.type in ("step.proposal", "claim.state"), timeout=20)
            return errors, later

    errors, later = run(scenario())
    assert errors[-1].code == "bad_jpeg" and not errors[-1].fatal
    # The same session goes on to analyse the good frames that follow.
    assert later[-1].session == errors[-1].session and later[-1].seq > errors[-1].seq
    if later[-1].type == "claim.state":
        assert later[-1].t_ns is not None and later[-1].t_ns >= 10**9
    else:
        assert later[-1].step == "S1"


def test_insufficient_claim_becomes_a_zenoh_deficit_and_a_robot_result_comes_back(
    service: RunningService, frames
) -> None:
    jpeg, pose = frames["away"]
    keys = KeySpace(service.config.site)
    received: list[ClaimDeficit] = []
    got = threading.Event()

    def on_deficit(key: str, deficit: ClaimDeficit) -> None:
        received.append(deficit)
        got.set()

    async def scenario(robot):
        async with connect(service.ws) as ws:
            created = (await recv_until(ws, lambda e: e.type == "session.created"))[-1]
            sender = asyncio.create_task(_send_frames(ws, jpeg, pose, 30, 10**9))
            events = await recv_until(ws, lambda e: e.type == "deficit", timeout=30)
            await sender
            deficit = events[-1].deficit
            assert await asyncio.to_thread(got.wait, 10)
            result = InspectionResult(
                claim=deficit.claim,
                state="supported",
                session=created.session,
                robot="robot-1",
                view_id="V3",
                deficit_id=deficit.deficit_id,
                g_plus=0.8,
                t_ns=time.time_ns(),
            )
            key = keys.result(created.session, deficit.claim)
            assert await asyncio.to_thread(wait_for, lambda: robot.has_subscribers(key))
            robot.put(key, result)
            after = await recv_until(
                ws, lambda e: e.type == "claim.state" and e.claim == deficit.claim and e.state == "supported"
            )
            after += await recv_until(  # then the answer, as an operator confirmation gets one
                ws, lambda e: e.type == "response" and deficit.claim in e.grounded_on.claims
            )
            return created, events, after

    with robot_endpoint(service.zenoh_endpoint) as robot:
        robot.subscribe(keys.deficit_subscription(), ClaimDeficit, on_deficit)
        wait_for_assistant(robot, keys)
        created, events, after = run(scenario(robot))
    deficit_event = events[-1]
    assert deficit_event.published is True
    d = received[0]
    assert d.session == created.session and d.task == "gearbox" and d.reason == "timeout"
    assert d.claim == deficit_event.deficit.claim and d.deficit_id == deficit_event.deficit.deficit_id
    assert d.missing_roles and all(0.0 <= v <= 1.0 for v in d.missing_roles.values())
    assert d.camera is not None and d.camera.source == "known"
    assert d.trace is not None and d.trace.file == created.trace
    robot_update = next(e for e in after if e.type == "inspection.result")
    assert robot_update.result.view_id == "V3" and robot_update.result.deficit_id == d.deficit_id
    assert after[-1].session == created.session

    robot_said = after[-1]  # answered as an operator confirmation would be
    assert robot_said.type == "response" and robot_said.grounded_on.states.get(d.claim) == "supported"

    # This session's own trace (read once the service has closed it) holds the deficit and the result,
    # and keeps the result apart from operator labels: a robot-sourced validity record.
    records = complete_trace(Path(service.config.trace_dir) / created.trace)
    topics: dict[str, int] = {}
    for rec in records:
        topics[rec.topic] = topics.get(rec.topic, 0) + 1
    assert topics.get("/inspection/deficit", 0) >= 1 and topics.get("/inspection/result", 0) == 1
    assert topics.get("/perception/evidence", 0) >= 1  # frames the detector kept up with (load-dependent)
    assert topics["/glasses/pose"] == topics["/glasses/image"] == topics["/glasses/transform"] == 30
    validity = [r.message for r in records if r.topic == "/reasoning/validity"]
    assert [(v.claim, v.source, v.operator) for v in validity] == [(d.claim, "robot", False)]
    shown = [r.message for r in records if r.topic == "/reasoning/claims" and r.message.claim == d.claim]
    assert (shown[-1].source, shown[-1].state, shown[-1].previous) == ("robot", "supported", "insufficient")


def run(coro):
    return asyncio.run(coro)


def test_verify_queryable_runs_the_shared_verifier_on_a_robot_image(service: RunningService, frames) -> None:
    from protocols import VerifyReply, VerifyRequest

    jpeg, _pose = frames["housing"]
    keys = KeySpace(service.config.site)
    with robot_endpoint(service.zenoh_endpoint) as robot:
        wait_for_assistant(robot, keys)
        req = VerifyRequest(task="gearbox", claim="housing_placed", image=jpeg, prerequisites_verified=True)
        replies = robot.query(keys.verify(), req, VerifyReply, timeout_s=60.0)
        bad = VerifyRequest(task="gearbox", claim="no_such_claim", image=jpeg)
        refused = robot.query(keys.verify(), bad, VerifyReply, timeout_s=60.0)
    assert len(replies) == 1 and replies[0].value is not None
    reply = replies[0].value
    assert reply.claim == "housing_placed" and reply.state in ("supported", "contradicted", "insufficient")
    assert set(reply.evidence.roles) == {
        "identity_disambiguation",
        "claim_disambiguation",
        "containment",
        "contact",
    }
    assert reply.latency_ms > 0
    assert len(refused) == 1 and refused[0].error is not None and refused[0].error.startswith("unknown_claim")
