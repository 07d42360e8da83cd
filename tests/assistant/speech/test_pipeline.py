from __future__ import annotations

import asyncio
import threading
import time
from collections.abc import Sequence

import numpy as np
import pytest

from assistant.speech import (
    AudioFormatError,
    PipelineClosedError,
    PipelineConfig,
    SpeechPipeline,
    Transcript,
    TranscriptFinal,
    TranscriptPartial,
    UtteranceDropped,
    UtteranceStarted,
    UtteranceStopped,
    VADConfig,
    WhisperSTT,
)
from assistant.speech.load import RecognizerLoad

from ._speech_audio import RATE, fuzzy_has, stream

CHUNK = 320  # 20 ms
NS_PER_SAMPLE = 1e9 / RATE
T0_NS = 1_700_000_000_000_000_000  # an arbitrary capture clock origin


def feed_stream(pipeline: SpeechPipeline, audio: np.ndarray, t0_ns: int = T0_NS) -> None:
    for i in range(0, audio.size, CHUNK):
        pipeline.feed(audio[i : i + CHUNK].tobytes(), t0_ns + round(i * NS_PER_SAMPLE))


def of_type(events: list, kind: type) -> list:
    return [e for e in events if isinstance(e, kind)]


def test_one_final_per_utterance_in_order(whisper_stt: WhisperSTT) -> None:
    ids = ["q_where_small_gear", "c_yes_seated", "q_tools", "x_unknown"]
    audio, truths = stream(ids, gap_s=1.0)
    events: list = []
    pipeline = SpeechPipeline(PipelineConfig(partial_interval_ms=None), whisper_stt, events.append)
    feed_stream(pipeline, audio)
    pipeline.close(flush=True, timeout=30)

    finals = of_type(events, TranscriptFinal)
    assert [f.utterance_id for f in finals] == [1, 2, 3, 4]
    for final, truth in zip(finals, truths, strict=True):
        assert final.reason == "silence" and final.path == "window"
        # Capture times map back to the true bounds (plus the 100 ms padding and the model's lag).
        true_start, true_end = T0_NS + truth.start * NS_PER_SAMPLE, T0_NS + truth.end * NS_PER_SAMPLE
        assert true_start - 0.25e9 <= final.start_ns <= true_start + 0.05e9
        assert true_end - 0.05e9 <= final.end_ns <= true_end + 0.3e9
        # (a final served by a speculative decode finished before the stop: latency < compute)
        assert final.latency_ms >= 0 and final.compute_ms > 0 and final.queue_ms >= 0
    assert fuzzy_has(finals[0].text, "small gear") and fuzzy_has(finals[3].text, "weather")
    # Per utterance: started, then stopped, then final.
    for uid in (1, 2, 3, 4):
        kinds = [type(e) for e in events if getattr(e, "utterance_id", None) == uid]
        assert kinds == [UtteranceStarted, UtteranceStopped, TranscriptFinal]
    stats = pipeline.stats
    assert (stats.utterances, stats.finals, stats.dropped_utterances) == (4, 4, 0)


def test_timestamps_follow_capture_clock_gaps(whisper_stt: WhisperSTT) -> None:
    """A client-side gap (dropped packets, paused mic) shows up in the capture times, not sample counts."""
    a, (ta,) = stream(["c_no_wrong"], gap_s=0.5)
    b, (tb,) = stream(["r_repeat"], gap_s=0.5)
    events: list = []
    pipeline = SpeechPipeline(PipelineConfig(partial_interval_ms=None), whisper_stt, events.append)
    feed_stream(pipeline, a, T0_NS)
    later = T0_NS + 60_000_000_000  # second recording starts one minute later
    feed_stream(pipeline, b, later)
    pipeline.close(timeout=30)
    first, second = of_type(events, TranscriptFinal)
    assert abs(first.end_ns - (T0_NS + ta.end * NS_PER_SAMPLE)) < 0.3e9
    assert abs(second.start_ns - (later + tb.start * NS_PER_SAMPLE)) < 0.3e9


def test_partials_arrive_while_speaking_and_before_the_final(whisper_stt: WhisperSTT) -> None:
    audio, _ = stream(["q_safety"], gap_s=0.5)
    events: list = []
    pipeline = SpeechPipeline(PipelineConfig(partial_interval_ms=500), whisper_stt, events.append)
    for i in range(0, audio.size, CHUNK):
        pipeline.feed(audio[i : i + CHUNK].tobytes(), T0_NS + round(i * NS_PER_SAMPLE))
        pipeline.wait_idle(10)  # as if the recogniser kept up with real time
    pipeline.close(timeout=30)
    partials = of_type(events, TranscriptPartial)
    assert partials and all(p.utterance_id == 1 and p.text for p in partials)
    assert [type(e) for e in events][-1] is TranscriptFinal
    assert events.index(partials[-1]) < events.index(of_type(events, UtteranceStopped)[0])
    assert pipeline.stats.partials == len(partials)


