"""``inspect-assist serve``: run the assistant service (FastAPI + uvicorn).

Startup happens before uvicorn runs, so every failure is one line and exit code 1: the listening
socket is bound here (a port in use is reported as such; ``--port 0`` picks a free one and the ready
message shows it), then the shared services are built (task file, models, Zenoh session). Only then
does uvicorn serve on that socket, and the app prints where it listens once it is ready.
Ctrl-C (SIGINT) stops it gracefully, closing sessions and their traces, with exit code 0.
"""

from __future__ import annotations

import contextlib
import socket
from pathlib import Path
from typing import TYPE_CHECKING

import typer

from clients.commands._output import EXIT_USAGE, fail, out_console

if TYPE_CHECKING:
    from assistant.config import ServiceConfig

__all__ = ["ready_lines", "register"]

_FLAG_NAMES = {
    "live_view.port": "--foxglove-port",
    "live_view.topics": "--foxglove-topics",
    "host": "--host",
    "port": "--port",
    "task": "--task",
    "trace_dir": "--trace-dir",
    "zenoh.listen": "--zenoh-listen",
    "zenoh.connect": "--zenoh-connect",
    "site": "--site",
    "access.token_file": "--token-file",
}


def serve(
    host: str | None = typer.Option(None, help="Bind address [env INSPECT_HOST; default 127.0.0.1]."),
    port: int | None = typer.Option(None, help="Port, 0 for any free one [env INSPECT_PORT; default 8765]."),
    task: str | None = typer.Option(
        None,
        help="Shipped task name (gearbox, bearing_block) or task file [env INSPECT_TASK; default gearbox].",
    ),
    trace_dir: Path | None = typer.Option(None, help="Folder for session traces [env INSPECT_TRACE_DIR]."),
    zenoh_listen: list[str] | None = typer.Option(
        None, help="Zenoh listen endpoint(s) [env INSPECT_ZENOH_LISTEN]."
    ),
    zenoh_connect: list[str] | None = typer.Option(
        None, help="Zenoh peers to connect to [env INSPECT_ZENOH_CONNECT]."
    ),
    no_zenoh: bool = typer.Option(False, "--no-zenoh", help="Run without Zenoh (no deficits, no robot)."),
    site: str | None = typer.Option(None, help="Zenoh site segment [env INSPECT_SITE; default local]."),
    config: Path | None = typer.Option(None, help="YAML/JSON config file (env and flags override it)."),
    token_file: Path | None = typer.Option(
        None, help="Hashed device tokens; required off loopback [env INSPECT_TOKEN_FILE]."
    ),
    no_speech: bool = typer.Option(False, "--no-speech", help="Run without speech recognition."),
    no_vision: bool = typer.Option(False, "--no-vision", help="Run without perception."),
    foxglove_port: int | None = typer.Option(
        None, help="Serve a live Foxglove view of every session on this port [env INSPECT_FOXGLOVE_PORT]."
    ),
    foxglove_topics: str | None = typer.Option(
        None, help="Live topic names: prefixed (/sessions/<id>/...) or plain (trace topics)."
    ),
    log_level: str = typer.Option("warning", help="uvicorn log level."),
) -> None:
    """Serve the glasses websocket /v1/stream, the /glasses page, /healthz, /v1/sessions, /metrics and /docs."""
    from assistant.config import ConfigError, load_service_config

    overrides = {
        "host": host,
        "port": port,
        "task": task,
        "trace_dir": trace_dir,
        "zenoh.listen": zenoh_listen or None,
        "zenoh.connect": zenoh_connect or None,
        "site": site,
        "zenoh_enabled": False if no_zenoh else None,
        "speech.enabled": False if no_speech else None,
        "vision.enabled": False if no_vision else None,
        "live_view.port": foxglove_port,
        "live_view.topics": foxglove_topics,
        "access.token_file": token_file,
    }
    try:
        cfg = load_service_config(config, overrides=overrides, flag_names=_FLAG_NAMES)
    except ConfigError as exc:
        fail(exc, EXIT_USAGE)
    from assistant.auth import AccessConfigError, AccessGuard, check_bind

    try:  # before any model loads: no tokens off loopback, and a token file that reads
        check_bind(cfg.host, cfg.access)
        AccessGuard(cfg.access)
    except AccessConfigError as exc:
        fail(exc, EXIT_USAGE)
    if cfg.glasses_page is None:  # lowest precedence: a config file or env may name another folder
        from clients.web import page_dir

        cfg = cfg.model_copy(update={"glasses_page": page_dir()})

    import logging

    import uvicorn

    from assistant.app import create_app
    from assistant.services import Services, ServiceStartupError

    logging.basicConfig(
        level=getattr(logging, log_level.upper(), logging.WARNING),
        format="%(asctime)s %(levelname)s %(name)s: %(message)s",
    )
    sock = _listen(cfg.host, cfg.port, cfg.limits.socket_send_buffer_bytes)
    try:
        try:
            services = Services.build(cfg)
        except ServiceStartupError as exc:
            fail(exc)
        port_bound = sock.getsockname()[1]
        console = out_console()

        def announce() -> None:
            live = services.live_view.port if services.live_view is not None else None
            for line in ready_lines(cfg, port_bound, live):
                console.print(line, markup=False)

        try:
            app = create_app(cfg, services=services, on_ready=announce)
            server = uvicorn.Server(
                uvicorn.Config(
                    app,
                    log_level=log_level,
                    ws_max_size=cfg.limits.hard_max_message_bytes + 1024,
                    ws_ping_interval=cfg.limits.ping_interval_s,
                    ws_ping_timeout=cfg.limits.ping_timeout_s,
                    # Frames are JPEG and audio is PCM: deflate buys nothing on them and costs both
                    # ends CPU that perception and speech need (profiled under an 8-session soak).
                    ws_per_message_deflate=False,
                    lifespan="on",
                )
            )
            # uvicorn re-raises the SIGINT it shut down on; that stop was requested, not a failure
            with contextlib.suppress(KeyboardInterrupt):
                server.run(sockets=[sock])
        except ServiceStartupError as exc:  # e.g. a glasses page folder without index.html
            fail(exc)
        finally:
            services.close()
    finally:
        sock.close()


