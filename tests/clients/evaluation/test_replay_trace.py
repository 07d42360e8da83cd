"""``inspect-assist replay trace`` on a short rendered session with real speech and perception.

The "recorded" trace holds what the glasses sent (frames, poses, audio), written with the service's
trace writer; the replay must add the assistant's channels, print the timeline diff, and re-scoring
its own output from the recorded evidence and transcripts must give the same timelines.
"""

from __future__ import annotations

import json
import wave
from pathlib import Path

import pytest
from typer.testing import CliRunner

from clients.cli import app
from clients.evaluation.live_trace import read_timelines
from clients.sim import SessionConfig, render_session
from kb import load_kb, shipped_task
from protocols import CameraPose, Pose, Topic
from protocols.traces import TraceConfig, TraceWriter, read_trace

KB = load_kb(shipped_task("gearbox"))
BASE = 1_700_000_000_000_000_000


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("replay")
    summary = render_session("random_7", root / "sim", seed=7, random=True, duration_s=8.0,
                             config=SessionConfig(seed=7, width=320, height=240, fps=5.0))  # fmt: skip
    meta = json.loads((summary.out / "session.json").read_text())
    with TraceWriter(TraceConfig(directory=root / "traces"), "rec1") as w:
        for f in meta["frames"]:
            t_ns = BASE + round(f["t_s"] * 1e9)
            w.write(Topic.GLASSES_POSE, CameraPose(t_ns=t_ns, pose=Pose.model_validate(f["pose"])),
                    log_time_ns=t_ns)  # fmt: skip
            w.write_image(t_ns, (summary.out / f["file"]).read_bytes(), log_time_ns=t_ns)
        with wave.open(str(summary.out / "audio.wav"), "rb") as wav:
            pcm = wav.readframes(wav.getnframes())
        step = 320 * 2  # 20 ms chunks
        for i in range(0, len(pcm), step):
            t_ns = BASE + round(i / 2 / 16000 * 1e9)
            w.write_audio(t_ns, pcm[i : i + step], 16000, log_time_ns=t_ns)
        return w.path


def test_replay_trace_reruns_speech_perception_and_reasoning(recorded: Path, tmp_path: Path) -> None:
    out = tmp_path / "new.mcap"
    result = CliRunner().invoke(app, ["replay", "trace", str(recorded), "-o", str(out)])
    assert result.exit_code == 0, result.output
    assert "replayed 40 frames" in result.output
    assert "step:" in result.output and "housing_placed:" in result.output
    topics = {r.topic for r in read_trace(out)}
    for topic in (Topic.GLASSES_IMAGE, Topic.PERCEPTION_EVIDENCE, Topic.REASONING_PROPOSAL,
                  Topic.REASONING_CLAIMS, Topic.SPEECH_TRANSCRIPT, Topic.DIALOGUE_RESPONSE):  # fmt: skip
        assert topic in topics, topic
    tl = read_timelines(out, KB)
    assert tl.proposals and tl.shown
    assert any(u.heard for u in tl.utterances)  # the spoken query was recognised and answered

    again = tmp_path / "again.mcap"
    result = CliRunner().invoke(app, ["replay", "trace", str(out), "-o", str(again),
                                      "--evidence", "recorded", "--speech", "recorded"])  # fmt: skip
    assert result.exit_code == 0, result.output
    assert "differ" not in result.output  # same evidence, same settings: same timelines


def test_replay_trace_config_changes_the_operating_point(recorded: Path, tmp_path: Path) -> None:
    first = tmp_path / "first.mcap"
    assert CliRunner().invoke(app, ["replay", "trace", str(recorded), "-o", str(first), "--speech",
                                    "recorded"]).exit_code == 0  # fmt: skip
    config = tmp_path / "strict.yaml"
    config.write_text("reasoning:\n  verifier:\n    tau_support: 1.0\n    tau_contradiction: 1.0\n")
    strict = tmp_path / "strict.mcap"
    result = CliRunner().invoke(app, ["replay", "trace", str(first), "-o", str(strict), "--config",
                                      str(config), "--evidence", "recorded", "--speech", "recorded"])  # fmt: skip
    assert result.exit_code == 0, result.output
    assert all(e.state == "insufficient" for e in read_timelines(strict, KB).shown)  # nothing decidable


def test_replay_trace_usage_errors_are_one_line(tmp_path: Path) -> None:
    bad = tmp_path / "x.mcap"
    bad.write_bytes(b"not an mcap file")
    result = CliRunner().invoke(app, ["replay", "trace", str(bad), "-o", str(tmp_path / "y.mcap")])
    assert result.exit_code == 1 and "not an MCAP file" in result.output  # a file the work cannot use
    cfg = tmp_path / "c.yaml"
    cfg.write_text("reasoning: {verifier: {tau_support: 7}}\n")
    result = CliRunner().invoke(app, ["replay", "trace", str(bad), "-o", str(tmp_path / "y.mcap"),
                                      "--config", str(cfg)])  # fmt: skip
    assert result.exit_code == 2 and "tau_support" in result.output


def test_a_replay_without_a_config_runs_the_services_point() -> None:
    from assistant.reasoning import ReasoningConfig
    from assistant.vision import SLOT_IDENTITY_KEEP
    from clients.evaluation.trace_replay import ReplayOptions

    default = ReplayOptions()  # the service's default: crops on, with their own operating point
    assert default.slot_identity is None and default.identity_keep == SLOT_IDENTITY_KEEP
    assert default.reasoning == ReasoningConfig.live_with_slot_identity()
    off = ReplayOptions(slot_identity=False)
    assert off.identity_keep is None and off.reasoning == ReasoningConfig.live()
    given = ReplayOptions.model_validate(
        {"reasoning": ReasoningConfig.live().model_dump(), "identity_keep": 0.5}
    )
    assert given.reasoning == ReasoningConfig.live() and given.identity_keep == 0.5  # a file's choice stands