def test_push_to_talk_commit(whisper_stt: WhisperSTT) -> None:
    audio, _ = stream(["c_yes_inserted"], gap_s=1.0)
    events: list = []
    config = PipelineConfig(vad=VADConfig(min_silence_ms=None), partial_interval_ms=None)
    pipeline = SpeechPipeline(config, whisper_stt, events.append)
    feed_stream(pipeline, audio)
    assert pipeline.wait_idle(5)
    assert not of_type(events, TranscriptFinal), "push-to-talk must wait for the commit"
    assert pipeline.commit() == 1
    assert pipeline.wait_idle(30)
    (final,) = of_type(events, TranscriptFinal)
    assert final.reason == "forced" and fuzzy_has(final.text, "inserted")
    assert pipeline.commit() is None  # nothing open any more
    pipeline.close()


def test_commit_mid_utterance_in_vad_mode(whisper_stt: WhisperSTT) -> None:
    audio, (truth,) = stream(["q_where_small_gear"], gap_s=0.5)
    events: list = []
    pipeline = SpeechPipeline(PipelineConfig(partial_interval_ms=None), whisper_stt, events.append)
    feed_stream(pipeline, audio[: truth.start + RATE])  # one second into the question
    assert pipeline.in_speech
    assert pipeline.commit() == 1
    pipeline.close(timeout=30)
    (final,) = of_type(events, TranscriptFinal)
    assert final.reason == "forced" and final.audio_s < 1.3


def test_events_are_delivered_on_the_event_loop(whisper_stt: WhisperSTT) -> None:
    audio, _ = stream(["q_next_step", "c_large_gear_in"], gap_s=1.0)

    async def main() -> tuple[list, set[int], int]:
        loop = asyncio.get_running_loop()
        queue: asyncio.Queue = asyncio.Queue()
        threads: set[int] = set()

        def on_event(event: object) -> None:
            threads.add(threading.get_ident())
            queue.put_nowait(event)

        pipeline = SpeechPipeline(PipelineConfig(), whisper_stt, on_event, loop=loop)
        for i in range(0, audio.size, CHUNK * 5):
            pipeline.feed(audio[i : i + CHUNK * 5].tobytes(), T0_NS + round(i * NS_PER_SAMPLE))
            await asyncio.sleep(0)
        assert await pipeline.drain(30)
        pipeline.close()
        events = []
        while not queue.empty():
            events.append(queue.get_nowait())
        return events, threads, threading.get_ident()

    events, threads, loop_thread = asyncio.run(main())
    assert threads == {loop_thread}
    finals = of_type(events, TranscriptFinal)
    assert len(finals) == 2
    for final in finals:
        stopped = next(
            e for e in events if isinstance(e, UtteranceStopped) and e.utterance_id == final.utterance_id
        )
        assert events.index(stopped) < events.index(final)
        late = [e for e in events[events.index(stopped) :] if isinstance(e, TranscriptPartial)]
        assert all(p.utterance_id != final.utterance_id for p in late)


class GatedSTT:
    """A deliberately slow recogniser (blocks until released) to overload the pipeline."""

    def __init__(self) -> None:
        self.release = threading.Event()
        self.started = threading.Event()
        self.calls: list[bool] = []

    def transcribe(
        self, audio: np.ndarray, *, partial: bool = False, vocabulary: Sequence[str] | None = None
    ) -> Transcript:
        self.calls.append(partial)
        self.started.set()
        assert self.release.wait(30)
        return Transcript("ok", audio.size / RATE, 1.0, "window", -0.1, 0.0)


def test_overload_drops_oldest_pending_and_counts_it() -> None:
    ids = ["c_yes_seated", "c_no_wrong", "r_repeat", "q_tools", "q_history", "x_unknown"]
    audio, truths = stream(ids, gap_s=0.8)
    stt = GatedSTT()
    events: list = []
    # No partials and no speculation: the first job is then always utterance 1's final, whatever
    # the thread scheduling (a queued partial may be discarded before the worker picks it up).
    config = PipelineConfig(max_pending_utterances=2, partial_interval_ms=None, speculative_final=False)
    pipeline = SpeechPipeline(config, stt, events.append)
    feed_stream(pipeline, audio)
    assert stt.started.is_set()
    # Utterance 1's final is stuck in the recogniser; only the newest two finals may wait, so
    # finals 2..4 are dropped as 5 and 6 arrive.
    assert stt.calls == [False]
    stats = pipeline.stats
    assert stats.dropped_utterances == 3
    assert [e.utterance_id for e in of_type(events, UtteranceDropped)] == [2, 3, 4]
    expected_s = sum(e.audio_s for e in of_type(events, UtteranceStopped) if 2 <= e.utterance_id <= 4)
    assert stats.dropped_audio_s == pytest.approx(expected_s)
    stt.release.set()
    assert pipeline.wait_idle(10)
    assert [f.utterance_id for f in of_type(events, TranscriptFinal)] == [1, 5, 6]
    assert pipeline.stats.finals + pipeline.stats.dropped_utterances == len(truths)
    assert stt.calls == [False, False, False]  # dropped audio was never recognised
    pipeline.close()


