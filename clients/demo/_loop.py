"""The live loop of the demo: operator session -> service -> deficit -> robot worker -> result -> operator.

``stage_session`` renders the demo's operator session (``robot_check`` in
``clients/sim/worlds/gearbox_demo_sessions.yaml``: a claim whose deciding detail the operator's view
does not show). ``stage_loop`` starts ``inspect-assist serve`` (its own process, Zenoh peer on
loopback), then ``inspect-assist worker --robot sim`` (its own process, a peer connected to the
service and listening itself, shipped policy unless ``--policy`` names one), watches the site's Zenoh
traffic from a third peer connected to both (:class:`ZenohMonitor`), and streams the session over the real websocket with the glasses
client. It fails unless a deficit went out, the worker decided on it, the verify queryable re-checked
the acquired view and the result reached the operator as an ``inspection.result`` and a spoken
answer naming the robot. ``stage_trace_readback`` reads the session's MCAP trace back.
"""

from __future__ import annotations

import asyncio
import json
from pathlib import Path

import httpx
from rich.table import Table

from clients.demo._processes import WorkerProcess
from clients.demo._runner import DemoContext
from clients.demo._zenoh_monitor import ZenohMonitor
from clients.glasses import PlainView, SimSessionSource, StreamConfig, stream_recording
from clients.service_process import ServiceProcess, free_port
from protocols import KeySpace

__all__ = ["SCENARIO_FILE", "SESSION_NAME", "stage_loop", "stage_session", "stage_trace_readback"]

SESSION_NAME = "robot_check"
SCENARIO_FILE = Path(__file__).resolve().parents[1] / "sim" / "worlds" / "gearbox_demo_sessions.yaml"
ROBOT_ID = "arm1"


def stage_session(ctx: DemoContext) -> str:
    from clients.sim import load_world
    from clients.sim.scenarios import load_scenarios
    from clients.sim.session import SessionConfig, export_session

    folder = ctx.out / "sim" / SESSION_NAME
    if not (folder / "session.json").exists():
        world = load_world()
        scenario = load_scenarios(world, SCENARIO_FILE)[SESSION_NAME]
        cfg = SessionConfig(seed=ctx.seed, fps=ctx.options.session_fps)
        export_session(world, scenario, ctx.out / "sim", cfg)
    source = SimSessionSource(folder)
    ctx.values["session_folder"] = str(folder)
    return (
        f"simulated session {source.name!r} (seed {ctx.seed}): {source.duration_s:.1f} s, "
        f"{len(source.dialogue)} spoken turns"
    )


def _robot_scene(ctx: DemoContext) -> Path:
    """The operator's assembly at the end of the session (``truth.jsonl``), for the simulated cell to
    render: the robot inspects the operator's workpiece, not a drawn setup. The demo session's
    assembly is settled before its first deficit, so its final state is the state the robot sees."""
    rows = (Path(ctx.values["session_folder"]) / "truth.jsonl").read_text().splitlines()
    last = json.loads(next(r for r in reversed(rows) if r.strip()))
    parts = {p: s for p, s in last.get("parts", {}).items() if s != "in_hand"}  # held parts: not on the cell
    path = ctx.out / "robot_scene.json"
    path.write_text(json.dumps({"parts": parts}, indent=1) + "\n")
    return path


def _worker_args(ctx: DemoContext, service: ServiceProcess) -> list[str]:
    args = [
        "--robot", "sim", "--site", service.site, "--robot-id", ROBOT_ID, "--task", str(ctx.task_file),
        "--zenoh-mode", "peer", "--zenoh-connect", service.zenoh_endpoint, "--sim-state", str(_robot_scene(ctx)),
    ]  # fmt: skip
    if ctx.options.policy is not None:
        args += ["--policy", str(ctx.options.policy)]
    return args


def stage_loop(ctx: DemoContext) -> str:
    source = SimSessionSource(Path(ctx.values["session_folder"]))
    service = ServiceProcess(ctx.task_file, ctx.out / "traces", ctx.out / "service.log").start()
    worker: WorkerProcess | None = None
    monitor: ZenohMonitor | None = None
    try:
        worker_endpoint = f"tcp/127.0.0.1:{free_port()}"
        monitor = ZenohMonitor([service.zenoh_endpoint, worker_endpoint], KeySpace(service.site))
        args = [*_worker_args(ctx, service), "--zenoh-listen", worker_endpoint]
        worker = WorkerProcess(args, ctx.out / "worker.log").start()
        config = StreamConfig(url=service.ws_url, speed=1.0, task=source.task, settle_s=5.0)
        result = asyncio.run(
            stream_recording(source.items(), config, source.intrinsics, on_event=PlainView(ctx.console))
        )
        (ctx.out / "metrics.txt").write_text(httpx.get(f"{service.http_url}/metrics", timeout=5.0).text)
    finally:
        if worker is not None:
            worker.stop()
        service.stop()
        if monitor is not None:
            monitor.close()
    assert monitor is not None
    _print_dialogue(ctx, result)
    _print_claims(ctx, result.of_type("claim.state"))
    _print_robot(ctx, monitor)
    finals = result.of_type("transcript.final")
    responses = result.of_type("response")
    intents = result.of_type("intent")
    results = result.of_type("inspection.result")
    errors = result.of_type("error")
    robot_answers = [r.text for r in responses if r.text.startswith("The robot checked")]
    ctx.values.update(
        session=result.session,
        trace=str(ctx.out / "traces" / f"{result.session}.mcap"),
        utterances=[{"heard": f.text, "intent": _intent_of(intents, f.utterance_id)} for f in finals],
        responses=[{"kind": r.kind, "text": r.text, "utterance_id": r.utterance_id} for r in responses],
        claims=_final_claims(result.of_type("claim.state")),
        deficits=[{"claim": d.claim, "reason": d.reason, "missing_roles": sorted(d.missing_roles)}
                  for d in monitor.deficits],
        decisions=[{"claim": d.claim, "action": d.action, "view": d.view_id, "reason": d.reason}
                   for d in monitor.decisions],
        results_on_zenoh=[{"claim": r.claim, "view": r.view_id, "state": r.state} for r in monitor.results],
        results_at_operator=[{"claim": e.result.claim, "view": e.result.view_id, "state": e.result.state}
                             for e in results],
        robot_answers=robot_answers,
        errors=[e.code for e in errors],
    )  # fmt: skip
    spoken = [d for d in source.dialogue if d.get("wav")]
    problems = []
    if len(finals) < len(spoken):
        problems.append(f"{len(spoken)} spoken turns but only {len(finals)} transcripts")
    answered = {r.utterance_id for r in responses if r.utterance_id is not None}
    if unanswered := [f.text for f in finals if f.utterance_id not in answered]:
        problems.append(f"utterances without a response: {unanswered}")
    if errors:
        problems.append(f"the service reported errors: {[e.code for e in errors]}")
    if not monitor.deficits:
        problems.append("no claim deficit crossed Zenoh")
    if not monitor.decisions:
        problems.append("the worker published no view decision")
    if not results:
        problems.append("no inspection.result reached the operator")
    if not robot_answers:
        problems.append("no spoken answer about the robot's check reached the operator")
    if problems:
        raise RuntimeError("; ".join(problems))
    return (
        f"session {result.session}: {len(finals)} utterances, {len(responses)} responses, "
        f"{len(monitor.deficits)} deficits, {len(monitor.decisions)} robot decisions, "
        f"{len(results)} results at the operator; robot said: {robot_answers[0]!r}"
    )


