import json
import math
from pathlib import Path

from typer.testing import CliRunner

from clients.cli import app
from inspection.supervision.accuracy import gate_accuracy
from kb import load_kb, shipped_task
from tests.inspection.trace_factory import FPS, orbit_episode, write_trace


def test_confusion_precision_and_recall() -> None:
    acc = gate_accuracy([
        ("camera_motion", "camera_motion"), ("camera_motion", "mixed_motion"), ("camera_motion", "state_change"),
        ("object_reorientation", "object_relative"), ("none", "mixed_motion"),
    ])  # fmt: skip
    assert acc.transitions == 5 and acc.transferable == 3
    assert acc.precision == 2 / 3 and acc.strict_precision == 1.0 and acc.recall == 2 / 3
    assert acc.row_names() == ["camera_motion", "object_reorientation", "none"]
    assert math.isnan(gate_accuracy([]).precision)


def _orbit_corpus(folder: Path, session: str = "seek_1") -> None:
    """A one-trace corpus: an orbit that reveals two roles, and the simulator truth beside it."""
    roles = load_kb(shipped_task("gearbox")).claim("small_gear_inserted").roles()
    frames = orbit_episode(roles, ["identity_disambiguation", "insertion"])
    write_trace(folder / "traces", session, frames)
    rows = []
    for i, f in enumerate(frames):
        motion = (
            "orbit"
            if 0 < f.azimuth_deg < 45.0 or (f.azimuth_deg == 45.0 and frames[i - 1].azimuth_deg < 45.0)
            else "static"
        )
        rows.append(
            {
                "t_s": i / FPS,
                "motion": motion,
                "parts": {},
                "carrying": [],
                "workpiece": {},
                "hand_passes": [],
            }
        )
    (folder / "sessions" / session).mkdir(parents=True)
    (folder / "sessions" / session / "truth.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))


def test_evaluate_supervision_command(tmp_path: Path) -> None:
    _orbit_corpus(tmp_path)
    out = tmp_path / "gate.json"
    r = CliRunner().invoke(app, ["evaluate", "supervision", "--corpus", str(tmp_path), "--out", str(out)])
    assert r.exit_code == 0, r.output
    result = json.loads(out.read_text())
    assert result["matrix"] == {"camera_motion": {"camera_motion": 1}}
    assert result["precision_camera_transferable"] == 1.0
    r = CliRunner().invoke(app, ["evaluate", "supervision", "--corpus", str(tmp_path / "nothing")])
    assert r.exit_code == 1 and "no traces" in r.output


def test_evaluate_supervision_pools_corpora_and_keeps_each_count(tmp_path: Path) -> None:
    _orbit_corpus(tmp_path / "a")
    _orbit_corpus(tmp_path / "b", "seek_2")
    out = tmp_path / "gate.json"
    args = ["evaluate", "supervision", "--corpus", str(tmp_path / "a"), "--corpus", str(tmp_path / "b")]
    r = CliRunner().invoke(app, [*args, "--out", str(out)])
    assert r.exit_code == 0, r.output
    result = json.loads(out.read_text())
    assert result["matrix"] == {"camera_motion": {"camera_motion": 2}}
    assert result["transitions"] == 2 and result["transferable"] == 2
    assert result["corpus"] == [str(tmp_path / "a"), str(tmp_path / "b")]
    assert {k: v["transitions"] for k, v in result["per_corpus"].items()} == {
        str(tmp_path / "a"): 1,
        str(tmp_path / "b"): 1,
    }
    assert "2 corpora" in r.output
