"""Speech recogniser output to wire events and utterances.

The speech pipeline (VAD -> STT on its own worker) reports :data:`~assistant.speech.SpeechEvent`
values on the loop; :meth:`SpeechProcessor.process_speech` turns each into its server event
(``speech.started``, ``speech.stopped``, ``transcript.partial``, ``transcript.final``), traces final
transcripts on ``/speech/transcript`` (publish time: end of speech on the capture clock) and hands
the text of a final transcript to the dialogue as an :class:`~assistant.processors.dialogue.Utterance`.
An empty final transcript gets "Sorry, I did not catch that"; recogniser backlog and errors become
``error`` events. Events are processed one at a time, in order, by :meth:`run`.
"""

from __future__ import annotations

import asyncio
import logging
import time
from typing import Protocol

from assistant.processors.dialogue import Utterance
from assistant.processors.ports import EventSink, SessionMetrics, TraceSink
from assistant.processors.responses import ResponseSender, ResponseTiming
from assistant.reasoning.responder import Response
from assistant.speech import (
    SpeechError,
    SpeechEvent,
    TranscriptFinal,
    TranscriptPartial,
    UtteranceDropped,
    UtteranceStarted,
    UtteranceStopped,
)
from assistant.utterances import UtteranceLedger
from protocols import (
    SpeechStartedEvent,
    SpeechStoppedEvent,
    Topic,
    TranscriptFinalEvent,
    TranscriptPartialEvent,
)

__all__ = ["SpeechProcessor", "UtteranceConsumer"]

log = logging.getLogger(__name__)
NOT_CAUGHT = "Sorry, I did not catch that. Could you say it again?"


class UtteranceConsumer(Protocol):
    async def process_input(self, item: Utterance) -> None: ...


class SpeechProcessor:
    def __init__(
        self,
        ledger: UtteranceLedger,
        dialogue: UtteranceConsumer,
        responses: ResponseSender,
        events: EventSink,
        trace: TraceSink,
        metrics: SessionMetrics,
        sample_rate: int = 16000,
    ) -> None:
        self.ledger = ledger
        self.dialogue = dialogue
        self.responses = responses
        self.events = events
        self.trace = trace
        self.metrics = metrics
        self.sample_rate = sample_rate
        self._queue: asyncio.Queue[SpeechEvent] = asyncio.Queue()
        self._closed = False

    def enqueue(self, event: SpeechEvent) -> None:
        """Loop callback of the speech pipeline: queue the event for :meth:`run`."""
        if not self._closed:
            self._queue.put_nowait(event)

    def stop(self) -> None:
        self._closed = True

    async def run(self) -> None:
        while True:
            event = await self._queue.get()
            try:
                await self.process_speech(event)
            except Exception:  # one bad event must not end the session's speech path
                log.exception("speech event failed")

    async def process_speech(self, event: SpeechEvent) -> None:
        ledger = self.ledger
        if isinstance(event, UtteranceStarted):
            uid = ledger.started(event.utterance_id, event.t_ns)
            await self.events.emit(SpeechStartedEvent, utterance_id=uid, t_ns=event.t_ns)
            return
        uid = ledger.uid(event.utterance_id)
        if isinstance(event, UtteranceStopped):
            ledger.stopped(event.utterance_id, event.detected_ns / 1e9)
            await self.events.emit(
                SpeechStoppedEvent, utterance_id=uid, t_ns=event.end_ns, duration_ms=event.audio_s * 1000
            )
        elif isinstance(event, TranscriptPartial):
            start = ledger.start_ns(event.utterance_id)
            await self.events.emit(
                TranscriptPartialEvent,
                utterance_id=uid,
                text=event.text,
                t_start_ns=start,
                t_end_ns=start + int(event.audio_s * 1e9),
                stt_ms=event.compute_ms,
            )
        elif isinstance(event, TranscriptFinal):
            await self._final(uid, event)
        elif isinstance(event, UtteranceDropped):
            self.metrics.audio_dropped(event.audio_s * self.sample_rate)
            await self.events.error(
                "audio_dropped", f"speech recognition fell behind; {event.audio_s:.1f} s not heard"
            )
        elif isinstance(event, SpeechError):
            await self.events.error(event.code, event.message)

    async def _final(self, uid: int, event: TranscriptFinal) -> None:
        self.metrics.transcript_done(event.compute_ms)
        end_ns = max(event.end_ns, event.start_ns)
        wire = await self.events.emit(
            TranscriptFinalEvent,
            utterance_id=uid,
            text=event.text,
            t_start_ns=event.start_ns,
            t_end_ns=end_ns,
            stt_ms=event.compute_ms,
        )
        self.trace.record(Topic.SPEECH_TRANSCRIPT, wire, end_ns)
        _, stopped = self.ledger.finish(event.utterance_id)
        timing = ResponseTiming(time.monotonic(), stopped, event.latency_ms)
        if event.text.strip():
            start_ns = min(event.start_ns, end_ns)
            await self.dialogue.process_input(Utterance(uid, event.text, "voice", end_ns, timing, start_ns))
        else:
            await self.responses.send(Response(NOT_CAUGHT, "answer"), uid, timing)
