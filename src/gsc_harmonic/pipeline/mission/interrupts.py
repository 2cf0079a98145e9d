"""Deferred interrupts: SIGINT and SIGTERM are recorded, and acted on only where the caller checks.

A mission's chunk loop (:func:`~.stream.stream_mission`) runs inside
:func:`deferred_interrupts` and calls :meth:`DeferredInterrupts.check` at each
chunk boundary, after a chunk is committed and before the next one starts.  A
signal therefore never lands inside an HDF5 write or a commit (an exception
raised between two of h5py's calls can leave the file unreadable), nor in a
weakref callback or another place where Python would print "Exception ignored"
and drop it.  The behaviour seen by a user is in docs/mission.md, "Interrupting
a mission".
"""
from __future__ import annotations

import logging
import signal
import threading
from types import FrameType, TracebackType
from typing import Any, final

log = logging.getLogger(__name__)

__all__ = ["DEFERRED_SIGNALS", "DeferredInterrupts", "MissionInterrupted", "deferred_interrupts"]

#: the signals recorded instead of acted on at once
DEFERRED_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class MissionInterrupted(KeyboardInterrupt):
    """A mission stopped at a chunk boundary by a signal (``signum``: SIGINT or SIGTERM).

    A subclass of ``KeyboardInterrupt``, so that code catching Ctrl-C catches
    SIGTERM too; ``exit_status`` is the shell's convention, 128 + signum
    (130 for SIGINT, 143 for SIGTERM).
    """

    def __init__(self, signum: int) -> None:
        self.signum = int(signum)
        super().__init__(f"stopped by {signal.Signals(self.signum).name}")

    @property
    def exit_status(self) -> int:
        return 128 + self.signum


@final
class DeferredInterrupts:
    """Records SIGINT and SIGTERM while active (a context manager; see :func:`deferred_interrupts`).

    In the main thread, entering installs handlers that only record the first
    signal (later ones are counted, never raised); leaving restores the previous
    handlers and, if a signal was recorded and no exception is on its way out,
    raises :class:`MissionInterrupted`, so that no signal is lost.  In any other
    thread (where Python cannot install handlers) nothing is installed and
    :meth:`check` never raises.
    """

    def __init__(self, signals: tuple[int, ...] = DEFERRED_SIGNALS) -> None:
        self.signals = tuple(signals)
        self.signum: int | None = None
        self.count = 0
        self.active = False
        self._previous: dict[int, Any] = {}

    def _record(self, signum: int, frame: FrameType | None) -> None:
        # a signal handler: only plain assignments (no logging, no I/O, never an exception)
        if self.signum is None:
            self.signum = signum
        self.count += 1

    def pending(self) -> int | None:
        """The first recorded signal's number, or None."""
        return self.signum

    def check(self) -> None:
        """Raise :class:`MissionInterrupted` if a signal was recorded (call only where stopping is safe)."""
        if self.signum is not None:
            signum, self.signum = self.signum, None
            log.info("%s received: stopping here (%d signal(s) recorded)", signal.Signals(signum).name, self.count)
            raise MissionInterrupted(signum)

    def clear(self) -> int | None:
        """Forget a recorded signal (returned, or None) so that leaving the context does not raise."""
        signum, self.signum = self.signum, None
        return signum

    def __enter__(self) -> DeferredInterrupts:
        if threading.current_thread() is threading.main_thread():
            for s in self.signals:
                self._previous[s] = signal.signal(s, self._record)
            self.active = True
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        for s, prev in self._previous.items():
            # None: a handler not installed from Python, which cannot be put back; the default then
            signal.signal(s, signal.SIG_DFL if prev is None else prev)
        self._previous.clear()
        self.active = False
        if exc_type is None:
            self.check()


def deferred_interrupts(signals: tuple[int, ...] = DEFERRED_SIGNALS) -> DeferredInterrupts:
    """A context in which SIGINT and SIGTERM are recorded and raised only by ``check()`` (or on leaving).

    Examples
    --------
    >>> with deferred_interrupts() as interrupts:   # doctest: +SKIP
    ...     for c in chunks:
    ...         interrupts.check()    # MissionInterrupted here, between chunks, if a signal came
    ...         compute_and_commit(c)
    """
    return DeferredInterrupts(signals)
