"""One test body, two networks: real Zenoh peers on loopback and the in-memory twin."""

from __future__ import annotations

import threading
from collections.abc import Callable, Iterator
from contextlib import AbstractContextManager, contextmanager

import pytest

from protocols import ClaimDeficit, InspectionResult, KeySpace, ProtocolError, VerifyReply, VerifyRequest
from protocols.transport import Endpoint, MemoryNetwork, TransportError, ZenohConfig, key_matches
from tests.helpers.net import free_port, wait_for

JPEG = b"\xff\xd8\xff\xe0" + b"\x00" * 16
KEYS = KeySpace("cell1")
Pair = Callable[..., AbstractContextManager[tuple[Endpoint, Endpoint]]]


@contextmanager
def zenoh_pair(late_joiner_samples: int = 0) -> Iterator[tuple[Endpoint, Endpoint]]:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    a = Endpoint.open(
        ZenohConfig(listen=[endpoint], late_joiner_samples=late_joiner_samples), role="assistant"
    )
    try:
        b = Endpoint.open(
            ZenohConfig(connect=[endpoint], late_joiner_samples=late_joiner_samples), role="robot"
        )
        try:
            yield a, b
        finally:
            b.close()
    finally:
        a.close()


@contextmanager
def memory_pair(late_joiner_samples: int = 0) -> Iterator[tuple[Endpoint, Endpoint]]:
    network = MemoryNetwork(cache_samples=late_joiner_samples)
    with (
        Endpoint(network.transport(), role="assistant") as a,
        Endpoint(network.transport(), role="robot") as b,
    ):
        yield a, b


@pytest.fixture(params=["zenoh", "memory"])
def pair(request: pytest.FixtureRequest) -> Pair:
    return zenoh_pair if request.param == "zenoh" else memory_pair


def _deficit(claim: str = "c1") -> ClaimDeficit:
    return ClaimDeficit(task="t", session="s1", claim=claim, created_ns=1, missing_roles={"q": 0.7})


def test_typed_put_reaches_subscriber_and_bad_payloads_are_counted(pair: Pair) -> None:
    with pair() as (a, b):
        got: list[tuple[str, ClaimDeficit]] = []
        b.subscribe(KEYS.deficit_subscription(), ClaimDeficit, lambda k, m: got.append((k, m)))
        key = KEYS.deficit("s1", "c1")
        assert wait_for(lambda: a.has_subscribers(key))
        assert not a.has_subscribers(KEYS.result("s1", "c1"))
        a.put(key, _deficit())
        a.transport.put(key, b"not json at all")
        a.transport.put(key, b'{"task": "t"}')  # JSON, but not a deficit
        a.put(key, _deficit("c2"))
        assert wait_for(lambda: len(got) == 2 and b.stats.bad_payloads == 2)
        assert [m.claim for _, m in got] == ["c1", "c2"]
        assert got[0] == (key, _deficit().model_copy(update={"deficit_id": got[0][1].deficit_id}))
        assert b.stats.received == 2 and a.stats.published == 2


def test_handler_errors_are_counted_and_delivery_goes_on(pair: Pair) -> None:
    with pair() as (a, b):
        got: list[str] = []

        def handler(key: str, message: ClaimDeficit) -> None:
            if message.claim == "boom":
                raise RuntimeError("handler bug")
            got.append(message.claim)

        b.subscribe(KEYS.deficit_subscription(), ClaimDeficit, handler)
        assert wait_for(lambda: a.has_subscribers(KEYS.deficit("s1", "boom")))
        a.put(KEYS.deficit("s1", "boom"), _deficit("boom"))
        a.put(KEYS.deficit("s1", "c3"), _deficit("c3"))
        assert wait_for(lambda: got == ["c3"] and b.stats.handler_errors == 1)


def test_slow_handler_drops_oldest_without_blocking_the_network(pair: Pair) -> None:
    with pair() as (a, b):
        release = threading.Event()
        seen: list[str] = []

        def slow(key: str, message: ClaimDeficit) -> None:
            release.wait(10.0)
            seen.append(message.claim)

        sub = b.subscribe(KEYS.deficit_subscription(), ClaimDeficit, slow, queue_size=2)
        fast: list[str] = []
        b.subscribe(KEYS.deficit_subscription(), ClaimDeficit, lambda k, m: fast.append(m.claim))
        assert wait_for(lambda: a.has_subscribers(KEYS.deficit("s1", "c0")))
        for i in range(10):
            a.put(KEYS.deficit("s1", f"c{i}"), _deficit(f"c{i}"))
        # The other subscriber of the same process keeps receiving while the slow one is stuck.
        assert wait_for(lambda: len(fast) == 10)
        assert wait_for(lambda: sub.dropped >= 7)
        release.set()
        assert wait_for(lambda: len(seen) == 10 - sub.dropped)
        assert seen[-2:] == ["c8", "c9"]  # the newest survive
        assert b.stats.dropped == sub.dropped


