"""JSON events the assistant service sends on ``GET /v1/stream`` (DESIGN.md §4).

Every event carries the envelope ``type``, ``session``, ``seq`` (per-session, starting at 0 and
increasing by one per event the server sends, so a client sees gaps and reordering) and
``server_ts_ns`` (server wall clock). ``t_ns`` fields inside events are on the glasses' capture clock.

Naming: every wire event model ends in ``Event`` (``ClaimStateEvent``, ``TranscriptFinalEvent``...),
so it never shares a name with the assistant's internal types (``assistant.reasoning.ClaimState`` is
the verifier's enum, ``assistant.speech.TranscriptFinal`` the recogniser's result).

Choices:

* ``utterance_id`` (per session, from 0) ties ``speech.started``/``speech.stopped``, the transcripts,
  the intent and the response of one utterance together; typed queries get an id too
  (``source == "text"``), so both paths produce the same sequence of events.
* ``response.latency`` fields are ``None`` when they do not apply (no speech for a typed query, no
  query at all for an unsolicited warning); ``total_ms`` runs from speech end (or query arrival).
* ``deficit`` and ``inspection.result`` wrap the Zenoh payloads unchanged, so the client sees
  exactly what the robot side saw.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, model_validator

from protocols._common import (
    MAX_EVENT_BYTES,
    ClaimStatus,
    EvidenceSummary,
    Id,
    NonNegFloat,
    NonNegInt,
    Strict,
    StrictMessage,
    UnitFloat,
    decode_tagged,
    type_registry,
)
from protocols._payloads import ClaimDeficit, InspectionResult
from protocols._verdict import ClaimVerdict

__all__ = [
    "SERVER_EVENT_TYPES",
    "ClaimStateEvent",
    "DeficitEvent",
    "ErrorEvent",
    "Grounding",
    "InspectionResultEvent",
    "IntentEvent",
    "IntentSlots",
    "LatencyBreakdown",
    "ResponseEvent",
    "ResponseKind",
    "ServerEvent",
    "SessionCreatedEvent",
    "SpeechStartedEvent",
    "SpeechStoppedEvent",
    "StepProbability",
    "StepProposalEvent",
    "TranscriptFinalEvent",
    "TranscriptPartialEvent",
    "parse_server_event",
]

ResponseKind = Literal["answer", "guidance", "confirm_request", "warning"]


class _ServerEvent(StrictMessage):
    session: Id
    seq: NonNegInt
    server_ts_ns: NonNegInt


class SessionCreatedEvent(_ServerEvent):
    """First event of a socket: the session id to use and what the server expects."""

    type: Literal["session.created"] = "session.created"
    task: Id
    task_title: str = ""
    sample_rate: int = Field(default=16000, ge=8000, le=48000)
    max_frame_bytes: NonNegInt | None = None  # binary messages above this are refused
    max_event_bytes: NonNegInt | None = None  # JSON messages above this are refused
    trace: str | None = None  # file name of this session's trace, when tracing is on


class SpeechStartedEvent(_ServerEvent):
    type: Literal["speech.started"] = "speech.started"
    utterance_id: NonNegInt
    t_ns: NonNegInt  # capture time of the detected speech start


class SpeechStoppedEvent(_ServerEvent):
    type: Literal["speech.stopped"] = "speech.stopped"
    utterance_id: NonNegInt
    t_ns: NonNegInt  # capture time of the detected speech end
    duration_ms: NonNegFloat = 0.0


class _Transcript(_ServerEvent):
    utterance_id: NonNegInt
    text: str
    t_start_ns: NonNegInt
    t_end_ns: NonNegInt
    stt_ms: NonNegFloat = 0.0  # recogniser compute time for this hypothesis
    source: Literal["speech", "text"] = "speech"

    @model_validator(mode="after")
    def _ordered(self) -> _Transcript:
        if self.t_end_ns < self.t_start_ns:
            raise ValueError("t_end_ns is before t_start_ns")
        return self


class TranscriptPartialEvent(_Transcript):
    type: Literal["transcript.partial"] = "transcript.partial"


class TranscriptFinalEvent(_Transcript):
    type: Literal["transcript.final"] = "transcript.final"
    confidence: UnitFloat | None = None


class IntentSlots(Strict):
    """KB ids the utterance refers to (resolved from names and synonyms), when any."""

    part: Id | None = None
    claim: Id | None = None
    step: Id | None = None


class IntentEvent(_ServerEvent):
    type: Literal["intent"] = "intent"
    utterance_id: NonNegInt | None = None
    name: Id  # e.g. "next_step", "identify_part", "confirm"
    slots: IntentSlots = Field(default_factory=IntentSlots)
    confidence: UnitFloat = 1.0
    text: str = ""  # the transcript or typed query it was parsed from


class StepProbability(Strict):
    step: Id
    p: UnitFloat


class StepProposalEvent(_ServerEvent):
    """Eq. proposal_to_claim: P_t over steps, its top-k, and the claims they expand to."""

    type: Literal["step.proposal"] = "step.proposal"
    t_ns: NonNegInt | None = None  # frame the proposal was computed on
    step: Id | None = None  # current step (argmax), None before anything is seen
    top_k: list[StepProbability] = Field(default_factory=list)
    active_claims: list[Id] = Field(default_factory=list)
    expert_weights: dict[str, UnitFloat] = Field(default_factory=dict)  # context gate alpha_t per expert


class ClaimStateEvent(ClaimVerdict, _ServerEvent):
    """The shown state of a claim changed (sent and traced on ``/reasoning/claims`` at each change).

    ``source`` says what changed it; the verdict fields are the latest visual verdict, when any.
    """

    type: Literal["claim.state"] = "claim.state"
    t_ns: NonNegInt | None = None
    step: Id | None = None
    previous: ClaimStatus | None = None  # state before this update, None on the first verdict
    # what set this state: the verifier (vision), an operator label, a robot result
    source: Literal["vision", "operator", "robot", "initial"] | None = None
    # the state the session's memory holds when it differs from the shown one: work done (verified
    # or confirmed) that this frame does not show is shown insufficient and held supported
    held: ClaimStatus | None = None


class LatencyBreakdown(Strict):
    speech_end_to_transcript_ms: NonNegFloat | None = None
    transcript_to_response_ms: NonNegFloat | None = None
    total_ms: NonNegFloat | None = None


class Grounding(Strict):
    """What a response rests on: the claims it cites, their states, and the evidence seen."""

    claims: list[Id] = Field(default_factory=list)
    states: dict[str, ClaimStatus] = Field(default_factory=dict)
    step: Id | None = None
    evidence: EvidenceSummary | None = None


class ResponseEvent(_ServerEvent):
    type: Literal["response"] = "response"
    utterance_id: NonNegInt | None = None  # None for unsolicited guidance and warnings
    text: str = Field(min_length=1)
    kind: ResponseKind
    intent: Id | None = None
    grounded_on: Grounding = Field(default_factory=Grounding)
    latency: LatencyBreakdown = Field(default_factory=LatencyBreakdown)


class DeficitEvent(_ServerEvent):
    type: Literal["deficit"] = "deficit"
    deficit: ClaimDeficit
    published: bool = True  # False when no Zenoh session was available to publish it


class InspectionResultEvent(_ServerEvent):
    type: Literal["inspection.result"] = "inspection.result"
    result: InspectionResult


class ErrorEvent(_ServerEvent):
    """A client message was refused (``code`` is a ProtocolError code or a server code)."""

    type: Literal["error"] = "error"
    code: Id
    message: str = ""
    event_id: str | None = None  # the client's event_id, when the bad event had one
    fatal: bool = False  # True when the server closes the socket after this event


SERVER_EVENT_MODELS = (
    SessionCreatedEvent,
    SpeechStartedEvent,
    SpeechStoppedEvent,
    TranscriptPartialEvent,
    TranscriptFinalEvent,
    IntentEvent,
    StepProposalEvent,
    ClaimStateEvent,
    ResponseEvent,
    DeficitEvent,
    InspectionResultEvent,
    ErrorEvent,
)

ServerEvent = Annotated[
    SessionCreatedEvent
    | SpeechStartedEvent
    | SpeechStoppedEvent
    | TranscriptPartialEvent
    | TranscriptFinalEvent
    | IntentEvent
    | StepProposalEvent
    | ClaimStateEvent
    | ResponseEvent
    | DeficitEvent
    | InspectionResultEvent
    | ErrorEvent,
    Field(discriminator="type"),
]

_REGISTRY = type_registry(SERVER_EVENT_MODELS)
SERVER_EVENT_TYPES: tuple[str, ...] = tuple(_REGISTRY)


def parse_server_event(data: str | bytes, *, max_bytes: int = MAX_EVENT_BYTES) -> ServerEvent:
    """Parse one server event (clients, replay tools, tests); problems raise ProtocolError."""
    return decode_tagged(data, _REGISTRY, what="server event", max_bytes=max_bytes)
