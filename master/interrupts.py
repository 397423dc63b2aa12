"""Signals held back while work must not be cut short.

``deferred_signals`` makes SIGINT and SIGTERM only note their arrival; the code
inside checks at points where stopping is safe (:func:`check_interrupted`,
between two FMU calls, before a result folder is switched in). Used around FMU
calls, where a KeyboardInterrupt in an FMU's Python code would be fmi2Fatal and
free the instance under the master, around the import of extension modules, whose
initialization an interrupt breaks ("ImportError: initialization failed", then
an abort when the interpreter finalizes), and around the writing of results.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager

from cbv_cosim.errors import Interrupted

_received: list[int] | None = None  # the signals noted by the active deferral


@contextmanager
def deferred_signals() -> Iterator[list[int]]:
    """Within the block SIGINT and SIGTERM only note their arrival (in the list it
    yields): a signal never lands inside an FMU call, where it would cut the FMU's
    code short (pythonfmu turns an exception there into fmi2Fatal and frees the
    instance under the master). Blocks nest (an inner one shares the outer list).
    Outside the main thread, where no handler can be set, the list stays empty and
    signals keep their handlers."""
    global _received
    if _received is not None:
        yield _received
        return
    received: list[int] = []
    if threading.current_thread() is not threading.main_thread():
        yield received
        return

    def note(signum, frame):  # noqa: ARG001 (signal handler signature)
        received.append(signum)

    previous = {s: signal.signal(s, note) for s in (signal.SIGINT, signal.SIGTERM)}
    _received = received
    try:
        yield received
    finally:
        _received = None
        for s, handler in previous.items():
            signal.signal(s, handler)


def check_interrupted(t: float) -> None:
    """Raise :class:`~cbv_cosim.errors.Interrupted` if a deferred signal arrived."""
    if _received:
        raise Interrupted(t)


__all__ = ["check_interrupted", "deferred_signals"]