def _intent_of(intents, utterance_id: int | None) -> str | None:
    return next((i.name for i in intents if i.utterance_id == utterance_id), None)


def _final_claims(claims) -> dict[str, dict[str, str | None]]:
    """Each claim's last shown state and what set it (vision, operator, robot)."""
    last: dict[str, dict[str, str | None]] = {}
    for c in claims:
        last[c.claim] = {"state": str(c.state), "source": c.source}
    return last


def _print_dialogue(ctx: DemoContext, result) -> None:
    by_uid: dict[int, dict] = {}
    for r in result.events:
        e = r.event
        uid = getattr(e, "utterance_id", None)
        if uid is None:
            continue
        row = by_uid.setdefault(uid, {})
        if e.type == "transcript.final":
            row["heard"] = e.text
        elif e.type == "intent":
            row["intent"] = e.name
        elif e.type == "response" and "response" not in row:
            row["response"] = e.text
            row["total"] = e.latency.total_ms
    table = Table(title="dialogue (latency: speech end -> response, ms)")
    for col in ("heard", "intent", "response", "ms"):
        table.add_column(col, overflow="fold")
    for row in by_uid.values():
        total = row.get("total")
        table.add_row(
            row.get("heard", "-"), row.get("intent", "-"), row.get("response", "-"),
            f"{total:.0f}" if total is not None else "-",
        )  # fmt: skip
    ctx.console.print(table)


def _print_claims(ctx: DemoContext, claims) -> None:
    table = Table(title="claim timeline")
    for col in ("t (s)", "claim", "state", "set by", "g+", "g-"):
        table.add_column(col)
    t0 = min((c.t_ns for c in claims if c.t_ns), default=0)
    for c in claims:
        when = f"{(c.t_ns - t0) / 1e9:.1f}" if c.t_ns else "label"  # labels carry no frame time
        table.add_row(
            when, c.claim, f"{c.previous or '-'} -> {c.state}", c.source or "-",
            f"{c.g_plus:.2f}", f"{c.g_minus:.2f}",
        )  # fmt: skip
    ctx.console.print(table)


def _print_robot(ctx: DemoContext, monitor: ZenohMonitor) -> None:
    table = Table(title="robot loop on Zenoh (deficit -> decision -> re-verification)")
    for col in ("claim", "missing roles", "decision", "view", "result"):
        table.add_column(col, overflow="fold")
    for d in monitor.deficits:
        dec = next((x for x in monitor.decisions if x.deficit_id == d.deficit_id), None)
        res = next((x for x in monitor.results if x.deficit_id == d.deficit_id), None)
        table.add_row(
            d.claim, ", ".join(sorted(d.missing_roles)), dec.action if dec else "-",
            (dec.view_id or "-") if dec else "-", str(res.state) if res else "-",
        )  # fmt: skip
    ctx.console.print(table)


def stage_trace_readback(ctx: DemoContext) -> str:
    """Read the session's trace back: it must be complete and hold the robot's result."""
    from mcap.reader import make_reader

    from protocols import Topic
    from protocols.traces import trace_info

    path = Path(ctx.values["trace"])
    info = trace_info(path)
    if not info.complete:
        raise RuntimeError(f"the trace is not a complete MCAP file ({info.stop_reason})")
    with path.open("rb") as f:
        n = sum(1 for _ in make_reader(f).iter_messages())
    if n != info.message_count or n == 0:
        raise RuntimeError(f"the mcap reader saw {n} messages, the scan {info.message_count}")
    counts = {ch.topic: ch.count for ch in info.channels}
    for topic in (Topic.INSPECTION_DEFICIT, Topic.INSPECTION_RESULT):
        if counts.get(topic.value, 0) == 0:
            raise RuntimeError(f"the trace holds no {topic.value} message")
    return f"{path.name}: {n} messages on {len(info.channels)} channels, complete ({info.size_bytes / 1e6:.1f} MB)"
