"""``evaluate live``: simulated operator sessions streamed through the real service, scored on truth.

For each session: render it with the simulator (``clients.sim``), stream its frames, poses and audio
through ``inspect-assist serve`` (its own process, the real websocket, real speech) with the glasses
client, read the session's MCAP trace back and score it against ``truth.jsonl``
(``live_scoring``). One service process serves all sessions in turn. Writes ``OUT/live.json``
(per session and pooled), ``OUT/live.md`` (the table) and ``OUT/timelines/NAME.png``.

With ``replay`` options given, the traces are not streamed again but re-run offline through
``trace_replay`` (how a new operating point is scored on recorded sessions).
"""

from __future__ import annotations

import asyncio
import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict, Field

from assistant.reasoning import ReasoningConfig
from clients.evaluation.identity_probe import probe_identity
from clients.evaluation.live_scoring import STATES, SessionScore, pool_scores, score_session
from clients.evaluation.live_trace import read_timelines, read_truth
from clients.evaluation.timeline_plot import plot_session_timeline
from kb import TaskKB, load_kb, shipped_task

__all__ = [
    "LiveEvalConfig",
    "LiveEvalResult",
    "render_markdown",
    "rescore_run",
    "run_live_evaluation",
    "score_trace",
]

_TARGETS = (
    ("false_support", "<= 0.01 in every session"),
    ("observable_agreement", ">= 0.85"),
    ("proposal_changes_per_min", "<= 1.5 x true changes"),
    ("false_assertions", "0"),
    ("identity_accuracy", ">= 0.9"),
    ("state_latency_p50_s", "<= 1.0 s"),
)


