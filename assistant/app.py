"""The FastAPI application: websocket ``/v1/stream``, session inspection, health and metrics.

With ``ServiceConfig.glasses_page`` set (``inspect-assist serve`` sets it to the shipped page), the
browser glasses page is served at ``/glasses/`` from that folder.

The app owns the shared, expensive parts (KB, STT model, detector, Zenoh bridge, thread pools) in
:class:`~assistant.services.Services`, built once in the lifespan; each websocket gets its own
:class:`~assistant.session.Session`. A socket's receive loop only validates sizes and hands messages
to the session; the session answers bad messages with ``error`` events, so one bad client never
affects another, and the loop closes the socket only for hard limits.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import uuid
from collections.abc import AsyncIterator, Callable
from contextlib import asynccontextmanager
from pathlib import Path

from fastapi import FastAPI, HTTPException, Response, WebSocket, WebSocketDisconnect
from fastapi.responses import RedirectResponse
from fastapi.staticfiles import StaticFiles
from fastapi_offline import FastAPIOffline
from starlette.websockets import WebSocketState

from assistant.auth import AccessGuard, AccessMiddleware, check_bind
from assistant.config import ServiceConfig
from assistant.metrics import CONTENT_TYPE as METRICS_CONTENT_TYPE
from assistant.services import Services, ServiceStartupError
from assistant.session import Session
from protocols import HealthStatus, HTTPErrorBody, SessionDetail, SessionList, SessionSummary

__all__ = ["create_app"]

log = logging.getLogger(__name__)

# Websocket close codes (RFC 6455 / IANA registry).
_CLOSE_TOO_BIG = 1009
_CLOSE_POLICY = 1008
_SESSION_ID_CHARS = set("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789-_.")


def create_app(
    config: ServiceConfig,
    services: Services | None = None,
    on_ready: Callable[[], None] | None = None,
) -> FastAPI:
    """Build the app; ``services`` may be given (then the caller closes them), else built at startup.

    ``on_ready`` runs once startup is complete, just before the first request is served."""
    check_bind(config.host, config.access)  # raises AccessConfigError: no tokens off loopback
    access = AccessGuard(config.access)

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        owned = services is None
        app.state.services = services or await asyncio.to_thread(Services.build, config)
        app.state.sessions = {}
        if on_ready is not None:
            on_ready()
        try:
            yield
        finally:
            for session in list(app.state.sessions.values()):
                await session.close(reason="server shutting down")
            if owned:
                await asyncio.to_thread(app.state.services.close)

    # Swagger UI and ReDoc assets are served by the app itself (``/static-offline-docs``): the
    # docs render on a shop-floor network without internet access.
    app: FastAPI = FastAPIOffline(
        title="inspect-assist",
        version=_version(),
        lifespan=lifespan,
        description="Smart-glasses assembly assistant: websocket `/v1/stream`, sessions, health, metrics.",
    )
    app.add_middleware(AccessMiddleware, guard=access)  # tokens, sessions per token, message rate
    app.state.access = access
    if config.glasses_page is not None:
        _mount_glasses_page(app, config.glasses_page)

    @app.get("/healthz", response_model=HealthStatus)
    async def healthz() -> HealthStatus:
        """Liveness and which parts (speech, vision, Zenoh) are running."""
        svc: Services = app.state.services
        return HealthStatus(
            task=svc.kb.task,
            sessions=len(app.state.sessions),
            speech=svc.stt is not None,
            vision=svc.detector is not None,
            zenoh=svc.bridge is not None and svc.bridge.running,
        )

    @app.get("/v1/sessions", response_model=SessionList)
    async def list_sessions() -> SessionList:
        """The open websocket sessions."""
        return SessionList(
            sessions=[SessionSummary.model_validate(s.summary()) for s in app.state.sessions.values()]
        )

    @app.get(
        "/v1/sessions/{session_id}",
        response_model=SessionDetail,
        responses={404: {"model": HTTPErrorBody, "description": "No open session with this id."}},
    )
    async def get_session(session_id: str) -> SessionDetail:
        """One open session's reasoning state: claims, steps, deficits, robot results."""
        session = app.state.sessions.get(session_id)
        if session is None:
            raise HTTPException(status_code=404, detail=f"no open session {session_id!r}")
        return SessionDetail.model_validate(session.detail())

    @app.get(
        "/metrics",
        response_class=Response,
        responses={200: {"content": {METRICS_CONTENT_TYPE: {}}, "description": "Prometheus text format."}},
    )
    async def metrics() -> Response:
        """Prometheus metrics of this service (text exposition format)."""
        text = app.state.services.metrics.render() + access.render_metrics()
        return Response(text, media_type=METRICS_CONTENT_TYPE)

    @app.websocket("/v1/stream")
    async def stream(ws: WebSocket, task: str | None = None, session: str | None = None) -> None:
        svc: Services = app.state.services
        await ws.accept()
        if task is not None and task != svc.kb.task:
            await _refuse(ws, "unknown_task", f"this service runs task {svc.kb.task!r}, not {task!r}")
            return
        sid = session or uuid.uuid4().hex[:12]
        if not (0 < len(sid) <= 64 and set(sid) <= _SESSION_ID_CHARS) or sid in app.state.sessions:
            await _refuse(ws, "bad_session", f"session id {sid!r} is invalid or already open")
            return
        sess = Session(sid, svc, send=ws.send_text)
        app.state.sessions[sid] = sess
        try:
            await sess.start()
            await _receive_loop(ws, sess, svc.config)
        finally:
            app.state.sessions.pop(sid, None)
            await sess.close(reason="socket closed")
            if ws.client_state == WebSocketState.CONNECTED:
                with contextlib.suppress(Exception):
                    await ws.close()

    return app


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("inspect-assist")
    except PackageNotFoundError:
        return "0.0.0+unknown"