def _listen(host: str, port: int, send_buffer: int | None = None) -> socket.socket:
    """The bound, listening socket uvicorn will serve on; a clear error when that is impossible."""
    try:
        infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM, flags=socket.AI_PASSIVE)
    except socket.gaierror as exc:
        fail(f"cannot listen on {host}:{port}: {exc.strerror or exc}")
    family, kind, proto, _, address = infos[0]
    sock = socket.socket(family, kind, proto)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    if send_buffer is not None:  # accepted connections inherit it (and lose the kernel's autotuning)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, send_buffer)
    try:
        sock.bind(address)
        sock.listen(128)
    except OSError as exc:
        sock.close()
        fail(f"cannot listen on {host}:{port}: {exc.strerror or exc}")
    sock.set_inheritable(True)
    return sock


def ready_lines(cfg: ServiceConfig, port: int, foxglove_port: int | None = None) -> list[str]:
    """What ``serve`` prints once it accepts connections: where, which task, traces, Zenoh, views."""
    base = f"{cfg.host}:{port}"
    if cfg.zenoh_enabled:
        endpoints = ", ".join(
            [*(f"listen {e}" for e in cfg.zenoh.listen), *(f"connect {e}" for e in cfg.zenoh.connect)]
        )
        zenoh = f"{cfg.zenoh.mode} mode, {endpoints or 'no endpoints'}; keys {cfg.key_prefix}/{cfg.site}/..."
    else:
        zenoh = "off"
    return [
        f"inspect-assist serving task {cfg.task.stem} ({cfg.task})",
        f"  websocket  ws://{base}/v1/stream",
        f"  http       http://{base}  (/healthz, /v1/sessions, /metrics, /docs)",
        f"  traces     {cfg.trace_dir.resolve()}",
        f"  zenoh      {zenoh}",
        *([f"  glasses    http://{base}/glasses/"] if cfg.glasses_page is not None else []),
        *(
            [f"  foxglove   ws://{cfg.live_view.host}:{foxglove_port}  ({cfg.live_view.topics} topics)"]
            if foxglove_port is not None
            else []
        ),
        "ready",
    ]


def register(root: typer.Typer) -> None:
    root.command("serve")(serve)
