"""The evidence pipeline on rendered frames: schema round trip, role scores that follow the state."""

from __future__ import annotations

import numpy as np
import pytest

from assistant.perception import (
    KnownPoseProvider,
    ObjectFrame,
    PerceptionConfig,
    PerceptionError,
    PerceptionPipeline,
)
from kb import load_kb, shipped_task
from protocols import Evidence, decode_model
from protocols.geometry import quat_to_matrix
from tests.assistant.perception.rendered import render

KB = load_kb(shipped_task("gearbox"))


@pytest.fixture(scope="module")
def pipe() -> PerceptionPipeline:
    return PerceptionPipeline(KB)


def test_evidence_is_complete_and_serialisable(pipe: PerceptionPipeline) -> None:
    pipe.reset()
    res = render({"housing_t5": "placed", "small_gear_t2": "inserted", "large_gear_t3": "inserted"})
    geo = KnownPoseProvider(ObjectFrame(origin=(0.0, 0.0, 0.03)))
    geo.set_pose(res.pose, res.intrinsics)
    ev = pipe.process(res.rgb, t_ns=123, geometry=geo.estimate(res.rgb, 123), depth=res.depth)
    assert ev.image_size == (320, 240) and ev.t_ns == 123
    assert set(ev.claims) == {c.id for c in KB.claims}
    for cid, ce in ev.claims.items():
        assert set(ce.roles) == set(KB.claim(cid).roles())
    confident = [d for d in ev.detections if d.confidence >= pipe.config.tracker.new_track_thresh]
    assert confident and all(d.track_id is not None for d in confident)
    assert ev.tracks and ev.relations and ev.geometry.source == "known"
    assert ev.geometry.azimuth_deg == pytest.approx(0.0, abs=1e-6)
    assert np.linalg.norm(ev.embedding) == pytest.approx(1.0)
    back = decode_model(Evidence, ev.model_dump_json())
    assert back == ev


def _support(pipe: PerceptionPipeline, parts: dict[str, str], claim: str, role: str) -> tuple[float, float]:
    scores, supports = [], []
    for yaw, el in [(0.0, 45.0), (45.0, 60.0), (-45.0, 60.0)]:
        pipe.reset()
        ev = pipe.process(render(parts, yaw, el).rgb, t_ns=0, claims=[claim])
        r = ev.role(claim, role)
        scores.append(r.score)
        supports.append(r.support)
    return float(np.mean(scores)), float(np.mean(supports))


def test_insertion_support_follows_the_gear_state(pipe: PerceptionPipeline) -> None:
    inserted = _support(
        pipe, {"housing_t5": "placed", "large_gear_t3": "inserted"}, "large_gear_inserted", "insertion"
    )
    on_table = _support(
        pipe, {"housing_t5": "placed", "large_gear_t3": "on_table"}, "large_gear_inserted", "insertion"
    )
    assert inserted[0] > 0.2  # observed
    assert inserted[1] > on_table[1]  # a gear on the table does not support "inserted"


def test_identity_support_follows_the_part_identity(pipe: PerceptionPipeline) -> None:
    claim, role = "large_gear_inserted", "identity_disambiguation"
    right = _support(pipe, {"housing_t5": "placed", "large_gear_t3": "inserted"}, claim, role)
    twin = _support(pipe, {"housing_t5": "placed", "large_gear_t7": "inserted"}, claim, role)
    assert right[1] > twin[1]


def test_an_empty_target_speaks_against_the_claim_a_seated_part_for_it(pipe: PerceptionPipeline) -> None:
    """With the absence cue the empty housing is observed too (against the claim, roles.py); without
    it an absent part is less observed than a present one."""
    claim, role = "cover_seated", "gap_visibility"
    absent = _support(pipe, {"housing_t5": "placed"}, claim, role)
    seated = _support(pipe, {"housing_t5": "placed", "cover_t5": "seated"}, claim, role)
    assert seated[0] > 0.2 and absent[0] > 0.2  # both observed
    assert seated[1] > absent[1] + 0.2
    no_cue = PerceptionPipeline(KB, PerceptionConfig(absence_weight=0.0))
    assert _support(no_cue, {"housing_t5": "placed"}, claim, role)[0] < seated[0]


def test_bad_claims_and_timestamps_are_typed_errors(pipe: PerceptionPipeline) -> None:
    rgb = render({"housing_t5": "placed"}).rgb
    with pytest.raises(PerceptionError):
        pipe.process(rgb, t_ns=0, claims=["no_such_claim"])
    with pytest.raises(PerceptionError):
        pipe.process(rgb, t_ns=-1)


