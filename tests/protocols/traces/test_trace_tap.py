"""Trace taps: every record as written, byte for byte, on the writer thread; a failing tap is counted."""

from __future__ import annotations

import threading
from pathlib import Path

from mcap.reader import make_reader

import protocols as P
from protocols.traces import TappedRecord, TraceConfig, TraceWriter, read_trace
from tests.protocols.examples import EXAMPLES


def test_tap_sees_each_record_exactly_as_the_file_holds_it(tmp_path: Path) -> None:
    seen: list[TappedRecord] = []
    threads: set[str] = set()

    def tap(record: TappedRecord) -> None:
        threads.add(threading.current_thread().name)
        seen.append(record)

    with TraceWriter(TraceConfig(directory=tmp_path), "s1", info=EXAMPLES[P.SessionInfo]) as writer:
        writer.add_tap(tap)  # after the SessionInfo was queued: the tap sees what comes next
        writer.write_image(5, EXAMPLES[P.CompressedImage].data)
        writer.write(P.Topic.REASONING_CLAIMS, EXAMPLES[P.ClaimStateEvent])
        writer.flush(wait=True)
        writer.remove_tap(tap)
        writer.write(P.Topic.DIALOGUE_RESPONSE, EXAMPLES[P.ResponseEvent])
    with open(writer.path, "rb") as f:
        in_file = [(c.topic, m.data, m.log_time) for _, c, m in make_reader(f).iter_messages()]
    tapped = [(r.channel.topic.value, r.data, r.log_time_ns) for r in seen]
    assert [t for t, _, _ in tapped] in (
        ["/glasses/image", "/reasoning/claims"],
        ["/session/info", "/glasses/image", "/reasoning/claims"],  # the info may still be queued
    )
    for record in tapped:
        assert record in in_file
    assert all(r.session == "s1" for r in seen) and threads == {"trace-s1"}


def test_a_failing_tap_is_counted_and_the_trace_is_complete(tmp_path: Path) -> None:
    def broken(record: TappedRecord) -> None:
        raise RuntimeError("viewer gone")

    with TraceWriter(TraceConfig(directory=tmp_path), "s2") as writer:
        writer.add_tap(broken)
        for i in range(3):
            writer.write(P.Topic.REASONING_CLAIMS, EXAMPLES[P.ClaimStateEvent], log_time_ns=i + 1)
    assert writer.stats.tap_failures == 3 and writer.stats.written == 3
    assert len(list(read_trace(writer.path))) == 3


def _tapped_within(writer: TraceWriter, n: int, timeout_s: float = 10.0) -> list[TappedRecord]:
    seen: list[TappedRecord] = []
    got = threading.Event()

    def tap(record: TappedRecord) -> None:
        seen.append(record)
        if len(seen) >= n:
            got.set()

    writer.add_tap(tap)
    for i in range(n):
        writer.write(P.Topic.REASONING_CLAIMS, EXAMPLES[P.ClaimStateEvent], log_time_ns=i + 1)
    assert got.wait(timeout_s), f"only {len(seen)} of {n} records reached the tap without a flush"
    return seen


def test_queued_records_reach_the_tap_on_the_periodic_wake_without_a_flush(tmp_path: Path) -> None:
    config = TraceConfig(directory=tmp_path, flush_interval_s=60.0, wake_interval_s=0.05, wake_items=1000)
    with TraceWriter(config, "s3") as writer:
        assert len(_tapped_within(writer, 2)) == 2  # fewer than wake_items: the 50 ms wake takes them


def test_a_full_wake_batch_wakes_the_writer_before_its_interval(tmp_path: Path) -> None:
    # 60 s intervals: only reaching wake_items can wake the writer within the 20 s allowed.
    config = TraceConfig(directory=tmp_path, flush_interval_s=60.0, wake_interval_s=60.0, wake_items=3)
    with TraceWriter(config, "s4") as writer:
        assert len(_tapped_within(writer, 3, timeout_s=20.0)) == 3


def test_a_new_trace_is_a_readable_mcap_prefix_at_once(tmp_path: Path) -> None:
    from protocols.traces import trace_info

    with TraceWriter(TraceConfig(directory=tmp_path, flush_interval_s=60.0), "s5") as writer:
        with open(writer.path, "rb") as f:
            assert f.read(8) == b"\x89MCAP0\r\n"  # before any flush of the writer thread
        assert not trace_info(writer.path).complete  # readable, and honestly not finished
    assert trace_info(writer.path).complete
