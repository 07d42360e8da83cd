"""The speech pipeline's events and counters, apart from the pipeline that makes them.

Each event carries its wire ``type`` (the websocket event name the session forwards); times are
capture nanoseconds of the audio stream, ``*_ms`` wall-clock milliseconds on the recognition side.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, Literal

__all__ = [
    "PipelineStats",
    "SpeechError",
    "SpeechEvent",
    "TranscriptFinal",
    "TranscriptPartial",
    "UtteranceDropped",
    "UtteranceStarted",
    "UtteranceStopped",
]


@dataclass(frozen=True)
class UtteranceStarted:
    type: ClassVar[str] = "speech.started"
    utterance_id: int
    t_ns: int
    detected_ns: int


@dataclass(frozen=True)
class UtteranceStopped:
    type: ClassVar[str] = "speech.stopped"
    utterance_id: int
    start_ns: int
    end_ns: int
    audio_s: float
    reason: Literal["silence", "max_length", "forced"]
    detected_ns: int


@dataclass(frozen=True)
class TranscriptPartial:
    type: ClassVar[str] = "transcript.partial"
    utterance_id: int
    text: str
    audio_s: float
    compute_ms: float


@dataclass(frozen=True)
class TranscriptFinal:
    type: ClassVar[str] = "transcript.final"
    utterance_id: int
    text: str
    start_ns: int
    end_ns: int
    audio_s: float
    reason: Literal["silence", "max_length", "forced"]
    path: Literal["window", "full"]
    queue_ms: float
    compute_ms: float
    latency_ms: float
    avg_logprob: float
    no_speech_prob: float


@dataclass(frozen=True)
class UtteranceDropped:
    type: ClassVar[str] = "utterance.dropped"
    utterance_id: int
    audio_s: float
    reason: str = "stt_backlog"


@dataclass(frozen=True)
class SpeechError:
    type: ClassVar[str] = "error"
    utterance_id: int
    code: str
    message: str


SpeechEvent = (
    UtteranceStarted | UtteranceStopped | TranscriptPartial | TranscriptFinal | UtteranceDropped | SpeechError
)


@dataclass
class PipelineStats:
    utterances: int = 0
    finals: int = 0
    partials: int = 0
    partials_skipped: int = 0
    dropped_utterances: int = 0
    dropped_audio_s: float = 0.0
    errors: int = 0
    speculative: int = 0  # speculative decodes run
    speculative_hits: int = 0  # finals served from a speculative decode
    early_turns: int = 0  # utterances ended early because the transcript was a complete request
