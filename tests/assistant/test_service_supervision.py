"""A rendered operator session with real speech through the real service: the trace carries supervision.

The simulated ``demo`` session (rendered frames, camera poses, spoken confirmations and a correction)
is streamed over the real websocket into the real service (perception, speech, reasoning); the
trace is read back with ``protocols.traces.read_trace`` and the mcap library, as learning and
Foxglove read it.
"""

from __future__ import annotations

import asyncio
from collections import defaultdict
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

from clients.glasses import SimSessionSource, StreamConfig, stream_recording
from clients.sim import ensure_session
from kb import load_kb, shipped_task
from protocols import TRACE_FORMAT_VERSION, Topic
from protocols.traces import TraceRecord, read_trace
from tests.helpers.service import running_service


@pytest.fixture(scope="module")
def streamed(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[TraceRecord]]:
    folder = ensure_session("demo", tmp_path_factory.mktemp("sim"))
    source = SimSessionSource(folder)
    traces = tmp_path_factory.mktemp("traces")
    with running_service(traces, **{"zenoh_enabled": False}) as svc:
        config = StreamConfig(url=svc.ws, speed=2.0, settle_s=3.0, max_wait_s=60.0)
        result = asyncio.run(stream_recording(source.items(), config, intrinsics=source.intrinsics))
    path = traces / f"{result.session}.mcap"
    return path, list(read_trace(path))


def _of(records: list[TraceRecord], topic: str) -> list:
    return [r.message for r in records if r.topic == topic]


def test_voice_labels_are_feedback_and_validity_records(streamed) -> None:
    _, records = streamed
    transcripts = {t.utterance_id: t for t in _of(records, Topic.SPEECH_TRANSCRIPT)}
    voice = [f for f in _of(records, Topic.DIALOGUE_FEEDBACK) if f.source == "voice"]
    assert voice, "the demo's spoken confirmations reach memory as labels"
    for f in voice:
        spoken = transcripts[f.utterance_id]
        assert f.text == spoken.text and f.t_ns == spoken.t_end_ns and 0 < f.confidence <= 1
    validity = [v for v in _of(records, Topic.REASONING_VALIDITY) if v.source == "voice"]
    assert sorted((v.utterance_id, v.claim, v.label) for v in validity) == sorted(
        (f.utterance_id, f.claim, 1 if f.value == "confirm" else -1) for f in voice
    )
    assert all(v.operator and v.memory for v in validity)
    feedback_at = {(f.utterance_id, f.claim): f.t_ns for f in voice}
    assert all(v.t_ns == feedback_at[(v.utterance_id, v.claim)] for v in validity)  # exact join keys


def test_every_evaluated_frame_has_a_verdict_for_every_step_claim(streamed) -> None:
    _, records = streamed
    proposals = sorted(
        ((r.publish_time_ns, r.message) for r in records if r.topic == Topic.REASONING_PROPOSAL),
        key=lambda x: x[0],
    )
    verdicts: dict[int, set[str]] = defaultdict(set)
    for v in _of(records, Topic.REASONING_VERDICTS):
        verdicts[v.t_ns].add(v.claim)
    frames = [z.t_ns for z in _of(records, Topic.PERCEPTION_EVIDENCE)]
    assert len(frames) >= 20 and proposals
    step_claims = set(load_kb(shipped_task("gearbox")).step_claims())
    for t_ns in frames:  # the live preset verifies every step claim, whatever step is proposed
        assert verdicts[t_ns] == step_claims, t_ns
    for _, p in proposals:
        assert set(p.active_claims) <= step_claims
    sources = {v.source for v in _of(records, Topic.REASONING_VERDICTS)}
    assert {"vision", "operator"} <= sources  # the demo's spoken labels set shown states too


def test_resolutions_are_recorded_as_claims_resolve(streamed) -> None:
    _, records = streamed
    resolutions = _of(records, Topic.REASONING_RESOLUTION)
    assert resolutions
    frames = {z.t_ns for z in _of(records, Topic.PERCEPTION_EVIDENCE)}
    for r in resolutions:
        if r.reason == "visual":
            assert r.t_ns in frames and (r.after is None or r.after.t_ns in frames)  # exact join keys
        if r.before is not None:
            assert r.before.t_ns in frames
        assert r.resolved_to in ("supported", "contradicted") and r.step is not None
        if r.reason in ("confirmation", "correction"):
            assert r.label_source in ("voice", "text", "button")


def test_session_info_after_update_and_foxglove_channels(streamed) -> None:
    path, records = streamed
    infos = _of(records, Topic.SESSION_INFO)
    assert [i.reason for i in infos][:2] == ["start", "session.update"]
    updated = infos[1]
    assert updated.client and updated.intrinsics is not None and updated.trace_format == TRACE_FORMAT_VERSION
    assert updated.reasoning_preset == "live" and "reasoning.verifier.tau_support" in updated.config
    expected = {
        "/glasses/image": "foxglove.CompressedImage",
        "/glasses/transform": "foxglove.FrameTransform",
        "/perception/annotations": "foxglove.ImageAnnotations",
        "/dialogue/log": "foxglove.Log",
    }
    seen: dict[str, str] = {}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == "inspect"
        for _s, channel, _m, pb in reader.iter_decoded_messages(topics=list(expected)):
            seen.setdefault(channel.topic, pb.DESCRIPTOR.full_name)
    assert seen == expected
    names = {line.name for line in _of(records, Topic.DIALOGUE_LOG)}
    assert names == {"operator", "assistant"}
