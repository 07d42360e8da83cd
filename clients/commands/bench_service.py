"""``inspect-assist bench service``: end-to-end speech and vision latency of the running service."""

from __future__ import annotations

import asyncio
from pathlib import Path

import typer
from rich.table import Table

from clients.commands._output import out_console

__all__ = ["register"]


def bench_service(
    out: Path = typer.Option(Path("runs/bench_service"), help="Run folder (service log, traces, results)."),
    task: Path | None = typer.Option(None, help="Task knowledge base (default: the shipped gearbox KB)."),
    rounds: int = typer.Option(2, min=1, help="How many times every shipped WAV is played."),
    fps: float = typer.Option(10.0, min=0.5, help="Frame rate of the concurrent JPEG stream."),
    no_vision: bool = typer.Option(False, "--no-vision", help="Stream no frames (speech alone)."),
    seed: int = typer.Option(0, help="Seed of the simulated session whose frames are streamed."),
) -> None:
    """Speech end -> response and frame -> claim.state, p50/p95, with the service in its own process."""
    import json

    from clients.bench.service import ServiceBenchConfig, ServiceBenchResult, run_service_bench
    from clients.service_process import ServiceProcess

    console = out_console()
    from clients.sim import ensure_session
    from kb import shipped_task

    task = task or shipped_task("gearbox")
    folder = ensure_session("demo", out / "sim", seed=seed)
    extra = ["--no-vision"] if no_vision else []
    with ServiceProcess(task, out / "traces", out / "service.log", extra_args=extra) as svc:
        config = ServiceBenchConfig(
            url=svc.ws_url, session_folder=folder, rounds=rounds, fps=0.0 if no_vision else fps
        )
        result: ServiceBenchResult = asyncio.run(run_service_bench(config))
    s50, s95 = result.percentiles(result.speech_to_response_ms)
    v50, v95 = result.percentiles(result.frame_to_claim_ms)
    srv50, srv95 = result.percentiles(result.server_latency_ms)
    table = Table(title=f"service latency ({'speech only' if no_vision else f'{fps:g} fps frames + speech'})")
    for col in ("measure", "n", "p50 ms", "p95 ms", "target p50"):
        table.add_column(col)
    table.add_row(
        "true speech end -> response",
        str(len(result.speech_to_response_ms)),
        f"{s50:.0f}",
        f"{s95:.0f}",
        "500",
    )
    table.add_row(
        "  (server: stop detected -> response)",
        str(len(result.server_latency_ms)),
        f"{srv50:.0f}",
        f"{srv95:.0f}",
        "",
    )
    table.add_row(
        "frame sent -> claim.state", str(len(result.frame_to_claim_ms)), f"{v50:.0f}", f"{v95:.0f}", "100"
    )
    console.print(table)
    console.print(
        f"utterances {result.utterances}, unanswered {result.unanswered}, frames sent {result.frames_sent}, "
        f"errors {sorted(set(result.errors)) or 'none'}",
        markup=False,
    )
    out.mkdir(parents=True, exist_ok=True)
    (out / "bench_service.json").write_text(
        json.dumps(
            {
                "speech_to_response_ms": {"p50": s50, "p95": s95, "n": len(result.speech_to_response_ms)},
                "server_stop_to_response_ms": {"p50": srv50, "p95": srv95},
                "frame_to_claim_state_ms": {"p50": v50, "p95": v95, "n": len(result.frame_to_claim_ms)},
                "utterances": result.utterances,
                "unanswered": result.unanswered,
                "frames_sent": result.frames_sent,
                "fps": 0 if no_vision else fps,
            },
            indent=2,
        )
    )


def register(root: typer.Typer) -> None:
    from clients.commands.bench import app as bench_app

    bench_app.command("service")(bench_service)
