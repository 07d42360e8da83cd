"""State reliability: bands of camera elevation, shrinking a crop's state belief, the file, the pipeline."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from assistant.perception import PerceptionConfig, PerceptionPipeline
from assistant.perception.state_reliability import (
    FamilyStateReliability,
    StateReliability,
    StateReliabilityError,
    load_state_reliability,
    shipped_state_reliability,
    shrink_states,
)
from kb import load_kb, shipped_task
from protocols import CameraGeometry, Detection
from tests.assistant.perception.rendered import render

KB = load_kb(shipped_task("gearbox"))
COVERS = ("cover_t5", "cover_t6")
STREAM = (480, 360)


def _rel(bands: list[float | None], pooled: float = 0.5) -> StateReliability:
    return StateReliability(
        families=(FamilyStateReliability(parts=COVERS, state="seated", pooled=pooled, bands=tuple(bands)),)
    )


def test_a_band_shrinks_the_belief_toward_one_half_by_its_reliability() -> None:
    rel = _rel([None, None, None, 1.0, 0.6, 0.0, 0.0, None, None])
    assert rel.n_bands == 9 and rel.band(35.0) == 3 and rel.band(90.0) == 8 and rel.band(-5.0) == 0
    assert rel.shrink("cover_t5", 0.95, 35.0) == 0.95  # r = 1: unchanged
    assert rel.shrink("cover_t6", 0.95, 45.0) == pytest.approx(0.5 + 0.6 * 0.45)
    assert rel.shrink("cover_t5", 0.95, 61.0) == 0.5  # the view cannot show it: can't tell
    assert rel.shrink("cover_t5", 0.05, 61.0) == 0.5  # nor the other way
    assert rel.shrink("cover_t5", 0.9, 75.0) == 0.9  # too few crops there: not measured, unchanged
    assert rel.shrink("cover_t5", 0.9, None) == 0.9  # no camera elevation: unchanged
    assert rel.shrink("small_gear_t2", 0.9, 61.0) == 0.9  # not measured: unchanged


def test_shrink_states_touches_only_crops_that_read_a_state() -> None:
    rel = _rel([0.0] * 9)
    read = Detection(label="cover_t5", class_id=4, box=(0, 0, 10, 10), confidence=0.9, slot_state=0.9)
    unread = Detection(label="housing_t5", class_id=0, box=(0, 0, 10, 10), confidence=0.9)
    out = shrink_states([read, unread], rel, 30.0)
    assert out[0].slot_state == 0.5 and out[1] == unread


def test_files_fail_with_one_line_naming_the_file(tmp_path: Path) -> None:
    with pytest.raises(StateReliabilityError, match="cannot read file"):
        load_state_reliability(tmp_path / "missing.json")
    bad = tmp_path / "bad.json"
    bad.write_text("[1, 2")
    with pytest.raises(StateReliabilityError, match="malformed JSON") as exc:
        load_state_reliability(bad)
    assert "\n" not in str(exc.value) and str(bad) in str(exc.value)
    short = tmp_path / "short.json"
    short.write_text(
        json.dumps({"families": [{"parts": ["a"], "state": "s", "pooled": 1.0, "bands": [1.0]}]})
    )
    with pytest.raises(StateReliabilityError, match="9 expected"):
        load_state_reliability(short)


def test_the_shipped_file_describes_the_shipped_classifier_and_names_its_sessions() -> None:
    rel = shipped_state_reliability()
    assert rel is not None and rel.classifier == "slot_identity.pt" and "seeds" in rel.source
    families = {frozenset([p.id, *p.confusable_with]) for p in KB.parts if p.confusable_with}
    assert rel.families and all(frozenset(f.parts) in families for f in rel.families)


def test_the_pipeline_shrinks_the_state_by_the_frame_elevation(tmp_path: Path) -> None:
    path = tmp_path / "rel.json"
    path.write_text(_rel([1.0, 1.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0], pooled=1.0).model_dump_json())
    pipe = PerceptionPipeline(KB, PerceptionConfig(slot_identity=None, state_reliability=path))
    plain = PerceptionPipeline(KB, PerceptionConfig(slot_identity=None, state_reliability=False))
    res = render({"housing_t5": "placed", "cover_t5": "seated"}, 30.0, 50.0, size=STREAM)
    for elevation, shrunk in ((45.0, False), (55.0, True)):
        geo = CameraGeometry(elevation_deg=elevation)
        pipe.reset()
        plain.reset()
        ev = pipe.process(res.rgb, t_ns=0, geometry=geo, claims=["cover_seated"])
        raw = plain.process(res.rgb, t_ns=0, geometry=geo, claims=["cover_seated"])
        got = [d.slot_state for d in ev.detections if d.label in COVERS]
        want = [d.slot_state for d in raw.detections if d.label in COVERS]
        assert got and len(got) == len(want) and all(w is not None for w in want)
        assert got == ([0.5] * len(want) if shrunk else want)
        if shrunk:  # a belief of one half withholds the seating roles' support; it never contradicts
            for role in ("gap_visibility", "boundary_alignment", "contact"):
                assert ev.role("cover_seated", role).support <= raw.role("cover_seated", role).support
