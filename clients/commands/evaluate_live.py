"""``inspect-assist evaluate live --sessions N --seed S --duration D --out DIR [--speed X]``.

Renders N random simulated operator sessions (seeds S..S+N-1, plus any ``--named`` scenarios),
streams each through the real service in its own process (websocket, speech, perception, reasoning),
and scores each session's trace against the simulator's per-frame truth: ``DIR/live.json``,
``DIR/live.md`` and a timeline PNG per session under ``DIR/timelines``
(``clients.evaluation.live``). Usage errors exit 2, runtime failures 1, each with one line on stderr.

``--rescore RUN --config F --out DIR`` scores other settings on a finished run without streaming: its
traces are replayed offline (``replay trace``; by default on the recorded evidence and transcripts).
"""

from __future__ import annotations

from pathlib import Path
from typing import NoReturn

import typer

from clients.commands._output import EXIT_RUNTIME, EXIT_USAGE, command_group, err_console, fail

__all__ = ["app"]

app = command_group("Live claims against simulator truth.")


def _fail(message: str, code: int) -> NoReturn:
    fail(message, code)


@app.command("live")
def live(
    out: Path = typer.Option(..., "--out", help="Output folder (live.json, live.md, timelines/, traces/)."),
    sessions: int = typer.Option(10, "--sessions", min=0, max=1000, help="Random sessions to render."),
    seed: int = typer.Option(200, "--seed", help="Seed of the first random session."),
    duration: float = typer.Option(40.0, "--duration", min=6.0, max=600.0, help="Seconds per session."),
    speed: float = typer.Option(1.0, "--speed", min=0.1, max=20.0, help="Streaming speed (x real time)."),
    named: list[str] = typer.Option([], "--named", help="Also score this named scenario (repeatable)."),
    task_name: str | None = typer.Option(
        None, "--task", help="Task KB: shipped name or YAML file (default: the shipped gearbox)."
    ),
    rescore: Path | None = typer.Option(
        None, "--rescore", help="A finished run's folder: replay its traces offline instead of streaming."
    ),
    config: Path | None = typer.Option(
        None, "--config", help="With --rescore: replay settings YAML/JSON (trace_replay.ReplayOptions)."
    ),
) -> None:
    """Stream simulated sessions through the service and score them against ground truth."""
    from clients.commands._task import task_file
    from clients.evaluation.live import LiveEvalConfig, run_live_evaluation

    task = None if task_name is None else task_file(task_name)
    if rescore is not None:
        _rescore(rescore, out, config, task)
        return
    if config is not None:
        _fail("--config needs --rescore (a live run uses the service's settings)", EXIT_USAGE)
    if sessions == 0 and not named:
        _fail("nothing to evaluate: give --sessions > 0 or --named NAME", EXIT_USAGE)
    if task is not None and not task.is_file():
        _fail(f"{task}: no such task file", EXIT_USAGE)
    console = err_console()
    cfg = LiveEvalConfig(out=out.resolve(), sessions=sessions, seed=seed, duration_s=duration, speed=speed,
                         named=tuple(named), task=task.resolve() if task else None)  # fmt: skip
    try:
        result = run_live_evaluation(cfg, log=lambda m: console.print(m, markup=False))
    except (OSError, RuntimeError, ValueError) as exc:
        _fail(str(exc).splitlines()[0] if str(exc) else type(exc).__name__, EXIT_RUNTIME)
    print(result.md_path.read_text())
    print(f"wrote {result.json_path} and {result.md_path}")


def _rescore(run: Path, out: Path, config: Path | None, task: Path | None) -> None:
    import json

    import yaml
    from pydantic import ValidationError

    from clients.evaluation.live import rescore_run
    from clients.evaluation.trace_replay import ReplayOptions

    if not (run / "live.json").is_file():
        _fail(f"{run}: not an evaluate live run (no live.json)", EXIT_USAGE)
    settings: dict = {"evidence": "recorded", "speech": "recorded"}
    if config is not None:
        try:
            text = config.read_text(encoding="utf-8")
            loaded = json.loads(text) if config.suffix == ".json" else yaml.safe_load(text)
        except (OSError, ValueError, yaml.YAMLError) as exc:
            _fail(
                f"{config}: cannot read replay settings: {getattr(exc, 'strerror', None) or exc}",
                EXIT_RUNTIME,
            )
        if not isinstance(loaded, dict):
            _fail(f"{config}: replay settings must be a mapping", EXIT_USAGE)
        settings.update(loaded)
    try:
        options = ReplayOptions.model_validate(settings)
    except ValidationError as exc:
        problem = exc.errors(include_url=False)[0]
        _fail(f"replay settings: {'.'.join(str(p) for p in problem['loc'])}: {problem['msg']}", EXIT_USAGE)
    console = err_console()
    try:
        result = rescore_run(
            run.resolve(), out.resolve(), options, task, log=lambda m: console.print(m, markup=False)
        )
    except (OSError, RuntimeError, ValueError, KeyError) as exc:
        _fail(str(exc).splitlines()[0] if str(exc) else type(exc).__name__, EXIT_RUNTIME)
    print(result.md_path.read_text())
    print(f"wrote {result.json_path} and {result.md_path}")
