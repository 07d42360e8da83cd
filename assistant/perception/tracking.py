"""Multi-object tracking of detections with ultralytics' ByteTrack (DESIGN.md §6).

Each frame's detections go through ``ultralytics.trackers.BYTETracker``; matched detections get the
tracker's id, and the tracker's active tracks become :class:`protocols.TrackState`. Thresholds are
the reference repository's light ByteTrack (high 0.32, low 0.10, new track 0.40, lost buffer 8)
with ultralytics' IoU matching (DESIGN.md §8).

Choice: a track keeps the label of its most recent detection; identity doubt stays in the
detection's class distribution, not in the track.
"""

from __future__ import annotations

from types import SimpleNamespace
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from assistant.perception._env import configure_ultralytics_env
from assistant.perception._lap import ensure_lap
from protocols import Detection, TrackState

__all__ = ["IdentityAccumulator", "PresenceAccumulator", "Tracker", "TrackerConfig"]


class TrackerConfig(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    track_high_thresh: float = Field(default=0.32, ge=0.0, le=1.0)
    track_low_thresh: float = Field(default=0.10, ge=0.0, le=1.0)
    new_track_thresh: float = Field(default=0.40, ge=0.0, le=1.0)
    track_buffer: int = Field(default=8, ge=1)
    match_thresh: float = Field(default=0.8, gt=0.0, le=1.0)
    fuse_score: bool = True
    # IdentityAccumulator; 0 = per frame. Kept off: at 0.85 a wrong twin read as the right part in
    # its slot kept that reading long enough to be shown supported (live evaluation, README)
    identity_keep: float = Field(default=0.0, ge=0.0, lt=1.0)
    # PresenceAccumulator on the claims' targets: the share of a target track's confidence kept per
    # frame; 0 = per frame
    presence_keep: float = Field(default=0.0, ge=0.0, lt=1.0)


class _Boxes:
    """The minimal results object BYTETracker reads: conf, cls, xywh, boolean indexing, len."""

    def __init__(self, xywh: np.ndarray, conf: np.ndarray, cls: np.ndarray) -> None:
        self.xywh, self.conf, self.cls = xywh, conf, cls

    def __len__(self) -> int:
        return len(self.conf)

    def __getitem__(self, idx: np.ndarray) -> _Boxes:
        return _Boxes(self.xywh[idx], self.conf[idx], self.cls[idx])


class Tracker:
    """Stateful tracker for one camera stream. ``update`` returns detections with track ids and tracks."""

    def __init__(self, names: dict[int, str], config: TrackerConfig | None = None) -> None:
        configure_ultralytics_env()
        ensure_lap()
        from ultralytics.trackers.byte_tracker import BYTETracker

        self.config = config or TrackerConfig()
        self.names = dict(names)
        self._tracker = BYTETracker(SimpleNamespace(**self.config.model_dump()))
        self._meta: dict[int, dict[str, int]] = {}  # track id -> age/hits bookkeeping

    def reset(self) -> None:
        self._tracker.reset()
        self._meta.clear()

    def update(self, detections: list[Detection]) -> tuple[list[Detection], list[TrackState]]:
        if detections:
            b = np.array([d.box for d in detections], dtype=np.float64)
            xywh = np.stack(
                [(b[:, 0] + b[:, 2]) / 2, (b[:, 1] + b[:, 3]) / 2, b[:, 2] - b[:, 0], b[:, 3] - b[:, 1]], 1
            )
            conf = np.array([d.confidence for d in detections], dtype=np.float64)
            cls = np.array([d.class_id for d in detections], dtype=np.float64)
        else:
            xywh, conf, cls = np.zeros((0, 4)), np.zeros((0,)), np.zeros((0,))
        out = self._tracker.update(_Boxes(xywh, conf, cls))
        by_det: dict[int, int] = {}
        seen: set[int] = set()
        tracks: list[TrackState] = []
        for row in np.asarray(out).reshape(-1, 8):
            x1, y1, x2, y2, tid, _, c, idx = row.tolist()
            tid, idx = int(tid), int(idx)
            by_det[idx] = tid
            seen.add(tid)
            m = self._meta.setdefault(tid, {"age": 0, "hits": 0})
            m["hits"] += 1
            label = (
                detections[idx].label if 0 <= idx < len(detections) else self.names.get(int(c), str(int(c)))
            )
            tracks.append(
                TrackState(
                    track_id=tid, label=label, box=(x1, y1, x2, y2), age=m["age"], hits=m["hits"], lost=0
                )
            )
        for strack in self._tracker.lost_stracks:
            tid = int(strack.track_id)
            m = self._meta.setdefault(tid, {"age": 0, "hits": 0})
            x1, y1, x2, y2 = (float(v) for v in strack.xyxy)
            tracks.append(
                TrackState(
                    track_id=tid,
                    label=self.names.get(int(strack.cls), str(int(strack.cls))),
                    box=(x1, y1, x2, y2),
                    age=m["age"],
                    hits=m["hits"],
                    lost=int(self._tracker.frame_id - strack.end_frame),
                )
            )
        for tid in list(self._meta):
            self._meta[tid]["age"] += 1
        alive = {t.track_id for t in tracks}
        self._meta = {k: v for k, v in self._meta.items() if k in alive}
        dets = [d.model_copy(update={"track_id": by_det.get(i)}) for i, d in enumerate(detections)]
        return dets, tracks


class _AlongTracks:
    """What an accumulator keeps per live track, with its ``keep`` share in [0, 1) (0: off)."""

    def __init__(self, keep: float) -> None:
        if not 0.0 <= keep < 1.0:
            raise ValueError(f"keep must be in [0, 1), got {keep}")
        self.keep = keep
        self._kept: dict[int, Any] = {}  # track id -> what is kept along it

    def reset(self) -> None:
        self._kept.clear()

    def update(self, detections: list[Detection], alive: set[int] | None = None) -> list[Detection]:
        """The detections with what their tracks kept applied; the tracks not in ``alive`` (the
        tracker's live ids; None keeps all) are forgotten first."""
        if alive is not None:
            self._kept = {k: v for k, v in self._kept.items() if k in alive}
        if self.keep == 0.0:
            return detections
        return [self._along(d) if d.track_id is not None and self._applies(d) else d for d in detections]

    def _applies(self, d: Detection) -> bool:
        return True

    def _along(self, d: Detection) -> Detection:
        """One tracked detection with its track's memory applied (and the memory updated)."""
        raise NotImplementedError


class IdentityAccumulator(_AlongTracks):
    """Identity accumulated along tracks: a track's class distribution is a running average.

    The detector's per-frame identity flickers between look-alikes (a housing read as its twin on
    one frame in three); the part under a track does not change. Each tracked detection's class
    probabilities are blended into its track's running distribution with weight ``(1 - keep)`` times
    the detection's confidence share, and the detection is re-labelled with the accumulated argmax
    and margin. Untracked detections pass unchanged. ``keep = 0`` turns accumulation off.
    """

    def __init__(self, names: dict[int, str], keep: float = 0.85) -> None:
        super().__init__(keep)  # track -> its running class distribution
        self._ids = {label: cid for cid, label in names.items()}

    def _applies(self, d: Detection) -> bool:
        return bool(d.class_probs)

    def _along(self, d: Detection) -> Detection:
        prev = self._kept.get(d.track_id)
        if prev is None:
            cur = dict(d.class_probs)
        else:
            w = (1.0 - self.keep) * (0.5 + 0.5 * d.confidence)
            labels = set(prev) | set(d.class_probs)
            cur = {k: (1 - w) * prev.get(k, 0.0) + w * d.class_probs.get(k, 0.0) for k in labels}
        self._kept[d.track_id] = cur
        ranked = sorted(cur.items(), key=lambda kv: -kv[1])
        label = ranked[0][0]
        margin = ranked[0][1] - (ranked[1][1] if len(ranked) > 1 else 0.0)
        update = {"class_probs": cur, "identity_margin": float(margin)}
        if label in self._ids:
            update |= {"label": label, "class_id": self._ids[label]}
        return d.model_copy(update=update)


class PresenceAccumulator(_AlongTracks):
    """How surely a target is seen, kept along its track: ``c'_t = max(c_t, keep * c'_{t-1})``.

    The claims' targets (the housing the parts go into) stay where they are, but the detector's
    confidence in them drops on many views that show them plainly (0.3-0.4 on a third of the frames
    that decide a part missing from its slot), and every cue of the parts on a target is capped by
    it (``roles.py``). A tracked detection of one of ``labels`` keeps a decaying share of what its
    track was seen at under the same label (a track taken over by another object keeps nothing);
    other detections and untracked ones pass unchanged. ``keep = 0`` turns it off.
    """

    def __init__(self, labels: set[str] | frozenset[str], keep: float = 0.0) -> None:
        super().__init__(keep)  # track -> (label, kept confidence)
        self.labels = frozenset(labels)

    def _applies(self, d: Detection) -> bool:
        return d.label in self.labels

    def _along(self, d: Detection) -> Detection:
        label, before = self._kept.get(d.track_id, (d.label, 0.0))
        kept = max(d.confidence, self.keep * before if label == d.label else 0.0)
        self._kept[d.track_id] = (d.label, kept)
        return d if kept <= d.confidence else d.model_copy(update={"confidence": kept})
