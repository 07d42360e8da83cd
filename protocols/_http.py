"""Bodies of the service's HTTP routes (``/healthz``, ``/v1/sessions``), typed for OpenAPI.

The service's ``/openapi.json`` is generated from these models, so a client author reads the same
field list the server validates against. Unknown fields are rejected (a route that starts sending a
new field must add it here first). ``HTTPErrorBody`` is FastAPI's ``{"detail": ...}`` error shape,
declared so that the documented 404s have a schema.
"""

from __future__ import annotations

from typing import Literal

from protocols._common import NonNegInt, Strict
from protocols._payloads import InspectionResult

__all__ = ["HTTPErrorBody", "HealthStatus", "SessionDetail", "SessionList", "SessionSummary"]


class HealthStatus(Strict):
    """``GET /healthz``: the service is up; which parts are running."""

    status: Literal["ok"] = "ok"
    task: str
    sessions: NonNegInt
    speech: bool
    vision: bool
    zenoh: bool


class SessionSummary(Strict):
    """One open websocket session, as listed by ``GET /v1/sessions``."""

    session: str
    task: str
    client: str | None = None
    current_step: str | None = None
    frames_received: NonNegInt = 0
    frames_dropped: NonNegInt = 0
    # the session's server events: created (the next seq), waiting for the socket, dropped unread
    events_created: NonNegInt = 0
    events_queued: NonNegInt = 0
    events_dropped: NonNegInt = 0
    trace: str | None = None  # file name of the session's MCAP trace


class SessionList(Strict):
    sessions: list[SessionSummary]


class SessionDetail(SessionSummary):
    """``GET /v1/sessions/{id}``: the session's reasoning state."""

    supported: list[str]
    contradicted: list[str]
    pending: list[str]
    completed_steps: list[str]
    claims: dict[str, str]  # claim id -> state
    deficits: list[str]  # claims a deficit was published for
    inspection_results: list[InspectionResult]
    frames_processed: NonNegInt
    errors: NonNegInt


class HTTPErrorBody(Strict):
    """An HTTP error: ``{"detail": "no open session 'x'"}``."""

    detail: str
