"""Stopping a study on request: Ctrl-C (SIGINT) and SIGTERM end it cleanly.

Python turns SIGINT into :class:`KeyboardInterrupt`; :func:`stop_on_sigterm` does the same for
SIGTERM while a study runs, so both unwind through the same ``finally`` blocks (workers stopped,
the journal closed) and leave as :class:`StudyInterrupted`, which says what was kept and how to
resume. The CLI exits with ``128 + signum`` (130 for SIGINT, 143 for SIGTERM). Bookkeeping that
must not be cut in half (a row and its count, a trial's state in the study database) runs
:func:`deferred`: a signal that arrives meanwhile is delivered when it ends.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator
from typing import Any

__all__ = ["StudyInterrupted", "deferred", "interrupted", "stop_on_sigterm"]

_STOPS = (signal.SIGINT, signal.SIGTERM)


class StudyInterrupted(KeyboardInterrupt):
    """A sweep or tuning study stopped by SIGINT or SIGTERM. Every finished row (or trial) is
    kept; the message says where and how to resume. ``signum``: the signal; ``exit_status``:
    ``128 + signum``, what a shell reports for a process the signal ended."""

    def __init__(self, message: str, signum: int = signal.SIGINT) -> None:
        super().__init__(message)
        self.signum = int(signum)

    @property
    def exit_status(self) -> int:
        return 128 + self.signum

    def __reduce__(self) -> tuple[Any, ...]:
        return (type(self), (str(self), self.signum))


def interrupted(cause: BaseException, message: str) -> StudyInterrupted:
    """The :class:`StudyInterrupted` for ``cause`` (a KeyboardInterrupt from SIGINT, or one
    raised by :func:`stop_on_sigterm`), saying ``message``."""
    signum = getattr(cause, "signum", signal.SIGINT)
    name = signal.Signals(signum).name
    return StudyInterrupted(f"{message} ({name})", signum)


@contextlib.contextmanager
def stop_on_sigterm() -> Iterator[None]:
    """Within: SIGTERM raises :class:`StudyInterrupted` in the main thread, like Ctrl-C raises
    KeyboardInterrupt. Only where SIGTERM has its default action (a handler the caller installed
    is left alone) and only in the main thread (the only one Python delivers signals to)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    if signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL:
        yield
        return

    def handler(signum: int, frame: Any) -> None:
        raise StudyInterrupted("terminated", signum)

    signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_DFL)


@contextlib.contextmanager
def deferred() -> Iterator[None]:
    """Within: SIGINT and SIGTERM are held, and delivered (to the handlers they had) when the
    block ends. Main thread only (elsewhere a no-op, as signals only reach the main thread)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    held: list[int] = []
    before = {s: signal.getsignal(s) for s in _STOPS}

    def hold(signum: int, frame: Any) -> None:
        held.append(signum)

    for s in _STOPS:
        signal.signal(s, hold)
    try:
        yield
    finally:
        for s, handler in before.items():
            signal.signal(s, handler)
        if held:
            signal.raise_signal(held[0])
