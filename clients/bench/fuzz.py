"""Bad input at scale: hypothesis-generated websocket messages against a live service.

Every case is one websocket message: a binary frame (the 1-byte tag + u64 timestamp codec) or a JSON
client event of every type (``session.update``, ``input_audio.commit``, ``text.query``,
``feedback``, ``camera.pose``, ``session.close``). Cases are built *with their verdict*: a valid
message (well-formed, known claim, supported rate) must get no ``error`` event; a broken one (each
kind of codec fault, wrong field types, missing or extra fields, unknown claims, unsupported
rates, oversized text, random bytes or JSON) must get at least one. Messages of unknown verdict
(random JSON values, random bytes) are judged by the protocol's own parser, so they still count.

How an answer is tied to its case: the socket loop handles a session's messages one at a time and
the outbox sends events in order, so after every case the driver sends a *barrier* - a ``feedback``
for the claim ``fuzz-barrier-<n>``, which the service answers with an ``unknown_claim`` error that
names ``n``. The ``error`` events between barrier ``n-1`` and barrier ``n`` are case ``n``'s answer.

What counts as harm: a fuzzed session must end the way a client ends it - a probe question still
gets a ``response``, then ``session.close`` closes the socket normally; a witness session that never
sees a bad message keeps answering its probes the same way and never sees an ``error``. A crash is
the service process exiting, ``/healthz`` failing, or a traceback in the service's log.

Choices: ``session.close`` is the last case of every fuzzed session (it ends it); a session gets
``cases_per_session`` cases (the service closes a client after 1000 bad messages, and every barrier
is one); the service runs with speech and vision off by default, so every answer comes from the
message path itself (with them on, a JPEG with a valid start marker but a broken body is decoded
later, latest-frame-wins, and may be dropped unanswered; the codec faults are the same either way).
"""

from __future__ import annotations

import json
import re
import time
import warnings
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from protocols import FRAME_HEADER_SIZE, FrameTag, ProtocolError, decode_frame, parse_client_event

__all__ = [
    "FuzzCase",
    "FuzzConfig",
    "FuzzResult",
    "case_strategy",
    "expected_error",
    "fuzz_service",
    "run_fuzz",
]

Verdict = Literal["ok", "error", "oracle"]
_BARRIER_PREFIX = "fuzz-barrier-"
_BARRIER_RE = re.compile(r"fuzz-barrier-(\d+)")
_SUPPORTED_RATES = (16000,)
_CHUNK = 1000  # examples per hypothesis run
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


