"""How a run ends: signals unwind it with cleanup; child processes die with their parent.

A signal becomes an exception, so every ``with`` block cleans up; a child asks the kernel to
kill it when its parent dies, even by SIGKILL, so nothing outlives the command.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import signal
from collections.abc import Iterator

from rrp_arm.exceptions import Interrupted

HANDLED = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
PR_SET_PDEATHSIG = 1  # <linux/prctl.h>


@contextlib.contextmanager
def signals_raise() -> Iterator[None]:
    """Turn SIGINT, SIGTERM and SIGHUP into :class:`~rrp_arm.exceptions.Interrupted`.

    The exception unwinds the stack, so every ``with`` block cleans up (staging folders, child
    processes, servers) before the program exits with 128 + the signal's number.
    """

    def handler(signum: int, frame: object) -> None:
        raise Interrupted(signum)

    previous = {s: signal.signal(s, handler) for s in HANDLED}
    try:
        yield
    finally:
        for s, old in previous.items():
            signal.signal(s, old)


def die_with_parent(parent_pid: int) -> None:
    """In a child process: ask the kernel for SIGKILL when the parent dies (Linux).

    Call it first thing in the child. The signals the parent handles get their default action
    back (the parent cleans up; a forked child just ends, without a traceback). If the parent is
    already gone (it died between the fork and this call), exit at once.
    """
    for s in HANDLED:
        signal.signal(s, signal.SIG_DFL)
    with contextlib.suppress(OSError, AttributeError):
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
    if os.getppid() != parent_pid:
        os._exit(1)
