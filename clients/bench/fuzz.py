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

from clients.bench.fuzz_cases import FuzzCase, FuzzConfig, case_strategy, expected_error

__all__ = [
    "FuzzCase",
    "FuzzConfig",
    "FuzzResult",
    "case_strategy",
    "expected_error",
    "fuzz_service",
    "run_fuzz",
]

_BARRIER_PREFIX = "fuzz-barrier-"
_BARRIER_RE = re.compile(r"fuzz-barrier-(\d+)")
_CHUNK = 1000  # examples per hypothesis run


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