@dataclass
class FuzzResult:
    cases: int = 0
    by_kind: Counter = field(default_factory=Counter)
    bad: int = 0
    bad_answered: int = 0
    good: int = 0
    good_with_error: int = 0
    sessions: int = 0
    harmed_sessions: int = 0
    witness_probes: int = 0
    error_codes: Counter = field(default_factory=Counter)
    failures: list[str] = field(default_factory=list)  # the first few, for the report
    elapsed_s: float = 0.0
    crashed: bool = False

    @property
    def bad_unanswered(self) -> int:
        return self.bad - self.bad_answered

    @property
    def ok(self) -> bool:
        return not (self.crashed or self.harmed_sessions or self.bad_unanswered or self.good_with_error)

    def note(self, text: str) -> None:
        if len(self.failures) < 20:
            self.failures.append(text)

    def as_dict(self) -> dict:
        return {
            "cases": self.cases,
            "bad": self.bad,
            "bad_answered": self.bad_answered,
            "bad_unanswered": self.bad_unanswered,
            "good": self.good,
            "good_with_error": self.good_with_error,
            "sessions": self.sessions,
            "harmed_sessions": self.harmed_sessions,
            "witness_probes": self.witness_probes,
            "crashed": self.crashed,
            "elapsed_s": round(self.elapsed_s, 1),
            "cases_per_s": round(self.cases / self.elapsed_s, 1) if self.elapsed_s else None,
            "by_kind": dict(sorted(self.by_kind.items())),
            "error_codes": dict(sorted(self.error_codes.items())),
            "failures": self.failures,
        }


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
class _Driver:
    """Feeds cases to sessions in batches, checks each answer, rotates and checks sessions."""

    def __init__(self, config: FuzzConfig, result: FuzzResult) -> None:
        self.config = config
        self.result = result
        self.claims = frozenset(config.claims)
        self.pending: list[FuzzCase] = []
        self.ws = None
        self.session_cases = 0
        self.witness = None
        self.n = 0  # barrier number of the next case sent
        self.generated = 0

    # sessions
    def _connect(self):
        from websockets.sync.client import connect

        ws = connect(
            self.config.url, max_size=None, open_timeout=30, compression=None
        ).__enter__()  # closed by _end_session
        created = self._recv_until(ws, lambda e: e.get("type") == "session.created")
        if created is None:
            raise RuntimeError("no session.created from the service")
        return ws

    def _recv_until(self, ws, predicate, errors: list | None = None):
        deadline = time.monotonic() + self.config.answer_timeout_s
        while time.monotonic() < deadline:
            try:
                raw = ws.recv(timeout=max(0.01, deadline - time.monotonic()))
            except TimeoutError:
                return None
            event = json.loads(raw)
            if errors is not None and event.get("type") == "error":
                errors.append(event)
            if predicate(event):
                return event
        return None

    def _probe(self, ws, who: str) -> bool:
        """A question that must get a response and no error."""
        ws.send(json.dumps({"type": "text.query", "text": "what step am I on"}))
        errors: list = []
        answer = self._recv_until(ws, lambda e: e.get("type") == "response", errors)
        if answer is None or errors:
            self.result.note(f"{who}: probe got {'no response' if answer is None else errors}")
            return False
        return True

    def start(self) -> None:
        self.witness = self._connect()

    def _open_session(self) -> None:
        self.ws = self._connect()
        self.session_cases = 0
        self.result.sessions += 1

    def _end_session(self) -> None:
        """Probe, then ``session.close`` (the session's last case): the socket must close normally."""
        from websockets.exceptions import ConnectionClosed

        ws, self.ws = self.ws, None
        healthy = self._probe(ws, f"session {self.result.sessions}")
        ws.send(json.dumps({"type": "session.close", "reason": "fuzz"}))
        self.result.by_kind["json.session.close"] += 1
        self.result.cases += 1
        self.result.good += 1
        errors: list = []
        try:
            while True:
                event = json.loads(ws.recv(timeout=self.config.answer_timeout_s))
                if event.get("type") == "error":
                    errors.append(event)
        except ConnectionClosed:
            code = ws.close_code
        except TimeoutError:
            code = None
        ws.close()
        if code not in (1000, 1001) or errors:
            healthy = False
            self.result.good_with_error += bool(errors)
            self.result.note(f"session {self.result.sessions}: close code {code}, errors {errors}")
        if not healthy:
            self.result.harmed_sessions += 1
        if self.witness is not None:
            self.result.witness_probes += 1
            if not self._probe(self.witness, "witness"):
                self.result.harmed_sessions += 1

    # cases
    def add(self, case: FuzzCase) -> None:
        self.pending.append(case)
        if len(self.pending) >= self.config.batch:
            self.flush()

    def flush(self) -> None:
        from websockets.exceptions import ConnectionClosed

        while self.pending:
            if self.ws is None:
                self._open_session()
            room = self.config.cases_per_session - self.session_cases
            batch, self.pending = self.pending[:room], self.pending[room:]
            first = self.n
            try:
                for case in batch:
                    self.ws.send(case.message)
                    self.ws.send(
                        json.dumps(
                            {"type": "feedback", "value": "confirm", "claim": f"{_BARRIER_PREFIX}{self.n}"}
                        )
                    )
                    self.n += 1
                answers = self._answers(first, self.n)
            except ConnectionClosed as exc:
                self.result.harmed_sessions += 1
                self.result.note(f"session {self.result.sessions} closed by the service: {exc}")
                answers = None
                self.ws = None
            self._judge(batch, answers)
            self.session_cases += len(batch)
            if self.ws is not None and self.session_cases >= self.config.cases_per_session:
                self._end_session()

    def _answers(self, first: int, end: int) -> list[list[dict]] | None:
        """The error events of cases ``first..end-1``, split at their barriers."""
        answers: list[list[dict]] = [[] for _ in range(end - first)]
        expect = first
        while expect < end:
            errors: list = []
            event = self._recv_until(self.ws, lambda e: e.get("type") == "error", errors)
            if event is None:
                self.result.note(f"no answer for case {expect} within {self.config.answer_timeout_s} s")
                return None
            m = _BARRIER_RE.search(event.get("message", "")) if event.get("code") == "unknown_claim" else None
            if m is not None and int(m.group(1)) == expect:
                expect += 1
            else:
                answers[expect - first].append(event)
        return answers

    def _judge(self, batch: list[FuzzCase], answers: list[list[dict]] | None) -> None:
        r = self.result
        for i, case in enumerate(batch):
            r.cases += 1
            r.by_kind[case.kind] += 1
            verdict = case.verdict
            if verdict == "oracle":
                verdict = "error" if expected_error(case.message, self.claims, self.config) else "ok"
            got = None if answers is None else answers[i]
            for e in got or []:
                r.error_codes[e.get("code", "?")] += 1
                if e.get("fatal"):
                    r.note(f"{case.kind}: fatal error {e}")
            if verdict == "error":
                r.bad += 1
                if got:
                    r.bad_answered += 1
                else:
                    r.note(f"{case.kind}: bad message not answered: {case.message[:120]!r}")
            else:
                r.good += 1
                if got is None or got:
                    r.good_with_error += 1
                    r.note(f"{case.kind}: valid message answered with {got}: {case.message[:120]!r}")

    def finish(self) -> None:
        if self.ws is not None:
            self._end_session()
        if self.witness is not None:
            self.witness.close()


