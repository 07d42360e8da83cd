"""``inspect-assist worker`` (the robot inspection worker) and ``inspect-assist bench selection``.

``worker --robot sim|none --site SITE --zenoh-connect ENDPOINT [--policy FILE] [--config FILE]`` runs
until interrupted; its settings (``inspection.worker_settings.WorkerSettings``) layer defaults < file
< ``INSPECT_*`` environment < flags. Without ``--policy`` it uses the shipped ``inspection/policies/<task>.json`` when it
exists, else the KB-only prior. ``--robot sim`` renders the simulated cell (assembled up to
``--sim-step``, drawn with ``--sim-seed``, or the assembly state of ``--sim-state FILE``, e.g. the
operator's scene); ``--robot none`` is a fixed camera that cannot move
(it defers every acquisition to a person).

``bench selection`` times one selection over the reference six-view lattice and over
``--candidates`` random candidate views and prints p50/p95 in milliseconds.
"""

from __future__ import annotations

import json
import signal
import threading
import time
from pathlib import Path
from typing import NoReturn

import typer
from rich.console import Console

__all__ = ["register"]


def _fail(message: str, code: int = 1) -> NoReturn:
    Console(stderr=True, highlight=False, soft_wrap=True).print(f"error: {message}", markup=False)
    raise typer.Exit(code)


_WORKER_FLAGS = {
    "site": "--site", "robot": "--robot", "policy": "--policy", "zenoh.connect": "--zenoh-connect",
    "zenoh.listen": "--zenoh-listen", "zenoh.mode": "--zenoh-mode", "robot_id": "--robot-id", "task": "--task",
    "prefix": "--prefix", "queue_size": "--queue-size", "metrics_port": "--metrics-port",
    "sim_step": "--sim-step", "sim_seed": "--sim-seed", "sim_state": "--sim-state", "lattice": "--lattice",
}  # fmt: skip


