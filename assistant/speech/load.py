"""How busy the recognisers shared by all sessions are: decodes in flight against worker threads.

Why: a partial transcript is a courtesy and a final is the contract. With one model and a small
thread pool shared by every session, partials of eight talking operators took about a fifth of the
analysed frames from perception (8-session ``bench soak``, 1.5 min: 3.6-3.9 analysed fps per session
with partials, 4.8-5.1 without) and delayed the finals they precede. Each session's pipeline already
skips a partial while its *own* recogniser is busy; with a shared :class:`RecognizerLoad` it also
skips one while more than ``partial_max_running`` decodes run in the pool (default 0: partials run
only on an idle pool). One operator talking gets every partial as before; eight talking at once get
their finals first. Finals and speculative finals never wait on it.
"""

from __future__ import annotations

import threading
from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["RecognizerLoad"]


class RecognizerLoad:
    """A thread-safe count of the decodes running on ``workers`` shared recogniser threads."""

    def __init__(self, workers: int, partial_max_running: int = 0) -> None:
        if workers < 1:
            raise ValueError(f"workers must be >= 1, got {workers}")
        if partial_max_running < 0:
            raise ValueError(f"partial_max_running must be >= 0, got {partial_max_running}")
        self.workers = workers
        self.partial_max_running = partial_max_running
        self._running = 0
        self._lock = threading.Lock()

    @property
    def running(self) -> int:
        """Decodes running now."""
        with self._lock:
            return self._running

    @property
    def saturated(self) -> bool:
        """True while every worker thread is decoding (a new decode would only queue)."""
        with self._lock:
            return self._running >= self.workers

    @property
    def admits_partial(self) -> bool:
        """True while at most ``partial_max_running`` decodes run (and a worker is free)."""
        with self._lock:
            return self._running <= self.partial_max_running and self._running < self.workers

    @contextmanager
    def decoding(self) -> Iterator[None]:
        """Count one decode for as long as the block runs."""
        with self._lock:
            self._running += 1
        try:
            yield
        finally:
            with self._lock:
                self._running -= 1
