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


def test_presence_along_a_target_track_decays_and_never_lowers_a_reading() -> None:
    from assistant.perception.tracking import PresenceAccumulator

    acc = PresenceAccumulator({"housing_t5"}, keep=0.9)

    def det(conf: float, label: str = "housing_t5", track: int | None = 3) -> Detection:
        return Detection(label=label, class_id=0, box=(0, 0, 10, 10), confidence=conf, track_id=track)

    assert acc.update([det(0.8)], {3})[0].confidence == 0.8
    weak = acc.update([det(0.3)], {3})[0]  # seen surely a frame ago: 0.9 x 0.8
    assert abs(weak.confidence - 0.72) < 1e-9
    again = acc.update([det(0.3)], {3})[0]
    assert abs(again.confidence - 0.648) < 1e-9  # decays frame by frame
    assert acc.update([det(0.95)], {3})[0].confidence == 0.95  # a surer reading stands
    assert acc.update([det(0.2, label="small_gear_t2")], {3})[0].confidence == 0.2  # not a target
    assert acc.update([det(0.2, track=None)], {3})[0].confidence == 0.2  # untracked
    assert acc.update([det(0.2)], set())[0].confidence == 0.2  # a track ended keeps nothing
    off = PresenceAccumulator({"housing_t5"}, keep=0.0)
    off.update([det(0.8)], {3})
    assert off.update([det(0.3)], {3})[0].confidence == 0.3


def test_presence_is_not_inherited_by_another_label_on_the_track() -> None:
    from assistant.perception.tracking import PresenceAccumulator

    acc = PresenceAccumulator({"housing_t5", "large_gear_t3"}, keep=0.9)
    acc.update([Detection(label="housing_t5", class_id=0, box=(0, 0, 9, 9), confidence=0.9, track_id=2)], {2})
    gear = Detection(label="large_gear_t3", class_id=1, box=(0, 0, 9, 9), confidence=0.3, track_id=2)
    assert acc.update([gear], {2})[0].confidence == 0.3
