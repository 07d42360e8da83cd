"""Clients that misbehave on the wire: gone mid-utterance, gone mid-frame, never reading.

Each test keeps a second, well-behaved session open through the fault: it must keep answering, and
the service must stay healthy and forget the broken session (its trace closed, complete)."""

from __future__ import annotations

import asyncio
import json
import os
import socket
import struct
import time
import wave
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
from websockets.asyncio.client import connect

from clients.service_process import ServiceProcess
from kb import shipped_task
from protocols import FrameTag, encode_frame
from protocols.traces import trace_info
from tests.helpers.net import wait_for
from tests.helpers.service import recv_until, send_json

AUDIO = Path(__file__).resolve().parents[2] / "clients" / "sim" / "audio"
_OUTBOX = 64  # a small outbox, so the never-reading client fills it quickly
_QUESTIONS = 1500  # sent once the outbox is full


@pytest.fixture(scope="module")
def service(tmp_path_factory: pytest.TempPathFactory) -> Iterator[ServiceProcess]:
    folder = tmp_path_factory.mktemp("clients")
    config = folder / "service.json"
    # keepalive slower than the flood (the never-reader answers no ping, and closing it is not the
    # point) and a small kernel send buffer, so the outbox fills after hundreds of events, not 8000
    limits = {"outbox_events": _OUTBOX, "ping_interval_s": 600, "socket_send_buffer_bytes": 32768}
    config.write_text(json.dumps({"limits": limits}))
    svc = ServiceProcess(
        shipped_task("gearbox"),
        folder / "traces",
        folder / "service.log",
        extra_args=["--no-vision", "--no-zenoh", "--config", str(config)],
    )
    with svc:
        yield svc
    assert "Traceback" not in (folder / "service.log").read_text()


def _pcm() -> bytes:
    name = sorted(AUDIO.glob("*.wav"))[0]
    with wave.open(str(name)) as w:
        return w.readframes(w.getnframes())


def _sessions(svc: ServiceProcess) -> set[str]:
    body = httpx.get(f"{svc.http_url}/v1/sessions", timeout=5).json()
    return {s["session"] for s in body["sessions"]}


async def _ask_events(ws) -> list:
    await send_json(ws, type="text.query", text="what is the next step")
    events = await recv_until(ws, lambda e: e.type == "response")
    assert not any(e.type == "error" for e in events)
    return events


async def _ask(ws) -> str:
    return (await _ask_events(ws))[-1].text


def _masked_binary_header(length: int, mask: bytes = b"\x01\x02\x03\x04") -> bytes:
    """A client->server websocket binary frame header claiming ``length`` payload bytes."""
    return bytes([0x82, 0x80 | 127]) + struct.pack(">Q", length) + mask


def _abandoned(svc: ServiceProcess, sid: str, trace_dir: Path, trace: str) -> None:
    assert wait_for(lambda: sid not in _sessions(svc), timeout=30), "the broken session is still open"
    path = trace_dir / trace
    assert wait_for(lambda: path.exists() and trace_info(path).complete, timeout=30)
    assert httpx.get(f"{svc.http_url}/healthz", timeout=5).status_code == 200