def test_query_and_queryable(pair: Pair) -> None:
    with pair() as (a, b):

        def verify(req: VerifyRequest) -> VerifyReply:
            if req.claim == "unknown":
                raise ProtocolError("unknown_claim", "no such claim")
            if req.claim == "crash":
                raise RuntimeError("detector failed")
            return VerifyReply(task=req.task, claim=req.claim, state="supported", g_plus=0.8)

        a.queryable(KEYS.verify(), VerifyRequest, verify)
        ok = VerifyRequest(task="t", claim="c1", image=JPEG)
        assert wait_for(lambda: len(b.query(KEYS.verify(), ok, VerifyReply, timeout_s=1.0)) == 1)
        [reply] = b.query(KEYS.verify(), ok, VerifyReply)
        assert reply.ok and reply.value is not None
        assert (reply.value.claim, reply.value.state, reply.value.g_plus) == ("c1", "supported", 0.8)
        [unknown] = b.query(KEYS.verify(), ok.model_copy(update={"claim": "unknown"}), VerifyReply)
        assert not unknown.ok and unknown.error == "unknown_claim: no such claim"
        [crash] = b.query(KEYS.verify(), ok.model_copy(update={"claim": "crash"}), VerifyReply)
        assert crash.error is not None and crash.error.startswith("handler_failed: detector failed")
        b.transport.query(KEYS.verify(), b"{}", 5.0)
        assert a.stats.bad_payloads == 1 and a.stats.queries_served == 2 and a.stats.handler_errors == 1


def test_liveliness_tokens_and_watch(pair: Pair) -> None:
    with pair() as (a, b):
        events: list[tuple[str, bool]] = []
        key = KEYS.alive("assistant", a.service_id)
        a.token(key)
        b.watch_alive(KEYS.alive_subscription("assistant"), lambda k, up: events.append((k, up)))
        assert wait_for(lambda: events == [(key, True)])
        assert wait_for(lambda: b.alive(KEYS.alive_subscription(), timeout_s=1.0) == [key])
        robot = b.token(KEYS.alive("robot", b.service_id))
        assert wait_for(lambda: len(a.alive(KEYS.alive_subscription("robot"), timeout_s=1.0)) == 1)
        robot.close()
        assert wait_for(lambda: a.alive(KEYS.alive_subscription("robot"), timeout_s=1.0) == [])
        a.close()
        assert wait_for(lambda: events == [(key, True), (key, False)])


def test_late_joiner_gets_cached_samples(pair: Pair) -> None:
    with pair(late_joiner_samples=4) as (a, b):
        key = KEYS.deficit("s1", "c1")
        a.put(key, _deficit("c1"), cached=True)
        a.put(KEYS.deficit("s1", "c2"), _deficit("c2"), cached=True)
        a.put(KEYS.deficit("s1", "c3"), _deficit("c3"))  # not cached: a late joiner misses it
        got: list[str] = []
        b.subscribe(KEYS.deficit_subscription(), ClaimDeficit, lambda k, m: got.append(m.claim), history=True)
        # each cached sample arrives, the uncached one never; a cache may be fetched twice (on
        # subscribing and again when the publisher is detected), and the worker drops repeated
        # deficit ids, so a repeat is allowed here
        assert wait_for(lambda: {"c1", "c2"} <= set(got), timeout=20.0), got
        assert set(got) == {"c1", "c2"}, got


def test_service_ids_are_unique_and_closed_endpoints_refuse(pair: Pair) -> None:
    with pair() as (a, b):
        assert a.service_id != b.service_id
        assert a.service_id.startswith("assistant-") and b.service_id.startswith("robot-")
        a.close()
        a.close()  # idempotent
        with pytest.raises(TransportError):
            a.put(KEYS.deficit("s1", "c1"), _deficit())


def test_results_round_trip_typed(pair: Pair) -> None:
    with pair() as (a, b):
        got: list[InspectionResult] = []
        a.subscribe(KEYS.result_subscription("s1"), InspectionResult, lambda k, m: got.append(m))
        result = InspectionResult(claim="c1", state="supported", session="s1", robot="r1", t_ns=2)
        assert wait_for(lambda: b.has_subscribers(KEYS.result("s1", "c1")))
        b.put(KEYS.result("s1", "c1"), result)
        b.put(KEYS.result("s2", "c1"), result.model_copy(update={"session": "s2"}))  # other session
        assert wait_for(lambda: got == [result])


def test_zenoh_port_in_use_is_one_clear_line() -> None:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    with Endpoint.open(ZenohConfig(listen=[endpoint])), pytest.raises(TransportError) as info:
        Endpoint.open(ZenohConfig(listen=[endpoint]))
    message = str(info.value)
    assert "Address already in use" in message and endpoint in message
    assert ".rs:" not in message and "\n" not in message


@pytest.mark.parametrize(
    ("pattern", "key", "expected"),
    [
        ("a/b", "a/b", True),
        ("a/*", "a/b", True),
        ("a/*", "a/b/c", False),
        ("a/**", "a", True),
        ("a/**", "a/b/c", True),
        ("a/**/c", "a/c", True),
        ("a/**/c", "a/x/y/c", True),
        ("a/**/c", "a/x/y/d", False),
        ("inspect/s/result/s1/*", "inspect/s/result/s2/c", False),
    ],
)
def test_key_matching_agrees_with_zenoh(pattern: str, key: str, expected: bool) -> None:
    import zenoh

    assert key_matches(pattern, key) is expected
    assert zenoh.KeyExpr(pattern).intersects(zenoh.KeyExpr(key)) is expected
