"""Replay a recorded session trace through the assistant offline: speech, perception, reasoning.

How an engineer checks a new detector, KB or operating point on yesterday's sessions: the recorded
frames, poses and audio go through a fresh perception pipeline, speech pipeline and reasoning engine
as fast as the CPU allows (no pacing, no frame dropped), and a new trace is written with the same
channels the live service writes, so the live scorer reads both alike.

Clock: every record of the new trace is stamped with the capture clock (log time = capture time), so
a response follows the frame or utterance that caused it. An utterance is handled at the capture
time its speech ended, before the frame at that time.

Options that trade fidelity for speed (for tuning loops): ``evidence="recorded"`` re-runs only
reasoning on the trace's ``/perception/evidence`` (no detector); ``evidence="detections"`` keeps the
recorded detections and recomputes tracks-free role evidence and relations (no detector);
``speech="recorded"`` reuses the trace's transcripts instead of re-running speech recognition.
"""

from __future__ import annotations

import bisect
import itertools
import shutil
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from assistant.reasoning import ReasoningConfig, ReasoningEngine
from assistant.speech.intents import IntentParser
from kb import TaskKB
from protocols import (
    CameraPose,
    ClaimStateEvent,
    Evidence,
    Grounding,
    IntentEvent,
    IntentSlots,
    ResponseEvent,
    SessionInfo,
    StepProbability,
    StepProposalEvent,
    Topic,
    TranscriptFinalEvent,
)
from protocols.traces import TraceConfig, TraceWriter, read_trace

__all__ = ["Recording", "ReplayOptions", "ReplayResult", "load_recording", "replay_recording"]


