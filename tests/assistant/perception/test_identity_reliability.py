"""Identity reliability: shrinking look-alike shares, loading the file, and what the pipeline uses."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from assistant.perception import DEFAULT_WEIGHTS, PerceptionConfig, claim_role_evidence
from assistant.perception.evidence import _reliability
from assistant.perception.identity_reliability import (
    FamilyReliability,
    IdentityReliability,
    IdentityReliabilityError,
    load_identity_reliability,
    shipped_identity_reliability,
)
from kb import load_kb, shipped_task
from protocols import Detection

KB = load_kb(shipped_task("gearbox"))
HOUSING = Detection(label="housing_t5", class_id=0, box=(100, 100, 220, 170), confidence=0.9)


def _small_gear(p_t2: float) -> Detection:
    probs = dict.fromkeys((p.id for p in KB.parts), 0.0)
    probs["small_gear_t2"], probs["small_gear_t8"] = p_t2, 1.0 - p_t2
    return Detection(
        label="small_gear_t2", class_id=2, box=(120, 110, 150, 135), confidence=0.8, class_probs=probs
    )


def _reliability_of(r: float) -> IdentityReliability:
    return IdentityReliability(
        families=(FamilyReliability(parts=("small_gear_t2", "small_gear_t8"), reliability=r),)
    )


def test_shrink_moves_shares_toward_uniform_by_the_reliability() -> None:
    rel = _reliability_of(0.25)
    assert rel.shrink("small_gear_t8", 0.9, 0.1, 2) == pytest.approx((0.6, 0.4))
    assert rel.shrink("large_gear_t3", 0.9, 0.1, 2) == (0.9, 0.1)  # not measured: unchanged
    assert _reliability_of(1.0).shrink("small_gear_t2", 0.9, 0.1, 2) == (0.9, 0.1)


def test_a_family_the_detector_cannot_tell_apart_gives_no_identity_support() -> None:
    dets = [HOUSING, _small_gear(0.9)]  # a confident "type 2" reading of whatever sits in the slot
    raw = claim_role_evidence(KB, "small_gear_inserted", dets, slot_near_target=True)
    chance = claim_role_evidence(
        KB, "small_gear_inserted", dets, slot_near_target=True, reliability=_reliability_of(0.0)
    )
    assert raw.roles["identity_disambiguation"].support == pytest.approx(0.9)
    assert chance.roles["identity_disambiguation"].support == pytest.approx(0.5)
    assert (
        chance.roles["identity_disambiguation"].score == raw.roles["identity_disambiguation"].score
    )  # still seen
    assert chance.roles["insertion"] == raw.roles["insertion"]  # relations are not identity


def test_reliability_files_fail_with_one_line_naming_the_file(tmp_path: Path) -> None:
    with pytest.raises(IdentityReliabilityError, match="no such identity reliability file"):
        load_identity_reliability(tmp_path / "missing.json")
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(IdentityReliabilityError, match="not JSON") as exc:
        load_identity_reliability(bad)
    assert "\n" not in str(exc.value) and str(bad) in str(exc.value)
    wrong = tmp_path / "wrong.json"
    wrong.write_text(json.dumps({"families": [{"parts": ["a", "b"], "reliability": 1.5}]}))
    with pytest.raises(IdentityReliabilityError, match="reliability"):
        load_identity_reliability(wrong)


def test_the_pipeline_applies_the_shipped_file_only_to_the_shipped_student(tmp_path: Path) -> None:
    class _Weights:
        def __init__(self, path: Path) -> None:
            self.weights = path

    from assistant.perception.slot_identity import SlotIdentityClassifier, SlotIdentityConfig
    from assistant.twinswap.slot_identity_training import (
        CropSet,
        SlotIdentityTrainConfig,
        train_slot_identity,
    )

    crops = SlotIdentityClassifier()
    shipped = shipped_identity_reliability()  # the student with the shipped crop classifier
    alone = shipped_identity_reliability(slot_identity=False)  # the student alone
    assert shipped is not None and shipped.families and alone is not None and alone.families
    assert shipped != alone and "slot_identity" in shipped.detector
    # the crops tell the small gears apart where the detector alone is at chance
    assert shipped.of("small_gear_t2") > 0.8 > 0.2 > alone.of("small_gear_t2")
    assert _reliability(PerceptionConfig(), _Weights(DEFAULT_WEIGHTS), crops) == shipped
    assert _reliability(PerceptionConfig(), _Weights(DEFAULT_WEIGHTS), None) == alone
    assert _reliability(PerceptionConfig(), _Weights(tmp_path / "other.pt"), crops) is None  # not described
    assert (
        _reliability(PerceptionConfig(identity_reliability=False), _Weights(DEFAULT_WEIGHTS), crops) is None
    )
    # another crop classifier beside the shipped student is not described by either file
    parts = crops.model.parts
    tiny = CropSet(np.zeros((4, 32, 32, 3), np.uint8), np.array([0, 1, 0, 1]), np.ones(4, bool), parts)
    other = tmp_path / "other_crops.pt"
    train_slot_identity(KB, tiny, other, SlotIdentityTrainConfig(crop=32, epochs=1, batch=2, threads=1))
    mine = SlotIdentityClassifier(SlotIdentityConfig(weights=other))
    assert _reliability(PerceptionConfig(), _Weights(DEFAULT_WEIGHTS), mine) is None
    own = tmp_path / "own.json"
    own.write_text(_reliability_of(0.3).model_dump_json())
    got = _reliability(PerceptionConfig(identity_reliability=own), _Weights(tmp_path / "other.pt"), crops)
    assert got is not None and got.of("small_gear_t8") == 0.3
