"""End-to-end latency of the running service, measured from the glasses' side of the websocket.

What is measured (client clock, ``time.perf_counter``):

* **speech end -> response**: the moment the audio chunk holding the *true* end of speech (from the
  WAV manifest's ``speech_end_s``) was sent, to the receipt of the ``response`` for that utterance.
  It includes the VAD's silence hang-over, STT, intent parsing, reasoning and both socket hops.
* **frame -> claim.state**: the send time of the frame whose capture timestamp a ``claim.state``
  event carries, to the receipt of that event (queueing behind other frames included).

Load: a 10 fps JPEG stream (frames of a simulated session, looped, with their camera poses) runs
for the whole benchmark while the shipped spoken WAVs are played one after another in real time,
separated by silence. The service runs in its own process, as in production.
"""

from __future__ import annotations

import asyncio
import json
import time
import wave
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from websockets.asyncio.client import connect

from clients.glasses import SimSessionSource
from protocols import FrameTag, encode_frame, parse_server_event

__all__ = ["ServiceBenchConfig", "ServiceBenchResult", "run_service_bench"]

AUDIO_DIR = Path(__file__).resolve().parents[1] / "sim" / "audio"


@dataclass(frozen=True)
class ServiceBenchConfig:
    url: str
    session_folder: Path
    rounds: int = 2
    fps: float = 10.0  # 0: no frame stream
    gap_s: float = 1.5
    chunk_ms: int = 20
    settle_s: float = 4.0
    utterances: int | None = None  # play only the first N shipped WAVs per round (None: all; 0: none)
    frames_only_s: float = 10.0  # with utterances == 0: how long the frame stream runs
    start_delay_s: float = 0.0  # stagger concurrent sessions so their speech does not line up
    stop_after_s: float | None = None  # start no new utterance after this long (soak runs)


@dataclass
class ServiceBenchResult:
    speech_to_response_ms: list[float] = field(default_factory=list)
    frame_to_claim_ms: list[float] = field(default_factory=list)
    utterances: int = 0
    unanswered: int = 0
    frames_sent: int = 0
    errors: list[str] = field(default_factory=list)
    server_latency_ms: list[float] = field(default_factory=list)
    session_id: str = ""
    duration_s: float = 0.0

    @staticmethod
    def percentiles(values: list[float]) -> tuple[float, float]:
        if not values:
            return float("nan"), float("nan")
        return float(np.percentile(values, 50)), float(np.percentile(values, 95))


def _utterances(limit: int | None = None) -> list[tuple[str, bytes, float]]:
    manifest = json.loads((AUDIO_DIR / "manifest.json").read_text())
    out = []
    items = list(manifest.items())
    for uid, meta in items if limit is None else items[:limit]:
        with wave.open(str(AUDIO_DIR / meta["file"])) as w:
            pcm = w.readframes(w.getnframes())
        out.append((uid, pcm, float(meta.get("speech_end_s", meta["duration_s"]))))
    return out