class LiveEvalConfig(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    out: Path
    sessions: int = Field(default=10, ge=0, le=1000)
    seed: int = 200
    duration_s: float = Field(default=40.0, gt=5.0, le=600.0)
    speed: float = Field(default=1.0, gt=0.0, le=20.0)
    named: tuple[str, ...] = ()  # named scenarios of the world file, scored beside the random ones
    task: Path | None = None
    service_args: tuple[str, ...] = ()


@dataclass
class LiveEvalResult:
    scores: list[SessionScore]
    pooled: SessionScore
    traces: dict[str, Path]
    json_path: Path
    md_path: Path


def score_trace(
    trace: Path,
    folder: Path,
    kb: TaskKB,
    name: str,
    png: Path | None = None,
    reasoning: ReasoningConfig | None = None,
) -> SessionScore:
    """Score one trace against one rendered session folder (and draw its timeline); ``reasoning``
    is the preset the trace was made with, for the identity probe (``identity_probe``)."""
    step_claims = [(s.id, list(s.claims)) for s in kb.steps]
    frames = read_truth(folder)
    tl = read_timelines(trace, kb)
    score = score_session(name, frames, tl.shown, tl.proposals, tl.utterances, step_claims)
    probe = probe_identity(trace, frames, kb, reasoning)
    score = replace(
        score,
        probe_carrying_frames=probe.carrying_frames, probe_carrying_named=probe.carrying_named,
        probe_carrying_correct=probe.carrying_correct, probe_idle_frames=probe.idle_frames,
        probe_idle_named=probe.idle_named, probe_idle_correct=probe.idle_correct,
    )  # fmt: skip
    if png is not None:
        labels = {c.id: c.id for c in kb.claims}
        plot_session_timeline(png, f"{name} ({trace.name})", frames, tl.shown, tl.proposals, tl.utterances,
                              step_claims, labels)  # fmt: skip
    return score


def _render(cfg: LiveEvalConfig, log: Callable[[str], None]) -> list[tuple[str, Path, int]]:
    from clients.sim import render_session

    sim_dir = cfg.out / "sim"
    jobs = [(f"random_{cfg.seed + i}", cfg.seed + i, True) for i in range(cfg.sessions)]
    jobs += [(name, cfg.seed, False) for name in cfg.named]
    out: list[tuple[str, Path, int]] = []
    for name, seed, random in jobs:
        folder = sim_dir / name
        if not (folder / "truth.jsonl").exists():
            log(f"rendering {name} (seed {seed})")
            render_session(name, sim_dir, seed=seed, random=random, duration_s=cfg.duration_s)
        out.append((name, folder, seed))
    return out


def _stream_all(
    cfg: LiveEvalConfig, sessions: Sequence[tuple[str, Path, int]], task: Path, log: Callable[[str], None]
) -> dict[str, Path]:
    from clients.glasses import SimSessionSource, StreamConfig, stream_recording
    from clients.service_process import ServiceProcess

    traces: dict[str, Path] = {}
    trace_dir = cfg.out / "traces"
    service = ServiceProcess(task, trace_dir, cfg.out / "service.log", site="evaluation",
                             extra_args=list(cfg.service_args)).start()  # fmt: skip
    try:
        for name, folder, _seed in sessions:
            source = SimSessionSource(folder)
            log(f"streaming {name} ({source.duration_s:.0f} s at speed {cfg.speed:g})")
            config = StreamConfig(url=service.ws_url, speed=cfg.speed, task=source.task)
            result = asyncio.run(stream_recording(source.items(), config, source.intrinsics))
            traces[name] = trace_dir / f"{result.session}.mcap"
    finally:
        service.stop()
    return traces


def run_live_evaluation(cfg: LiveEvalConfig, log: Callable[[str], None] = lambda _: None) -> LiveEvalResult:
    """Render, stream, score and report (module docstring)."""
    task = cfg.task or shipped_task("gearbox")
    kb = load_kb(task)
    cfg.out.mkdir(parents=True, exist_ok=True)
    sessions = _render(cfg, log)
    traces = _stream_all(cfg, sessions, task, log)
    scores = [
        score_trace(traces[name], folder, kb, name, cfg.out / "timelines" / f"{name}.png")
        for name, folder, _ in sessions
    ]
    return write_report(cfg.out, scores, traces, {"command": "evaluate live", **_settings(cfg)})


def rescore_run(
    run: Path, out: Path, options: Any, task: Path | None = None, log: Callable[[str], None] = lambda _: None
) -> LiveEvalResult:
    """Re-run a finished ``evaluate live`` run's traces offline with other settings and score them.

    ``options`` is a ``trace_replay.ReplayOptions``; the new traces go to ``out/traces``.
    """
    from clients.evaluation.trace_replay import load_recording, replay_recording

    kb = load_kb(task or shipped_task("gearbox"))
    doc = json.loads((Path(run) / "live.json").read_text())
    classifier = None
    if options.intent_classifier:  # one encoder for every replayed trace
        from assistant.speech.intents import IntentClassifier

        classifier = IntentClassifier.shipped(options.intent_head)
    out.mkdir(parents=True, exist_ok=True)
    scores: list[SessionScore] = []
    traces: dict[str, Path] = {}
    for name, row in doc["sessions"].items():
        log(f"replaying {name}")
        new = out / "traces" / f"{name}.mcap"
        replay_recording(load_recording(Path(row["trace"])), kb, new, options, classifier=classifier)
        traces[name] = new
        folder = Path(run) / "sim" / name
        png = out / "timelines" / f"{name}.png"
        scores.append(score_trace(new, folder, kb, name, png, options.reasoning))
    settings = {**doc["settings"], "command": "evaluate live --rescore", "rescored_from": str(run),
                "replay": options.model_dump(mode="json")}  # fmt: skip
    return write_report(out, scores, traces, settings)


def _settings(cfg: LiveEvalConfig) -> dict[str, Any]:
    return {
        "sessions": cfg.sessions, "seed": cfg.seed, "seeds": [cfg.seed + i for i in range(cfg.sessions)],
        "duration_s": cfg.duration_s, "speed": cfg.speed, "named": list(cfg.named),
        "task": str(cfg.task) if cfg.task else "gearbox (shipped)",
    }  # fmt: skip


def write_report(
    out: Path, scores: list[SessionScore], traces: dict[str, Path], settings: dict[str, Any]
) -> LiveEvalResult:
    pooled = pool_scores(scores) if scores else None
    doc = {
        "settings": settings,
        "pooled": pooled.metrics() if pooled else None,
        "pooled_confusion": pooled.confusion_json() if pooled else None,
        "sessions": {s.name: {**s.metrics(), "trace": str(traces.get(s.name, "")),
                              "per_claim_agreement": s.per_claim_agreement,
                              "confusion": s.confusion_json()} for s in scores},
    }  # fmt: skip
    json_path = Path(out) / "live.json"
    json_path.write_text(json.dumps(doc, indent=1))
    md_path = Path(out) / "live.md"
    md_path.write_text(render_markdown(scores, pooled, settings))
    assert pooled is not None
    return LiveEvalResult(scores, pooled, traces, json_path, md_path)


def _fmt(v: object, digits: int = 3) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.{digits}f}"
    return str(v)


