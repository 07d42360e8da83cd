"""Scene-graph relations move in the expected direction when the configuration changes."""

from __future__ import annotations

from assistant.perception import relation_scores, scene_relations
from protocols import Detection

HOUSING = (100.0, 100.0, 220.0, 170.0)


def test_inside_drops_when_a_part_leaves_its_target() -> None:
    inserted = relation_scores((130, 115, 160, 130), HOUSING)
    on_table = relation_scores((240, 150, 270, 165), HOUSING)
    assert inserted["inside"] == 1.0 and on_table["inside"] == 0.0
    assert inserted["near"] > on_table["near"]
    assert inserted["contacting"] == 1.0 > on_table["contacting"]


def test_lid_alignment_and_gap() -> None:
    seated = relation_scores((100, 70, 220, 100), (100, 100, 220, 140))
    shifted = relation_scores((112, 70, 232, 100), (100, 100, 220, 140))
    raised = relation_scores((100, 60, 220, 92), (100, 100, 220, 140))
    assert seated["aligned_with"] > shifted["aligned_with"]
    assert seated["gap"] == 0.0 < raised["gap"]
    assert seated["contacting"] > raised["contacting"]


def test_a_lid_beside_its_base_shows_a_gap_not_a_seat() -> None:
    # boxes of a cover lying on the table just right of the housing (its top above the housing's
    # top, its bottom inside the housing's height): no vertical separation, but no overlap either
    base = (165.0, 124.0, 316.0, 239.0)
    beside = relation_scores((323, 101, 445, 164), base)
    half_on = relation_scores((240, 80, 380, 124), base)
    seated = relation_scores((165, 84, 316, 124), base)
    assert beside["gap"] == 1.0
    assert seated["gap"] == 0.0 < half_on["gap"] < beside["gap"]


def test_scene_relations_use_best_detection_per_label_and_pairs() -> None:
    dets = [
        Detection(label="g", class_id=0, box=(130, 115, 160, 130), confidence=0.9),
        Detection(label="g", class_id=0, box=(300, 0, 310, 10), confidence=0.2),
        Detection(label="h", class_id=1, box=HOUSING, confidence=0.8),
    ]
    rels = scene_relations(dets, pairs=[("g", "h")])
    assert {r.predicate for r in rels} == {"inside", "aligned_with", "contacting", "near", "gap"}
    assert all(r.subject == "g" and r.object == "h" for r in rels)
    assert next(r for r in rels if r.predicate == "inside").score == 1.0
    assert len(scene_relations(dets)) == 10  # both ordered pairs by default
