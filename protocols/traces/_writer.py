"""One MCAP trace file per session, written by a background thread.

Why a thread: the assistant's asyncio loop must never wait on disk. :meth:`TraceWriter.write`
serialises the message in the caller (so a later mutation of the object cannot change what is
logged, and a message that cannot be encoded is refused right there with a ``ProtocolError``, never
reaching the file), then appends the bytes to a bounded queue and returns. When the queue is full
(more than ``queue_items`` records or ``queue_bytes`` bytes waiting) the record is dropped and
counted: the writer never blocks the caller.

Why small chunks and periodic flushes (DESIGN.md §3): with the default 1 MiB chunk a killed
process leaves an empty file. Here a chunk closes at ``chunk_size`` (64 KiB) and the thread
finishes the open chunk and flushes the file every ``flush_interval_s`` (1 s), so a SIGKILL loses
at most about the last second; :func:`~protocols.traces.recover_trace` salvages the rest.
``flush`` hands data to the operating system; ``fsync=True`` also forces it to disk at every flush
(survives power loss, costs a disk sync per second).

Time stamps (the join keys, see ``protocols.CHANNELS``): ``log_time`` is the server wall clock
when :meth:`write` was called, unless the caller passes one (replay and simulation do);
``publish_time`` is the capture clock: the message's own ``t_ns`` when it has one, else what the
caller passes, else the log time.

Header: profile ``inspect`` (the channels of ``protocols.CHANNELS``), library ``inspect-assist``,
and an ``inspect`` metadata record with the session id, protocol version and trace-format version. The optional ``SessionInfo`` given at construction is
the first record, logged at its ``started_ns``.

Why the writer wakes in batches: a session queues a few hundred records a second (frames, audio
chunks, evidence). Waking the writer thread for each one cost the event loop a thread hand-off per
record - about a sixth of the loop's busy time under an 8-session load. The thread wakes every
``wake_interval_s`` (50 ms) or when ``wake_items`` records wait, and drains the queue in one go, so a
record reaches the file and the taps within about 50 ms; flushes and close still wake it at once.

Taps (:meth:`TraceWriter.add_tap`): a live view sees every record exactly as it is written, as a
:class:`TappedRecord` holding the channel and the encoded bytes. Taps run on the writer thread, after
the record reached the MCAP writer (so they never slow the caller, and they keep running when the
disk fails); a tap that raises is counted in ``TraceStats.tap_failures`` and logged once, and the
record is still in the file.

File name: ``<session>.mcap`` in ``directory``; if that exists, ``<session>-2.mcap``, ``-3``... (a
reconnecting session never overwrites its earlier trace). The session id must be a plain file-name
segment.
"""

from __future__ import annotations

import logging
import os
import re
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Literal

from mcap.writer import CompressionType, Writer
from pydantic import BaseModel, ConfigDict, Field

from protocols import (
    CHANNELS,
    PROTOCOL_VERSION,
    TRACE_FORMAT_VERSION,
    AudioChunk,
    Channel,
    CompressedImage,
    ProtocolError,
    SessionInfo,
    Topic,
    channel,
)

from ._encoding import encode_message, schema_data

__all__ = ["TappedRecord", "TraceConfig", "TraceStats", "TraceTap", "TraceWriter"]

log = logging.getLogger(__name__)

LIBRARY = "inspect-assist"
PROFILE = "inspect"  # MCAP header profile: channels follow protocols.CHANNELS
_SESSION_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]{0,127}$")
_COMPRESSION = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}