async def run_service_bench(config: ServiceBenchConfig) -> ServiceBenchResult:
    source = SimSessionSource(config.session_folder)
    frames = [it for it in source.items() if it.kind == "frame"]
    if not frames:
        raise ValueError(f"{config.session_folder}: no frames to stream")
    result = ServiceBenchResult()
    frame_sent: dict[int, float] = {}
    speech_end_sent: list[tuple[int, float]] = []  # per utterance: (capture ns, send time)
    responses: dict[int, float] = {}  # session utterance id -> receipt time
    finals: list[tuple[int, int]] = []  # (utterance id, capture ns of the detected end)
    done = asyncio.Event()

    async with connect(config.url, max_size=None, compression=None) as ws:
        created = parse_server_event(await ws.recv())
        if created.type != "session.created":
            raise RuntimeError(f"expected session.created, got {created.type}")
        result.session_id = created.session
        await ws.send(json.dumps({"type": "session.update", "sample_rate": 16000, "client": "bench"}))
        t_base = time.time_ns()
        t0 = time.perf_counter()

        def capture_ns(now: float) -> int:
            return t_base + int((now - t0) * 1e9)

        async def receive() -> None:
            async for raw in ws:
                now = time.perf_counter()
                ev = parse_server_event(raw)
                if ev.type == "response" and ev.utterance_id is not None and ev.utterance_id not in responses:
                    responses[ev.utterance_id] = now
                    if ev.latency.total_ms is not None:
                        result.server_latency_ms.append(ev.latency.total_ms)
                elif ev.type == "transcript.final":
                    finals.append((ev.utterance_id, ev.t_end_ns))
                elif ev.type == "claim.state" and ev.t_ns in frame_sent:
                    result.frame_to_claim_ms.append((now - frame_sent[ev.t_ns]) * 1000)
                elif ev.type == "error":
                    result.errors.append(ev.code)

        async def send_frames() -> None:
            if config.fps <= 0:
                return
            i = 0
            period = 1.0 / config.fps
            while not done.is_set():
                item = frames[i % len(frames)]
                due = t0 + i * period
                await asyncio.sleep(max(0.0, due - time.perf_counter()))
                now = time.perf_counter()
                t_ns = capture_ns(now)
                if item.pose is not None:
                    pose = {"type": "camera.pose", "t_ns": t_ns, "pose": item.pose.model_dump()}
                    await ws.send(json.dumps(pose))
                await ws.send(encode_frame(FrameTag.JPEG, t_ns, item.payload))
                frame_sent[t_ns] = now
                result.frames_sent += 1
                i += 1

        async def send_audio() -> None:
            chunk = 16000 * config.chunk_ms // 1000 * 2
            silence = b"\x00\x00" * int(16000 * config.gap_s)
            utterances = _utterances(config.utterances)
            if not utterances:
                await asyncio.sleep(config.frames_only_s)
                done.set()
                return
            await asyncio.sleep(config.start_delay_s)
            sent_samples = int(config.start_delay_s * 16000)
            for _round in range(config.rounds):
                for _uid, pcm, end_s in utterances:
                    if config.stop_after_s is not None and time.perf_counter() - t0 > config.stop_after_s:
                        break
                    for part, is_speech in ((pcm, True), (silence, False)):
                        end_byte = int(end_s * 16000) * 2 if is_speech else -1
                        for k in range(0, len(part), chunk):
                            due = t0 + sent_samples / 16000
                            await asyncio.sleep(max(0.0, due - time.perf_counter()))
                            piece = part[k : k + chunk]
                            now = time.perf_counter()
                            await ws.send(encode_frame(FrameTag.PCM16, capture_ns(now), piece))
                            if is_speech and k <= end_byte < k + len(piece):
                                speech_end_sent.append((capture_ns(now), now))
                            sent_samples += len(piece) // 2
                        if is_speech:
                            result.utterances += 1
            await asyncio.sleep(config.settle_s)
            done.set()

        receiver = asyncio.create_task(receive())
        await asyncio.gather(send_frames(), send_audio())
        result.duration_s = time.perf_counter() - t0
        await ws.send(json.dumps({"type": "session.close"}))
        try:
            await asyncio.wait_for(receiver, timeout=10)
        except (TimeoutError, Exception):
            receiver.cancel()

    # Each WAV is one utterance: a final belongs to the utterance whose true end is nearest to the
    # end the VAD detected (within 1.5 s); the first response to that final closes the measurement.
    used: set[int] = set()
    for uid, end_ns in finals:
        best = min(
            (k for k in range(len(speech_end_sent)) if k not in used),
            key=lambda k: abs(speech_end_sent[k][0] - end_ns),
            default=None,
        )
        if best is None or abs(speech_end_sent[best][0] - end_ns) > 1_500_000_000 or uid not in responses:
            continue
        used.add(best)
        result.speech_to_response_ms.append((responses[uid] - speech_end_sent[best][1]) * 1000)
    result.unanswered = result.utterances - len(result.speech_to_response_ms)
    return result
