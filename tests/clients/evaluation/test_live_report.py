"""live.json / live.md from hand-made scores: the confusion travels into both."""

from __future__ import annotations

import json
from pathlib import Path

from clients.evaluation.live import write_report
from clients.evaluation.live_scoring import ClaimTruth, ShownState, TruthFrame, score_session

SUP, CON, INS = "supported", "contradicted", "insufficient"


def test_report_says_where_agreement_is_lost(tmp_path: Path) -> None:
    frames = [TruthFrame(float(i), {"a": ClaimTruth(SUP, SUP), "b": ClaimTruth(CON, CON)}) for i in range(4)]
    shown = [ShownState(2.0, "a", SUP)]  # a "can't tell" for 2 frames; b never decided
    score = score_session("s", frames, shown, [], [], [("S1", ["a"]), ("S2", ["b"])])
    result = write_report(tmp_path, [score], {}, {"seeds": [7], "duration_s": 4.0, "speed": 1.0})
    doc = json.loads(result.json_path.read_text())
    assert doc["pooled_confusion"]["all"] == {
        "contradicted>insufficient": 4,
        "supported>insufficient": 2,
        "supported>supported": 2,
    }
    assert doc["sessions"]["s"]["confusion"]["b"] == {"contradicted>insufficient": 4}
    md = result.md_path.read_text()
    assert "Where agreement is lost" in md
    row_b = next(line for line in md.splitlines() if line.startswith("| b |"))
    assert "0.500" in row_b and row_b.rstrip().endswith("0.000 |")  # 4 of 8 frames; b agrees never
    row_all = next(line for line in md.splitlines() if line.startswith("| **all** |"))
    assert row_all.rstrip().endswith("0.250 |")
