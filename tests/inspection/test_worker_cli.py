"""``inspect-assist worker`` as a process: it joins a site, answers a deficit and stops on SIGTERM."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

from clients.service_process import free_port
from protocols import CameraGeometry, ClaimDeficit, KeySpace, ViewDecision, ZenohConfig
from protocols.transport import Endpoint

ROOT = Path(__file__).resolve().parents[2]


def test_worker_process_defers_with_the_kb_prior(tmp_path: Path) -> None:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    keys = KeySpace("cellp")
    site = Endpoint.open(
        ZenohConfig(mode="router", listen=[endpoint], late_joiner_samples=8), role="assistant"
    )
    decisions: list[ViewDecision] = []
    got = threading.Event()

    def on_decision(key: str, d: ViewDecision) -> None:
        decisions.append(d)
        got.set()

    site.subscribe(keys.decision_subscription(), ViewDecision, on_decision)
    env = dict(os.environ, PYTHONPATH=str(ROOT), COLUMNS="40")  # a narrow terminal must not wrap lines
    proc = subprocess.Popen(
        [sys.executable, "-m", "clients.cli", "worker", "--site", "cellp", "--robot", "none", "--robot-id", "fixed1",
         "--zenoh-connect", endpoint, "--policy", "kb-prior"],
        cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        deadline = time.monotonic() + 60
        while not site.alive(keys.alive("robot", "fixed1"), timeout_s=1.0):
            assert proc.poll() is None, proc.communicate()[1]
            assert time.monotonic() < deadline, "the worker never became alive"
        deficit = ClaimDeficit(
            task="gearbox", session="op", claim="small_gear_inserted", created_ns=time.time_ns(),
            role_scores={"insertion": 0.1}, prerequisites_verified=True,
            camera=CameraGeometry(source="known", azimuth_deg=0.0, elevation_deg=30.0),
        )  # fmt: skip
        site.put(keys.deficit("op", deficit.claim), deficit, cached=True)
        assert got.wait(30)
    finally:
        proc.send_signal(signal.SIGTERM)
        try:
            _, err = proc.communicate(timeout=30)
        finally:
            site.close()
    assert proc.returncode == 0, err
    from clients.demo._processes import WORKER_READY

    ready = [line for line in err.splitlines() if line.startswith("worker fixed1 on site cellp")]
    assert len(ready) == 1 and ready[0].endswith(WORKER_READY), err  # one line: what the demo waits for
    d = decisions[0]
    # the KB-only prior has a uniform pi: no predicted decidability gain, so the worker defers
    assert d.deficit_id == deficit.deficit_id and d.robot == "fixed1" and d.action == "defer"
    assert set(d.scores) == {"V0", "V2", "V3", "V4", "V5"}  # V1 is where the camera is