def test_a_part_seen_in_its_slot_counts_as_hidden_for_the_absence_memory(pipe: PerceptionPipeline) -> None:
    """The large gear seen in the housing, then not seen: hidden (nothing observed) for
    absence_memory_s, then the empty slot is evidence against the claim; a pipeline that never saw
    it there reads the empty slot at once."""
    from protocols import Detection

    housing = Detection(label="housing_t5", class_id=0, box=(100, 100, 220, 170), confidence=0.9)
    gear = Detection(label="large_gear_t3", class_id=4, box=(150, 110, 200, 140), confidence=0.9)
    memory = pipe.config.absence_memory_s
    assert memory is not None and memory > 0
    pipe.reset()
    rgb = np.zeros((240, 320, 3), dtype=np.uint8)

    def roles(t_s: float, dets: list[Detection]) -> dict:
        ev = pipe.process(rgb, t_ns=round(t_s * 1e9), detections=dets, claims=["large_gear_inserted"])
        return ev.claims["large_gear_inserted"].roles

    assert roles(0.0, [housing, gear])["insertion"].support > 0.5
    t, seen = 0.0, []  # 10 fps without the gear (its lost track also keeps it in the slot a while)
    while t < memory * 2:
        t += 0.1
        ev = roles(t, [housing])["insertion"]
        seen.append((t, ev.score > 0.5 and ev.support == 0.0))
    assert not any(empty for t_s, empty in seen if t_s <= memory)  # hidden, not known absent
    assert all(empty for t_s, empty in seen if t_s > memory + 1.0)  # the empty slot is seen
    pipe.reset()
    assert roles(0.0, [housing])["insertion"].support == 0.0  # never seen in the slot


def test_a_slot_seen_filled_before_reads_its_emptiness_at_the_raw_target_confidence(
    pipe: PerceptionPipeline,
) -> None:
    """An empty slot never seen filled is read at how surely the target is seen (0.4 / TARGET_FULL);
    once its part was seen in it, a later empty view is likelier a missed detection than a part
    taken out, and reads at the raw confidence (0.4) - until the part is seen away from its target."""
    from assistant.perception import TARGET_FULL
    from protocols import Detection

    housing = Detection(label="housing_t5", class_id=0, box=(100, 100, 220, 170), confidence=0.4)
    gear = Detection(label="large_gear_t3", class_id=4, box=(150, 110, 200, 140), confidence=0.9)
    on_table = gear.model_copy(update={"box": (400, 200, 450, 230)})
    memory = pipe.config.absence_memory_s
    assert memory is not None
    rgb = np.zeros((240, 320, 3), dtype=np.uint8)

    def insertion(t_s: float, dets: list[Detection]):
        ev = pipe.process(rgb, t_ns=round(t_s * 1e9), detections=dets, claims=["large_gear_inserted"])
        return ev.claims["large_gear_inserted"].roles["insertion"]

    pipe.reset()
    never = insertion(0.0, [housing])
    assert never.support == 0.0 and never.score == pytest.approx(0.4 / TARGET_FULL)
    pipe.reset()
    insertion(0.0, [housing, gear])
    t = 0.0
    while t < memory + 1.0:  # 10 fps without the gear (its lost track keeps it in the slot a while)
        t += 0.1
        missed = insertion(t, [housing])
    assert missed.support == 0.0 and missed.score == pytest.approx(0.4)
    insertion(t + 0.1, [housing, on_table])  # taken out: seen on the table
    taken_out = insertion(t + 0.2, [housing])
    assert taken_out.support == 0.0 and taken_out.score == pytest.approx(0.4 / TARGET_FULL)


def test_a_later_part_seen_on_the_target_a_moment_ago_hides_the_slot(pipe: PerceptionPipeline) -> None:
    """The seated cover, then on one frame only the housing (the cover misread as the housing, or
    lifted an instant): the gears may be under it, so the slot is not seen empty for
    absence_memory_s after the cover was last seen on the housing."""
    from protocols import Detection

    housing = Detection(label="housing_t5", class_id=0, box=(100, 100, 220, 170), confidence=0.9)
    cover = Detection(label="cover_t5", class_id=6, box=(100, 90, 220, 160), confidence=0.9)
    memory = pipe.config.absence_memory_s
    assert memory is not None and memory > 0
    rgb = np.zeros((240, 320, 3), dtype=np.uint8)

    def insertion(t_s: float, dets: list[Detection]):
        ev = pipe.process(rgb, t_ns=round(t_s * 1e9), detections=dets, claims=["large_gear_inserted"])
        return ev.claims["large_gear_inserted"].roles["insertion"]

    pipe.reset()
    assert insertion(0.0, [housing, cover]).score == 0.0  # covered: nothing observed
    assert insertion(0.1, [housing]).score == 0.0  # the cover a moment ago: still hidden
    empty = insertion(memory + 0.5, [housing])
    assert empty.score > 0.5 and empty.support == 0.0  # long enough: the empty slot is seen
    pipe.reset()
    assert insertion(0.0, [housing]).support == 0.0  # never covered: empty at once