def run_fuzz(config: FuzzConfig, progress: Callable[[FuzzResult], None] | None = None) -> FuzzResult:
    """Drive ``config.cases`` hypothesis cases against the service at ``config.url``."""
    from hypothesis import HealthCheck, Phase, given, seed, settings
    from hypothesis.errors import HypothesisDeprecationWarning

    result = FuzzResult()
    driver = _Driver(config, result)
    t0 = time.monotonic()
    driver.start()
    every = max(1, config.cases // 20)

    def chunk_runner(chunk: int, examples: int) -> Callable[[], None]:
        # hypothesis remembers every example of a run to steer towards new ones, so its cost per
        # example grows with the run; runs of at most _CHUNK examples, each seeded, keep it linear
        @seed(config.seed * 1_000_003 + chunk)
        @settings(
            max_examples=examples,
            database=None,
            deadline=None,
            phases=[Phase.generate],
            suppress_health_check=list(HealthCheck),
        )
        @given(strategy)
        def feed(case: FuzzCase) -> None:
            if driver.generated >= config.cases:
                return
            driver.add(case)
            driver.generated += 1
            if progress is not None and driver.generated % every == 0:
                progress(result)

        return feed

    strategy = case_strategy(config.claims, config)
    try:
        with warnings.catch_warnings():
            # the websocket client draws its frame masks from ``random`` inside the test function
            warnings.simplefilter("ignore", HypothesisDeprecationWarning)
            chunk = 0
            while driver.generated < config.cases:
                before = driver.generated
                chunk_runner(chunk, min(_CHUNK, config.cases - driver.generated))()
                chunk += 1
                if driver.generated == before:
                    raise RuntimeError("hypothesis generated no cases")
            driver.flush()
            driver.finish()
    finally:
        result.elapsed_s = time.monotonic() - t0
        if config.health is not None and not config.health():
            result.crashed = True
    return result


def log_has_traceback(log_file: Path) -> bool:
    """A crash in the service's log (an unhandled exception anywhere, also in a worker thread)."""
    return log_file.exists() and "Traceback (most recent call last)" in log_file.read_text(errors="replace")


FUZZ_MAX_BINARY_BYTES = 64 * 1024  # the fuzzed service's frame limit: oversized cases stay cheap to send


def fuzz_service(
    out: Path,
    task: Path,
    cases: int,
    *,
    seed: int = 0,
    speech: bool = False,
    vision: bool = False,
    progress: Callable[[FuzzResult], None] | None = None,
) -> FuzzResult:
    """Start ``inspect-assist serve`` in its own process under ``out`` and fuzz it.

    The service gets a config file that lowers its frame limit to :data:`FUZZ_MAX_BINARY_BYTES`
    (the limit's code path is the same; megabyte cases would only make the run slow)."""
    import httpx

    from clients.service_process import ServiceProcess
    from kb import load_kb

    kb = load_kb(task)
    out.mkdir(parents=True, exist_ok=True)
    config_file = out / "service.json"
    config_file.write_text(json.dumps({"limits": {"max_binary_bytes": FUZZ_MAX_BINARY_BYTES}}))
    extra = ["--config", str(config_file)]
    extra += [] if speech else ["--no-speech"]
    extra += [] if vision else ["--no-vision"]
    log_file = out / "service.log"
    with ServiceProcess(task, out / "traces", log_file, site="fuzz", extra_args=extra) as svc:

        def healthy() -> bool:
            if svc.proc is None or svc.proc.poll() is not None:
                return False
            try:
                return httpx.get(f"{svc.http_url}/healthz", timeout=5.0).status_code == 200
            except httpx.HTTPError:
                return False

        config = FuzzConfig(
            url=svc.ws_url,
            claims=tuple(c.id for c in kb.claims),
            cases=cases,
            seed=seed,
            max_binary_bytes=FUZZ_MAX_BINARY_BYTES,
            speech=speech,
            health=healthy,
        )
        result = run_fuzz(config, progress)
    if log_has_traceback(log_file):
        result.crashed = True
        result.note(f"traceback in {log_file}")
    return result
