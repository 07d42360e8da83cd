"""``inspect-assist bench --quick``: the suite writes its files with every key and finite numbers.

Timing is never asserted; the test checks that every figure the report promises was measured (or is
explicitly marked not available) and that the plots are PNG files.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[3]


def _finite(summary: dict) -> bool:
    return summary["n"] > 0 and all(math.isfinite(summary[k]) for k in ("p50", "p95"))


@pytest.mark.timeout(1500)
def test_quick_suite_writes_results_report_and_plots(tmp_path: Path) -> None:
    out = tmp_path / "bench-out"
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    proc = subprocess.run(
        [sys.executable, "-m", "clients.cli", "bench", "--quick", "--out", str(out)],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=1400,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    results = json.loads((out / "results.json").read_text())
    assert results["quick"] is True and "seed 0" in results["data"]
    assert _finite(results["speech_to_response_ms"]["with_10fps_frames"])
    assert _finite(results["speech_to_response_ms"]["without_frames"])
    assert _finite(results["frame_to_claim_ms"])
    rates = results["sustained_fps"]["by_rate"]
    assert [r["offered_fps"] for r in rates] == [5.0, 10.0]
    assert all(r["analysed_fps"] is not None and r["analysed_fps"] > 0 for r in rates)
    conc = results["concurrent_sessions"]
    assert [c["sessions"] for c in conc] == [1, 2]
    for c in conc:
        assert len(c["per_session"]) == c["sessions"] == len(c["analysed_fps_per_session"])
        assert c["rss_mb_max"] > 0
    assert _finite(results["deficits"]["deficit_to_view_decision_ms"])
    assert _finite(results["deficits"]["deficit_to_inspection_result_ms"])
    assert list(results["detector_batch_ms_per_image"]) == ["1", "2", "4", "8"]
    assert all(_finite(s) for s in results["detector_batch_ms_per_image"].values())
    assert list(results["detector_batch_ms_per_image_torch"]) == ["1", "2", "4", "8"]
    assert list(results["detector_batch_ms_per_image_int8"]) == ["1", "2", "4", "8"]
    assert list(results["selection_ms_by_candidates"]) == ["6", "100", "1000"]
    assert all(_finite(s) for s in results["selection_ms_by_candidates"].values())
    learning = results["learning"]
    records = learning["by_record_count"]
    assert records["available"] is True, records
    assert [r["records"] for r in records["rows"]] == [100, 1000]
    assert all(r["total_s"] > 0 and r["sessions"] >= 1 for r in records["rows"])
    hours = learning["by_trace_hours"]
    assert hours["reason"] if not hours["available"] else all(r["seconds"] > 0 for r in hours["rows"])
    assert results["profile"]["top"] and all(r["calls"] > 0 for r in results["profile"]["top"])
    report = (out / "report.md").read_text()
    assert "## Where the time goes" in report and "## Selection cost by candidate count" in report
    for name in (
        "fps_sustained.png",
        "concurrent_sessions.png",
        "detector_batching.png",
        "selection_by_candidates.png",
    ):
        assert (out / name).read_bytes()[:4] == b"\x89PNG", name