class TraceConfig(BaseModel):
    """Where and how traces are written."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    directory: Path
    chunk_size: int = Field(default=64 * 1024, ge=1024, le=64 * 1024 * 1024)
    flush_interval_s: float = Field(default=1.0, gt=0.0, le=60.0)
    compression: Literal["zstd", "lz4", "none"] = "zstd"
    queue_items: int = Field(default=4096, ge=1)
    queue_bytes: int = Field(default=64 * 1024 * 1024, ge=1024)
    fsync: bool = False
    # The writer thread wakes every ``wake_interval_s`` or when ``wake_items`` records wait, and
    # takes everything queued at once (see the module docstring).
    wake_interval_s: float = Field(default=0.05, gt=0.0, le=60.0)
    wake_items: int = Field(default=64, ge=1)


@dataclass(frozen=True, slots=True)
class TraceStats:
    queued: int  # accepted by write()
    written: int  # handed to the MCAP writer
    dropped: int  # refused because the queue was full or the writer had closed
    failed: int  # lost to an I/O error in the writer thread
    flushes: int
    error: str | None  # first I/O error, if any
    tap_failures: int = 0  # tap calls that raised


@dataclass(frozen=True, slots=True)
class TappedRecord:
    """One record as written to the trace: what a tap receives."""

    session: str
    channel: Channel
    log_time_ns: int
    publish_time_ns: int
    data: bytes  # the encoded message, byte for byte as in the MCAP file


TraceTap = Callable[[TappedRecord], None]


@dataclass(frozen=True, slots=True)
class _Record:
    topic: str
    log_time: int
    publish_time: int
    data: bytes


_FLUSH = object()
_STOP = object()


class TraceWriter:
    """Writes one session's trace; use as a context manager or call :meth:`close`."""

    def __init__(self, config: TraceConfig, session: str, info: SessionInfo | None = None) -> None:
        if not isinstance(session, str) or not _SESSION_RE.match(session):
            raise ProtocolError("bad_session", f"session id {session!r} is not a plain file name segment")
        self.config = config
        self.session = session
        try:
            config.directory.mkdir(parents=True, exist_ok=True)
            self.path, self._file = _create_unique(config.directory, session)
        except OSError as exc:
            raise ProtocolError(
                "trace_io", f"cannot create a trace in {config.directory}: {exc.strerror or exc}"
            ) from None
        self._mcap = Writer(
            self._file, chunk_size=config.chunk_size, compression=_COMPRESSION[config.compression]
        )
        self._mcap.start(profile=PROFILE, library=LIBRARY)
        self._mcap.add_metadata(
            "inspect",
            {
                "session": session,
                "protocol_version": str(PROTOCOL_VERSION),
                "trace_format": str(TRACE_FORMAT_VERSION),
            },
        )
        try:  # header and metadata on disk now: from its first moment the file is an MCAP prefix
            self._file.flush()
        except OSError as exc:
            raise ProtocolError("trace_io", f"cannot write {self.path}: {exc.strerror or exc}") from None
        self._cond = threading.Condition()
        self._queue: deque[object] = deque()
        self._queued_bytes = 0
        self._urgent = False  # a flush or close is queued: the writer takes the queue at once
        self._closed = False
        self._flush_done: list[threading.Event] = []
        self._n_queued = self._n_written = self._n_dropped = self._n_failed = self._n_flushes = 0
        self._error: str | None = None
        self._channel_ids: dict[str, int] = {}
        self._sequence: dict[str, int] = {}
        self._taps: tuple[TraceTap, ...] = ()
        self._n_tap_failures = 0
        self._thread = threading.Thread(target=self._run, name=f"trace-{session}", daemon=True)
        self._thread.start()
        if info is not None:
            self.write(Topic.SESSION_INFO, info, log_time_ns=info.started_ns)

    # -- caller side (any thread, including the asyncio loop) -------------------------------------

    def write(
        self,
        topic: str,
        message: BaseModel,
        *,
        log_time_ns: int | None = None,
        publish_time_ns: int | None = None,
    ) -> bool:
        """Queue one message; False if it was dropped (queue full, or writer closed)."""
        data = encode_message(channel(topic), message)  # bad topic/type: ProtocolError, nothing queued
        log_time = time.time_ns() if log_time_ns is None else log_time_ns
        if publish_time_ns is None:
            t_ns = getattr(message, "t_ns", None)
            publish_time_ns = t_ns if isinstance(t_ns, int) else log_time
        if not (0 <= log_time < 1 << 64 and 0 <= publish_time_ns < 1 << 64):
            raise ProtocolError("bad_record", "log and publish times must be unsigned 64-bit nanoseconds")
        record = _Record(str(topic), log_time, publish_time_ns, data)
        with self._cond:
            full = (
                len(self._queue) >= self.config.queue_items
                or self._queued_bytes + len(data) > self.config.queue_bytes
            )
            if self._closed or full:
                self._n_dropped += 1
                return False
            self._queue.append(record)
            self._queued_bytes += len(data)
            self._n_queued += 1
            if len(self._queue) >= self.config.wake_items:
                self._cond.notify()
        return True

    def write_image(
        self, t_ns: int, jpeg: bytes, *, frame_id: str = "glasses", log_time_ns: int | None = None
    ) -> bool:
        return self.write(
            Topic.GLASSES_IMAGE,
            CompressedImage(t_ns=t_ns, frame_id=frame_id, data=jpeg),
            log_time_ns=log_time_ns,
        )

    def write_audio(
        self, t_ns: int, pcm16: bytes, sample_rate: int, *, log_time_ns: int | None = None
    ) -> bool:
        return self.write(
            Topic.GLASSES_AUDIO,
            AudioChunk(t_ns=t_ns, sample_rate=sample_rate, data=pcm16),
            log_time_ns=log_time_ns,
        )

    def flush(self, *, wait: bool = False, timeout: float = 5.0) -> bool:
        """Ask the thread to flush now; with ``wait`` block (not on the event loop!) until done."""
        done = threading.Event()
        with self._cond:
            if self._closed:
                return True
            self._queue.append(_FLUSH)
            self._flush_done.append(done)
            self._urgent = True
            self._cond.notify()
        return done.wait(timeout) if wait else True

    def add_tap(self, tap: TraceTap) -> None:
        """Call ``tap`` with every record written from now on (on the writer thread)."""
        with self._cond:
            self._taps = (*self._taps, tap)

    def remove_tap(self, tap: TraceTap) -> None:
        with self._cond:
            self._taps = tuple(t for t in self._taps if t is not tap)

    @property
    def stats(self) -> TraceStats:
        with self._cond:
            return TraceStats(
                self._n_queued,
                self._n_written,
                self._n_dropped,
                self._n_failed,
                self._n_flushes,
                self._error,
                self._n_tap_failures,
            )

    def close(self, timeout: float = 30.0) -> TraceStats:
        """Write what is queued, the summary and index, and close the file. Idempotent."""
        with self._cond:
            if not self._closed:
                self._closed = True
                self._queue.append(_STOP)
                self._urgent = True
                self._cond.notify()
        self._thread.join(timeout)
        return self.stats

    def __enter__(self) -> TraceWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- writer thread ------------------------------------------------------------------------------

    def _run(self) -> None:
        interval = self.config.flush_interval_s
        wake = self.config.wake_interval_s
        next_flush = time.monotonic() + interval
        dirty = False
        while True:
            with self._cond:
                deadline = min(next_flush, time.monotonic() + wake)
                while len(self._queue) < self.config.wake_items and not self._urgent:
                    remaining = deadline - time.monotonic()
                    if remaining <= 0:
                        break
                    self._cond.wait(remaining)
                self._urgent = False
                items = list(self._queue)
                self._queue.clear()
                self._queued_bytes = 0
            for item in items:
                if item is _STOP:
                    self._finish()
                    return
                if isinstance(item, _Record):
                    self._add(item)
                    dirty = True
                elif item is _FLUSH:
                    self._flush()
                    dirty = False
                    next_flush = time.monotonic() + interval
                    with self._cond:
                        self._flush_done.pop(0).set()
            if time.monotonic() >= next_flush:
                if dirty:
                    self._flush()
                dirty = False
                next_flush = time.monotonic() + interval

    def _add(self, record: _Record) -> None:
        self._write_to_file(record)
        taps = self._taps
        if taps:
            self._call_taps(taps, record)

    def _call_taps(self, taps: tuple[TraceTap, ...], record: _Record) -> None:
        tapped = TappedRecord(
            self.session, CHANNELS[record.topic], record.log_time, record.publish_time, record.data
        )
        for tap in taps:
            try:
                tap(tapped)
            except Exception:
                with self._cond:
                    self._n_tap_failures += 1
                    first = self._n_tap_failures == 1
                if first:
                    log.exception("trace tap failed on %s (further failures are only counted)", record.topic)

    def _write_to_file(self, record: _Record) -> None:
        if self._error is not None:
            with self._cond:
                self._n_failed += 1
            return
        try:
            cid = self._channel_ids.get(record.topic)
            if cid is None:
                cid = self._register(record.topic)
            seq = self._sequence[record.topic] = self._sequence.get(record.topic, -1) + 1
            self._mcap.add_message(
                cid,
                log_time=record.log_time,
                data=record.data,
                publish_time=record.publish_time,
                sequence=seq,
            )
        except Exception as exc:  # disk full, closed file...: stop writing, keep counting
            self._fail(exc)
            with self._cond:
                self._n_failed += 1
            return
        with self._cond:
            self._n_written += 1

    def _register(self, topic: str) -> int:
        ch = CHANNELS[topic]
        schema_id = self._mcap.register_schema(ch.schema_name, ch.schema_encoding, schema_data(ch))
        cid = self._mcap.register_channel(topic, ch.message_encoding, schema_id)
        self._channel_ids[topic] = cid
        return cid

    def _flush(self) -> None:
        if self._error is not None:
            return
        try:
            self._mcap.flush()
            if self.config.fsync:
                os.fsync(self._file.fileno())
        except Exception as exc:
            self._fail(exc)
            return
        with self._cond:
            self._n_flushes += 1

    def _finish(self) -> None:
        try:
            if self._error is None:
                self._mcap.finish()
                self._file.flush()
                if self.config.fsync:
                    os.fsync(self._file.fileno())
        except Exception as exc:
            self._fail(exc)
        finally:
            self._file.close()
            with self._cond:
                for done in self._flush_done:
                    done.set()
                self._flush_done.clear()

    def _fail(self, exc: Exception) -> None:
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc) or type(exc).__name__
        with self._cond:
            if self._error is None:
                self._error = f"{self.path.name}: {reason}"


def _create_unique(directory: Path, session: str) -> tuple[Path, IO[bytes]]:
    for n in range(1, 10_000):
        path = directory / (f"{session}.mcap" if n == 1 else f"{session}-{n}.mcap")
        try:
            return path, open(path, "xb")
        except FileExistsError:
            continue
    raise FileExistsError(f"too many traces named {session}-N.mcap in {directory}")