def _disagreement_table(pooled: SessionScore) -> list[str]:
    """Where agreement is lost: each claim's claim-frames by (observable, shown) where they differ,
    as a share of all claim-frames of the run."""
    total = pooled.claim_frames or 1
    pairs = [(o, s) for o in STATES for s in STATES if o != s]
    short = {"supported": "sup", "contradicted": "con", "insufficient": "can't tell"}
    head = " | ".join(f"{short[o]} > {short[s]}" for o, s in pairs)
    lines = [
        "Where agreement is lost (share of all claim-frames, observable > shown; agreement within "
        "the claim):",
        "",
        f"| claim | {head} | agreement |",
        "|---|" + "---|" * (len(pairs) + 1),
    ]
    for claim in sorted(pooled.confusion):
        table = pooled.confusion[claim]
        n = sum(table.values()) or 1
        agree = sum(v for (o, s), v in table.items() if o == s) / n
        cells = " | ".join(f"{table.get(p, 0) / total:.3f}" for p in pairs)
        lines.append(f"| {claim} | {cells} | {agree:.3f} |")
    both = pooled.confusion_pooled()
    cells = " | ".join(f"{both.get(p, 0) / total:.3f}" for p in pairs)
    lines.append(f"| **all** | {cells} | {pooled.agreeing_frames / total:.3f} |")
    return lines


def render_markdown(
    scores: Sequence[SessionScore], pooled: SessionScore | None, settings: dict[str, Any]
) -> str:
    """The live.md table: one row per session, then the pooled row, then the targets."""
    cols = (
        ("false_support", "false sup."), ("false_contradiction", "false con."),
        ("observable_agreement", "obs. agree"), ("proposal_changes_per_min", "prop. ch/min"),
        ("true_step_changes_per_min", "true ch/min"), ("state_latency_p50_s", "lat. p50 s"),
        ("state_latency_p95_s", "lat. p95 s"), ("latency_samples", "lat. n"),
        ("false_assertions", "false assert."), ("identity_accuracy", "identity acc."),
        ("identity_named", "id. n"),
    )  # fmt: skip
    seeds = settings.get("seeds")
    lines = [
        "# Live assistant against simulator truth",
        "",
        f"Simulated gearbox cell, random operator sessions (seeds {seeds[0]}-{seeds[-1]}), "
        f"{settings.get('duration_s')} s each, streamed at speed {settings.get('speed')} through the real "
        "service; named sessions: " + (", ".join(settings.get("named") or []) or "none") + "."
        if seeds
        else f"Sessions: {', '.join(s.name for s in scores)}.",
        "",
        "| session | " + " | ".join(c[1] for c in cols) + " |",
        "|---|" + "---|" * len(cols),
    ]
    rows = [*scores, *([pooled] if pooled is not None else [])]
    for s in rows:
        m = s.metrics()
        name = f"**{s.name}**" if s is pooled else s.name
        lines.append(f"| {name} | " + " | ".join(_fmt(m[k]) for k, _ in cols) + " |")
    if pooled is not None:
        worst = max((s.metrics()["false_support"] or 0.0) for s in scores)
        m = pooled.metrics()
        ratio = (
            m["proposal_changes_per_min"] / m["true_step_changes_per_min"]
            if m["true_step_changes_per_min"]
            else None
        )
        lines += [
            "",
            "Targets (pooled unless stated): "
            + "; ".join(f"{k} {t}" for k, t in _TARGETS)
            + f". Worst session false support: {worst:.3f}; proposal / true changes: {_fmt(ratio, 2)}.",
            "",
            "Identity asked after every frame (identity_probe): while a part is carried "
            f"{_fmt(m['identity_probe_carrying'])} of {m['identity_probe_carrying_named']} named answers "
            f"({m['identity_probe_carrying_frames']} frames), with nothing carried "
            f"{_fmt(m['identity_probe_idle'])} of {m['identity_probe_idle_named']} "
            f"({m['identity_probe_idle_frames']} frames).",
        ]
    if pooled is not None:
        lines += ["", *_disagreement_table(pooled)]
    lines += [
        "",
        "Definitions: clients/evaluation/live_scoring.py. Latency counts only changes that became "
        "observable; missed and unobservable changes are in live.json.",
        "",
    ]
    return "\n".join(lines)
