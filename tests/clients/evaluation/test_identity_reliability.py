"""Measuring identity reliability from scored sessions: matching, balanced accuracy, the CLI."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from clients.cli import app
from clients.evaluation.identity_reliability import (
    IdentityReliabilityMeasureError,
    measure_identity_reliability,
)
from kb import load_kb, shipped_task
from protocols import Detection, Evidence, Topic
from protocols.traces import TraceConfig, TraceWriter

KB = load_kb(shipped_task("gearbox"))
BASE = 1_000_000_000_000
SLOT = [100.0, 100.0, 140.0, 140.0]
TABLE = [300.0, 200.0, 340.0, 240.0]


def _det(label: str, box: list[float], p_t2: float) -> Detection:
    probs = dict.fromkeys((p.id for p in KB.parts), 0.0)
    probs["small_gear_t2"], probs["small_gear_t8"] = p_t2, 1.0 - p_t2
    return Detection(label=label, class_id=2, box=tuple(box), confidence=0.8, class_probs=probs)


def _run(tmp_path: Path, frames: list[tuple[str, str, float]]) -> Path:
    """One scored session: per frame (part in the slot, detected label, p(type 2)); a loose twin on the table
    is always read wrong (it must not count: not in a slot)."""
    run = tmp_path / "run"
    sim = run / "sim" / "s1"
    sim.mkdir(parents=True)
    truth = []
    with TraceWriter(TraceConfig(directory=run / "traces"), "s1") as w:
        for k, (in_slot, label, p_t2) in enumerate(frames):
            t_ns = BASE + k * 100_000_000
            loose = "small_gear_t8" if in_slot == "small_gear_t2" else "small_gear_t2"
            dets = [_det(label, SLOT, p_t2), _det(in_slot, TABLE, 1.0 if loose == "small_gear_t8" else 0.0)]
            w.write(
                Topic.PERCEPTION_EVIDENCE,
                Evidence(t_ns=t_ns, frame_index=k, detections=dets),
                log_time_ns=t_ns,
            )
            truth.append({"t_s": k * 0.1, "claims": {}, "parts": {in_slot: "inserted", loose: "on_table"},
                          "boxes": {in_slot: SLOT, loose: TABLE}})  # fmt: skip
        trace = w.path
    (sim / "truth.jsonl").write_text("\n".join(json.dumps(t) for t in truth) + "\n")
    (run / "live.json").write_text(json.dumps({"sessions": {"s1": {"trace": str(trace)}}}))
    return run


def test_balanced_accuracy_over_the_parts_seen_in_the_slot(tmp_path: Path) -> None:
    # type 2 in the slot on 8 frames, read right on 6; type 8 on 4 frames, read right on 1
    frames = [("small_gear_t2", "small_gear_t2", 0.9)] * 6 + [("small_gear_t2", "small_gear_t8", 0.3)] * 2
    frames += [("small_gear_t8", "small_gear_t8", 0.2)] + [("small_gear_t8", "small_gear_t2", 0.8)] * 3
    rel = measure_identity_reliability([_run(tmp_path, frames)], KB)
    (fam,) = rel.families
    assert fam.parts == ("small_gear_t2", "small_gear_t8")
    assert fam.accuracy == {"small_gear_t2": 0.75, "small_gear_t8": 0.25}
    assert fam.balanced_accuracy == 0.5 and fam.reliability == 0.0  # chance, whichever sits there more often
    assert fam.detections == 12  # the loose twins on the table are not counted


def test_one_part_seen_is_not_a_measurement(tmp_path: Path) -> None:
    rel = measure_identity_reliability([_run(tmp_path, [("small_gear_t2", "small_gear_t2", 0.9)] * 5)], KB)
    assert rel.families == () and rel.of("small_gear_t2") == 1.0


def test_cli_writes_the_file_and_a_bad_folder_is_one_line(tmp_path: Path) -> None:
    frames = [("small_gear_t2", "small_gear_t2", 0.9)] * 3 + [("small_gear_t8", "small_gear_t8", 0.1)] * 3
    run = _run(tmp_path, frames)
    out = tmp_path / "rel.json"
    res = CliRunner().invoke(app, ["detector", "reliability", str(run), "-o", str(out), "--source", "unit"])
    assert res.exit_code == 0, res.output
    doc = json.loads(out.read_text())
    assert doc["source"] == "unit" and doc["families"][0]["reliability"] == 1.0
    bad = CliRunner().invoke(app, ["detector", "reliability", str(tmp_path / "nothing"), "-o", str(out)])
    assert bad.exit_code == 1 and "no such file" in bad.output and len(bad.output.strip().splitlines()) == 1
    with pytest.raises(IdentityReliabilityMeasureError):
        measure_identity_reliability([tmp_path / "nothing"], KB)
