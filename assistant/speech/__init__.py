"""Speech path: streaming VAD, speech-to-text and the per-session speech pipeline.

Importing the package sets the thread-runtime defaults (``OMP_WAIT_POLICY=PASSIVE``,
``OPENBLAS_NUM_THREADS=1``) before CTranslate2 or onnxruntime can load; the heavy libraries themselves
load only when a ``StreamingVAD`` or ``WhisperSTT`` is constructed. Intent parsing lives in
``assistant.speech.intents``.
"""

from assistant.speech._env import apply_thread_env_defaults

apply_thread_env_defaults()

from assistant.speech.events import (  # noqa: E402
    PipelineStats,
    SpeechError,
    SpeechEvent,
    TranscriptFinal,
    TranscriptPartial,
    UtteranceDropped,
    UtteranceStarted,
    UtteranceStopped,
)
from assistant.speech.load import RecognizerLoad  # noqa: E402
from assistant.speech.pipeline import PipelineClosedError, PipelineConfig, SpeechPipeline  # noqa: E402
from assistant.speech.stt import (  # noqa: E402
    SpeechToText,
    STTConfig,
    STTModelError,
    Transcript,
    WhisperSTT,
    bundled_model_path,
)
from assistant.speech.vad import (  # noqa: E402
    AudioFormatError,
    SpeechStarted,
    SpeechStopped,
    StreamingVAD,
    VADConfig,
    VADEvent,
    pcm16_to_array,
)

__all__ = [
    "AudioFormatError",
    "PipelineClosedError",
    "PipelineConfig",
    "PipelineStats",
    "RecognizerLoad",
    "STTConfig",
    "STTModelError",
    "SpeechError",
    "SpeechEvent",
    "SpeechPipeline",
    "SpeechStarted",
    "SpeechStopped",
    "SpeechToText",
    "StreamingVAD",
    "Transcript",
    "TranscriptFinal",
    "TranscriptPartial",
    "UtteranceDropped",
    "UtteranceStarted",
    "UtteranceStopped",
    "VADConfig",
    "VADEvent",
    "WhisperSTT",
    "apply_thread_env_defaults",
    "bundled_model_path",
    "pcm16_to_array",
]
