"""Scene-graph relations between tracked parts (DESIGN.md §6): inside, aligned_with, contacting,
near, gap.

Relations are measured in the image plane from the two boxes, normalised by the object's box, so
they need no task knowledge and no calibration. Each is a belief in [0, 1]:

* ``inside``      = area(s n o) / area(s) (containment of the subject in the object's box).
* ``near``        = exp(-|c_s - c_o| / (0.5 (diag_s + diag_o))).
* ``contacting``  = 1 when the boxes overlap, else exp(-d / (0.05 diag_o)) for the box-to-box gap d.
* ``aligned_with``: boxes of comparable width (ratio >= 0.6, a lid on a box) compare their left and
  right edges, exp(-mean |edge offset| / (0.05 w_o)); a narrow subject on a wide object compares only
  its vertical band, exp(-|cy_s - cy_o| / (0.25 h_o)). A slot relation between a small part and a
  large target is only weakly observable from boxes; this code does not invent slot geometry.
* ``gap``         = for comparable widths, the visible separation between the subject's and the
  object's facing edges relative to the subject's height, clip(sep / (0.1 h_s), 0, 1) (boxes are
  visible-pixel boxes: a seated lid's box ends where the base's box begins), and at least the share
  of the narrower box's width that the two boxes do not share, 1 - ix / min(w_s, w_o): a lid beside
  the base, whose box overlaps the base's only in height, is separated from it however its
  edges line up vertically (it read as "no gap", i.e. seated, when a cover lay on the table next to
  the housing); 0 otherwise.

With a depth image, ``value`` carries the metric depth difference (m) between the subject's and the
object's median depth, for consumers that want it.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np

from assistant.perception.geometry import box_depth
from protocols import Detection, Relation, RelationPredicate

__all__ = ["PREDICATES", "relation_scores", "scene_relations"]

PREDICATES: tuple[RelationPredicate, ...] = ("inside", "aligned_with", "contacting", "near", "gap")

Box = tuple[float, float, float, float]


def _area(b: Box) -> float:
    return max(0.0, b[2] - b[0]) * max(0.0, b[3] - b[1])


def relation_scores(s: Box, o: Box) -> dict[RelationPredicate, float]:
    """All five relation beliefs of subject box ``s`` with respect to object box ``o``."""
    ix = max(0.0, min(s[2], o[2]) - max(s[0], o[0]))
    iy = max(0.0, min(s[3], o[3]) - max(s[1], o[1]))
    inter = ix * iy
    a_s = max(_area(s), 1e-6)
    w_o, h_o = max(o[2] - o[0], 1e-6), max(o[3] - o[1], 1e-6)
    diag_s = math.hypot(s[2] - s[0], s[3] - s[1])
    diag_o = math.hypot(w_o, h_o)
    cs = ((s[0] + s[2]) / 2, (s[1] + s[3]) / 2)
    co = ((o[0] + o[2]) / 2, (o[1] + o[3]) / 2)
    inside = inter / a_s
    near = math.exp(-math.hypot(cs[0] - co[0], cs[1] - co[1]) / max(0.5 * (diag_s + diag_o), 1e-6))
    dx = max(0.0, max(s[0], o[0]) - min(s[2], o[2]))
    dy = max(0.0, max(s[1], o[1]) - min(s[3], o[3]))
    gap_px = math.hypot(dx, dy)
    contacting = 1.0 if gap_px == 0.0 else math.exp(-gap_px / max(0.05 * diag_o, 1e-6))
    w_s = max(s[2] - s[0], 1e-6)
    if min(w_s, w_o) / max(w_s, w_o) >= 0.6:  # comparable widths: a lid on a box, a plate on a base
        off = (abs(s[0] - o[0]) + abs(s[2] - o[2])) / (2 * w_o)
        aligned = math.exp(-off / 0.05)
        above = cs[1] <= co[1]
        sep = max(0.0, o[1] - s[3]) if above else max(0.0, s[1] - o[3])
        gap = min(1.0, sep / max(0.1 * (s[3] - s[1]), 1e-6))
        gap = max(gap, 1.0 - ix / min(w_s, w_o))  # side by side: separated, not on it
    else:
        aligned = math.exp(-abs(cs[1] - co[1]) / (0.25 * h_o))
        gap = 0.0
    return {
        "inside": float(min(1.0, inside)),
        "aligned_with": float(aligned),
        "contacting": float(contacting),
        "near": float(near),
        "gap": float(gap),
    }


def scene_relations(
    detections: Iterable[Detection],
    depth: np.ndarray | None = None,
    pairs: Iterable[tuple[str, str]] | None = None,
) -> list[Relation]:
    """Relations between the best detection of each label.

    ``pairs`` restricts the (subject, object) label pairs (e.g. the KB claims' part/target); by default
    every ordered pair of distinct detected labels is related.
    """
    best: dict[str, Detection] = {}
    for d in detections:
        if d.label not in best or d.confidence > best[d.label].confidence:
            best[d.label] = d
    if pairs is None:
        wanted = [(a, b) for a in best for b in best if a != b]
    else:
        wanted = [(a, b) for a, b in dict.fromkeys(pairs) if a in best and b in best and a != b]
    out: list[Relation] = []
    for a, b in wanted:
        sa, sb = best[a], best[b]
        value = None
        if depth is not None:
            da, db = box_depth(depth, sa.box), box_depth(depth, sb.box)
            value = None if da is None or db is None else float(da - db)
        for pred, score in relation_scores(sa.box, sb.box).items():
            out.append(Relation(subject=a, predicate=pred, object=b, score=score, value=value))
    return out
