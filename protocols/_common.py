"""Pieces shared by websocket events, Zenoh payloads and trace records.

Choices made here (DESIGN.md §4 leaves them open):

* Timestamps are integers in nanoseconds. ``t_ns`` fields are on the *capture* clock of the device
  that produced the data (the glasses' frame/audio timestamps); ``server_ts_ns`` and ``created_ns``
  are the server's wall clock (Unix epoch, ``time.time_ns()``).
* Raw bytes (JPEG images, PCM audio) inside JSON are base64 strings. Pydantic writes the URL-safe
  alphabet (RFC 4648 §5, JSON-schema ``format: base64url``) and reads both the standard and the
  URL-safe alphabet, so a browser's ``btoa`` output is accepted.
* Models of this package reject NaN and infinities: they do not survive a JSON round trip.
* Decoding a *tagged* message (one with a ``type`` field) distinguishes bad UTF-8, bad JSON, a
  missing or unknown ``type`` and an invalid body, each with its own :class:`ProtocolError` code.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Annotated, Literal, TypeVar

import pydantic_core
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from protocols._base import PROTOCOL_VERSION, Message, ProtocolError

__all__ = [
    "MAX_EVENT_BYTES",
    "ClaimStatus",
    "EvidenceSummary",
    "TimeNs",
    "TraceRef",
    "UnitFloat",
]

MAX_EVENT_BYTES = 1 << 20  # JSON events over 1 MiB are refused before parsing (code ``too_large``)

ClaimStatus = Literal["supported", "contradicted", "insufficient"]
UnitFloat = Annotated[float, Field(ge=0.0, le=1.0)]
SignedUnitFloat = Annotated[float, Field(ge=-1.0, le=1.0)]
NonNegInt = Annotated[int, Field(ge=0)]
TimeNs = Annotated[int, Field(ge=0, lt=1 << 64)]  # a capture time: what the frame header and MCAP can hold
NonNegFloat = Annotated[float, Field(ge=0.0)]
Id = Annotated[str, Field(min_length=1, max_length=200)]
RoleWeights = dict[str, UnitFloat]

_STRICT = ConfigDict(extra="forbid", allow_inf_nan=False, ser_json_bytes="base64", val_json_bytes="base64")


class Strict(BaseModel):
    """Base of the nested (unversioned) models of this package."""

    model_config = _STRICT


class StrictMessage(Message):
    """Base of the versioned top-level messages of this package."""

    model_config = _STRICT


class EvidenceSummary(Strict):
    """What the evidence looked like when a decision was made: small enough to ship on every event.

    ``roles`` maps a role to e_tq for the claim concerned; ``labels`` maps each detected label to its
    best detector confidence in that frame.
    """

    t_ns: NonNegInt | None = None
    frame_index: NonNegInt | None = None
    labels: dict[str, UnitFloat] = Field(default_factory=dict)
    roles: dict[str, UnitFloat] = Field(default_factory=dict)
    occlusion: UnitFloat | None = None
    geometry_source: Literal["known", "fiducial", "depth", "none"] = "none"
    text: str = ""  # one line for people, e.g. "gear seen at 0.91, insertion cue weak (0.20)"
    # where the claim sits in that frame (x1, y1, x2, y2 pixels): its part's best detection, else its
    # target's; a robot with depth predicts from it which views have a clear line of sight
    region: tuple[float, float, float, float] | None = None

    @field_validator("region")
    @classmethod
    def _ordered_box(
        cls, box: tuple[float, float, float, float] | None
    ) -> tuple[float, float, float, float] | None:
        if box is not None and (box[2] < box[0] or box[3] < box[1]):
            raise ValueError("region must be (x1, y1, x2, y2) with x1 <= x2 and y1 <= y2")
        return box


class TraceRef(Strict):
    """Where in a session trace a message can be found: file name (no folder) and MCAP log time."""

    file: Id
    log_time_ns: NonNegInt


M = TypeVar("M", bound=BaseModel)


def decode_tagged(
    data: bytes | bytearray | memoryview | str,
    registry: Mapping[str, type[M]],
    *,
    what: str,
    max_bytes: int = MAX_EVENT_BYTES,
) -> M:
    """Decode a JSON object whose ``type`` field selects the model in ``registry``.

    Codes: ``too_large``, ``bad_encoding``, ``bad_json``, ``not_object``, ``missing_type``,
    ``unknown_event``, ``invalid_message``, ``unsupported_version``.
    """
    if isinstance(data, str):
        try:
            raw = data.encode("utf-8")
        except UnicodeEncodeError as exc:  # lone surrogates
            raise ProtocolError("bad_encoding", f"{what} is not valid Unicode: {exc.reason}") from None
    elif isinstance(data, bytes | bytearray | memoryview):
        raw = bytes(data)
    else:
        raise ProtocolError("invalid_message", f"{what} must be text or bytes, not {type(data).__name__}")
    if len(raw) > max_bytes:
        raise ProtocolError("too_large", f"{what} of {len(raw)} bytes exceeds {max_bytes}")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ProtocolError("bad_encoding", f"{what} is not UTF-8: {exc.reason}") from None
    try:
        obj = pydantic_core.from_json(text)
    except ValueError as exc:
        raise ProtocolError("bad_json", f"{what} is not JSON: {exc}") from None
    if not isinstance(obj, dict):
        raise ProtocolError("not_object", f"{what} must be a JSON object, got {type(obj).__name__}")
    kind = obj.get("type")
    if kind is None:
        raise ProtocolError("missing_type", f"{what} has no 'type' field")
    if not isinstance(kind, str) or kind not in registry:
        known = ", ".join(sorted(registry))
        raise ProtocolError("unknown_event", f"unknown {what} type {str(kind)[:80]!r} (known: {known})")
    model = registry[kind]
    try:
        msg = model.model_validate_json(text)
    except ValidationError as exc:
        first = exc.errors()[0]
        loc = ".".join(str(p) for p in first.get("loc", ()))
        raise ProtocolError("invalid_message", f"{kind}: {loc + ': ' if loc else ''}{first['msg']}") from None
    version = getattr(msg, "v", PROTOCOL_VERSION)
    if version != PROTOCOL_VERSION:
        raise ProtocolError("unsupported_version", f"protocol version {version}, expected {PROTOCOL_VERSION}")
    return msg


def type_registry(models: tuple[type[M], ...]) -> dict[str, type[M]]:
    """Map each model's ``type`` literal default to the model (used by the event parsers)."""
    out: dict[str, type[M]] = {}
    for model in models:
        tag = model.model_fields["type"].default
        if not isinstance(tag, str) or tag in out:
            raise TypeError(f"{model.__name__} needs a unique string default for 'type'")
        out[tag] = model
    return out
