"""How a run ends: signals unwind it with cleanup; child processes die with their parent.

A signal becomes an exception, so every ``with`` block cleans up; a child asks the kernel to
kill it when its parent dies, even by SIGKILL, so nothing outlives the command.
"""

from __future__ import annotations

import contextlib
import signal
from collections.abc import Iterator

from rrp_arm._process import HANDLED, clear_signals, die_with_parent, note_signal
from rrp_arm.exceptions import Interrupted

__all__ = ["HANDLED", "die_with_parent", "signals_raise"]


@contextlib.contextmanager
def signals_raise() -> Iterator[None]:
    """Turn SIGINT, SIGTERM and SIGHUP into :class:`~rrp_arm.exceptions.Interrupted`.

    The exception unwinds the stack, so every ``with`` block cleans up (staging folders, child
    processes, servers) before the program exits with 128 + the signal's number.
    """

    def handler(signum: int, frame: object) -> None:
        note_signal(signum)  # in case the exception is swallowed (a weakref callback, __del__)
        raise Interrupted(signum)

    clear_signals()
    previous = {s: signal.signal(s, handler) for s in HANDLED}
    try:
        yield
    finally:
        for s, old in previous.items():
            signal.signal(s, old)