class ReplayOptions(BaseModel):
    """What the replay re-runs and with which settings (``--config`` files validate against this)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    reasoning: ReasoningConfig = Field(default_factory=ReasoningConfig.live)  # see _service_point
    weights: Path | None = None  # detector weights; None: the shipped student
    imgsz: int = Field(default=320, ge=64)
    conf: float = Field(default=0.10, ge=0.0, le=1.0)
    # as the service's vision.precision: auto runs the int8 sidecar graph when it matches the weights
    precision: Literal["auto", "float32", "int8"] = "auto"
    evidence: Literal["rerun", "detections", "recorded"] = "rerun"
    identity_keep: float | None = Field(default=None, ge=0.0, lt=1.0)  # None: the tracker's default
    presence_keep: float | None = Field(default=None, ge=0.0, lt=1.0)  # None: the service's
    slot_near_target: bool | None = None  # None: the perception default
    absence_weight: float | None = Field(default=None, ge=0.0, le=1.0)  # None: the perception default
    absence_memory_s: float | None = Field(default=None, ge=0.0)  # None: the perception default
    absence_min_target: float | None = Field(default=None, ge=0.0, le=1.0)  # None: the perception default
    # None: the service's (``_service_point``)
    occupied_min_confidence: float | None = Field(default=None, ge=0.0, le=1.0)
    target_full: float | None = Field(default=None, gt=0.0, le=1.0)  # None: the perception default
    slot_geometry: bool = True  # False: the another-slot rule off (PerceptionConfig.slot_yaw_tolerance_deg)
    # the slot-identity classifier (PerceptionConfig.slot_identity): None the shipped one (the
    # service's default), False off; with ``evidence: detections`` it re-reads the recorded
    # look-alike detections on the frames. With the crops, and unless given, ``reasoning`` and
    # ``identity_keep`` take the service's crops point (``_service_point``).
    slot_identity: Path | Literal[False] | None = None
    # PerceptionConfig.identity_reliability: None the file measured for what runs, False off
    identity_reliability: Path | Literal[False] | None = None
    # PerceptionConfig.state_reliability: None the file measured for the shipped classifier, False off
    state_reliability: Path | Literal[False] | None = None
    speech: Literal["rerun", "recorded"] = "rerun"
    # the service's parser: the rules with the learned intent classifier (assistant.config.IntentSettings)
    intent_classifier: bool = True
    intent_head: Path | None = None  # None: the shipped head

    @model_validator(mode="before")
    @classmethod
    def _service_point(cls, data: object) -> object:
        """The service keeps a target's presence along its track at ``LIVE_PRESENCE_KEEP`` and
        fills a slot from ``LIVE_OCCUPIED_MIN_CONFIDENCE``; with the crops on it also runs
        ``ReasoningConfig.live_with_slot_identity`` and keeps identity along tracks at
        ``SLOT_IDENTITY_KEEP`` (``assistant.vision``). A replay does the same unless the file says
        otherwise, so that a replay without a config is the service."""
        if not isinstance(data, dict):
            return data
        from assistant.vision import LIVE_OCCUPIED_MIN_CONFIDENCE, LIVE_PRESENCE_KEEP, SLOT_IDENTITY_KEEP

        data = dict(data)
        if data.get("presence_keep") is None:
            data["presence_keep"] = LIVE_PRESENCE_KEEP
        if data.get("occupied_min_confidence") is None:
            data["occupied_min_confidence"] = LIVE_OCCUPIED_MIN_CONFIDENCE
        if data.get("slot_identity") is False:
            return data
        if "reasoning" not in data:
            data["reasoning"] = ReasoningConfig.live_with_slot_identity()
        if data.get("identity_keep") is None:
            data["identity_keep"] = SLOT_IDENTITY_KEEP
        return data


@dataclass
class Utterance:
    uid: int
    text: str
    start_ns: int
    end_ns: int


@dataclass
class Recording:
    info: SessionInfo | None
    frames: list[tuple[int, bytes]] = field(default_factory=list)
    poses: list[CameraPose] = field(default_factory=list)
    audio: list[tuple[int, bytes, int]] = field(default_factory=list)
    evidence: dict[int, Evidence] = field(default_factory=dict)
    transcripts: list[Utterance] = field(default_factory=list)


@dataclass
class ReplayResult:
    path: Path
    frames: int
    utterances: int
    seconds: float
    recorded_s: float


def load_recording(path: Path) -> Recording:
    """Frames, poses, audio, evidence and transcripts of a trace (complete or cut off)."""
    rec = Recording(info=None)
    topics = [
        Topic.SESSION_INFO, Topic.GLASSES_IMAGE, Topic.GLASSES_POSE, Topic.GLASSES_AUDIO,
        Topic.PERCEPTION_EVIDENCE, Topic.SPEECH_TRANSCRIPT,
    ]  # fmt: skip
    for r in read_trace(path, topics, skip_invalid=True):
        m: Any = r.message
        if r.topic == Topic.SESSION_INFO:
            rec.info = m
        elif r.topic == Topic.GLASSES_IMAGE:
            rec.frames.append((m.t_ns, bytes(m.data)))
        elif r.topic == Topic.GLASSES_POSE:
            rec.poses.append(m)
        elif r.topic == Topic.GLASSES_AUDIO:
            rec.audio.append((m.t_ns, bytes(m.data), m.sample_rate))
        elif r.topic == Topic.PERCEPTION_EVIDENCE:
            rec.evidence[m.t_ns] = m
        elif r.topic == Topic.SPEECH_TRANSCRIPT:
            rec.transcripts.append(Utterance(m.utterance_id, m.text, m.t_start_ns, m.t_end_ns))
    rec.frames.sort(key=lambda f: f[0])
    rec.poses.sort(key=lambda p: p.t_ns)
    rec.audio.sort(key=lambda a: a[0])
    rec.transcripts.sort(key=lambda u: u.end_ns)
    return rec


def _recognise(rec: Recording, kb: TaskKB) -> list[Utterance]:
    """Speech recognition over the recorded audio, with the service's settings and vocabulary."""
    from assistant.config import SpeechSettings
    from assistant.speech import PipelineConfig, SpeechPipeline, STTConfig, TranscriptFinal, VADConfig
    from assistant.speech.stt import WhisperSTT

    settings = SpeechSettings()
    vocabulary = tuple(dict.fromkeys([p.name for p in kb.parts] + [s.name for s in kb.steps]))
    stt = WhisperSTT(
        STTConfig(model=settings.model, compute_type=settings.compute_type, cpu_threads=settings.cpu_threads,
                  num_workers=1, beam_size=settings.beam_size, vocabulary=vocabulary)
    )  # fmt: skip
    finals: list[Utterance] = []
    counter = itertools.count(1)

    def on_event(event: object) -> None:
        if isinstance(event, TranscriptFinal) and event.text.strip():
            finals.append(
                Utterance(next(counter), event.text, event.start_ns, max(event.end_ns, event.start_ns))
            )

    config = PipelineConfig(
        vad=VADConfig(min_silence_ms=settings.silence_ms), partial_interval_ms=None,
        max_pending_utterances=64, vocabulary=vocabulary,
    )  # fmt: skip
    pipeline = SpeechPipeline(config, stt, on_event)
    for t_ns, pcm, _rate in rec.audio:
        pipeline.feed(pcm, t_ns)
    pipeline.close(flush=True, timeout=120.0)
    return sorted(finals, key=lambda u: u.end_ns)


