"""Measuring the state head's reliability by elevation: tallies per band, the pooled r, the CLI."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import pytest
from typer.testing import CliRunner

from clients.cli import app
from clients.evaluation.state_reliability import (
    StateMeasureError,
    StateMeasureSettings,
    measure_state_reliability,
    session_folders,
)

BOX = [100.0, 100.0, 160.0, 150.0]


@dataclass(frozen=True)
class _Model:
    families: tuple[tuple[str, ...], ...] = (("lid_a", "lid_b"), ("peg_a", "peg_b"))
    states: tuple[str | None, ...] = ("seated", None)
    crop: int = 8
    margin: float = 0.0


class _BrightnessHead:
    """A stand-in classifier whose state belief is the crop's brightness (the frame says the reading)."""

    model = _Model()
    path = Path("head.pt")

    def read(self, crops: np.ndarray, parts: list[str]) -> tuple[np.ndarray, np.ndarray]:
        return np.zeros((len(parts), 4)), crops.reshape(len(parts), -1).mean(axis=1) / 255.0


def _session(root: Path, name: str, frames: list[tuple[float, str, float]]) -> Path:
    """One rendered session: per frame (elevation, the lid's state, the belief its crop gives)."""
    folder = root / name
    (folder / "frames").mkdir(parents=True)
    entries, rows = [], []
    for k, (elevation, state, belief) in enumerate(frames):
        img = np.full((240, 320, 3), round(belief * 255), np.uint8)
        cv2.imwrite(str(folder / "frames" / f"{k:06d}.png"), img)
        entries.append(
            {"index": k, "t_s": k * 0.2, "file": f"frames/{k:06d}.png", "elevation_deg": elevation}
        )
        parts = {"lid_a": state, "lid_b": "on_table", "peg_a": "inserted"}
        rows.append({"index": k, "t_s": k * 0.2, "parts": parts, "boxes": {p: BOX for p in parts}})
    (folder / "session.json").write_text(json.dumps({"frames": entries}))
    (folder / "truth.jsonl").write_text("\n".join(json.dumps(r) for r in rows) + "\n")
    return folder


def test_each_band_gets_the_balanced_accuracy_of_its_crops(tmp_path: Path) -> None:
    low = [(35.0, "seated", 0.9)] * 4 + [(35.0, "gap", 0.1)] * 3 + [(35.0, "gap", 0.8)]  # gap: 3 of 4 right
    high = [(62.0, "seated", 0.9)] * 4 + [(62.0, "gap", 0.9)] * 4  # a gap always read seated
    folder = _session(tmp_path, "s1", low + high)
    rel = measure_state_reliability([folder], _BrightnessHead(), StateMeasureSettings(min_samples=4))
    (fam,) = rel.families  # the family without a state head is not measured; loose lids are not counted
    assert fam.parts == ("lid_a", "lid_b") and fam.state == "seated"
    assert fam.balanced_accuracy[3] == pytest.approx(0.875) and fam.bands[3] == pytest.approx(0.75)
    assert fam.balanced_accuracy[6] == 0.5 and fam.bands[6] == 0.0
    assert fam.crops[3] == (4, 4) and fam.crops[6] == (4, 4) and fam.bands[0] is None
    assert fam.pooled == pytest.approx(2 * (0.5 * (1.0 + 3 / 8)) - 1)
    assert rel.of("lid_b", 61.0) == 0.0 and rel.of("lid_a", 10.0) == 1.0  # unmeasured band: unchanged


def test_too_few_crops_in_a_band_leave_it_unmeasured(tmp_path: Path) -> None:
    frames = (
        [(35.0, "seated", 0.9)] * 4
        + [(35.0, "gap", 0.1)] * 4
        + [(62.0, "seated", 0.9)] * 4
        + [(62.0, "gap", 0.9)]
    )
    rel = measure_state_reliability(
        [_session(tmp_path, "s1", frames)], _BrightnessHead(), StateMeasureSettings(min_samples=4)
    )
    (fam,) = rel.families
    assert fam.bands[3] == 1.0 and fam.bands[6] is None


def test_one_outcome_seen_is_not_a_measurement(tmp_path: Path) -> None:
    folder = _session(tmp_path, "s1", [(35.0, "seated", 0.9)] * 6)
    assert measure_state_reliability([folder], _BrightnessHead()).families == ()


def test_session_folders_are_found_under_a_run_and_a_missing_one_is_one_line(tmp_path: Path) -> None:
    _session(tmp_path / "run" / "sim", "s1", [(35.0, "seated", 0.9)])
    _session(tmp_path / "run" / "sim", "s2", [(35.0, "seated", 0.9)])
    assert [p.name for p in session_folders([tmp_path / "run"])] == ["s1", "s2"]
    assert session_folders([tmp_path / "run" / "sim" / "s1"])[0].name == "s1"
    with pytest.raises(StateMeasureError, match="no rendered sessions"):
        session_folders([tmp_path])
    with pytest.raises(StateMeasureError, match="no such folder"):
        session_folders([tmp_path / "nowhere"])


def test_cli_measures_the_shipped_classifier_and_a_bad_folder_is_one_line(tmp_path: Path) -> None:
    from clients.sim import AssemblyState, CameraSpec, Renderer, default_world_path, load_world

    renderer = Renderer(load_world(default_world_path()), 480, 360)
    folder = tmp_path / "sessions" / "random_1"
    (folder / "frames").mkdir(parents=True)
    entries, rows = [], []
    for k, (state, elevation) in enumerate(
        [("seated", 35.0), ("gap", 35.0), ("seated", 62.0), ("gap", 62.0)]
    ):
        parts = {"housing_t5": "placed", "cover_t5": state}
        res = renderer.render(
            AssemblyState(parts=parts),
            CameraSpec.orbit(yaw_deg=20.0, elevation_deg=elevation, distance_m=0.4),
        )
        cv2.imwrite(str(folder / "frames" / f"{k:06d}.jpg"), cv2.cvtColor(res.rgb, cv2.COLOR_RGB2BGR))
        entries.append(
            {"index": k, "t_s": k * 0.2, "file": f"frames/{k:06d}.jpg", "elevation_deg": elevation}
        )
        rows.append(
            {"index": k, "t_s": k * 0.2, "parts": parts, "boxes": {p: list(b) for p, b in res.boxes.items()}}
        )
    (folder / "session.json").write_text(json.dumps({"frames": entries}))
    (folder / "truth.jsonl").write_text("\n".join(json.dumps(r) for r in rows) + "\n")
    out = tmp_path / "state.json"
    res = CliRunner().invoke(
        app,
        ["detector", "state-reliability", str(tmp_path / "sessions"), "-o", str(out), "--min-samples", "1"],
    )
    assert res.exit_code == 0, res.output
    doc = json.loads(out.read_text())
    assert doc["format"] == "inspect.state_reliability" and doc["classifier"] == "slot_identity.pt"
    (fam,) = doc["families"]
    assert (
        set(fam["parts"]) == {"cover_t5", "cover_t6"}
        and fam["crops"][3] == [1, 1]
        and fam["crops"][6] == [1, 1]
    )
    assert "random_1" in doc["source"] and "| cover_t5 / cover_t6 (seated) |" in res.output
    bad = CliRunner().invoke(app, ["detector", "state-reliability", str(tmp_path / "none"), "-o", str(out)])
    assert bad.exit_code != 0 and "no such folder" in bad.output and len(bad.output.strip().splitlines()) == 1
