"""Per-session speech pipeline: streaming VAD inline, speech-to-text on a worker thread.

``feed(pcm, t_ns)`` is synchronous and cheap (the VAD costs ~0.1 ms per 32 ms window), so it can be
called straight from the websocket handler on the event loop. Recognition runs off the loop: jobs go to
a small per-session queue drained by one task at a time on an executor (so one session's transcripts
stay in order while several sessions share a thread pool and one loaded model).

Load shedding (memory stays bounded by ``max_pending_utterances`` × ``max_utterance_s``):
* a partial is only started when this session's recogniser is idle and, with a shared
  :class:`~assistant.speech.load.RecognizerLoad`, while the shared pool is idle enough; otherwise
  it is skipped and counted — partials are a courtesy, finals are the contract. None starts during a pause in speech
  (the VAD's silence hang-over), where it would only delay the final;
* a final always queues; when ``max_pending_utterances`` finals are already waiting, the oldest waiting
  one is dropped, counted, and reported as ``UtteranceDropped`` so the client knows it was not heard.

End of turn (``turns`` settings, ``assistant.speech.turns``): with a ``turn_judge`` given, the
speculative final's transcript is judged when its decode finishes; if it is a complete request, the
utterance ends as soon as its pause is ``early_silence_ms`` long (on the recognition thread if the
pause is already that long, else on the ``feed`` that makes it so) instead of waiting for the VAD's
full silence hang-over. The final is then served from that very decode. Without a judge, or with
``early_silence_ms=None``, only the hang-over ends an utterance.

Speculative decode beside a partial: a partial started just before the speech ended would hold the
session's worker through the pause (on a busy CPU past the hang-over), so the pause decode is then
submitted to the executor as a separate task (the executor needs a second thread for that to help;
the pipeline's own has two). A final whose audio that decode covers waits for it without holding a
thread: the worker parks it and the side decode restarts the worker. Results of a side decode are
only stored, never emitted, so the per-session event order is unchanged.

Events are small dataclasses delivered to ``on_event``. With ``loop`` given, every event (VAD ones from
``feed`` and recogniser ones from the worker) is delivered through ``loop.call_soon_threadsafe`` in one
FIFO order, so ``speech.stopped`` always precedes its ``transcript.final`` and no partial follows its
utterance's stop. Without a loop, worker events are delivered on the worker thread.

Times: ``*_ns`` fields named ``t_ns``/``start_ns``/``end_ns`` are capture timestamps (the client's clock,
mapped from the sample position through the timestamps given to ``feed``); ``detected_ns`` and latency
figures use this process's monotonic clock. ``latency_ms`` of a final is speech-stop detection →
transcript ready.
"""

from __future__ import annotations

import asyncio
import contextlib
import threading
import time
from collections import deque
from collections.abc import Callable, Sequence
from concurrent.futures import Executor, ThreadPoolExecutor
from dataclasses import dataclass
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from assistant.speech._timeline import SampleTimeline
from assistant.speech.events import (
    PipelineStats,
    SpeechError,
    SpeechEvent,
    TranscriptFinal,
    TranscriptPartial,
    UtteranceDropped,
    UtteranceStarted,
    UtteranceStopped,
)
from assistant.speech.load import RecognizerLoad
from assistant.speech.stt import SpeechToText, Transcript
from assistant.speech.turns import EndOfTurnConfig, TurnJudge
from assistant.speech.vad import (
    AudioFormatError,
    SpeechStarted,
    SpeechStopped,
    StreamingVAD,
    VADConfig,
    VADEvent,
    pcm16_to_array,
)

__all__ = ["PipelineClosedError", "PipelineConfig", "SpeechPipeline"]


class PipelineClosedError(RuntimeError):
    """Audio or a commit arrived after ``close()``."""


