"""``inspect-assist bench ...``: latency benchmarks that print p50/p95 (tests never time anything).

``bench`` alone (same as ``bench all``) runs the whole suite: :mod:`clients.commands.bench_suite`
registers that default on this group.

``bench transport`` times put-to-handler of the typed Zenoh endpoint over loopback peers and over
its in-memory twin (:mod:`clients.bench.transport`).

``bench perception`` renders frames of the simulated cell (an orbit around changing assembly
states), then times the per-frame evidence z_t (detect + track + relations + role scores for all KB
claims) with the student detector. Rendering is done before timing and is not included.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import typer

from clients.commands._output import CONTEXT_SETTINGS, EXIT_CODES_HELP, EXIT_USAGE, fail

app = typer.Typer(
    help="Latency benchmarks (p50/p95). Without a subcommand: the whole suite (as 'bench all').",
    invoke_without_command=True,
    rich_markup_mode=None,
    context_settings=CONTEXT_SETTINGS,
    epilog=EXIT_CODES_HELP,
)


_STATES: list[dict[str, str]] = [
    {"housing_t5": "placed"},
    {"housing_t5": "placed", "small_gear_t2": "partial"},
    {"housing_t5": "placed", "small_gear_t2": "inserted", "large_gear_t3": "on_table"},
    {"housing_t5": "placed", "small_gear_t2": "inserted", "large_gear_t3": "inserted"},
    {"housing_t5": "placed", "small_gear_t2": "inserted", "large_gear_t3": "inserted", "cover_t5": "gap"},
    {"housing_t5": "placed", "small_gear_t2": "inserted", "large_gear_t3": "inserted", "cover_t5": "seated"},
]


def _percentile(values: list[float], q: float) -> float:
    import numpy as np

    return float(np.percentile(np.asarray(values), q))


@app.command("perception")
def perception(
    frames: int = typer.Option(120, "--frames", min=1, help="Timed frames."),
    warmup: int = typer.Option(5, "--warmup", min=0),
    imgsz: int = typer.Option(320, "--imgsz", min=32),
    weights: Path | None = typer.Option(None, "--weights", help="Default: the shipped student."),
    threads: int = typer.Option(2, "--threads", min=1, help="Detector intra-op threads."),
    backend: str = typer.Option(
        "onnxruntime", "--backend", help="Detector backend: onnxruntime (the service's) or torch."
    ),
    precision: str = typer.Option(
        "float32", "--precision", help="float32, or int8 (the weights' quantized graph, the service's)."
    ),
    task: str = typer.Option("gearbox", "--task"),
    width: int = typer.Option(320, "--width", min=32, help="Rendered frame width (the glasses stream 480)."),
    height: int = typer.Option(
        240, "--height", min=32, help="Rendered frame height (the glasses stream 360)."
    ),
    slot_identity: bool = typer.Option(
        True,
        "--slot-identity/--no-slot-identity",
        help="The crop classifier for look-alikes (timed alone too).",
    ),
    json_out: Path | None = typer.Option(None, "--json", help="Also write the figures here."),
) -> None:
    """p50/p95 per-frame evidence time at IMGSZ on rendered frames."""
    from assistant.perception import (
        DetectorConfig,
        KnownPoseProvider,
        ObjectFrame,
        PerceptionConfig,
        PerceptionError,
        PerceptionPipeline,
    )
    from clients.sim import AssemblyState, CameraSpec, Renderer, default_world_path, load_world
    from kb import load_kb, shipped_task

    if backend not in ("onnxruntime", "torch"):
        fail(f"--backend must be onnxruntime or torch, got {backend!r}", EXIT_USAGE)
    if precision not in ("float32", "int8") or (precision == "int8" and backend != "onnxruntime"):
        fail(
            f"--precision must be float32, or int8 with --backend onnxruntime; got {precision!r}", EXIT_USAGE
        )
    kb = load_kb(shipped_task(task))
    world = load_world(default_world_path())
    total = frames + warmup
    rendered = []
    with Renderer(world, width, height) as renderer:
        for i in range(total):
            state = AssemblyState(parts=_STATES[(i // 20) % len(_STATES)])
            cam = CameraSpec.orbit(
                yaw_deg=-45 + 90 * ((i % 40) / 39), elevation_deg=30 + 15 * ((i // 40) % 3), distance_m=0.45
            )
            res = renderer.render(state, cam)
            rendered.append((res.rgb, res.pose, res.intrinsics))
    try:
        geometry = KnownPoseProvider(ObjectFrame(origin=(0.0, 0.0, 0.03)))
        pipe = PerceptionPipeline(
            kb,
            PerceptionConfig(
                weights=weights,
                detector=DetectorConfig(imgsz=imgsz, threads=threads, backend=backend, precision=precision),
                slot_identity=None if slot_identity else False,
            ),
            geometry=geometry,
        )
    except PerceptionError as exc:
        fail(exc)
    times: list[float] = []
    det_times: list[float] = []
    crop_times: list[float] = []
    for i, (rgb, pose, intr) in enumerate(rendered):
        geometry.set_pose(pose, intr)
        t0 = time.perf_counter()
        pipe.process(rgb, t_ns=i * 100_000_000)
        dt = (time.perf_counter() - t0) * 1000
        t1 = time.perf_counter()
        dets = pipe.detector.detect(rgb)
        dd = (time.perf_counter() - t1) * 1000
        if pipe.slot_identity is not None:
            t2 = time.perf_counter()
            pipe.slot_identity.refine(rgb, dets, pipe.detector.names)
            dc = (time.perf_counter() - t2) * 1000
        if i >= warmup:
            times.append(dt)
            det_times.append(dd)
            if pipe.slot_identity is not None:
                crop_times.append(dc)
    figures = {
        "frames": len(times),
        "imgsz": imgsz,
        "threads": threads,
        "backend": backend,
        "precision": precision,
        "evidence_ms_p50": round(_percentile(times, 50), 2),
        "evidence_ms_p95": round(_percentile(times, 95), 2),
        "detector_ms_p50": round(_percentile(det_times, 50), 2),
        "detector_ms_p95": round(_percentile(det_times, 95), 2),
        "frame_size": [width, height],
        "slot_identity_ms_p50": round(_percentile(crop_times, 50), 2) if crop_times else None,
        "slot_identity_ms_p95": round(_percentile(crop_times, 95), 2) if crop_times else None,
    }
    typer.echo(
        f"perception evidence per frame at {imgsz} px ({len(times)} frames, {backend} {precision}, {threads} threads): "
        f"p50 {figures['evidence_ms_p50']:.1f} ms, p95 {figures['evidence_ms_p95']:.1f} ms "
        f"(detector alone p50 {figures['detector_ms_p50']:.1f} ms, p95 {figures['detector_ms_p95']:.1f} ms"
        + (
            f"; slot identity alone p50 {figures['slot_identity_ms_p50']:.1f} ms, p95 {figures['slot_identity_ms_p95']:.1f} ms"
            if crop_times
            else "; slot identity off"
        )
        + f"; frames {width}x{height})"
    )
    if json_out is not None:
        json_out.write_text(json.dumps(figures, indent=2) + "\n")


@app.command("transport")
def transport(
    samples: int = typer.Option(500, "--samples", min=1, help="Timed samples per network."),
    size: int = typer.Option(1024, "--size", min=0, help="Approximate JSON payload size in bytes."),
    network: list[str] = typer.Option(["zenoh", "memory"], "--network", help="zenoh and/or memory."),
) -> None:
    """p50/p95 put-to-handler latency of protocols.transport.Endpoint."""
    from clients.bench.transport import measure_put_latency

    for name in network:
        if name not in ("zenoh", "memory"):
            fail(f"--network must be zenoh or memory, got {name!r}", EXIT_USAGE)
    for name in network:
        try:
            times = measure_put_latency(name, samples, size)  # type: ignore[arg-type]
        except RuntimeError as exc:
            fail(exc)
        typer.echo(
            f"{name}: {samples} samples of ~{size} B: p50 {_percentile(times, 50):.3f} ms, "
            f"p95 {_percentile(times, 95):.3f} ms"
        )


@app.command("fuzz")
def fuzz(
    cases: int = typer.Option(500, "--cases", min=1, help="Hypothesis cases (websocket messages)."),
    seed: int = typer.Option(0, "--seed"),
    task: str = typer.Option("gearbox", "--task", help="Shipped task name or task file."),
    out: Path | None = typer.Option(
        None, "--out", help="Run folder (service log, traces); default: a temp folder."
    ),
    speech: bool = typer.Option(False, "--speech", help="Run the service with speech recognition."),
    vision: bool = typer.Option(False, "--vision", help="Run the service with perception."),
    json_out: Path | None = typer.Option(None, "--json", help="Also write the figures here."),
) -> None:
    """Bad input at scale: hypothesis over the binary codec and every JSON event, against a live service."""
    import tempfile

    from clients.bench.fuzz import fuzz_service
    from kb import KBValidationError, UnknownTaskError, load_kb, resolve_task

    try:
        task_file = resolve_task(task)
    except UnknownTaskError as exc:
        fail(exc, EXIT_USAGE)
    try:
        load_kb(task_file)
    except KBValidationError as exc:  # a file that does not validate: a runtime failure
        fail(exc)
    with tempfile.TemporaryDirectory(prefix="fuzz-") as tmp:
        try:
            result = fuzz_service(out or Path(tmp), task_file, cases, seed=seed, speech=speech, vision=vision)
        except RuntimeError as exc:
            fail(exc)
    figures = result.as_dict()
    typer.echo(
        f"fuzz: {result.cases} cases in {result.elapsed_s:.1f} s ({figures['cases_per_s']} cases/s), "
        f"{result.sessions} fuzzed sessions + 1 witness; bad {result.bad}: answered {result.bad_answered}, "
        f"unanswered {result.bad_unanswered}; valid {result.good}: answered with an error {result.good_with_error}; "
        f"harmed sessions {result.harmed_sessions}; crashed {'yes' if result.crashed else 'no'}"
    )
    for line in result.failures:
        typer.echo(f"  {line}", err=True)
    if json_out is not None:
        json_out.write_text(json.dumps(figures, indent=2) + "\n")
    if not result.ok:
        raise typer.Exit(1)