def test_each_claim_says_whether_its_slot_holds_a_part(pipe: PerceptionPipeline) -> None:
    """slot_occupied: a part of the family near the target (or its track hidden a moment ago); False
    for a target seen with nothing near it; None without the target."""
    from protocols import Detection

    housing = Detection(label="housing_t5", class_id=0, box=(100, 100, 220, 170), confidence=0.9)
    gear = Detection(label="large_gear_t3", class_id=4, box=(150, 110, 200, 140), confidence=0.9)
    far = gear.model_copy(update={"box": (10.0, 200.0, 40.0, 230.0)})
    rgb = np.zeros((240, 320, 3), dtype=np.uint8)

    def occupied(dets: list[Detection]) -> bool | None:
        pipe.reset()
        ev = pipe.process(rgb, t_ns=0, detections=dets, claims=["large_gear_inserted"])
        return ev.claims["large_gear_inserted"].slot_occupied

    assert occupied([housing, gear]) is True
    assert occupied([housing, far]) is False
    assert occupied([housing]) is False
    assert occupied([gear]) is None


def test_a_posed_camera_tells_a_housing_on_the_table_from_one_on_the_fixture(
    pipe: PerceptionPipeline,
) -> None:
    claim = "housing_placed"
    supports = {}
    for state in ("placed", "on_table"):
        pipe.reset()
        res = render({"housing_t5": state}, 0.0, 50.0, 0.55)
        geo = KnownPoseProvider()
        geo.set_pose(res.pose, res.intrinsics)
        ev = pipe.process(res.rgb, t_ns=0, geometry=geo.estimate(res.rgb, 0), claims=[claim])
        blind = PerceptionPipeline(
            KB, pipe.config.model_copy(update={"workpiece_origin": None}), detector=pipe.detector
        )
        no_anchor = blind.process(res.rgb, t_ns=0, geometry=geo.estimate(res.rgb, 0), claims=[claim])
        supports[state] = (ev.role(claim, "containment"), no_anchor.role(claim, "containment"))
    (placed, placed_blind), (table, table_blind) = supports["placed"], supports["on_table"]
    assert placed_blind.support > 0.2
    assert placed.score > 0.2 and table.score > 0.2  # the housing is seen in both
    assert placed.support > 0.9 > 0.2 > table.support  # only the posed camera tells them apart
    assert table_blind.support > 0.2  # presence alone reads "on the fixture" wherever it lies


def test_a_base_part_elsewhere_says_nothing_about_the_fixture_when_the_fixture_is_out_of_view() -> None:
    """A claim without a target reads whether its part's box holds the projected workpiece origin;
    when the camera looks away (the origin projects outside the image) a box elsewhere - a
    distractor read as the look-alike housing - is not evidence that the fixture is empty."""
    from protocols import Detection

    pipe = PerceptionPipeline(KB)
    res = render({"housing_t5": "placed"})
    geo = KnownPoseProvider(ObjectFrame(origin=(0.0, 0.0, 0.03)))
    geo.set_pose(res.pose, res.intrinsics)
    geometry = geo.estimate(res.rgb, 0)
    elsewhere = Detection(label="housing_t5", class_id=0, box=(0, 0, 60, 40), confidence=0.8)

    def containment(g) -> float:
        pipe.reset()
        ev = pipe.process(res.rgb, t_ns=0, geometry=g, claims=["housing_placed"], detections=[elsewhere])
        return ev.role("housing_placed", "containment").support

    assert containment(geometry) < 0.2  # the fixture in view, the box away from it: not on it
    rot = np.array(quat_to_matrix(geometry.pose.orientation))
    far = tuple(float(x) for x in np.asarray(geometry.pose.position) + rot[:, 0] * 2.0)  # 2 m to the side
    away = geometry.model_copy(update={"pose": geometry.pose.model_copy(update={"position": far})})
    assert containment(away) > 0.5  # the fixture out of view: the box is only a housing seen