def _evidence_source(
    rec: Recording, kb: TaskKB, options: ReplayOptions
) -> Iterator[tuple[int, bytes, Evidence]]:
    if options.evidence == "recorded":
        for t_ns, jpeg in rec.frames:
            if t_ns in rec.evidence:
                yield t_ns, jpeg, rec.evidence[t_ns]
        return
    from assistant.perception import (
        Detector,
        DetectorConfig,
        KnownPoseProvider,
        PerceptionConfig,
        PerceptionPipeline,
    )
    from assistant.perception.evidence import slot_places
    from assistant.perception.identity_reliability import shipped_identity_reliability
    from assistant.perception.roles import claim_role_evidence
    from assistant.perception.tracking import IdentityAccumulator, TrackerConfig
    from assistant.vision import decode_jpeg

    tracker = TrackerConfig()
    if options.identity_keep is not None:
        tracker = tracker.model_copy(update={"identity_keep": options.identity_keep})
    if options.presence_keep is not None:
        tracker = tracker.model_copy(update={"presence_keep": options.presence_keep})
    if options.evidence == "detections":
        # the recorded detections re-scored frame by frame: no tracker runs here, so presence along
        # tracks and the absence cue (with ``occupied_min_confidence``) are the rerun's alone
        from assistant.perception.slot_identity import SlotIdentityClassifier, SlotIdentityConfig
        from assistant.perception.state_reliability import resolve_state_reliability, shrink_states

        names = {d.class_id: d.label for ev in rec.evidence.values() for d in ev.detections}
        identity = IdentityAccumulator(names, tracker.identity_keep)
        crops = None
        if options.slot_identity is not False:
            crops = SlotIdentityClassifier(SlotIdentityConfig(weights=options.slot_identity))
        shipped = None if crops is None else crops.shipped
        states = resolve_state_reliability(options.state_reliability, shipped)
        # the recorded detections are the service's detector's; the shipped one's reliability applies
        reliability = None
        if options.identity_reliability not in (None, False):
            from assistant.perception.identity_reliability import load_identity_reliability

            reliability = load_identity_reliability(options.identity_reliability)
        elif (
            options.identity_reliability is None
            and options.weights is None
            and (crops is None or crops.shipped)
        ):
            reliability = shipped_identity_reliability(slot_identity=crops is not None)
        default = PerceptionConfig()  # what an option left out means, read once for every frame
        near = default.slot_near_target if options.slot_near_target is None else options.slot_near_target
        full = default.target_full if options.target_full is None else options.target_full
        places = slot_places(kb, default) if options.slot_geometry else None
        for t_ns, jpeg in rec.frames:
            ev = rec.evidence.get(t_ns)
            if ev is None:
                continue
            dets = list(ev.detections)
            if crops is not None:  # idempotent: the same box gives the same crop and shares
                dets = crops.refine(decode_jpeg(jpeg), dets, names)
                if states is not None:
                    dets = shrink_states(dets, states, ev.geometry.elevation_deg)
            dets = identity.update(dets, {t.track_id for t in ev.tracks})
            claims = {
                c.id: claim_role_evidence(
                    kb,
                    c.id,
                    dets,
                    slot_near_target=near,
                    reliability=reliability,
                    target_full=full,
                    slot_place=None if places is None else places.judge(c.id, ev.geometry),
                )
                for c in kb.claims
            }
            yield t_ns, jpeg, ev.model_copy(update={"claims": claims, "detections": dets})
        return
    precision = options.precision
    if precision == "auto":
        from assistant.vision import resolve_precision

        precision, _why = resolve_precision(options.weights, "onnxruntime")
    det_cfg = DetectorConfig(imgsz=options.imgsz, conf=options.conf, precision=precision)
    config = PerceptionConfig(
        weights=options.weights,
        detector=det_cfg,
        tracker=tracker,
        slot_identity=options.slot_identity,
        identity_reliability=options.identity_reliability,
        state_reliability=options.state_reliability,
    )
    if options.slot_near_target is not None:
        config = config.model_copy(update={"slot_near_target": options.slot_near_target})
    if options.absence_weight is not None:
        config = config.model_copy(update={"absence_weight": options.absence_weight})
    if options.absence_memory_s is not None:
        config = config.model_copy(update={"absence_memory_s": options.absence_memory_s})
    if options.absence_min_target is not None:
        config = config.model_copy(update={"absence_min_target": options.absence_min_target})
    if options.occupied_min_confidence is not None:
        config = config.model_copy(update={"occupied_min_confidence": options.occupied_min_confidence})
    if options.target_full is not None:
        config = config.model_copy(update={"target_full": options.target_full})
    if not options.slot_geometry:
        config = config.model_copy(update={"slot_yaw_tolerance_deg": None})
    provider = KnownPoseProvider(intrinsics=rec.info.intrinsics if rec.info is not None else None)
    pipeline = PerceptionPipeline(kb, config, provider, Detector(options.weights, det_cfg))
    pose_times = [p.t_ns for p in rec.poses]
    for t_ns, jpeg in rec.frames:
        i = bisect.bisect_right(pose_times, t_ns) - 1
        provider.set_pose(rec.poses[i].pose if i >= 0 else None)
        yield t_ns, jpeg, pipeline.process(decode_jpeg(jpeg), t_ns)