def test_busy_recogniser_skips_partials() -> None:
    audio, _ = stream(["q_where_small_gear", "q_history"], gap_s=0.8)
    stt = GatedSTT()
    events: list = []
    pipeline = SpeechPipeline(PipelineConfig(partial_interval_ms=200), stt, events.append)
    feed_stream(pipeline, audio)
    assert stt.started.is_set()
    assert pipeline.stats.partials_skipped > 0  # nothing more starts while the recogniser is stuck
    stt.release.set()
    assert pipeline.wait_idle(10)
    assert not of_type(events, TranscriptPartial)  # a stale partial of an ended utterance is never sent
    pipeline.close()


class InstantSTT:
    """A recogniser that answers at once and records which kinds of decode it ran."""

    def __init__(self) -> None:
        self.calls: list[bool] = []

    def transcribe(
        self, audio: np.ndarray, *, partial: bool = False, vocabulary: Sequence[str] | None = None
    ) -> Transcript:
        self.calls.append(partial)
        return Transcript("ok", audio.size / RATE, 1.0, "window", -0.1, 0.0)


def feed_paced(pipeline: SpeechPipeline, audio: np.ndarray, t0_ns: int = T0_NS) -> None:
    """``feed_stream``, waiting after each chunk until the pipeline is idle: every decode it schedules
    runs before the next audio arrives, as with live audio on an idle machine (fed at full speed, a
    newer partial replaces one the worker thread has not started yet, however loaded the machine)."""
    for i in range(0, audio.size, CHUNK):
        pipeline.feed(audio[i : i + CHUNK].tobytes(), t0_ns + round(i * NS_PER_SAMPLE))
        assert pipeline.wait_idle(10)


def test_partials_yield_to_other_sessions_decodes_in_the_shared_pool() -> None:
    audio, truths = stream(["q_where_small_gear"], gap_s=0.8)
    config = PipelineConfig(partial_interval_ms=100, speculative_final=False)
    runs: dict[str, list[bool]] = {}
    for case in ("idle pool", "busy pool"):
        load = RecognizerLoad(workers=2, partial_max_running=0)
        stt = InstantSTT()
        events: list = []
        pipeline = SpeechPipeline(config, stt, events.append, load=load)
        if case == "busy pool":
            with load.decoding():  # another session's final is being decoded meanwhile
                assert not load.admits_partial and load.running == 1
                feed_paced(pipeline, audio)
        else:
            feed_paced(pipeline, audio)
        assert load.running == 0  # every decode was counted in and out
        assert [f.utterance_id for f in of_type(events, TranscriptFinal)] == [1]  # finals never wait
        runs[case] = stt.calls
        pipeline.close()
    assert runs["idle pool"].count(True) >= 3  # a partial every 100 ms of speech on an idle pool
    assert runs["busy pool"] == [False]  # only the final ran; every partial was skipped
    assert truths


def test_recognizer_load_counts_decodes_and_admits_partials_below_its_limit() -> None:
    load = RecognizerLoad(workers=2, partial_max_running=1)
    assert load.admits_partial and not load.saturated
    with load.decoding():
        assert load.admits_partial and load.running == 1
        with load.decoding():
            assert not load.admits_partial and load.saturated
    assert load.running == 0
    with pytest.raises(ValueError):
        RecognizerLoad(workers=0)
    with pytest.raises(ValueError):
        RecognizerLoad(workers=1, partial_max_running=-1)


def test_bad_input_is_a_typed_error(whisper_stt: WhisperSTT) -> None:
    pipeline = SpeechPipeline(PipelineConfig(), whisper_stt, lambda e: None)
    with pytest.raises(AudioFormatError):
        pipeline.feed(b"\x00\x01\x02", T0_NS)
    with pytest.raises(AudioFormatError):
        pipeline.feed(b"\x00\x00", -5)
    with pytest.raises(AudioFormatError):
        pipeline.feed(b"\x00\x00", 1.5)  # type: ignore[arg-type]
    pipeline.close()
    with pytest.raises(PipelineClosedError):
        pipeline.feed(b"\x00\x00", T0_NS)
    with pytest.raises(PipelineClosedError):
        pipeline.commit()


