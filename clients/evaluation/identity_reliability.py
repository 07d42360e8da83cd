"""Measure the detector's identity reliability between look-alikes in their slots, from scored
live sessions (``inspect-assist evaluate live`` folders: traces plus the simulator's truth).

For every frame of every session, each recorded detection of a look-alike family's part is matched
to the truth box of a family member (IoU >= ``min_iou``, the best one) whose state puts it in a slot
(any state but ``on_table``, ``in_hand`` and ``absent``). It is *right* when the true member has
the largest within-family class share. Per family: the accuracy of each member seen, the balanced
accuracy BA (their mean) and r = clip((BA - 1/n) / (1 - 1/n), 0, 1)
(``assistant.perception.identity_reliability``). A family with fewer than two members seen in a
slot is left out (r = 1, not measured): how often the detector names the one part it saw says
nothing about whether it tells it from the other (on the tuning sessions only the type-5 housing
was ever placed). Only the traces' recorded detections are read: the sessions must have run the
detector being described.
"""

from __future__ import annotations

import bisect
import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from assistant.perception.identity_reliability import FamilyReliability, IdentityReliability
from assistant.perception.metrics import box_iou
from clients.evaluation.trace_replay import load_recording
from kb import TaskKB

__all__ = ["IdentityReliabilityMeasureError", "ReliabilitySettings", "measure_identity_reliability"]

_NOT_IN_SLOT = ("on_table", "in_hand", "absent")


class IdentityReliabilityMeasureError(ValueError):
    """A run folder without what the measurement reads (one line, with the path)."""


@dataclass(frozen=True)
class ReliabilitySettings:
    min_iou: float = 0.5


@dataclass
class _Tally:
    right: dict[str, int] = field(default_factory=dict)
    seen: dict[str, int] = field(default_factory=dict)

    def add(self, part: str, right: bool) -> None:
        self.seen[part] = self.seen.get(part, 0) + 1
        self.right[part] = self.right.get(part, 0) + int(right)


def _sessions(run: Path) -> list[tuple[Path, Path]]:
    """(trace, truth.jsonl) of each scored session of one run folder."""
    doc_path = run / "live.json"
    try:
        doc = json.loads(doc_path.read_text())
    except FileNotFoundError:
        raise IdentityReliabilityMeasureError(
            f"{doc_path}: no such file (not an evaluate live folder)"
        ) from None
    except json.JSONDecodeError as exc:
        raise IdentityReliabilityMeasureError(f"{doc_path}: not JSON ({exc.msg})") from None
    out = []
    for name, row in doc.get("sessions", {}).items():
        trace = Path(row["trace"])
        if not trace.is_absolute():
            trace = run / trace
        truth = run / "sim" / name / "truth.jsonl"
        if not truth.is_file():
            raise IdentityReliabilityMeasureError(f"{truth}: no such file (the run's simulator truth)")
        out.append((trace, truth))
    return out


def measure_identity_reliability(
    runs: Sequence[Path],
    kb: TaskKB,
    settings: ReliabilitySettings = ReliabilitySettings(),
    detector: str = "",
) -> IdentityReliability:
    families = {p.id: (p.id, *p.confusable_with) for p in kb.parts if p.confusable_with}
    tally: dict[tuple[str, ...], _Tally] = {}
    sources = []
    for run in runs:
        sessions = _sessions(Path(run))
        sources.append(f"{Path(run).name} ({len(sessions)} sessions)")
        for trace, truth_path in sessions:
            rec = load_recording(trace)
            truth = [json.loads(line) for line in truth_path.read_text().splitlines() if line.strip()]
            times = [float(row["t_s"]) for row in truth]
            stamps = sorted(rec.evidence)
            if not stamps or not truth:
                continue
            t0 = stamps[0]
            for t_ns in stamps:
                row = truth[max(0, bisect.bisect_right(times, (t_ns - t0) / 1e9 + 1e-6) - 1)]
                states, boxes = row.get("parts", {}), row.get("boxes", {})
                for det in rec.evidence[t_ns].detections:
                    fam = families.get(det.label)
                    if fam is None:
                        continue
                    members = [m for m in fam if m in boxes and states.get(m, "absent") not in _NOT_IN_SLOT]
                    if not members:
                        continue
                    overlap = box_iou(np.array([det.box]), np.array([boxes[m] for m in members]))[0]
                    if overlap.max() < settings.min_iou:
                        continue
                    best = members[int(np.argmax(overlap))]
                    shares = {m: det.class_probs.get(m, 1.0 if m == det.label else 0.0) for m in fam}
                    top = max(fam, key=lambda m: shares[m])
                    tally.setdefault(tuple(sorted(fam)), _Tally()).add(best, top == best)
    out = []
    for fam, t in sorted(tally.items()):
        if len(t.seen) < 2:
            continue  # one member's accuracy says nothing about telling it from the other: not measured
        acc = {p: t.right[p] / t.seen[p] for p in sorted(t.seen)}
        ba = sum(acc.values()) / len(acc)
        n = len(fam)
        r = min(1.0, max(0.0, (ba - 1.0 / n) / (1.0 - 1.0 / n)))
        out.append(FamilyReliability(parts=fam, reliability=round(r, 4), balanced_accuracy=round(ba, 4),
                                     accuracy={p: round(a, 4) for p, a in acc.items()},
                                     detections=sum(t.seen.values())))  # fmt: skip
    return IdentityReliability(detector=detector, source="; ".join(sources), families=tuple(out))