def test_a_posed_camera_sees_a_gear_on_the_wrong_shaft_that_the_boxes_read_as_inserted() -> None:
    """On the rendered cell the small gear on the large gear's shaft lies inside the housing's box
    like an inserted one: the boxes alone support "inserted"; cast onto its slot's height with the
    camera pose it lands on the other shaft, and the claim's relation roles are observed against it
    (``slot_geometry.py``). The gear on its own shaft keeps its support."""
    cfg = PerceptionConfig(slot_identity=False)
    posed = PerceptionPipeline(KB, cfg)
    blind = PerceptionPipeline(
        KB, cfg.model_copy(update={"slot_yaw_tolerance_deg": None}), detector=posed.detector
    )
    claim = "small_gear_inserted"
    read = {}
    for state in ("wrong_slot", "inserted"):
        res = render({"housing_t5": "placed", "small_gear_t2": state}, 20.0, 60.0)
        geo = KnownPoseProvider()
        geo.set_pose(res.pose, res.intrinsics)
        for name, pipe in (("posed", posed), ("blind", blind)):
            pipe.reset()
            ev = pipe.process(res.rgb, t_ns=0, geometry=geo.estimate(res.rgb, 0), claims=[claim])
            read[state, name] = ev.role(claim, "insertion")
    assert read["wrong_slot", "blind"].support > 0.5  # boxes: inside the housing, as if inserted
    assert read["wrong_slot", "posed"].score > 0.2 and read["wrong_slot", "posed"].support == 0.0
    assert read["inserted", "posed"].support > 0.5 and read["inserted", "posed"] == read["inserted", "blind"]


def test_a_gear_on_a_workpiece_turned_beyond_the_tolerance_is_not_read_inserted_from_its_boxes() -> None:
    """Rendered with the workpiece turned 60 degrees (the fixture's tolerance is 45), the small gear
    on the large gear's shaft cannot be placed on either shaft from the pose: its relation roles are
    unobserved instead of read as inserted from the boxes (``slot_geometry.py``: undecided); the
    boxes alone would support it."""
    cfg = PerceptionConfig(slot_identity=False)
    posed = PerceptionPipeline(KB, cfg)
    blind = PerceptionPipeline(
        KB, cfg.model_copy(update={"slot_yaw_tolerance_deg": None}), detector=posed.detector
    )
    claim = "small_gear_inserted"
    res = render({"housing_t5": "placed", "small_gear_t2": "wrong_slot"}, 20.0, 60.0, workpiece_yaw=60.0)
    geo = KnownPoseProvider()
    geo.set_pose(res.pose, res.intrinsics)
    read = {}
    for name, pipe in (("posed", posed), ("blind", blind)):
        pipe.reset()
        ev = pipe.process(res.rgb, t_ns=0, geometry=geo.estimate(res.rgb, 0), claims=[claim])
        read[name] = ev.role(claim, "insertion")
    assert read["blind"].support > 0.5 and read["blind"].score > 0.2  # boxes: inside, as if inserted
    assert read["posed"].score == 0.0


def test_a_target_kept_along_its_track_serves_the_claims_measured_against_it_only() -> None:
    """With presence kept along tracks, a housing read 0.9 and then 0.25 still shows the large
    gear's slot empty (the claims measured against the housing), while the housing's own claim and
    the published detections keep what the detector saw on this frame."""
    from assistant.perception import TrackerConfig
    from protocols import Detection

    config = PerceptionConfig(tracker=TrackerConfig(presence_keep=0.98), workpiece_origin=None)
    kept = PerceptionPipeline(KB, config)
    plain = PerceptionPipeline(KB, PerceptionConfig(workpiece_origin=None))
    rgb = np.zeros((240, 320, 3), dtype=np.uint8)
    sure = Detection(label="housing_t5", class_id=0, box=(100, 100, 220, 170), confidence=0.9)
    faint = sure.model_copy(update={"confidence": 0.25})
    claims = ["large_gear_inserted", "housing_placed"]
    for pipe in (kept, plain):
        for i in range(3):
            pipe.process(rgb, t_ns=i * 100_000_000, detections=[sure], claims=claims)
    ev = kept.process(rgb, t_ns=300_000_000, detections=[faint], claims=claims)
    base = plain.process(rgb, t_ns=300_000_000, detections=[faint], claims=claims)
    empty = ev.role("large_gear_inserted", "insertion")
    assert empty.support == 0.0 and empty.score > 0.9  # the housing seen surely a moment ago
    assert base.role("large_gear_inserted", "insertion").score == 0.0  # 0.25: below the absence cue
    assert ev.role("housing_placed", "identity_disambiguation") == base.role(
        "housing_placed", "identity_disambiguation"
    )
    assert [d.confidence for d in ev.detections] == [0.25]