def test_close_flushes_the_open_utterance(whisper_stt: WhisperSTT) -> None:
    audio, (truth,) = stream(["c_cover_not_seated"], gap_s=0.5)
    events: list = []
    pipeline = SpeechPipeline(PipelineConfig(partial_interval_ms=None), whisper_stt, events.append)
    feed_stream(pipeline, audio[: truth.end])  # stream ends mid-hang-over
    assert not of_type(events, TranscriptFinal)
    pipeline.close(flush=True, timeout=30)
    (final,) = of_type(events, TranscriptFinal)
    assert final.reason == "forced" and fuzzy_has(final.text, "seated")


def test_close_from_another_thread_while_feeding(whisper_stt: WhisperSTT) -> None:
    audio, (truth,) = stream(["q_where_pinion"], gap_s=0.5)
    events: list = []
    pipeline = SpeechPipeline(PipelineConfig(partial_interval_ms=None), whisper_stt, events.append)
    feed_stream(pipeline, audio[: truth.start + RATE // 2])
    closer = threading.Thread(target=pipeline.close, kwargs={"flush": True, "timeout": 30})
    closer.start()
    silence = np.zeros(CHUNK, np.int16).tobytes()
    i, rejected = truth.start + RATE // 2, False
    deadline = time.monotonic() + 30
    while not rejected and time.monotonic() < deadline:  # feed until the close lands
        chunk = audio[i : i + CHUNK].tobytes() if i < audio.size else silence
        try:
            pipeline.feed(chunk, T0_NS + round(i * NS_PER_SAMPLE))
        except PipelineClosedError:
            rejected = True
        i += CHUNK
    closer.join(30)
    assert not closer.is_alive() and rejected
    finals = of_type(events, TranscriptFinal)
    assert len(finals) == 1 and finals[0].reason in ("forced", "silence")
    assert pipeline.stats.utterances == 1


class RecordingSTT:
    """Returns at once and keeps the audio it was asked to recognise (to check what was decoded)."""

    def __init__(self) -> None:
        self.audio: list[np.ndarray] = []

    def transcribe(
        self, audio: np.ndarray, *, partial: bool = False, vocabulary: Sequence[str] | None = None
    ) -> Transcript:
        self.audio.append(audio.copy())
        return Transcript(f"decode {len(self.audio)}", audio.size / RATE, 1.0, "window", -0.1, 0.0)


def test_speculative_final_decodes_the_final_audio_once_in_the_pause() -> None:
    audio, _truths = stream(["q_tools"], gap_s=1.0)
    stt = RecordingSTT()
    events: list = []
    pipeline = SpeechPipeline(PipelineConfig(partial_interval_ms=None), stt, events.append)
    # Let every speculative decode finish before more audio arrives, as it does in real time when
    # recognition is faster than the VAD's silence hang-over.
    for i in range(0, audio.size, CHUNK):
        pipeline.feed(audio[i : i + CHUNK].tobytes(), T0_NS + round(i * NS_PER_SAMPLE))
        assert pipeline.wait_idle(10)
    pipeline.close(flush=True, timeout=10)
    stopped = of_type(events, UtteranceStopped)
    finals = of_type(events, TranscriptFinal)
    assert len(stopped) == len(finals) == 1
    stats = pipeline.stats
    assert stats.speculative >= 1 and stats.speculative_hits == 1
    # The final is the last speculative result: no second decode of the same audio ...
    assert len(stt.audio) == stats.speculative and finals[0].text == f"decode {len(stt.audio)}"
    # ... and what was decoded is exactly the final utterance's audio.
    assert stt.audio[-1].size == round(stopped[0].audio_s * RATE)


def test_speech_after_a_pause_discards_the_speculation() -> None:
    audio, _ = stream(["q_where_small_gear", "q_tools"], gap_s=0.0)  # ~1 s of silence between the clips
    stt = RecordingSTT()
    events: list = []
    config = PipelineConfig(partial_interval_ms=None, vad=VADConfig(min_silence_ms=2500))
    pipeline = SpeechPipeline(config, stt, events.append)
    for i in range(0, audio.size, CHUNK):
        pipeline.feed(audio[i : i + CHUNK].tobytes(), T0_NS + round(i * NS_PER_SAMPLE))
        pipeline.wait_idle(10)  # every speculation finishes before more audio arrives
    pipeline.close(flush=True, timeout=10)
    finals = of_type(events, TranscriptFinal)
    assert len(finals) == 1  # one utterance: the pause was shorter than the hang-over
    # The speculation taken in the inner pause did not serve the final: the final audio is longer.
    assert pipeline.stats.speculative >= 2
    assert stt.audio[0].size < round(finals[0].audio_s * RATE)
