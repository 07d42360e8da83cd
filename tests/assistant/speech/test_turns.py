"""End of turn: the intent judge, and the pipeline ending complete requests early on real speech.

Pipeline tests feed the shipped espeak WAVs through the real faster-whisper model. To be independent
of CPU speed they wait for the recogniser to be idle after every chunk fed during a pause, so each
speculative decode has finished before more audio arrives; turn ends are then compared in stream
samples, never in wall time.
"""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from assistant.speech import (
    PipelineConfig,
    SpeechPipeline,
    Transcript,
    TranscriptFinal,
    UtteranceStopped,
    VADConfig,
    WhisperSTT,
)
from assistant.speech.intents import IntentParser
from assistant.speech.turns import EndOfTurnConfig, IntentTurnJudge, transcript_words
from kb import load_kb, shipped_task

from ._speech_audio import RATE, fuzzy_has, stream

CHUNK = 320
PARSER = IntentParser(load_kb(shipped_task("gearbox")))


class _Always:
    def __init__(self, answer: bool) -> None:
        self.answer = answer
        self.calls: list[str] = []

    def is_complete(self, text: str, audio: np.ndarray | None = None) -> bool:
        assert audio is not None and audio.dtype == np.int16 and audio.size > 0
        self.calls.append(text)
        return self.answer


class _Broken:
    def is_complete(self, text: str, audio: np.ndarray | None = None) -> bool:
        raise RuntimeError("judge failed")


# -- the judge ------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "text",
    [
        "Where does the small gear go?",
        "What is the next step?",
        "Can you repeat that?",
        "Is there anything I should be careful about?",
        "No, that is wrong.",
        "The gear will not slide on.",
    ],
)
def test_complete_requests_are_complete(text: str) -> None:
    assert IntentTurnJudge(PARSER).is_complete(text)


@pytest.mark.parametrize(
    "text",
    [
        "",
        "Yes.",  # a whole answer, but also how "yes, it is seated" begins
        "No,",
        "Where does the",  # ends in an article
        "What do I need for",  # ends in a preposition
        "Which part am I um",  # ends in a filler
        "What is the weather like today?",  # no known intent
    ],
)
def test_incomplete_or_unknown_phrases_keep_the_long_pause(text: str) -> None:
    assert not IntentTurnJudge(PARSER).is_complete(text)


def test_min_words_and_confidence_are_configurable() -> None:
    assert IntentTurnJudge(PARSER, EndOfTurnConfig(min_words=1)).is_complete("Repeat.")
    assert not IntentTurnJudge(PARSER, EndOfTurnConfig(min_confidence=1.0)).is_complete(
        "Where does the small gear go?"
    )


def test_a_failing_context_falls_back_to_parsing_without_it() -> None:
    def context() -> dict:
        raise RuntimeError("dict changed size during iteration")

    assert IntentTurnJudge(PARSER, context=context).is_complete("What is the next step?")


def test_transcript_words_drop_punctuation() -> None:
    assert transcript_words("No, the cover isn't seated.") == ["no", "the", "cover", "isn't", "seated"]


# -- the pipeline with real speech ----------------------------------------------------------------


def _run(
    stt: WhisperSTT, audio: np.ndarray, judge: object | None, early_ms: int | None = 150
) -> tuple[list, list[int], SpeechPipeline]:
    """Feed ``audio``; returns events and, per ``speech.stopped``, the stream sample fed when it came."""
    events: list = []
    stop_fed_at: list[int] = []
    config = PipelineConfig(
        vad=VADConfig(min_silence_ms=300),
        partial_interval_ms=None,
        turns=EndOfTurnConfig(early_silence_ms=early_ms),
    )
    pipeline = SpeechPipeline(config, stt, events.append, turn_judge=judge)  # type: ignore[arg-type]
    try:
        for i in range(0, audio.size, CHUNK):
            pipeline.feed(audio[i : i + CHUNK], round(i * 1e9 / RATE))
            if pipeline.in_speech:
                assert pipeline.wait_idle(timeout=30)
            stops = sum(isinstance(e, UtteranceStopped) for e in events)
            stop_fed_at += [i + CHUNK] * (stops - len(stop_fed_at))
        pipeline.close(flush=True, timeout=30)
    finally:
        pipeline.close(flush=False)
    return events, stop_fed_at, pipeline


def test_a_complete_request_ends_its_turn_sooner_than_the_fixed_pause(whisper_stt: WhisperSTT) -> None:
    audio, (truth,) = stream(["q_where_small_gear"], gap_s=1.0)
    fixed_events, fixed_at, fixed = _run(whisper_stt, audio, judge=None)
    early_events, early_at, early = _run(whisper_stt, audio, IntentTurnJudge(PARSER))

    assert fixed.stats.early_turns == 0 and early.stats.early_turns == 1
    # Both end once, after the last voiced sample; the intent judge at least 100 ms of audio sooner.
    assert len(fixed_at) == len(early_at) == 1
    assert early_at[0] > truth.end and fixed_at[0] - early_at[0] >= 0.1 * RATE
    (final,) = [e for e in early_events if isinstance(e, TranscriptFinal)]
    assert fuzzy_has(final.text, "small gear") and final.reason == "silence"
    # The early final is served from the speculative decode of exactly the audio it covers.
    assert early.stats.speculative_hits == 1
    (fixed_final,) = [e for e in fixed_events if isinstance(e, TranscriptFinal)]
    assert final.end_ns <= fixed_final.end_ns


