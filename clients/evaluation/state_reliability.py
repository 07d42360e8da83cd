"""Measure the slot-identity state head's reliability by camera elevation, from rendered sessions
(``inspect-assist sim session`` folders: frames, poses and the simulator's per-frame truth).

For every frame of every session, each part of a family with a state head that the truth puts in a
slot (any state but ``on_table``, ``in_hand`` and ``absent``) and whose truth box is at least
``min_side_px`` on its shorter side is cropped from the frame as rendered and read by the classifier
(``crop_square``, the crop the service reads). Its camera elevation (``session.json``) picks the
band. Per family and band: the accuracy on crops in the asserted state (belief >= 0.5) and on crops
in another slot state (belief < 0.5), their mean BA and r = clip(2 BA - 1, 0, 1)
(``assistant.perception.state_reliability``); a band with fewer than ``min_samples`` crops of either
outcome gets None (the pooled r applies there). Truth boxes, not detections: the reading is measured
apart from the detector, on sessions the live evaluation does not score (say which in ``source``).
"""

from __future__ import annotations

import json
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from assistant.perception.slot_identity import SlotIdentityClassifier, crop_square
from assistant.perception.state_reliability import FamilyStateReliability, StateReliability

__all__ = ["StateMeasureError", "StateMeasureSettings", "measure_state_reliability", "session_folders"]

_NOT_IN_SLOT = ("on_table", "in_hand", "absent")


class StateMeasureError(ValueError):
    """A folder without rendered sessions, or a session without what is read (one line, with the path)."""


@dataclass(frozen=True)
class StateMeasureSettings:
    band_deg: float = 10.0
    min_samples: int = 30
    min_side_px: float = 10.0
    frame_step: int = 1


def session_folders(roots: Sequence[Path]) -> list[Path]:
    """Every rendered session under the given folders (a session folder itself, its parent, or an
    ``evaluate live`` run with its ``sim/``)."""
    found: list[Path] = []
    for root in roots:
        root = Path(root)
        if (root / "session.json").exists():
            found.append(root)
            continue
        base = root / "sim" if (root / "sim").is_dir() else root
        if not base.is_dir():
            raise StateMeasureError(f"{root}: no such folder")
        subs = sorted(p for p in base.iterdir() if (p / "session.json").exists())
        if not subs:
            raise StateMeasureError(f"{root}: no rendered sessions (folders with session.json)")
        found.extend(subs)
    return found


def _frames(folder: Path, step: int) -> Iterator[tuple[dict, dict]]:
    """(truth row, frame entry) of every ``step``-th frame of one session."""
    try:
        session = json.loads((folder / "session.json").read_text())
        rows = [json.loads(line) for line in (folder / "truth.jsonl").read_text().splitlines() if line]
    except (OSError, json.JSONDecodeError) as exc:
        raise StateMeasureError(f"{folder}: unreadable session ({exc})") from None
    frames = {f["index"]: f for f in session.get("frames", [])}
    for row in rows[::step]:
        frame = frames.get(row["index"])
        if frame is not None and "elevation_deg" in frame:
            yield row, frame


def measure_state_reliability(
    folders: Sequence[Path],
    classifier: SlotIdentityClassifier,
    settings: StateMeasureSettings = StateMeasureSettings(),
    source: str = "",
) -> StateReliability:
    m = classifier.model
    family_of = {p: i for i, fam in enumerate(m.families) for p in fam}
    probe = StateReliability(band_deg=settings.band_deg)  # the bands, before anything is measured
    # tally[family][band] = [asserted right, asserted seen, other right, other seen]
    tally = {i: np.zeros((probe.n_bands, 4), dtype=np.int64) for i, s in enumerate(m.states) if s is not None}
    for folder in folders:
        for row, frame in _frames(folder, settings.frame_step):
            items = []
            for part, state in row.get("parts", {}).items():
                fam = family_of.get(part)
                box = row.get("boxes", {}).get(part)
                if fam not in tally or state in _NOT_IN_SLOT or box is None:
                    continue
                if min(box[2] - box[0], box[3] - box[1]) < settings.min_side_px:
                    continue
                items.append((part, fam, state == m.states[fam], tuple(float(v) for v in box)))
            if not items:
                continue
            bgr = cv2.imread(str(folder / frame["file"]))
            if bgr is None:
                raise StateMeasureError(f"{folder / frame['file']}: unreadable frame")
            rgb = cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
            crops = np.stack([crop_square(rgb, box, m.crop, m.margin) for *_, box in items])
            _, belief = classifier.read(crops, [part for part, *_ in items])
            band = probe.band(float(frame["elevation_deg"]))
            for (_, fam, asserted, _), b in zip(items, belief, strict=True):
                col = 0 if asserted else 2
                tally[fam][band, col] += int((b >= 0.5) == asserted)
                tally[fam][band, col + 1] += 1
    families = []
    for fam, t in tally.items():
        pooled_ba = _balanced(t.sum(axis=0), 1)
        if pooled_ba is None:
            continue  # never seen in both outcomes: nothing to say about this head
        bas = [_balanced(row, settings.min_samples) for row in t]
        families.append(
            FamilyStateReliability(
                parts=m.families[fam],
                state=str(m.states[fam]),
                pooled=round(_r(pooled_ba), 4),
                bands=tuple(None if ba is None else round(_r(ba), 4) for ba in bas),
                balanced_accuracy=tuple(None if ba is None else round(ba, 4) for ba in bas),
                crops=tuple((int(row[1]), int(row[3])) for row in t),
            )
        )
    return StateReliability(
        classifier=classifier.path.name,
        source=source,
        band_deg=settings.band_deg,
        families=tuple(families),
    )


def _balanced(row: np.ndarray, min_samples: int) -> float | None:
    """Mean of the two outcomes' accuracies; None when either has fewer than ``min_samples`` crops."""
    if row[1] < min_samples or row[3] < min_samples:
        return None
    return 0.5 * (row[0] / row[1] + row[2] / row[3])


def _r(ba: float) -> float:
    return float(min(1.0, max(0.0, 2.0 * ba - 1.0)))
