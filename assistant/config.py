"""Configuration of the assistant service, validated at construction.

Built by the one settings loader of :mod:`protocols.settings`: defaults < a YAML/JSON file
(``--config FILE``) < environment (``INSPECT_*``: the short names in :data:`ENV_VARS`, or
``INSPECT_<SECTION>__<FIELD>`` for any field) < command-line flags. Every source goes through the
same pydantic model, so a bad value from any of them gets the same clear error naming the source.

``task`` takes a shipped task name (``gearbox``, ``bearing_block``) or a path to a task file; the
default is the packaged gearbox KB, found by package location, so the service starts from any
directory.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any, ClassVar, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator

from assistant.auth import AccessConfig
from kb import UnknownTaskError, resolve_task, shipped_task
from protocols import ZenohConfig
from protocols.settings import Settings, SettingsError, load_settings

__all__ = [
    "ENV_VARS",
    "ConfigError",
    "DeficitConfig",
    "LimitsConfig",
    "LiveViewConfig",
    "ServiceConfig",
    "SpeechSettings",
    "VisionSettings",
    "load_service_config",
]


ConfigError = SettingsError  # a configuration source holds an invalid value (names source and field)


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid")


class LimitsConfig(_Section):
    """Hard and soft limits of one websocket session."""

    max_text_bytes: int = Field(default=64 * 1024, gt=0)  # larger JSON messages get an error event
    max_binary_bytes: int = Field(default=2 * 1024 * 1024, gt=0)  # larger frames get an error event
    hard_max_message_bytes: int = Field(default=8 * 1024 * 1024, gt=0)  # larger: the socket is closed
    max_errors_per_session: int = Field(default=1000, gt=0)  # a client spamming errors is closed
    audio_queue_seconds: float = Field(default=20.0, gt=0)  # STT backlog kept before dropping oldest
    outbox_events: int = Field(default=1024, gt=0)  # events waiting for a slow reader before dropping oldest
    # Keepalive: a client that answers no ping within ping_timeout_s of one sent every ping_interval_s
    # is gone (glasses out of range) and its session is closed, its trace finished.
    ping_interval_s: float = Field(default=20.0, gt=0)
    ping_timeout_s: float = Field(default=20.0, gt=0)
    # Kernel send buffer of each connection; None: the kernel's autotuning, which lets a stalled
    # client hold megabytes of events in kernel memory before the outbox starts dropping.
    socket_send_buffer_bytes: int | None = Field(default=None, ge=4096)


class SpeechSettings(_Section):
    enabled: bool = True
    model: str | None = None  # CTranslate2 folder or hub name; None -> bundled tiny.en
    compute_type: str = "int8"
    cpu_threads: int = Field(default=1, ge=1)
    num_workers: int = Field(default=2, ge=1)
    beam_size: int = Field(default=1, ge=1)
    sample_rate: int = Field(default=16000, gt=0)
    silence_ms: int = Field(default=300, ge=50)
    # A pause this long ends the turn when the transcript so far is a complete request; None: off.
    turn_silence_ms: int | None = Field(default=150, ge=32)
    partials: bool = True
    partial_interval_ms: int = Field(default=500, ge=100)
    # A partial starts only while at most this many decodes run in the shared pool (0: an idle pool);
    # see assistant.speech.load.
    partial_max_running: int = Field(default=0, ge=0)


class IntentSettings(_Section):
    # A learned second opinion on the intent name beside the rules (assistant.speech.intents.classifier):
    # on phrasings written apart from both, intent accuracy 0.878 / 0.856 with it, 0.823 / 0.815
    # without (gearbox / bearing_block). Off: the rules alone, no sentence encoder loaded.
    classifier: bool = True
    head: str | None = None  # None -> the shipped head


class VisionSettings(_Section):
    enabled: bool = True
    weights: str | None = None  # None -> shipped student weights
    imgsz: int = Field(default=320, ge=64)
    conf: float = Field(default=0.10, ge=0.0, le=1.0)
    backend: Literal["onnxruntime", "torch"] = "onnxruntime"  # see assistant.perception.detector
    # int8: the weights' quantized sidecar graph (same Detector Protocol scores on held-out seeds,
    # about a third less CPU a frame; assistant.perception._quantize), ONNX Runtime only. auto: int8
    # when the backend is onnxruntime and the weights have a sidecar quantized from them, else
    # float32 (the service log says which and why).
    precision: Literal["auto", "float32", "int8"] = "auto"
    # Detector intra-op threads (None: the runtime's choice). One: the service shares its cores with
    # speech and other sessions, and one thread per call wastes no CPU on intra-op hand-offs
    # (8-session soak: 4.1-4.4 analysed fps per session with 1, 3.8-4.1 with 2).
    threads: int | None = Field(default=1, ge=1)
    max_fps: float = Field(default=15.0, gt=0)
    # Frames of up to this many sessions go through the detector in one call (assistant.vision).
    max_batch: int = Field(default=8, ge=1, le=64)
    # Look-alike identity and slot state re-read from crops of the frame as streamed
    # (assistant.perception.slot_identity, its state reading shrunk by its reliability from the
    # camera's elevation: assistant.perception.state_reliability); weights None -> the shipped
    # classifier. On by default since the state reliability: on the simulated cell's replays it
    # lifts observable agreement by 0.10 and cuts state latency p50 from 3.1 s to 0.6 s with no
    # false support or false assertion (README, live claims); off, a lid resting with a gap seen
    # from above had read seated.
    slot_identity: bool = True
    slot_identity_weights: str | None = None


class DeficitConfig(_Section):
    insufficient_after_s: float = Field(default=3.0, ge=0.0)  # publish when a claim stays insufficient
    republish_after_s: float = Field(default=15.0, gt=0.0)


# Environment variable -> dotted field path.
ENV_VARS: dict[str, str] = {
    "INSPECT_HOST": "host",
    "INSPECT_PORT": "port",
    "INSPECT_TASK": "task",
    "INSPECT_TRACE_DIR": "trace_dir",
    "INSPECT_SITE": "site",
    "INSPECT_KEY_PREFIX": "key_prefix",
    "INSPECT_SERVICE_ID": "service_id",
    "INSPECT_ZENOH_LISTEN": "zenoh.listen",
    "INSPECT_ZENOH_CONNECT": "zenoh.connect",
    "INSPECT_ZENOH_ENABLED": "zenoh_enabled",
    "INSPECT_STT_MODEL": "speech.model",
    "INSPECT_STT_THREADS": "speech.cpu_threads",
    "INSPECT_DETECTOR_WEIGHTS": "vision.weights",
    "INSPECT_TOKEN_FILE": "access.token_file",
    "INSPECT_FOXGLOVE_PORT": "live_view.port",
    "INSPECT_GLASSES_PAGE": "glasses_page",
}


class LiveViewConfig(_Section):
    """Foxglove WebSocket live view of every session's trace channels (off unless a port is set).

    ``topics``: ``prefixed`` publishes each session under ``/sessions/<id>/<trace topic>`` (many
    operators at once); ``plain`` publishes every session on the trace topics themselves, so the
    shipped layout works unchanged on a one-operator station.
    """

    port: int | None = Field(default=None, ge=0, le=65535)  # None: off; 0: any free port
    host: str = "127.0.0.1"
    topics: Literal["prefixed", "plain"] = "prefixed"


class ServiceConfig(Settings):
    env_aliases: ClassVar[Mapping[str, str]] = ENV_VARS

    host: str = "127.0.0.1"
    port: int = Field(default=8765, ge=0, le=65535)
    task: Path = Field(default_factory=lambda: shipped_task("gearbox"))
    trace_dir: Path = Path("traces")
    site: str = "local"
    key_prefix: str = "inspect"
    service_id: str | None = None  # None: a unique id per process (liveliness key)
    zenoh: ZenohConfig = Field(default_factory=lambda: ZenohConfig(listen=["tcp/127.0.0.1:7447"]))
    zenoh_enabled: bool = True
    limits: LimitsConfig = Field(default_factory=LimitsConfig)
    access: AccessConfig = Field(default_factory=AccessConfig)  # tokens; required off loopback
    speech: SpeechSettings = Field(default_factory=SpeechSettings)
    intents: IntentSettings = Field(default_factory=IntentSettings)
    vision: VisionSettings = Field(default_factory=VisionSettings)
    deficits: DeficitConfig = Field(default_factory=DeficitConfig)
    reasoning_preset: str = "live"
    live_view: LiveViewConfig = Field(default_factory=LiveViewConfig)
    glasses_page: Path | None = None  # folder of the browser glasses page, served at /glasses

    @field_validator("task", mode="before")
    @classmethod
    def _task_name_or_path(cls, value: object) -> object:
        if isinstance(value, str | Path):
            try:
                return resolve_task(value)
            except UnknownTaskError as exc:
                raise ValueError(str(exc)) from None
        return value


def load_service_config(
    file: Path | None = None,
    env: Mapping[str, str] | None = None,
    overrides: Mapping[str, Any] | None = None,
    flag_names: Mapping[str, str] | None = None,
) -> ServiceConfig:
    """Build the config from file < environment < overrides (dotted keys, ``None`` values skipped)."""
    return load_settings(ServiceConfig, file=file, env=env, flags=overrides, flag_names=flag_names)