class PipelineConfig(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")

    vad: VADConfig = VADConfig()
    # Audio time between partial transcripts while speaking; None disables partials.
    partial_interval_ms: int | None = Field(500, ge=100)
    max_pending_utterances: int = Field(3, ge=1, le=64)
    # Phrases biasing recognition (e.g. the KB's part names); None = the recogniser's own default.
    vocabulary: tuple[str, ...] | None = None
    # Speculative final: once a pause is ``speech_pad_ms`` old, decode exactly the audio the final
    # would get if the pause became the end; if it does, the final is that result, ready at once.
    speculative_final: bool = True
    # Early end of turn on a complete request (needs a turn judge and speculative finals).
    turns: EndOfTurnConfig = EndOfTurnConfig()


@dataclass
class _Job:
    kind: Literal["partial", "final", "speculative"]
    utterance_id: int
    audio: np.ndarray
    enqueued_ns: int
    stopped: UtteranceStopped | None = None
    key: tuple[int, int] | None = None  # (utterance id, end sample) of a speculative decode


class SpeechPipeline:
    """One audio stream: ``feed`` chunks, get speech and transcript events."""

    def __init__(
        self,
        config: PipelineConfig,
        stt: SpeechToText,
        on_event: Callable[[SpeechEvent], object],
        *,
        loop: asyncio.AbstractEventLoop | None = None,
        executor: Executor | None = None,
        vad: StreamingVAD | None = None,
        turn_judge: TurnJudge | None = None,
        load: RecognizerLoad | None = None,
    ) -> None:
        self.config = config
        self._load = load
        self._stt = stt
        self._on_event = on_event
        self._loop = loop
        self._owns_executor = executor is None
        self._executor = executor or ThreadPoolExecutor(max_workers=2, thread_name_prefix="speech-stt")
        self._vad = vad or StreamingVAD(config.vad)
        self._rate = self._vad.config.sample_rate
        self._timeline = SampleTimeline(self._rate)
        self._partial_every = (
            None
            if config.partial_interval_ms is None
            else round(self._rate * config.partial_interval_ms / 1000)
        )
        self._feed_lock = threading.Lock()  # the VAD and timeline: feed/commit/close may race
        self._lock = threading.RLock()  # re-entrant: a direct callback may call back in
        self._idle = threading.Condition(self._lock)
        self._jobs: deque[_Job] = deque()
        self._running = False
        self._closed = False  # no more audio or commits
        self._stopping = False  # the worker drops what is left
        self._next_id = 1
        self._open_id: int | None = None
        self._last_partial_at = 0
        self._spec_key: tuple[int, int] | None = None  # last speculative decode submitted
        self._spec_results: dict[tuple[int, int], Transcript] = {}
        self._running_spec: tuple[int, int] | None = None  # key of the speculative decode running now
        self._running_kind: str | None = None  # kind of the job the worker is recognising now
        self._side_spec: tuple[int, int] | None = None  # speculative decode running beside a partial
        self._stats = PipelineStats()
        early_ms = config.turns.early_silence_ms
        self._turn_judge = turn_judge if config.speculative_final and early_ms is not None else None
        self._early_silence = 0 if early_ms is None else round(self._rate * early_ms / 1000)
        self._complete_key: tuple[int, int] | None = None  # speculative decode judged complete

    # -- public API -------------------------------------------------------------------------------

    @property
    def stats(self) -> PipelineStats:
        with self._lock:
            return PipelineStats(**vars(self._stats))

    @property
    def in_speech(self) -> bool:
        return self._vad.in_speech

    def feed(self, pcm: bytes | bytearray | memoryview | np.ndarray, t_ns: int) -> None:
        """Add one chunk of mono PCM16 captured at ``t_ns`` (capture time of its first sample)."""
        if self._closed:
            raise PipelineClosedError("speech pipeline is closed")
        if isinstance(t_ns, bool) or not isinstance(t_ns, int | np.integer) or t_ns < 0:
            raise AudioFormatError(f"capture timestamp must be a non-negative integer in ns, got {t_ns!r}")
        samples = pcm16_to_array(pcm)
        with self._feed_lock:
            if self._closed:
                raise PipelineClosedError("speech pipeline is closed")
            self._timeline.add(samples.size, int(t_ns))
            self._handle(self._vad.feed(samples))
            self._maybe_partial()
            self._maybe_end_turn_locked()

    def commit(self) -> int | None:
        """Push-to-talk end: finish the open utterance now. Returns its id, or None if none was open."""
        if self._closed:
            raise PipelineClosedError("speech pipeline is closed")
        with self._feed_lock:
            return self._handle(self._vad.end_utterance("forced"))

    def wait_idle(self, timeout: float | None = None) -> bool:
        """Block until no recognition is queued or running; False on timeout."""
        with self._idle:
            return self._idle.wait_for(
                lambda: not self._running and not self._jobs and self._side_spec is None, timeout
            )

    async def drain(self, timeout: float | None = None) -> bool:
        """Async ``wait_idle``; events scheduled on the loop before it returns are delivered first."""
        return await asyncio.to_thread(self.wait_idle, timeout)

    def close(self, *, flush: bool = True, timeout: float | None = 10.0) -> None:
        """Stop accepting audio; with ``flush`` finish the open utterance and wait for its final."""
        with self._feed_lock:
            if self._closed:
                return
            if flush:
                self._handle(self._vad.end_utterance("forced"))
            self._closed = True
        if flush:
            self.wait_idle(timeout)
        with self._lock:
            self._stopping = True
            self._jobs.clear()
            self._idle.notify_all()
        if self._owns_executor:
            self._executor.shutdown(wait=False, cancel_futures=True)

    # -- VAD events -------------------------------------------------------------------------------

    def _handle(self, events: Sequence[VADEvent]) -> int | None:
        finished: int | None = None
        for ev in events:
            if isinstance(ev, SpeechStarted):
                with self._lock:
                    self._open_id = self._next_id
                    self._next_id += 1
                    self._stats.utterances += 1
                    self._last_partial_at = self._vad.position_samples
                    self._emit_locked(
                        UtteranceStarted(
                            self._open_id, self._timeline.ns(ev.start_sample), time.monotonic_ns()
                        )
                    )
            elif isinstance(ev, SpeechStopped):
                finished = self._on_stopped(ev)
        return finished

    def _on_stopped(self, ev: SpeechStopped) -> int:
        now = time.monotonic_ns()
        with self._lock:
            utterance_id = self._open_id if self._open_id is not None else self._next_id
            self._open_id = None
            stopped = UtteranceStopped(
                utterance_id=utterance_id,
                start_ns=self._timeline.ns(ev.start_sample),
                end_ns=self._timeline.ns(ev.end_sample),
                audio_s=ev.duration_s,
                reason=ev.reason,
                detected_ns=now,
            )
            self._emit_locked(stopped)
            # Pending partials are obsolete once the utterance has ended.
            self._jobs = deque(j for j in self._jobs if j.kind == "final")
            # A final whose speculative decode is running counts as being recognised, not waiting.
            in_flight = (self._running_spec, self._side_spec)
            while sum(1 for j in self._jobs if j.key not in in_flight) >= self.config.max_pending_utterances:
                dropped = next(j for j in self._jobs if j.key not in in_flight)
                self._jobs.remove(dropped)
                audio_s = dropped.audio.size / self._rate
                self._stats.dropped_utterances += 1
                self._stats.dropped_audio_s += audio_s
                self._emit_locked(UtteranceDropped(dropped.utterance_id, audio_s))
            key = (utterance_id, ev.end_sample)
            self._spec_results = {k: v for k, v in self._spec_results.items() if k == key}
            self._jobs.append(_Job("final", utterance_id, ev.audio, now, stopped, key))
            self._start_worker_locked()
        return utterance_id

    def _maybe_end_turn_locked(self) -> None:
        """End the open utterance if its pause is long enough and was judged a complete request.

        Caller holds ``_feed_lock``. The key check makes sure the judged decode covers exactly the
        audio the final would get now (same utterance, same pause).
        """
        vad = self._vad
        pause = vad.pause_start_sample
        if self._turn_judge is None or pause is None or self._open_id is None or self._closed:
            return
        if self._complete_key != (self._open_id, pause + vad.pad_samples):
            return
        if vad.position_samples - pause < self._early_silence:
            return
        with self._lock:
            self._stats.early_turns += 1
        self._handle(vad.end_utterance("silence"))

    def _judge_turn(self, key: tuple[int, int], text: str, audio: np.ndarray) -> None:
        """On the recognition thread: judge a speculative transcript, end the turn if it is done."""
        assert self._turn_judge is not None
        try:
            complete = self._turn_judge.is_complete(text, audio)
        except Exception:  # a failing judge must not cost the utterance: keep the long pause
            complete = False
        if not complete:
            return
        with self._feed_lock:
            self._complete_key = key
            self._maybe_end_turn_locked()

    def _maybe_speculate(self) -> None:
        """In a pause at least one pad long, decode the would-be final audio (once per pause)."""
        vad = self._vad
        pause = vad.pause_start_sample
        if not self.config.speculative_final or pause is None or self._open_id is None:
            return
        end = pause + vad.pad_samples
        if vad.position_samples < end:
            return
        key = (self._open_id, end)
        with self._lock:
            if key == self._spec_key or self._jobs or self._side_spec is not None:
                return
            # A partial started just before the speech ended would hold the recogniser through the
            # pause (on a busy CPU, past the hang-over): decode beside it instead of after it.
            beside_partial = self._running and self._running_kind == "partial"
            if self._running and not beside_partial:
                return
            audio = vad.current_audio()
            if audio is None:
                return
            self._spec_key = key
            self._stats.speculative += 1
            clip = audio[: end - vad.padded_start_sample]
            job = _Job("speculative", self._open_id, clip, time.monotonic_ns(), key=key)
            if beside_partial and not self._stopping:
                self._side_spec = key
                try:
                    self._executor.submit(self._run_side_speculation, job)
                except RuntimeError:  # executor shut down
                    self._side_spec = None
                return
            self._jobs.append(job)
            self._start_worker_locked()

    def _run_side_speculation(self, job: _Job) -> None:
        """A speculative decode beside the session's worker (see ``_maybe_speculate``)."""
        assert job.key is not None
        try:
            with self._decoding():
                result: Transcript | None = self._stt.transcribe(
                    job.audio, partial=False, vocabulary=self.config.vocabulary
                )
        except Exception:  # the final will be decoded on its own
            result = None
        with self._lock:
            if result is not None and not self._stopping:
                self._spec_results[job.key] = result
            self._side_spec = None
            if self._jobs:
                self._start_worker_locked()  # a final parked for this decode
            self._idle.notify_all()
        if result is not None and self._turn_judge is not None:
            self._judge_turn(job.key, result.text, job.audio)

    def _maybe_partial(self) -> None:
        # No partial in a pause: the words are already out, and a recognition started now would only
        # delay the final that is probably about to follow (a speculative final runs instead).
        if self._vad.in_pause:
            self._maybe_speculate()
            return
        if self._partial_every is None or not self._vad.in_speech:
            return
        position = self._vad.position_samples
        if position - self._last_partial_at < self._partial_every:
            return
        with self._lock:
            self._last_partial_at = position
            busy = self._load is not None and not self._load.admits_partial  # the shared pool is busy
            if self._running or self._jobs or self._open_id is None or busy:
                self._stats.partials_skipped += 1
                return
            audio = self._vad.current_audio()
            if audio is None:
                return
            self._jobs.append(_Job("partial", self._open_id, audio, time.monotonic_ns()))
            self._start_worker_locked()

    # -- worker -----------------------------------------------------------------------------------

    def _decoding(self) -> contextlib.AbstractContextManager[None]:
        return self._load.decoding() if self._load is not None else contextlib.nullcontext()

    def _start_worker_locked(self) -> None:
        if self._running or self._stopping:
            return
        self._running = True
        try:
            self._executor.submit(self._drain_jobs)
        except RuntimeError:  # executor shut down
            self._running = False
            self._idle.notify_all()

    def _drain_jobs(self) -> None:
        while True:
            with self._lock:
                parked = (
                    self._side_spec is not None and bool(self._jobs) and self._jobs[0].key == self._side_spec
                )
                if not self._jobs or self._stopping or parked:
                    # A final whose decode runs beside: it waits without holding a worker thread;
                    # the side decode restarts the worker when it is done.
                    self._running = False
                    self._running_kind = None
                    self._idle.notify_all()
                    return
                job = self._jobs.popleft()
                self._running_kind = job.kind
                ready = self._spec_results.pop(job.key, None) if job.kind == "final" else None
                if ready is not None:  # the speculative decode of exactly this audio is done
                    self._stats.speculative_hits += 1
                    self._emit_result_locked(job, ready, time.monotonic_ns())
                    continue
                self._running_spec = job.key if job.kind == "speculative" else None
            started = time.monotonic_ns()
            try:
                with self._decoding():
                    result = self._stt.transcribe(
                        job.audio, partial=job.kind == "partial", vocabulary=self.config.vocabulary
                    )
            except Exception as exc:  # report, keep serving the session
                with self._lock:
                    self._stats.errors += 1
                    if job.kind == "final":
                        self._emit_locked(
                            SpeechError(job.utterance_id, "stt_failed", f"{type(exc).__name__}: {exc}")
                        )
                continue
            with self._lock:
                self._emit_result_locked(job, result, started)
            if job.kind == "speculative" and self._turn_judge is not None and job.key is not None:
                self._judge_turn(
                    job.key, result.text, job.audio
                )  # outside ``_lock``: takes ``_feed_lock`` first

    def _emit_result_locked(self, job: _Job, result: Transcript, started_ns: int) -> None:
        if job.kind == "speculative":
            assert job.key is not None
            self._spec_results[job.key] = result
            return
        if job.kind == "partial":
            if job.utterance_id != self._open_id or not result.text:
                return
            self._stats.partials += 1
            self._emit_locked(
                TranscriptPartial(job.utterance_id, result.text, result.audio_s, result.compute_ms)
            )
            return
        stopped = job.stopped
        assert stopped is not None
        self._stats.finals += 1
        self._emit_locked(
            TranscriptFinal(
                utterance_id=job.utterance_id,
                text=result.text,
                start_ns=stopped.start_ns,
                end_ns=stopped.end_ns,
                audio_s=result.audio_s,
                reason=stopped.reason,
                path=result.path,
                queue_ms=(started_ns - job.enqueued_ns) / 1e6,
                compute_ms=result.compute_ms,
                latency_ms=(time.monotonic_ns() - stopped.detected_ns) / 1e6,
                avg_logprob=result.avg_logprob,
                no_speech_prob=result.no_speech_prob,
            )
        )

    def _emit_locked(self, event: SpeechEvent) -> None:
        if self._loop is not None:
            with contextlib.suppress(RuntimeError):  # loop closed: the session is gone
                self._loop.call_soon_threadsafe(self._on_event, event)
        else:
            self._on_event(event)
