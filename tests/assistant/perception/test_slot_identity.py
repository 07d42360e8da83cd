"""The slot-identity crop classifier: crops, the shipped file on rendered look-alikes, and refine()."""

from __future__ import annotations

import numpy as np
import pytest

from assistant.perception.slot_identity import (
    SHIPPED_SLOT_IDENTITY,
    SlotIdentityClassifier,
    SlotIdentityConfig,
    SlotIdentityError,
    crop_square,
)
from kb import load_kb, shipped_task
from protocols import Detection
from tests.assistant.perception.rendered import render

KB = load_kb(shipped_task("gearbox"))
NAMES = {i: p.id for i, p in enumerate(KB.parts)}
IDS = {v: k for k, v in NAMES.items()}
STREAM = (480, 360)  # the simulated glasses' frame size


@pytest.fixture(scope="module")
def clf() -> SlotIdentityClassifier:
    return SlotIdentityClassifier()


def _det(label: str, box, probs: dict[str, float], conf: float = 0.8) -> Detection:
    return Detection(label=label, class_id=IDS[label], box=tuple(float(v) for v in box), confidence=conf,
                     class_probs=probs, identity_margin=0.0)  # fmt: skip


def test_a_crop_is_square_centred_and_zero_padded_at_the_border() -> None:
    img = np.full((100, 200, 3), 200, np.uint8)
    inside = crop_square(img, (90, 40, 110, 60), 32, 0.0)
    assert inside.shape == (32, 32, 3) and (inside == 200).all()
    corner = crop_square(img, (-10, -10, 10, 10), 20, 0.0)  # centred on the corner: 3/4 outside
    assert (corner[10:, 10:] == 200).all() and (corner[:10, :] == 0).all() and (corner[:, :10] == 0).all()
    wide = crop_square(img, (50, 45, 150, 55), 40, 0.0)  # the longer side sets the square
    assert (wide[:, :] == 200).all()


def test_the_shipped_file_names_its_families_not_the_code(clf: SlotIdentityClassifier) -> None:
    kb_families = {frozenset([p.id, *p.confusable_with]) for p in KB.parts if p.confusable_with}
    assert {frozenset(f) for f in clf.model.families} == kb_families
    assert clf.shipped and clf.model.crop >= 32


@pytest.mark.parametrize(("part", "twin", "state", "base"), [
    ("small_gear_t2", "small_gear_t8", "inserted", "housing_t5"),
    ("cover_t5", "cover_t6", "seated", "housing_t5"),
])  # fmt: skip
def test_look_alikes_the_detector_confuses_are_told_apart_in_their_slot(
    clf: SlotIdentityClassifier, part: str, twin: str, state: str, base: str
) -> None:
    right = 0
    views = [(0.0, 45.0), (60.0, 55.0), (-120.0, 50.0)]
    for member, other in ((part, twin), (twin, part)):
        for yaw, el in views:
            res = render({base: "placed", member: state}, yaw, el, size=STREAM)
            # the detector's reading: confident, and always the other member
            det = _det(other, res.boxes[member], {other: 0.85, member: 0.1, base: 0.05})
            (out,) = clf.refine(res.rgb, [det], NAMES)
            right += out.label == member
            assert sum(out.class_probs.values()) == pytest.approx(1.0)
            assert out.class_probs[base] == pytest.approx(0.05)  # other families keep their share
            assert out.box == det.box and out.confidence == det.confidence
    assert right >= 5  # of 6 renders (two members x three views)


def test_refine_leaves_other_families_small_boxes_and_bridged_boxes_alone(
    clf: SlotIdentityClassifier,
) -> None:
    res = render({"housing_t5": "placed", "small_gear_t2": "inserted"}, size=STREAM)
    lonely = _det("housing_t5", res.boxes["housing_t5"], {"housing_t5": 0.9, "housing_t6": 0.1})
    x1, y1 = res.boxes["small_gear_t2"][:2]
    tiny = _det("small_gear_t8", (x1, y1, x1 + 6, y1 + 6), {"small_gear_t8": 0.9, "small_gear_t2": 0.1})
    bridged = _det("small_gear_t8", res.boxes["small_gear_t2"], {"small_gear_t8": 0.9, "small_gear_t2": 0.1})
    bridged = bridged.model_copy(update={"identity_safe": False})
    only_small = SlotIdentityClassifier(SlotIdentityConfig(min_side_px=10))
    out = only_small.refine(res.rgb, [tiny, bridged], NAMES)
    assert out == [tiny, bridged]
    assert clf.refine(res.rgb, [], NAMES) == []
    assert "housing_t5" in clf.model.parts  # a family it knows: re-read, shares still sum to one
    (h,) = clf.refine(res.rgb, [lonely], NAMES)
    assert h.class_probs["housing_t5"] + h.class_probs["housing_t6"] == pytest.approx(1.0)


def test_refine_is_idempotent(clf: SlotIdentityClassifier) -> None:
    res = render({"housing_t5": "placed", "small_gear_t8": "inserted"}, 30.0, 50.0, size=STREAM)
    det = _det("small_gear_t2", res.boxes["small_gear_t8"], {"small_gear_t2": 0.7, "small_gear_t8": 0.2})
    once = clf.refine(res.rgb, [det], NAMES)
    twice = clf.refine(res.rgb, once, NAMES)
    assert twice[0].class_probs == pytest.approx(once[0].class_probs)


def test_a_bad_file_is_one_line(tmp_path) -> None:
    missing = tmp_path / "nope.pt"
    with pytest.raises(SlotIdentityError, match="no such slot-identity file") as err:
        SlotIdentityClassifier(SlotIdentityConfig(weights=missing))
    assert "\n" not in str(err.value)
    junk = tmp_path / "junk.pt"
    junk.write_text("not a checkpoint")
    with pytest.raises(SlotIdentityError, match="not a slot-identity file") as err:
        SlotIdentityClassifier(SlotIdentityConfig(weights=junk))
    assert "\n" not in str(err.value)
    assert SHIPPED_SLOT_IDENTITY.name == "slot_identity.pt"


def test_the_pipeline_reads_the_slot_identity_and_state_for_the_claims() -> None:
    from assistant.perception import PerceptionConfig, PerceptionPipeline

    on = PerceptionPipeline(KB, PerceptionConfig(slot_identity=None))  # the shipped classifier
    off = PerceptionPipeline(KB)  # the default: off
    assert on.slot_identity is not None and off.slot_identity is None
    ident = {"right": [], "twin": []}
    for case, gear in (("right", "small_gear_t2"), ("twin", "small_gear_t8")):
        for yaw, el in [(0.0, 50.0), (90.0, 55.0), (-60.0, 60.0)]:
            res = render({"housing_t5": "placed", gear: "inserted"}, yaw, el, size=STREAM)
            on.reset()
            ev = on.process(res.rgb, t_ns=0, claims=["small_gear_inserted"])
            ident[case].append(ev.role("small_gear_inserted", "identity_disambiguation").support)
            slot = [d for d in ev.detections if d.label.startswith("small_gear")]
            assert slot and all(d.slot_state is not None for d in slot)
    # the detector alone cannot tell these two apart in the slot; with the crops the claim can
    assert min(ident["right"]) > 0.5 > max(ident["twin"])
