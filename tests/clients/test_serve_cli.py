"""``inspect-assist serve`` as a user runs it: from any directory, ready message, one-line failures."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import httpx
import pytest

from protocols.transport import Endpoint, ZenohConfig
from tests.helpers.net import free_port

REPO = Path(__file__).resolve().parents[2]
LEAN = ["--no-speech", "--no-vision"]


def _env() -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("INSPECT_")}
    env["PYTHONPATH"] = str(REPO)
    return env


def _serve(args: list[str], cwd: Path) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [sys.executable, "-m", "clients.cli", "serve", *args],
        cwd=cwd,
        env=_env(),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


@contextmanager
def _running(args: list[str], cwd: Path) -> Iterator[tuple[subprocess.Popen[str], list[str]]]:
    proc = _serve(args, cwd)
    try:
        assert proc.stdout is not None
        lines: list[str] = []
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            line = proc.stdout.readline()
            if not line:
                break
            lines.append(line.rstrip("\n"))
            if line.strip() == "ready":
                break
        assert lines and lines[-1] == "ready", (lines, proc.stderr.read() if proc.poll() is not None else "")
        yield proc, lines
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


def _field(lines: list[str], name: str) -> str:
    return next(line.split(name, 1)[1].strip() for line in lines if line.strip().startswith(name))


@pytest.mark.parametrize("task", [None, "bearing_block"])
def test_serve_from_another_directory_prints_where_it_listens(tmp_path: Path, task: str | None) -> None:
    zenoh = f"tcp/127.0.0.1:{free_port()}"
    args = ["--port", "0", "--zenoh-listen", zenoh, "--trace-dir", "traces", *LEAN]
    if task is not None:
        args += ["--task", task]
    with _running(args, cwd=tmp_path) as (proc, lines):
        expected = task or "gearbox"
        assert lines[0].startswith(f"inspect-assist serving task {expected} (")
        assert Path(lines[0].split("(", 1)[1].rstrip(")")).is_file()
        http = _field(lines, "http").split()[0]
        assert _field(lines, "websocket") == http.replace("http://", "ws://") + "/v1/stream"
        assert _field(lines, "traces") == str((tmp_path / "traces").resolve())
        assert f"listen {zenoh}" in _field(lines, "zenoh")
        health = httpx.get(f"{http}/healthz", timeout=5).json()
        assert health["task"] == expected and health["zenoh"] is True
    assert proc.returncode == 0


def test_serve_reports_a_zenoh_port_in_use_in_one_line(tmp_path: Path) -> None:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    with Endpoint.open(ZenohConfig(listen=[endpoint])):
        proc = _serve(["--port", "0", "--zenoh-listen", endpoint, *LEAN], cwd=tmp_path)
        out, err = proc.communicate(timeout=120)
    assert proc.returncode == 1, (out, err)
    assert err.count("\n") == 1 and err.startswith("error: cannot open the Zenoh session")
    assert "Address already in use" in err and ".rs:" not in err and "Traceback" not in err


def test_serve_reports_an_http_port_in_use_in_one_line(tmp_path: Path) -> None:
    import socket

    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen(1)
        port = taken.getsockname()[1]
        proc = _serve(["--port", str(port), "--no-zenoh", *LEAN], cwd=tmp_path)
        _, err = proc.communicate(timeout=120)
    assert proc.returncode == 1
    assert err.count("\n") == 1 and f"cannot listen on 127.0.0.1:{port}" in err


def test_serve_reports_bad_tasks_without_a_traceback(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("task: x\nparts: 3\n")
    proc = _serve(["--task", str(bad), "--no-zenoh", *LEAN], cwd=tmp_path)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 1 and "Traceback" not in err
    assert err.count("\n") == 1 and err.startswith("error: task file is invalid") and "bad.yaml" in err
    proc = _serve(["--task", "nosuch", "--no-zenoh", *LEAN], cwd=tmp_path)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 2
    assert err.count("\n") == 1 and "--task (command line): task: Value error, unknown task 'nosuch'" in err


def test_serve_declines_websocket_compression_for_jpeg_and_pcm(tmp_path: Path) -> None:
    """Deflate on JPEG frames and PCM audio costs both ends CPU and saves nothing: it is refused."""
    import asyncio

    from websockets.asyncio.client import connect

    zenoh = f"tcp/127.0.0.1:{free_port()}"
    args = ["--port", "0", "--zenoh-listen", zenoh, "--trace-dir", "traces", *LEAN]

    async def negotiated(url: str) -> tuple[str | None, list[object]]:
        async with connect(url, compression="deflate") as ws:  # a browser-like client offers it
            header = ws.response.headers.get("Sec-WebSocket-Extensions")
            return header, list(ws.protocol.extensions)

    with _running(args, cwd=tmp_path) as (_proc, lines):
        url = _field(lines, "websocket")
        header, extensions = asyncio.run(negotiated(url))
    assert header is None and extensions == []


def test_listening_socket_carries_the_configured_send_buffer() -> None:
    import socket

    from clients.commands.serve import _listen

    default = _listen("127.0.0.1", 0)
    capped = _listen("127.0.0.1", 0, send_buffer=32768)
    try:
        got = capped.getsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF)
        assert 32768 <= got <= 2 * 32768  # Linux doubles it for its bookkeeping
        client = socket.create_connection(capped.getsockname())
        accepted, _ = capped.accept()  # what uvicorn serves a connection on inherits it
        assert accepted.getsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF) == got
        accepted.close()
        client.close()
        assert default.getsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF) != got
    finally:
        default.close()
        capped.close()


def test_limits_reject_a_send_buffer_below_a_page() -> None:
    from pydantic import ValidationError

    from assistant.config import LimitsConfig

    with pytest.raises(ValidationError):
        LimitsConfig(socket_send_buffer_bytes=100)
    assert LimitsConfig().socket_send_buffer_bytes is None and LimitsConfig().ping_interval_s == 20.0
