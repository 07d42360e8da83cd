"""The glasses streaming client: paces a recording over the real websocket and collects events.

Frames and audio are sent at their capture times divided by ``speed`` (``speed=0`` sends as fast as
the socket takes them). Capture timestamps are the wall clock at the start plus the recording's own
time, so server latencies read in the same clock. A frame with a known camera pose is preceded by a
``camera.pose`` event carrying the same timestamp (DESIGN.md §4).
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import time
from collections.abc import Callable
from dataclasses import dataclass, field

from pydantic import BaseModel, ConfigDict, Field
from websockets.asyncio.client import connect
from websockets.exceptions import ConnectionClosed

from clients.glasses._source import Item
from protocols import (
    CameraIntrinsics,
    FrameTag,
    ProtocolError,
    ServerEvent,
    encode_frame,
    parse_server_event,
)

__all__ = ["ReceivedEvent", "StreamConfig", "StreamResult", "stream_recording"]


class StreamConfig(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    url: str = "ws://127.0.0.1:8765/v1/stream"
    speed: float = Field(default=1.0, ge=0.0)  # 0 = as fast as possible
    settle_s: float = Field(default=2.5, ge=0.0)  # after the last item, wait this long without events
    max_wait_s: float = Field(default=30.0, gt=0.0)
    connect_timeout_s: float = Field(default=15.0, gt=0.0)
    client_name: str = "inspect-assist glasses"
    task: str | None = None
    sample_rate: int = 16000


@dataclass(frozen=True)
class ReceivedEvent:
    wall_s: float  # time.perf_counter() at receipt
    event: ServerEvent


@dataclass
class StreamResult:
    session: str = ""
    events: list[ReceivedEvent] = field(default_factory=list)
    frames_sent: int = 0
    audio_chunks_sent: int = 0
    started_wall_s: float = 0.0  # perf_counter when the first item was due
    base_ns: int = 0  # capture clock of recording time 0
    send_wall_s: dict[float, float] = field(default_factory=dict)  # audio item t_s -> perf_counter sent
    protocol_errors: list[str] = field(default_factory=list)

    def of_type(self, kind: str) -> list[ServerEvent]:
        return [r.event for r in self.events if r.event.type == kind]


async def stream_recording(
    items: list[Item],
    config: StreamConfig,
    intrinsics: CameraIntrinsics | None = None,
    on_event: Callable[[ServerEvent], None] | None = None,
) -> StreamResult:
    """Stream ``items`` to the service and return everything it sent back."""
    url = config.url + (f"?task={config.task}" if config.task and "?" not in config.url else "")
    result = StreamResult()
    last_event = [time.perf_counter()]
    async with connect(url, max_size=None, open_timeout=config.connect_timeout_s, compression=None) as ws:
        first = await asyncio.wait_for(ws.recv(), timeout=config.connect_timeout_s)
        created = parse_server_event(first)
        if created.type != "session.created":
            raise ProtocolError("unexpected_event", f"expected session.created, got {created.type}")
        result.session = created.session
        result.events.append(ReceivedEvent(time.perf_counter(), created))
        if on_event:
            on_event(created)
        update: dict = {"type": "session.update", "sample_rate": config.sample_rate}
        update["client"] = config.client_name
        if intrinsics is not None:
            update["intrinsics"] = intrinsics.model_dump()
        await ws.send(json.dumps(update))

        async def receive() -> None:
            with contextlib.suppress(ConnectionClosed):
                async for message in ws:
                    if isinstance(message, bytes):
                        result.protocol_errors.append("server sent a binary message")
                        continue
                    try:
                        event = parse_server_event(message)
                    except ProtocolError as exc:
                        result.protocol_errors.append(str(exc))
                        continue
                    now = time.perf_counter()
                    last_event[0] = now
                    result.events.append(ReceivedEvent(now, event))
                    if on_event:
                        on_event(event)

        receiver = asyncio.create_task(receive())
        try:
            result.base_ns = time.time_ns()
            result.started_wall_s = start = time.perf_counter()
            for item in items:
                if config.speed > 0:
                    delay = start + item.t_s / config.speed - time.perf_counter()
                    if delay > 0:
                        await asyncio.sleep(delay)
                t_ns = result.base_ns + int(item.t_s * 1e9)
                if item.kind == "frame":
                    if item.pose is not None:
                        pose = {"type": "camera.pose", "t_ns": t_ns, "pose": item.pose.model_dump()}
                        await ws.send(json.dumps(pose))
                    await ws.send(encode_frame(FrameTag.JPEG, t_ns, item.payload))
                    result.frames_sent += 1
                else:
                    await ws.send(encode_frame(FrameTag.PCM16, t_ns, item.payload))
                    result.send_wall_s[round(item.t_s, 3)] = time.perf_counter()
                    result.audio_chunks_sent += 1
            deadline = time.perf_counter() + config.max_wait_s
            last_event[0] = max(last_event[0], time.perf_counter())
            while time.perf_counter() < deadline and not receiver.done():
                if time.perf_counter() - last_event[0] >= config.settle_s:
                    break
                await asyncio.sleep(0.05)
            with contextlib.suppress(ConnectionClosed):
                await ws.send(json.dumps({"type": "session.close", "reason": "recording finished"}))
            with contextlib.suppress(asyncio.TimeoutError):
                await asyncio.wait_for(asyncio.shield(receiver), timeout=10.0)
        finally:
            if not receiver.done():
                receiver.cancel()
                with contextlib.suppress(asyncio.CancelledError):
                    await receiver
    return result