def worker(
    site: str | None = typer.Option(
        None, "--site", help="Zenoh site whose deficits it serves [env INSPECT_SITE]."
    ),
    robot: str | None = typer.Option(None, "--robot", help="sim | none [default sim]."),
    policy: Path | None = typer.Option(
        None,
        "--policy",
        help="Learned policy JSON, or kb-prior for the KB-only preferences (default: the shipped one).",
    ),
    zenoh_connect: list[str] | None = typer.Option(
        None, "--zenoh-connect", help="Zenoh endpoint(s) to connect to."
    ),
    zenoh_listen: list[str] | None = typer.Option(
        None, "--zenoh-listen", help="Zenoh endpoint(s) to listen on."
    ),
    zenoh_mode: str | None = typer.Option(
        None, "--zenoh-mode", help="client | peer | router [default client]."
    ),
    robot_id: str | None = typer.Option(None, "--robot-id", help="This robot's id (liveliness, decisions)."),
    task: str | None = typer.Option(None, "--task", help="Task KB (shipped name or file) [default gearbox]."),
    prefix: str | None = typer.Option(None, "--prefix", help="Zenoh key prefix."),
    queue_size: int | None = typer.Option(None, "--queue-size", min=1),
    metrics_port: int | None = typer.Option(None, "--metrics-port", help="Serve Prometheus /metrics here."),
    sim_step: str | None = typer.Option(
        None, "--sim-step", help="Simulated cell: assembled up to this step."
    ),
    sim_seed: int | None = typer.Option(None, "--sim-seed"),
    sim_state: Path | None = typer.Option(
        None, "--sim-state", help="Simulated cell: render this assembly state (JSON) instead of a drawn one."
    ),
    lattice: Path | None = typer.Option(
        None,
        "--lattice",
        help="LatticeSpec JSON of the cell (--robot none; default: the reference six views).",
    ),
    config: Path | None = typer.Option(
        None, "--config", help="YAML/JSON settings file (env and flags override it)."
    ),
) -> None:
    """Serve a site's claim deficits with a robot: select a view, acquire it, re-verify."""
    from inspection.policy_loader import PolicyLoadError, load_preferences
    from inspection.worker import InspectionWorker, open_endpoint
    from inspection.worker_settings import WorkerSettings
    from kb import KBValidationError, load_kb, shipped_task
    from protocols import LatticeSpec, ProtocolError, decode_model
    from protocols.settings import SettingsError, load_settings
    from protocols.transport import TransportError

    flags = {
        "site": site, "robot": robot, "policy": policy, "zenoh.connect": zenoh_connect or None,
        "zenoh.listen": zenoh_listen or None, "zenoh.mode": zenoh_mode, "robot_id": robot_id, "task": task,
        "prefix": prefix, "queue_size": queue_size, "metrics_port": metrics_port, "sim_step": sim_step,
        "sim_seed": sim_seed, "sim_state": sim_state, "lattice": lattice,
    }  # fmt: skip
    try:
        cfg = load_settings(WorkerSettings, file=config, flags=flags, flag_names=_WORKER_FLAGS)
        wcfg = cfg.worker_config()
    except (SettingsError, ValueError) as exc:
        _fail(str(exc), 2)
    try:
        kb = load_kb(Path(cfg.task) if cfg.task.endswith((".yaml", ".yml")) else shipped_task(cfg.task))
    except KBValidationError as exc:  # a task file that does not validate: a runtime failure
        _fail(str(exc).splitlines()[0], 1)
    except (FileNotFoundError, OSError) as exc:  # a task file that is not there: the flag is wrong
        _fail(str(exc).splitlines()[0], 2)
    try:
        prefs, source = load_preferences(kb, cfg.policy)
    except PolicyLoadError as exc:
        _fail(str(exc), 1)
    spec = LatticeSpec.grid()
    if cfg.lattice is not None:
        try:
            spec = decode_model(LatticeSpec, cfg.lattice.read_bytes())
        except OSError as exc:
            _fail(f"{cfg.lattice}: cannot read ({exc.strerror or exc})", 2)
        except ProtocolError as exc:
            _fail(f"{cfg.lattice}: {exc.message}", 1)
    adapter = _robot(cfg.robot, cfg.robot_id, cfg.sim_step, cfg.sim_seed, spec, cfg.sim_state)
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    try:
        w = InspectionWorker(kb, prefs, adapter, open_endpoint(cfg.zenoh, cfg.robot_id), wcfg)
        w.start()
    except (ProtocolError, TransportError, RuntimeError, OSError) as exc:
        _fail(f"cannot start the worker: {exc}", 1)
    if cfg.metrics_port is not None:
        from prometheus_client import start_http_server

        start_http_server(cfg.metrics_port, addr="127.0.0.1", registry=w.metrics.registry)
    err = Console(stderr=True, highlight=False, soft_wrap=True)
    err.print(
        f"worker {cfg.robot_id} on site {cfg.site} ({cfg.robot} robot, policy {source}); Ctrl-C stops",
        markup=False,
    )
    err.file.flush()
    try:
        while not stop.wait(1.0):
            pass
    finally:
        w.close()
        close = getattr(adapter, "close", None)
        if callable(close):
            close()


def _robot(kind: str, robot_id: str, sim_step: str | None, seed: int, lattice, sim_state: Path | None = None):
    from inspection.robots import NoMotionRobot

    if kind == "none":
        return NoMotionRobot(robot_id, lattice)
    import numpy as np

    from clients.sim import AssemblyState, load_world
    from clients.sim.lattice import LatticeConfig, draw_setup_state
    from clients.sim.robot import SimRobot
    from clients.sim.state import SimStateError, check_state
    from protocols import ProtocolError, decode_model

    world = load_world()
    if sim_state is not None:
        try:
            state = decode_model(AssemblyState, sim_state.read_bytes())
            check_state(world, state)
        except OSError as exc:
            _fail(f"{sim_state}: cannot read ({exc.strerror or exc})", 2)
        except ProtocolError as exc:  # not JSON, or not an assembly state: one line, as for --lattice
            _fail(f"{sim_state}: {exc.message}", 1)
        except SimStateError as exc:
            _fail(f"{sim_state}: {str(exc).splitlines()[0]}", 1)
        return SimRobot(world, state, robot_id=robot_id)
    order = world.kb.step_order()
    step = sim_step or order[-1]
    if step not in order:
        _fail(f"--sim-step {step!r} is not a step of {world.kb.task} ({', '.join(order)})", 2)
    claims = [c for c in world.kb.step(step).claims if c in world.spec.claims]
    if not claims:
        _fail(f"step {step!r} has no simulated claim", 2)
    state, _ = draw_setup_state(world, step, claims[0], LatticeConfig(), np.random.default_rng(seed))
    return SimRobot(world, state, robot_id=robot_id)


