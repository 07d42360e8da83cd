"""The benchmark suite: every latency, throughput and growth figure of the product in one run.

What runs (all against real parts: the service in its own process, websocket clients, loopback
Zenoh, the shipped detector and STT, frames of a simulated operator session):

* ``speech_to_response_ms`` {p50, p95} from the last voiced sample of each shipped WAV, once with a
  10 fps frame stream beside the speech and once without (:mod:`clients.bench.service`);
* ``frame_to_claim_ms`` {p50, p95} from that 10 fps run;
* ``sustained_fps``: one session streams frames alone at rising rates; a rate is sustained while the
  service analyses at least 95% of the frames sent (counted in the session's trace);
* ``concurrent_sessions``: 1, 2, 4, 8 sessions at once, each with per-session latency and analysed fps;
* ``detector_batch_ms_per_image``: detector cost per image at batch sizes 1, 2, 4, 8
  (:mod:`clients.bench.batching`), what batching frames of several sessions buys;
* ``deficits``: deficit -> ViewDecision and deficit -> InspectionResult (:mod:`clients.bench.deficits`);
* ``selection_ms_by_candidates`` (:mod:`clients.bench.selection`);
* ``learning``: learning time against trace hours, the suite's own session traces repeated, and the
  fit's time against role-record count (10^2 to 10^5; ``clients.bench.learning``: the traces'
  records replicated into new sessions);
* ``profile``: cProfile top entries of the frame path (:mod:`clients.bench.profiling`).

``quick`` shrinks every section (fewer utterances, shorter streams, 1 and 2 sessions, fewer sizes)
for a smoke test: the same files and keys, numbers not comparable with a full run.
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from clients.bench.service import ServiceBenchConfig
from clients.bench.stats import summarize

__all__ = ["SuiteConfig", "run_suite"]

SUSTAINED_FRACTION = 0.95


@dataclass(frozen=True)
class SuiteConfig:
    out: Path
    quick: bool = False
    seed: int = 0
    task: Path | None = None  # default: the shipped gearbox KB

    def __post_init__(self) -> None:
        if self.seed < 0:
            raise ValueError(f"seed must be >= 0, got {self.seed}")

    @property
    def fps_rates(self) -> list[float]:
        return [5.0, 10.0] if self.quick else [5.0, 10.0, 15.0, 20.0, 30.0]

    @property
    def session_counts(self) -> list[int]:
        return [1, 2] if self.quick else [1, 2, 4, 8]

    @property
    def candidate_sizes(self) -> list[int]:
        return [6, 100, 1000] if self.quick else [6, 30, 100, 300, 1000, 3000, 10_000]

    @property
    def learn_hours(self) -> list[float]:
        return [0.01, 0.02] if self.quick else [0.05, 0.1, 0.25, 0.5]

    @property
    def learn_records(self) -> list[int]:
        return [100, 1000] if self.quick else [100, 1000, 10_000, 100_000]


def _new_traces(trace_dir: Path, before: set[str]) -> list[Path]:
    return sorted(p for p in trace_dir.glob("*.mcap") if p.name not in before)


def _analysed_fps(trace_dir: Path, before: set[str], seconds: float) -> list[float]:
    from clients.bench.load import analysed_frames_by_trace

    counts = analysed_frames_by_trace(trace_dir)
    return [round(counts[p.name] / seconds, 2) for p in _new_traces(trace_dir, before) if seconds > 0]


def _wait_closed(trace_dir: Path, before: set[str], expected: int, timeout_s: float = 30.0) -> None:
    """Sessions finish their traces after the socket closes: wait for the files (with a deadline)."""
    deadline = time.monotonic() + timeout_s
    while len(_new_traces(trace_dir, before)) < expected and time.monotonic() < deadline:
        time.sleep(0.1)
    time.sleep(0.5)  # the writer closes the file just after creating it; the reader copes with either


def run_suite(config: SuiteConfig, log: Callable[[str], None] = print) -> dict[str, Any]:
    """Run every section, write ``results.json``, ``report.md`` and the plots into ``config.out``."""
    from clients.bench.batching import measure_batching
    from clients.bench.deficits import measure_deficit_latency
    from clients.bench.load import run_sessions, session_summary
    from clients.bench.profiling import profile_frame_path
    from clients.bench.report import write_report
    from clients.bench.selection import measure_line_of_sight, measure_selection
    from clients.service_process import ServiceProcess
    from clients.sim import ensure_session
    from kb import shipped_task

    out = config.out
    out.mkdir(parents=True, exist_ok=True)
    task = config.task or shipped_task("gearbox")
    folder = ensure_session("demo", out / "sim", seed=config.seed)
    utterances = 2 if config.quick else None
    stream_s = 4.0 if config.quick else 12.0
    results: dict[str, Any] = {
        "quick": config.quick,
        "data": f"simulated gearbox cell, session 'demo' seed {config.seed}; shipped spoken WAVs",
        "machine": {"cpus": os.cpu_count(), "load_average_start": [round(x, 2) for x in os.getloadavg()]},
    }
    trace_dir = out / "traces"
    trace_dir.mkdir(parents=True, exist_ok=True)
    with ServiceProcess(task, trace_dir, out / "service.log") as svc:
        base = ServiceBenchConfig(url=svc.ws_url, session_folder=folder, rounds=1, utterances=utterances)
        log("speech -> response with a 10 fps frame stream ...")
        with_frames = run_sessions(base, 1).sessions[0]
        log("speech -> response without frames ...")
        without = run_sessions(replace(base, fps=0.0), 1).sessions[0]
        results["speech_to_response_ms"] = {
            "with_10fps_frames": summarize(with_frames.speech_to_response_ms),
            "without_frames": summarize(without.speech_to_response_ms),
        }
        results["frame_to_claim_ms"] = summarize(with_frames.frame_to_claim_ms)
        results["unanswered_utterances"] = with_frames.unanswered + without.unanswered

        log("sustained frame rate of one session ...")
        rates: list[dict[str, Any]] = []
        for fps in config.fps_rates:
            before = {p.name for p in trace_dir.glob("*.mcap")}
            cfg = replace(base, fps=fps, utterances=0, frames_only_s=stream_s)
            res = run_sessions(cfg, 1).sessions[0]
            _wait_closed(trace_dir, before, 1)
            analysed = _analysed_fps(trace_dir, before, res.duration_s)
            sent_fps = res.frames_sent / res.duration_s if res.duration_s else math.nan
            rates.append({"offered_fps": fps, "sent_fps": round(sent_fps, 2),
                          "analysed_fps": analysed[0] if analysed else None})  # fmt: skip
        sustained = [r["offered_fps"] for r in rates
                     if r["analysed_fps"] is not None and r["analysed_fps"] >= SUSTAINED_FRACTION * r["sent_fps"]]  # fmt: skip
        results["sustained_fps"] = {"by_rate": rates, "max_sustained_fps": max(sustained) if sustained else None,
                                    "rule": f"analysed >= {SUSTAINED_FRACTION:.0%} of sent"}  # fmt: skip

        log("concurrent sessions ...")
        conc: list[dict[str, Any]] = []
        conc_utt = 1 if config.quick else 4
        for n in config.session_counts:
            before = {p.name for p in trace_dir.glob("*.mcap")}
            load = run_sessions(replace(base, utterances=conc_utt), n, svc.proc.pid)
            _wait_closed(trace_dir, before, n)
            seconds = max(s.duration_s for s in load.sessions)
            conc.append({
                "sessions": n,
                "per_session": [session_summary(s) for s in load.sessions],
                "speech_to_response_ms_all": summarize([v for s in load.sessions for v in s.speech_to_response_ms]),
                "frame_to_claim_ms_all": summarize([v for s in load.sessions for v in s.frame_to_claim_ms]),
                "analysed_fps_per_session": _analysed_fps(trace_dir, before, seconds),
                "rss_mb_max": round(max(load.rss_mb), 1) if load.rss_mb else None,
            })  # fmt: skip
        results["concurrent_sessions"] = conc
    log("detector cost by batch size ...")
    results["detector_batch_ms_per_image"] = measure_batching(folder, runs=3 if config.quick else 20)
    results["detector_batch_ms_per_image_int8"] = measure_batching(
        folder, runs=3 if config.quick else 20, precision="int8"
    )
    results["detector_batch_ms_per_image_torch"] = measure_batching(
        folder, runs=3 if config.quick else 20, backend="torch", precision="float32"
    )
    log("deficit -> decision / result ...")
    results["deficits"] = measure_deficit_latency(2 if config.quick else 12, seed=config.seed)
    log("selection cost by candidate count ...")
    results["selection_ms_by_candidates"] = measure_selection(
        config.candidate_sizes, 5 if config.quick else 50, seed=config.seed
    )
    results["selection_ms_by_candidates_with_sight"] = measure_selection(
        config.candidate_sizes, 5 if config.quick else 50, seed=config.seed, line_of_sight=True
    )
    results["line_of_sight_ms"] = measure_line_of_sight(5 if config.quick else 50, seed=config.seed)
    log("learning time ...")
    results["learning"] = _learning(config, trace_dir, task)
    log("profile of the frame path ...")
    results["profile"] = {
        "path": "frame -> evidence (JPEG decode, detector, tracking, relations, role scores)",
        "frames": 20 if config.quick else 100,
        "top": profile_frame_path(folder, 20 if config.quick else 100),
    }
    results["machine"]["load_average_end"] = [round(x, 2) for x in os.getloadavg()]
    (out / "results.json").write_text(json.dumps(results, indent=2) + "\n")
    write_report(results, out)
    return results


def _learning(config: SuiteConfig, trace_dir: Path, task: Path) -> dict[str, Any]:
    """Learning wall time against trace hours (the suite's traces repeated to reach each size)."""
    out: dict[str, Any] = {}
    traces = [p for p in sorted(trace_dir.glob("*.mcap")) if p.stat().st_size > 0]
    try:
        from inspection.learn import LearningSettings, learn, load_kb_source
        from protocols.traces import trace_info

        durations = [trace_info(p).duration_s for p in traces]
        traces = [p for p, d in zip(traces, durations, strict=True) if d > 0]
        if not traces:
            raise RuntimeError("no session trace with a duration to learn from")
        per_trace = sum(d for d in durations if d > 0) / len(traces)
        kb = load_kb_source(str(task))
        rows = []
        for hours in config.learn_hours:
            n = max(1, round(hours * 3600 / per_trace))
            urls = [str(traces[i % len(traces)]) for i in range(n)]
            t0 = time.perf_counter()
            learn(urls, kb, LearningSettings(), scheduler="serial")
            rows.append({"trace_hours": round(n * per_trace / 3600, 4), "traces": n,
                         "seconds": round(time.perf_counter() - t0, 3)})  # fmt: skip
        out["by_trace_hours"] = {"available": True, "scheduler": "serial", "rows": rows}
    except Exception as exc:  # reported, never replaced by a made-up number
        out["by_trace_hours"] = {"available": False, "reason": f"{type(exc).__name__}: {exc}"}
        out["by_record_count"] = {"available": False, "reason": "no traces were learned from"}
        return out
    try:
        from clients.bench.learning import replicate_records, time_fit

        base = learn([str(p) for p in traces], kb, LearningSettings(), scheduler="serial").artifact.records
        fits = [time_fit(kb, replicate_records(base, n)).as_dict() for n in config.learn_records]
        out["by_record_count"] = {"available": True, "extracted_records": len(base), "rows": fits}
    except Exception as exc:  # reported, never replaced by a made-up number
        out["by_record_count"] = {"available": False, "reason": f"{type(exc).__name__}: {exc}"}
    return out
