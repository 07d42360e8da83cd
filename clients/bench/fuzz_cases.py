"""Fuzz cases built with their verdict: the codec and JSON strategies, and the protocol's oracle.

:mod:`clients.bench.fuzz` sends them to a live service and judges the answers; this module says
what each case is and what the service must do with it (the module docstring there says how the
verdicts are read).
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

from protocols import FRAME_HEADER_SIZE, FrameTag, ProtocolError, decode_frame, parse_client_event

__all__ = ["FuzzCase", "FuzzConfig", "Verdict", "case_strategy", "expected_error"]

Verdict = Literal["ok", "error", "oracle"]
_SUPPORTED_RATES = (16000,)
_TINY_JPEG = bytes.fromhex(
    "ffd8ffe000104a46494600010100000100010000ffdb004300080606070605080707070909080a0c140d0c0b0b0c1912"
    "130f141d1a1f1e1d1a1c1c20242e2720222c231c1c2837292c30313434341f27393d38323c2e333432ffc0000b08000100"
    "0101011100ffc4001f0000010501010101010100000000000000000102030405060708090a0bffc400b5100002010303"
    "020403050504040000017d01020300041105122131410613516107227114328191a1082342b1c11552d1f02433627282"
    "090a161718191a25262728292a3435363738393a434445464748494a535455565758595a636465666768696a737475"
    "767778797a838485868788898a92939495969798999aa2a3a4a5a6a7a8a9aab2b3b4b5b6b7b8b9bac2c3c4c5c6c7c8c9"
    "cad2d3d4d5d6d7d8d9dae1e2e3e4e5e6e7e8e9eaf1f2f3f4f5f6f7f8f9faffda0008010100003f00fbd3ffd9"
)
_QUESTIONS = (
    "what is the next step",
    "what step am I on",
    "which part am I holding",
    "what tools do I need",
    "is it seated",
    "yes it's seated",
    "why am I not progressing",
    "what should I watch out for",
)


@dataclass(frozen=True)
class FuzzCase:
    """One websocket message and what the service must do with it."""

    kind: str  # e.g. "binary.bad_tag", "json.feedback.ok", "json.random"
    message: str | bytes
    verdict: Verdict


@dataclass(frozen=True)
class FuzzConfig:
    """What to run; ``url`` is the websocket URL of a running service."""

    url: str
    claims: tuple[str, ...]
    cases: int = 500
    seed: int = 0
    cases_per_session: int = 300
    batch: int = 50  # cases in flight before the driver reads their answers
    max_text_bytes: int = 64 * 1024
    max_binary_bytes: int = 2 * 1024 * 1024
    speech: bool = False
    answer_timeout_s: float = 30.0
    health: Callable[[], bool] | None = None  # the service is alive and healthy

    def __post_init__(self) -> None:
        if self.cases < 1 or self.cases_per_session < 1 or self.batch < 1:
            raise ValueError("cases, cases_per_session and batch must be at least 1")
        if not self.claims:
            raise ValueError("the task has no claims")


# -- the oracle -------------------------------------------------------------------------------------
def expected_error(message: str | bytes, claims: frozenset[str], config: FuzzConfig) -> bool:
    """Whether the service must answer ``message`` with an error (the protocol's own rules)."""
    from protocols import Feedback, InputAudioCommit, SessionUpdate

    if isinstance(message, bytes):
        try:
            decode_frame(message, max_payload=config.max_binary_bytes)
        except ProtocolError:
            return True
        return False
    try:
        event = parse_client_event(message, max_bytes=config.max_text_bytes)
    except ProtocolError:
        return True
    if isinstance(event, SessionUpdate):
        return event.sample_rate not in _SUPPORTED_RATES
    if isinstance(event, Feedback):
        return event.claim is not None and event.claim not in claims
    if isinstance(event, InputAudioCommit):
        return not config.speech
    return False


# -- the strategies ---------------------------------------------------------------------------------
def case_strategy(claims: tuple[str, ...], config: FuzzConfig):
    """A hypothesis strategy of :class:`FuzzCase` over the codec and every JSON client event."""
    from hypothesis import strategies as st

    u64 = st.integers(0, (1 << 64) - 1)
    finite = st.floats(-1e3, 1e3, allow_nan=False, allow_infinity=False)
    any_float = st.floats(allow_nan=True, allow_infinity=True)
    json_scalar = st.none() | st.booleans() | st.integers() | any_float | st.text(max_size=20)
    json_value = st.recursive(
        json_scalar,
        lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4),
        max_leaves=12,
    )
    claim_ok = st.sampled_from(claims)
    claim_bad = st.text(min_size=1, max_size=30).filter(lambda c: c not in claims)

    def dumps(obj: object) -> str:
        return json.dumps(obj)  # NaN / Infinity stay in: a client may send them

    def case(kind: str, verdict: Verdict) -> Callable[[object], FuzzCase]:
        return lambda msg: FuzzCase(kind, msg, verdict)

    # binary codec
    pcm_ok = st.builds(
        lambda t, n, b: bytes([FrameTag.PCM16]) + t.to_bytes(8, "little") + b[: 2 * n].ljust(2 * n, b"\0"),
        u64,
        st.integers(1, 800),
        st.binary(max_size=1600),
    ).map(case("binary.pcm.ok", "ok"))
    jpeg_ok = u64.map(lambda t: bytes([FrameTag.JPEG]) + t.to_bytes(8, "little") + _TINY_JPEG).map(
        case("binary.jpeg.ok", "ok")
    )
    bad_tag = st.builds(
        lambda tag, t, p: bytes([tag]) + t.to_bytes(8, "little") + p,
        st.integers(0, 255).filter(lambda v: v not in (FrameTag.JPEG, FrameTag.PCM16)),
        u64,
        st.binary(max_size=64),
    ).map(case("binary.bad_tag", "error"))
    truncated = st.binary(max_size=FRAME_HEADER_SIZE - 1).map(case("binary.truncated", "error"))
    empty = st.builds(
        lambda tag, t: bytes([tag]) + t.to_bytes(8, "little"), st.sampled_from(list(FrameTag)), u64
    ).map(case("binary.empty_payload", "error"))
    odd_pcm = st.builds(
        lambda t, p: bytes([FrameTag.PCM16]) + t.to_bytes(8, "little") + p,
        u64,
        st.binary(min_size=1, max_size=801).filter(lambda p: len(p) % 2 == 1),
    ).map(case("binary.odd_pcm_length", "error"))
    not_jpeg = st.builds(
        lambda t, p: bytes([FrameTag.JPEG]) + t.to_bytes(8, "little") + p,
        u64,
        st.binary(min_size=1, max_size=200).filter(lambda p: not p.startswith(b"\xff\xd8\xff")),
    ).map(case("binary.bad_jpeg", "error"))
    too_large = st.builds(
        lambda tag, extra: (
            bytes([tag]) + b"\0" * 8 + b"\xff\xd8\xff" + b"\0" * (config.max_binary_bytes + extra)
        ),
        st.sampled_from([FrameTag.JPEG, FrameTag.PCM16]),
        st.integers(1, 64).map(lambda e: e * 2),
    ).map(case("binary.too_large", "error"))
    random_bytes = st.binary(max_size=256).map(case("binary.random", "oracle"))
    flipped = st.builds(
        lambda base, i, bit: (
            base[:i] + bytes([base[i] ^ (1 << bit)]) + base[i + 1 :] if i < len(base) else base[:i]
        ),
        st.sampled_from(
            [bytes([FrameTag.JPEG]) + b"\0" * 8 + _TINY_JPEG, bytes([FrameTag.PCM16]) + b"\0" * 10]
        ),
        st.integers(0, 12),
        st.integers(0, 7),
    ).map(case("binary.bitflip", "oracle"))

    # JSON events, valid
    intrinsics = st.fixed_dictionaries(
        {
            "fx": st.floats(1, 2000),
            "fy": st.floats(1, 2000),
            "cx": finite,
            "cy": finite,
            "width": st.integers(1, 4096),
            "height": st.integers(1, 4096),
        }
    )
    update_ok = st.fixed_dictionaries(
        {"type": st.just("session.update"), "sample_rate": st.just(16000)},
        optional={"intrinsics": intrinsics, "client": st.text(min_size=1, max_size=100)},
    )
    quat = st.tuples(finite, finite, finite, finite)
    pose_ok = st.fixed_dictionaries(
        {
            "type": st.just("camera.pose"),
            "t_ns": st.integers(0, (1 << 63) - 1),
            "pose": st.fixed_dictionaries(
                {"position": st.tuples(finite, finite, finite), "orientation": quat}
            ),
        }
    )
    query_ok = st.fixed_dictionaries(
        {
            "type": st.just("text.query"),
            "text": st.sampled_from(_QUESTIONS) | st.text(min_size=1, max_size=200),
        }
    )
    feedback_ok = st.fixed_dictionaries(
        {"type": st.just("feedback"), "value": st.sampled_from(["confirm", "correct"])},
        optional={"claim": claim_ok, "t_ns": st.integers(0, (1 << 63) - 1)},
    )
    commit = st.fixed_dictionaries(
        {"type": st.just("input_audio.commit")}, optional={"t_ns": st.integers(0, 1 << 62)}
    )
    json_ok = st.one_of(
        update_ok.map(dumps).map(case("json.session.update.ok", "ok")),
        pose_ok.map(dumps).map(case("json.camera.pose.ok", "ok")),
        query_ok.map(dumps).map(case("json.text.query.ok", "ok")),
        feedback_ok.map(dumps).map(case("json.feedback.ok", "ok")),
        commit.map(dumps).map(case("json.input_audio.commit", "error" if not config.speech else "ok")),
    )

    # JSON events, broken on purpose
    valid_dicts = st.one_of(update_ok, pose_ok, query_ok, feedback_ok, commit)

    def drop_field(d: dict, i: int) -> dict:
        keys = [k for k in d if k != "type"]
        return d if not keys else {k: v for k, v in d.items() if k != keys[i % len(keys)]}

    def set_field(d: dict, i: int, value: object) -> dict:
        keys = [k for k in d if k != "type"] or ["type"]
        return {**d, keys[i % len(keys)]: value}

    json_broken = st.one_of(
        st.builds(drop_field, valid_dicts, st.integers(0, 5))
        .map(dumps)
        .map(case("json.missing_field", "oracle")),
        st.builds(set_field, valid_dicts, st.integers(0, 5), json_value)
        .map(dumps)
        .map(case("json.wrong_type", "oracle")),
        st.builds(lambda d, k, v: {**d, "x_" + k: v}, valid_dicts, st.text(max_size=8), json_scalar)
        .map(dumps)
        .map(case("json.extra_field", "error")),
        st.builds(
            lambda v, c: {"type": "feedback", "value": v, "claim": c},
            st.sampled_from(["confirm", "correct"]),
            claim_bad,
        )
        .map(dumps)
        .map(case("json.feedback.unknown_claim", "error")),
        st.integers(8000, 48000)
        .filter(lambda r: r not in _SUPPORTED_RATES)
        .map(lambda r: dumps({"type": "session.update", "sample_rate": r}))
        .map(case("json.session.update.rate", "error")),
        st.text(max_size=30)
        .filter(
            lambda t: (
                t
                not in (
                    "session.update",
                    "input_audio.commit",
                    "text.query",
                    "feedback",
                    "camera.pose",
                    "session.close",
                )
            )
        )
        .map(lambda t: dumps({"type": t}))
        .map(case("json.unknown_type", "error")),
        st.integers(1, 64)
        .map(lambda n: dumps({"type": "text.query", "text": "x" * (config.max_text_bytes + n)}))
        .map(case("json.too_large", "error")),
        json_value.map(dumps).map(case("json.random", "oracle")),
        st.text(max_size=80).map(case("json.random_text", "oracle")),
        st.builds(lambda d, n: dumps(d)[:n], valid_dicts, st.integers(0, 40)).map(
            case("json.truncated", "oracle")
        ),
    )
    binary = st.one_of(
        pcm_ok, jpeg_ok, bad_tag, truncated, empty, odd_pcm, not_jpeg, too_large, random_bytes, flipped
    )
    return st.one_of(binary, json_ok, json_broken)


# -- the driver -------------------------------------------------------------------------------------