def bench_selection(
    runs: int = typer.Option(2000, "--runs", min=10, help="Timed selections per case."),
    candidates: int = typer.Option(10_000, "--candidates", min=2, help="Dense candidate set size."),
    dense_runs: int = typer.Option(200, "--dense-runs", min=5),
    claim: str = typer.Option("small_gear_inserted", "--claim"),
    task: str = typer.Option("gearbox", "--task"),
    seed: int = typer.Option(0, "--seed"),
    json_out: Path | None = typer.Option(None, "--json", help="Also write the figures here."),
) -> None:
    """p50/p95 of one view selection: six-view lattice and a dense candidate set."""
    from collections.abc import Mapping

    import numpy as np

    from inspection.preferences import PriorPreferences
    from inspection.selection import CandidateViews, SelectionRequest, ViewSelector
    from kb import load_kb, shipped_task
    from protocols import ORBIT_TOKENS, LatticeSpec

    kb = load_kb(shipped_task(task))
    if not kb.has_claim(claim):
        _fail(f"claim {claim!r} is not in task {kb.task}", 2)
    rng = np.random.default_rng(seed)

    class RandomPolicy(PriorPreferences):
        """A concentrated pi per role, so every term of the selector is exercised."""

        def __init__(self) -> None:
            super().__init__(kb)
            self._pi = {
                q: dict(zip(ORBIT_TOKENS, rng.dirichlet(np.full(8, 0.3)), strict=True)) for q in kb.roles
            }

        def action_policy(self, c: str, q: str) -> Mapping[str, float]:
            return self._pi[q]

        def reveal_correction(self, c, q, w, dpsi, dtheta, quality=1.0):
            a = np.clip(np.exp(0.3 * np.cos(dpsi) - 0.2 * np.abs(dtheta)), 0.25, 4.0)
            return a, np.full(len(a), 2.0)

    prefs = RandomPolicy()
    roles = kb.claim(claim).roles()
    out: dict[str, dict[str, float]] = {}
    cases = [
        ("lattice_6", ViewSelector(kb, prefs, LatticeSpec.grid()), runs, {"current_view": "V0"}),
        (
            f"dense_{candidates}",
            ViewSelector(
                kb, prefs,
                CandidateViews(tuple(f"c{i}" for i in range(candidates)), rng.uniform(-180, 180, candidates),
                               rng.uniform(5, 85, candidates)),
            ),
            dense_runs,
            {"current_yaw_deg": 0.0, "current_elevation_deg": 30.0},
        ),
    ]  # fmt: skip
    console = Console(highlight=False, soft_wrap=True)
    for name, selector, n, where in cases:
        times = []
        for i in range(n + 5):
            scores = {q: float(x) for q, x in zip(roles, rng.uniform(0, 0.6, len(roles)), strict=True)}
            req = SelectionRequest(claim=claim, role_scores=scores, family="spatial_relation", **where)
            t0 = time.perf_counter()
            selector.select(req)
            if i >= 5:  # the first calls fill the per-claim cache
                times.append((time.perf_counter() - t0) * 1000)
        p50, p95 = float(np.percentile(times, 50)), float(np.percentile(times, 95))
        out[name] = {"views": float(len(selector.candidates)), "runs": float(n), "p50_ms": p50, "p95_ms": p95}
        console.print(f"{name:>14}: {len(selector.candidates):>6} views  p50 {p50:.3f} ms  p95 {p95:.3f} ms")
    if json_out is not None:
        json_out.write_text(json.dumps(out, indent=1))


def register(root: typer.Typer) -> None:
    from clients.commands.bench import app as bench_app

    root.command("worker")(worker)
    bench_app.command("selection")(bench_selection)