def test_socket_dropped_mid_utterance(service: ServiceProcess) -> None:
    async def scenario() -> tuple[str, str, str, str]:
        async with connect(service.ws_url) as other:
            await recv_until(other, lambda e: e.type == "session.created")
            before = await _ask(other)
            ws = await connect(service.ws_url)
            created = (await recv_until(ws, lambda e: e.type == "session.created"))[-1]
            pcm = _pcm()
            step = 640
            for i in range(0, len(pcm) // 2, step):  # half the utterance, then the cable is pulled
                await ws.send(encode_frame(FrameTag.PCM16, 1 + (i // 2) * 62_500, pcm[i : i + step]))
            await recv_until(ws, lambda e: e.type == "speech.started")
            ws.transport.abort()  # no close frame, no FIN handshake: the socket just dies
            after = await _ask(other)
            return created.session, created.trace, before, after

    sid, trace, before, after = asyncio.run(scenario())
    assert after == before
    _abandoned(service, sid, service.trace_dir, trace)


def test_socket_dropped_mid_frame(service: ServiceProcess) -> None:
    async def scenario() -> tuple[str, str, str]:
        async with connect(service.ws_url) as other:
            await recv_until(other, lambda e: e.type == "session.created")
            ws = await connect(service.ws_url)
            created = (await recv_until(ws, lambda e: e.type == "session.created"))[-1]
            frame = encode_frame(FrameTag.JPEG, 5, b"\xff\xd8\xff" + os.urandom(5000))
            ws.transport.write(_masked_binary_header(len(frame)) + frame[:1000])  # 1000 of 5012 bytes
            await asyncio.sleep(0)  # let the partial frame reach the socket
            ws.transport.abort()
            return created.session, created.trace, await _ask(other)

    sid, trace, answer = asyncio.run(scenario())
    assert answer
    _abandoned(service, sid, service.trace_dir, trace)


def _dropped(svc: ServiceProcess) -> float:
    text = httpx.get(f"{svc.http_url}/metrics", timeout=30).text
    for line in text.splitlines():
        if line.startswith("inspect_events_dropped_total "):
            return float(line.split()[1])
    raise AssertionError("no inspect_events_dropped_total metric")


def _outbox(svc: ServiceProcess, sid: str) -> dict[str, int]:
    body = httpx.get(f"{svc.http_url}/v1/sessions/{sid}", timeout=30).json()
    return {k: body[f"events_{k}"] for k in ("created", "queued", "dropped")}


async def _answered(svc: ServiceProcess, sid: str, events: int, timeout: float = 120) -> dict[str, int]:
    """The session's outbox once it has created ``events`` events: the service has worked through
    the questions sent. Polled off the loop, so open sessions keep answering the service's pings."""
    deadline = time.monotonic() + timeout
    while True:
        state = await asyncio.to_thread(_outbox, svc, sid)
        if state["created"] >= events or time.monotonic() > deadline:
            return state
        await asyncio.sleep(0.2)


async def _flood(ws, questions: int) -> None:
    for _ in range(questions):
        await ws.send('{"type": "text.query", "text": "what is the next step"}')


def test_a_client_that_never_reads_is_bounded(service: ServiceProcess) -> None:
    """A flood of questions, no reads: the server drops the oldest waiting events, not memory.

    Once the never-reader's socket buffers (the service's kernel send buffer capped by its config)
    and its outbox are full, every further event must displace one waiting event: the session's and the service's
    drop counters rise by exactly the events produced and the outbox holds its bound. The server's RSS
    is not asserted: over these 3000 events (~1 MiB of JSON) it moves by as much for other reasons
    (the trace's chunk index, allocator arenas), so only the outbox's own accounting is exact."""

    async def scenario() -> tuple[int, dict[str, int], float, str]:
        assert service.proc is not None
        async with connect(service.ws_url) as other:
            await recv_until(other, lambda e: e.type == "session.created")
            events = await _ask_events(other)
            per_question = len(events)  # the events one question produces
            # a reader that never reads: a tiny receive buffer, no read loop, no pings of its own
            sock = socket.socket()
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
            sock.connect(("127.0.0.1", service.port))
            ws = await connect(service.ws_url, sock=sock, max_queue=1, ping_interval=None)
            sid = (await recv_until(ws, lambda e: e.type == "session.created"))[-1].session
            ws.transport.pause_reading()
            state = await asyncio.to_thread(_outbox, service, sid)
            deadline = time.monotonic() + 240
            while state["dropped"] == 0:  # fill every buffer, at the pace the service answers
                assert time.monotonic() < deadline, f"nothing dropped after {state['created']} events"
                await _flood(ws, 100)
                state = await _answered(service, sid, state["created"] + 100 * per_question)
            full, metric_full = state, await asyncio.to_thread(_dropped, service)
            await _flood(ws, _QUESTIONS)
            produced = per_question * _QUESTIONS
            after = await _answered(service, sid, full["created"] + produced, timeout=240)
            metric = await asyncio.to_thread(_dropped, service) - metric_full
            answer = await _ask(other)  # the well-behaved session is unaffected
            ws.transport.abort()
            delta = {k: after[k] - full[k] for k in ("created", "dropped")} | {"queued": after["queued"]}
            return produced, delta, metric, answer

    produced, delta, metric, answer = asyncio.run(scenario())
    assert answer
    assert delta["created"] == produced and delta["queued"] == _OUTBOX
    assert delta["dropped"] == produced and metric == produced, (produced, delta, metric)
