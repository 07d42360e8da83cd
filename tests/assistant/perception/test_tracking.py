"""ByteTrack tracking keeps ids across frames and reports lost tracks."""

from __future__ import annotations

from assistant.perception import Tracker
from protocols import Detection


def _dets(k: int, with_b: bool = True) -> list[Detection]:
    out = [Detection(label="a", class_id=0, box=(10 + 2 * k, 10, 50 + 2 * k, 50), confidence=0.9)]
    if with_b:
        out.append(Detection(label="b", class_id=1, box=(100, 100, 150, 160), confidence=0.8))
    return out


def test_ids_persist_and_lost_tracks_are_reported() -> None:
    tr = Tracker({0: "a", 1: "b"})
    first, _ = tr.update(_dets(0))
    ids = [d.track_id for d in first]
    assert None not in ids and len(set(ids)) == 2
    for k in range(1, 4):
        dets, tracks = tr.update(_dets(k))
        assert [d.track_id for d in dets] == ids
    dets, tracks = tr.update(_dets(4, with_b=False))
    lost = [t for t in tracks if t.lost > 0]
    assert [t.label for t in lost] == ["b"]
    dets, _ = tr.update(_dets(5))
    assert [d.track_id for d in dets] == ids  # re-found with the same id
    tr.reset()
    assert tr.update([])[1] == []


def test_identity_accumulated_along_a_track_outlasts_a_one_frame_flip() -> None:
    from assistant.perception.tracking import IdentityAccumulator
    from protocols import Detection

    names = {0: "housing_t5", 1: "housing_t6"}
    acc = IdentityAccumulator(names, keep=0.8)

    def det(p5: float) -> Detection:
        label = "housing_t5" if p5 >= 0.5 else "housing_t6"
        return Detection(label=label, class_id=0 if p5 >= 0.5 else 1, box=(0, 0, 10, 10), confidence=0.6,
                         class_probs={"housing_t5": p5, "housing_t6": 1 - p5}, track_id=7)  # fmt: skip

    for _ in range(4):
        acc.update([det(0.8)], {7})
    flipped = acc.update([det(0.3)], {7})[0]  # the detector reads the twin on one frame
    assert flipped.label == "housing_t5" and flipped.class_id == 0
    assert flipped.identity_margin > 0.3
    untracked = Detection(label="housing_t6", class_id=1, box=(0, 0, 1, 1), confidence=0.5,
                          class_probs={"housing_t6": 1.0})  # fmt: skip
    assert acc.update([untracked], {7})[0] == untracked
    off = IdentityAccumulator(names, keep=0.0)
    assert off.update([det(0.3)], {7})[0].label == "housing_t6"