class _Out:
    """Builds the server-event records of the new trace (sequence numbers, session id)."""

    def __init__(self, writer: TraceWriter, session: str) -> None:
        self.writer, self.session, self.seq = writer, session, 0

    def event(self, topic: Topic, model: type, at_ns: int, **fields: Any) -> Any:
        ev = model(session=self.session, seq=self.seq, server_ts_ns=at_ns, **fields)
        self.seq += 1
        self.writer.write(topic, ev, log_time_ns=at_ns, publish_time_ns=at_ns)
        return ev


def replay_recording(
    rec: Recording,
    kb: TaskKB,
    out: Path,
    options: ReplayOptions | None = None,
    progress: Callable[[int], None] | None = None,
    classifier: Any = None,
) -> ReplayResult:
    """Run the assistant over a recording and write the new trace to ``out`` (replaced if present).

    ``classifier``: an ``IntentClassifier`` to share across replays (with ``options.intent_classifier``;
    None loads ``options.intent_head``, or the shipped head, for this replay)."""
    options = options or ReplayOptions()
    started = time.perf_counter()
    if not rec.frames:
        raise ValueError("the trace holds no frames to replay")
    session = (rec.info.session if rec.info is not None else "replay") + "-replay"
    utterances = rec.transcripts if options.speech == "recorded" else _recognise(rec, kb)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp_dir = out.parent / f".{out.name}.partial"
    shutil.rmtree(tmp_dir, ignore_errors=True)  # left over from an interrupted replay
    tmp_dir.mkdir()
    t0 = rec.frames[0][0]
    info = SessionInfo(
        session=session, task=kb.task, task_title=kb.title, started_ns=t0, software="inspect-assist replay",
        intrinsics=rec.info.intrinsics if rec.info is not None else None,
    )  # fmt: skip
    writer = TraceWriter(TraceConfig(directory=tmp_dir), session, info)
    emit = _Out(writer, session)
    engine = ReasoningEngine(kb, options.reasoning, t0=t0 / 1e9)
    if not options.intent_classifier:
        classifier = None
    elif classifier is None:
        from assistant.speech.intents import IntentClassifier

        classifier = IntentClassifier.shipped(options.intent_head)
    parser = IntentParser(kb, classifier=classifier)
    shown: dict[str, str] = {}
    last_step: tuple[str | None, tuple[str, ...]] = (None, ())
    pending = list(utterances)
    frames = 0

    def respond(response: Any, uid: int | None, t_ns: int) -> None:
        memory = engine.memory
        states = {c: memory.state(c).value for c in response.grounded_on if memory.tracks(c)}
        emit.event(Topic.DIALOGUE_RESPONSE, ResponseEvent, t_ns, utterance_id=uid, text=response.text,
                   kind=response.kind, intent=response.intent,
                   grounded_on=Grounding(claims=list(response.grounded_on), states=states,
                                         step=engine.current_step()))  # fmt: skip

    def publish_claims(t_ns: int, frame_t_ns: int | None, only: set[str] | None = None) -> None:
        for cid in kb.step_claims():
            if only is not None and cid not in only:
                continue
            state = engine.shown_state(cid).value
            if shown.get(cid) == state:
                continue
            previous, shown[cid] = shown.get(cid), state
            v = engine.verdicts.get(cid)
            fields: dict[str, Any] = {"claim": cid, "state": state, "previous": previous}
            if v is not None:
                fields.update(g_plus=float(v.g_plus), g_minus=float(v.g_minus),
                              margin=float(max(-1.0, min(1.0, v.margin))),
                              missing_roles={k: float(x) for k, x in v.missing_roles.items()},
                              admissible=bool(v.admissible))  # fmt: skip
            step = kb.step_of_claim(cid)
            emit.event(Topic.REASONING_CLAIMS, ClaimStateEvent, t_ns, t_ns=frame_t_ns,
                       step=step.id if step else None, **fields)  # fmt: skip

    def hear(u: Utterance) -> None:
        emit.event(Topic.SPEECH_TRANSCRIPT, TranscriptFinalEvent, u.end_ns, utterance_id=u.uid, text=u.text,
                   t_start_ns=u.start_ns, t_end_ns=u.end_ns)  # fmt: skip
        started = min(u.start_ns, u.end_ns) / 1e9
        intent = parser.parse(u.text, engine.intent_context(started))
        emit.event(Topic.DIALOGUE_INTENT, IntentEvent, u.end_ns, utterance_id=u.uid, name=intent.name,
                   slots=IntentSlots(part=intent.slots.part, claim=intent.slots.claim, step=intent.slots.step),
                   confidence=float(min(1.0, max(0.0, intent.confidence))), text=u.text)  # fmt: skip
        response = engine.on_intent(intent, u.end_ns / 1e9, started)
        respond(response, u.uid, u.end_ns)
        if response.claim and response.kind != "confirm_request":
            publish_claims(u.end_ns, None, None if not shown else set(shown))

    try:
        for t_ns, pose in ((p.t_ns, p) for p in rec.poses):
            writer.write(Topic.GLASSES_POSE, pose, log_time_ns=t_ns, publish_time_ns=t_ns)
        for t_ns, pcm, rate in rec.audio:
            writer.write_audio(t_ns, pcm, rate, log_time_ns=t_ns)
        for t_ns, jpeg, evidence in _evidence_source(rec, kb, options):
            while pending and pending[0].end_ns <= t_ns:
                hear(pending.pop(0))
            writer.write_image(t_ns, jpeg, log_time_ns=t_ns)
            writer.write(Topic.PERCEPTION_EVIDENCE, evidence, log_time_ns=t_ns, publish_time_ns=t_ns)
            update = engine.on_evidence(evidence)
            proposal = update.proposal
            key = (proposal.current_step, tuple(proposal.active_claims))
            if proposal.settled and key != last_step:
                last_step = key
                emit.event(Topic.REASONING_PROPOSAL, StepProposalEvent, t_ns, t_ns=t_ns, step=proposal.current_step,
                           top_k=[StepProbability(step=s, p=float(proposal.probabilities[s]))
                                  for s in proposal.steps],
                           active_claims=list(proposal.active_claims),
                           expert_weights={k: float(v) for k, v in proposal.expert_weights.items()})  # fmt: skip
            publish_claims(t_ns, t_ns, set(update.verdicts))
            for response in update.responses:
                respond(response, None, t_ns)
            frames += 1
            if progress is not None:
                progress(1)
        for u in pending:
            hear(u)
    finally:
        writer.close()
        if writer.path.exists():
            writer.path.replace(out)
        shutil.rmtree(tmp_dir, ignore_errors=True)
    recorded_s = (rec.frames[-1][0] - t0) / 1e9
    return ReplayResult(out, frames, len(utterances), time.perf_counter() - started, recorded_s)
