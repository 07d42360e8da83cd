"""The part query asked after every frame of a trace, scored on truth (clients.evaluation.identity_probe)."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from clients.evaluation.identity_probe import probe_identity
from clients.evaluation.live_scoring import TruthFrame
from kb import load_kb, shipped_task
from protocols import Detection, Evidence, Topic
from protocols.traces import TraceConfig, TraceWriter

KB = load_kb(shipped_task("gearbox"))
JPEG = cv2.imencode(".jpg", np.zeros((8, 8, 3), np.uint8))[1].tobytes()
BASE = 1_000_000_000_000
COVER = Detection(label="cover_t5", class_id=6, box=(300, 100, 420, 170), confidence=0.95,
                  identity_margin=0.8, track_id=1)  # fmt: skip
GEAR = Detection(label="small_gear_t2", class_id=2, box=(320, 240, 370, 290), confidence=0.8,
                 identity_margin=0.6, track_id=2)  # fmt: skip


def test_the_probe_scores_carried_and_idle_frames_apart(tmp_path: Path) -> None:
    # 1 s with both parts on the table, then the hand takes the gear (it vanishes) for 1 s
    frames, truth = [], []
    for k in range(20):
        t_ns = BASE + k * 100_000_000
        carried = k >= 10
        frames.append((t_ns, [COVER] if carried else [COVER, GEAR]))
        truth.append(TruthFrame(k * 0.1, {}, ("small_gear_t2",) if carried else (),
                                ("cover_t5",) if carried else ("cover_t5", "small_gear_t2")))  # fmt: skip
    with TraceWriter(TraceConfig(directory=tmp_path), "s1") as w:
        for k, (t_ns, dets) in enumerate(frames):
            w.write_image(t_ns, JPEG, log_time_ns=t_ns)
            ev = Evidence(t_ns=t_ns, frame_index=k, image_size=(480, 360), detections=dets)
            w.write(Topic.PERCEPTION_EVIDENCE, ev, log_time_ns=t_ns)
        path = w.path
    probe = probe_identity(path, truth, KB)
    assert (probe.idle_frames, probe.idle_named, probe.idle_correct) == (10, 10, 10)  # a loose part in view
    assert probe.carrying_frames == 10 and probe.carrying_named == 10
    # two frames without the gear still name the cover; from the third (lost_frames) it is lifted
    assert probe.carrying_correct == 8