def _mount_glasses_page(app: FastAPI, folder: Path) -> None:
    """Serve the browser glasses page (its folder holds ``index.html`` and its assets) at /glasses/."""
    if not (folder / "index.html").is_file():
        raise ServiceStartupError(f"glasses page folder {folder} has no index.html")

    @app.get("/glasses", include_in_schema=False)
    async def glasses_redirect() -> RedirectResponse:
        return RedirectResponse("/glasses/")  # relative asset URLs need the trailing slash

    app.mount("/glasses", StaticFiles(directory=folder, html=True), name="glasses")


async def _refuse(ws: WebSocket, code: str, message: str) -> None:
    import json
    import time

    event = {"type": "error", "session": "none", "seq": 0, "server_ts_ns": time.time_ns()}
    event.update(code=code, message=message, fatal=True, v=1)
    with contextlib.suppress(Exception):
        await ws.send_text(json.dumps(event))
        await ws.close(code=_CLOSE_POLICY)


async def _receive_loop(ws: WebSocket, sess: Session, config: ServiceConfig) -> None:
    limits = config.limits
    while not (sess.closed or sess.close_requested):
        try:
            message = await ws.receive()
        except (WebSocketDisconnect, RuntimeError):
            return
        if message["type"] == "websocket.disconnect":
            return
        text = message.get("text")
        data = message.get("bytes")
        size = len(text.encode("utf-8")) if text is not None else len(data or b"")
        if size > limits.hard_max_message_bytes:
            await sess.fatal("message_too_large", f"{size} bytes exceeds the hard limit")
            with contextlib.suppress(Exception):
                await ws.close(code=_CLOSE_TOO_BIG)
            return
        if text is not None:
            await sess.on_text(text)
        elif data is not None:
            await sess.on_binary(data)
        # A receive whose message is already buffered returns without suspending: a flooding client
        # would hold the loop and starve every other session and /metrics. Yield once per message.
        await asyncio.sleep(0)
        if sess.errors > limits.max_errors_per_session:
            await sess.fatal("too_many_errors", f"more than {limits.max_errors_per_session} bad messages")
            with contextlib.suppress(Exception):
                await ws.close(code=_CLOSE_POLICY)
            return
