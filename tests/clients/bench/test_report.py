"""The report's growth exponent, and a report with plots written from a results dict."""

from __future__ import annotations

from pathlib import Path

import pytest

from clients.bench.report import growth_exponent, write_report


def test_growth_exponent_of_linear_flat_and_degenerate_curves() -> None:
    assert growth_exponent([10, 100, 1000], [1.0, 10.0, 100.0]) == pytest.approx(1.0)
    assert growth_exponent([10, 1000], [5.0, 5.0]) == pytest.approx(0.0)
    assert growth_exponent([10], [1.0]) is None
    assert growth_exponent([10, 100], [0.0, 0.0]) is None


def _summary(p50: float | None) -> dict:
    return {"p50": p50, "p95": None if p50 is None else p50 * 2, "n": 0 if p50 is None else 3}


def _results(learning: dict) -> dict:
    """A complete results document with the given learning section."""
    return {
        "quick": True,
        "data": "simulated cell, seed 0",
        "machine": {"cpus": 2, "load_average_start": [1.0, 1.0, 1.0], "load_average_end": [2.0, 1.0, 1.0]},
        "speech_to_response_ms": {"with_10fps_frames": _summary(400.0), "without_frames": _summary(None)},
        "frame_to_claim_ms": _summary(40.0),
        "sustained_fps": {"by_rate": [{"offered_fps": 5.0, "sent_fps": 5.0, "analysed_fps": 4.9}],
                          "max_sustained_fps": 5.0, "rule": "analysed >= 95% of sent"},
        "concurrent_sessions": [{"sessions": 1, "per_session": [{"speech_to_response_ms": _summary(300.0)}],
                                 "speech_to_response_ms_all": _summary(300.0), "frame_to_claim_ms_all": _summary(45.0),
                                 "analysed_fps_per_session": [9.0], "rss_mb_max": 800.0}],
        "deficits": {"deficit_to_view_decision_ms": _summary(60.0), "deficit_to_inspection_result_ms": _summary(250.0)},
        "detector_batch_ms_per_image": {"1": _summary(30.0), "8": _summary(15.0)},
        "selection_ms_by_candidates": {"6": _summary(0.1), "1000": _summary(1.0)},
        "learning": learning,
        "profile": {"path": "frame path", "frames": 3, "top": [{"function": "f.py:1(g)", "calls": 3,
                    "cumulative_ms_per_frame": 10.0, "own_ms_per_frame": 1.0}]},
    }  # fmt: skip


def test_report_names_missing_figures_and_writes_every_plot(tmp_path: Path) -> None:
    results = _results({"by_record_count": {"available": False, "reason": "no knob"},
                        "by_trace_hours": {"available": False, "reason": "no traces"}})  # fmt: skip
    plots = write_report(results, tmp_path)
    assert [p.name for p in plots] == [
        "fps_sustained.png",
        "concurrent_sessions.png",
        "detector_batching.png",
        "selection_by_candidates.png",
    ]
    for p in plots:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    text = (tmp_path / "report.md").read_text()
    assert "| speech end -> response, no frames | 0 | n/a | n/a |" in text
    assert "By trace hours: not available (no traces)" in text
    assert "candidates^0.45 from 6 to 1000" in text  # log(1.0 / 0.1) / log(1000 / 6)


def test_report_tables_and_plots_learning_by_record_count(tmp_path: Path) -> None:
    rows = [
        {"records": n, "sessions": n // 10, "calibrate_requirements_s": t * 0.6, "calibrate_kernel_s": t * 0.3,
         "fit_s": t * 0.1, "total_s": t}
        for n, t in ((100, 0.01), (1000, 0.1), (10_000, 1.0))
    ]  # fmt: skip
    results = _results({"by_record_count": {"available": True, "extracted_records": 107, "rows": rows},
                        "by_trace_hours": {"available": False, "reason": "no traces"}})  # fmt: skip
    plots = write_report(results, tmp_path)
    assert "learning_by_record_count.png" in [p.name for p in plots]
    assert (tmp_path / "learning_by_record_count.png").read_bytes()[:4] == b"\x89PNG"
    text = (tmp_path / "report.md").read_text()
    assert "| 10000 | 1000 | 0.6 | 0.3 | 0.1 | 1 |" in text and "Growth: time ~ records^1." in text