def test_a_pause_after_no_does_not_cut_the_phrase(whisper_stt: WhisperSTT) -> None:
    # "No, the cover is not seated yet." pauses ~250 ms after "No" (the comma).
    audio, (truth,) = stream(["c_cover_not_seated"], gap_s=1.0)
    events, stop_at, pipeline = _run(whisper_stt, audio, IntentTurnJudge(PARSER))
    finals = [e for e in events if isinstance(e, TranscriptFinal)]
    assert len(finals) == 1 and stop_at[0] > truth.end
    assert fuzzy_has(finals[0].text, "seated")
    assert pipeline.stats.early_turns == 1  # it did end early - after the whole phrase


def test_a_judge_that_calls_everything_complete_cuts_at_the_inner_pause(whisper_stt: WhisperSTT) -> None:
    """The same phrase with a judge that ignores the words: the turn ends at the comma (the check of
    the test above is able to fail)."""
    audio, (truth,) = stream(["c_cover_not_seated"], gap_s=1.0)
    events, stop_at, _ = _run(whisper_stt, audio, _Always(True))
    assert len([e for e in events if isinstance(e, TranscriptFinal)]) == 2
    assert stop_at[0] < truth.end


def test_without_early_silence_or_with_a_failing_judge_only_the_hang_over_ends_turns(
    whisper_stt: WhisperSTT,
) -> None:
    audio, _ = stream(["q_next_step"], gap_s=1.0)
    never = _Always(True)
    _, off_at, off = _run(whisper_stt, audio, never, early_ms=None)
    _, broken_at, broken = _run(whisper_stt, audio, _Broken())
    _, fixed_at, _ = _run(whisper_stt, audio, judge=None)
    assert never.calls == [] and off.stats.early_turns == 0 and broken.stats.early_turns == 0
    assert off_at == broken_at == fixed_at


class _SlowPartials:
    """The real recogniser, except that partial decodes wait for ``release`` (a busy CPU, in effect)."""

    def __init__(self, stt: WhisperSTT) -> None:
        self.stt = stt
        self.release = threading.Event()

    def transcribe(
        self, audio: np.ndarray, *, partial: bool = False, vocabulary: tuple[str, ...] | None = None
    ) -> Transcript:
        if partial:
            assert self.release.wait(60)
        return self.stt.transcribe(audio, partial=partial, vocabulary=vocabulary)


class _Recording:
    """The intent judge, signalling once its judgement is made (not when it starts: on a loaded
    machine the judgement itself takes a while, and audio fed meanwhile would count as delay)."""

    def __init__(self) -> None:
        self.judged = threading.Event()

    def is_complete(self, text: str, audio: np.ndarray | None = None) -> bool:
        complete = IntentTurnJudge(PARSER).is_complete(text, audio)
        self.judged.set()
        return complete


def test_a_partial_running_into_the_pause_does_not_delay_the_early_end(whisper_stt: WhisperSTT) -> None:
    audio, (truth,) = stream(["q_where_small_gear"], gap_s=1.0)
    slow, judge, events = _SlowPartials(whisper_stt), _Recording(), []
    config = PipelineConfig(
        vad=VADConfig(min_silence_ms=300),
        partial_interval_ms=100,
        turns=EndOfTurnConfig(early_silence_ms=150),
    )
    pipeline = SpeechPipeline(config, slow, events.append, turn_judge=judge)  # type: ignore[arg-type]
    stop_at: int | None = None
    try:
        for i in range(0, audio.size, CHUNK):
            before = pipeline.stats.speculative
            pipeline.feed(audio[i : i + CHUNK], round(i * 1e9 / RATE))
            if pipeline.stats.speculative > before:  # a pause decode started: let it finish
                assert judge.judged.wait(30)
            # the glasses stream at real time; fed as fast as the loop runs, the audio would outrun
            # the recognition thread on a loaded machine (a partial still queued, not yet running,
            # holds the pause decode back) - streamed at twice real time here
            time.sleep(CHUNK / RATE / 2)
            if stop_at is None and any(isinstance(e, UtteranceStopped) for e in events):
                stop_at = i + CHUNK
                break
        # The turn ended early while the first partial was still being recognised.
        assert stop_at is not None and truth.end < stop_at < truth.end + 0.3 * RATE
        assert not slow.release.is_set() and pipeline.stats.early_turns == 1
        slow.release.set()
        assert pipeline.wait_idle(timeout=30)
    finally:
        slow.release.set()
        pipeline.close(flush=False)
    (final,) = [e for e in events if isinstance(e, TranscriptFinal)]
    assert fuzzy_has(final.text, "small gear") and pipeline.stats.speculative_hits == 1
