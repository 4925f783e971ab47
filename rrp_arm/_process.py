"""Work shared among forked processes that die with their parent.

Pinocchio's parallel calls synchronise their threads at every call; a sweep makes tens of
thousands of small calls, and on a machine whose cores are shared each one waits for the
slowest thread. Whole processes, each integrating its own columns with single-threaded
Pinocchio, never wait for one another until the end. They are forked (no re-import, nothing
pickled on the way in) and ask the kernel to kill them when their parent dies, even by SIGKILL.
"""

from __future__ import annotations

import contextlib
import ctypes
import multiprocessing
import os
import signal
import traceback
from collections.abc import Callable, Sequence
from typing import Any, TypeVar

from rrp_arm.exceptions import RRPArmError

HANDLED = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
PR_SET_PDEATHSIG = 1  # <linux/prctl.h>

# Signals received while handled. The handler raises, but Python swallows an exception raised
# inside a weakref callback or a __del__; recorded here, such a signal still stops the run at
# its next check (before an output folder commits, and when the command returns).
_RECEIVED: list[int] = []


def note_signal(signum: int) -> None:
    """Record that a handled signal arrived."""
    _RECEIVED.append(signum)


def pending_signal() -> int | None:
    """The first handled signal received since :func:`clear_signals`, or None."""
    return _RECEIVED[0] if _RECEIVED else None


def clear_signals() -> None:
    """Forget the signals received (a new run starts)."""
    _RECEIVED.clear()


T = TypeVar("T")
R = TypeVar("R")


WORKER_NOTE = "in the worker process:\n"
"""How the note that carries a child's traceback starts (see :func:`fork_map`)."""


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


def fork_map(function: Callable[[T], R], items: Sequence[T]) -> list[R]:
    """``[function(item) for item in items]``, the first item here and the others in children.

    Each child is forked, runs its item and sends the result back through a pipe. If anything
    fails, or this process is interrupted, the children are killed and reaped before the error
    goes on: none outlives the call.

    Raises:
        RRPArmError: A child failed for a reason of the input (its message), or died.
        RuntimeError: A child failed otherwise (an internal error): its message is the child's
            error line (``ValueError: ...``), and a note holds its traceback.
    """
    if len(items) <= 1:
        return [function(item) for item in items]
    children: list[Child] = []
    try:
        children += [Child(function, item) for item in items[1:]]
        return [function(items[0])] + [child.result() for child in children]
    finally:
        for child in children:
            child.stop()


class Child:
    """``function(item)`` in a forked child that dies with this process.

    Args:
        function: What to run; its result must pickle.
        item: Its argument (inherited by the fork, not pickled).
    """

    def __init__(self, function: Callable[[T], R], item: T) -> None:
        context = multiprocessing.get_context("fork")
        self._receive, send = context.Pipe(duplex=False)
        # Not a daemon: a child may have workers of its own. It still cannot outlive this
        # process (the kernel kills it), and stop() reaps it.
        self._process = context.Process(target=_child, args=(send, os.getpid(), function, item))
        self._process.start()
        send.close()

    def result(self) -> Any:
        """Wait for the result.

        Raises:
            RRPArmError: The child failed for a reason of the input (its message), or died.
            RuntimeError: It failed otherwise (an internal error), as :func:`fork_map` says.
        """
        return _receive(self._process, self._receive)

    def stop(self) -> None:
        """Kill the child if it is still running, and reap it."""
        if self._process.is_alive():
            self._process.kill()
        self._process.join()
        self._receive.close()


def _receive(child: Any, receive: Any) -> Any:
    try:
        kind, payload = receive.recv()
    except EOFError:
        raise RRPArmError(f"a worker process died (exit code {child.exitcode})") from None
    if kind == "error":
        raise RRPArmError(payload)
    if kind == "crash":
        line, text = payload
        error = RuntimeError(line)
        error.add_note(WORKER_NOTE + text)
        raise error
    return payload


def _child(send: Any, parent: int, function: Callable[[Any], Any], item: Any) -> None:
    die_with_parent(parent)
    # Exceptions with their own constructors do not survive pickling; send the message.
    outcome: tuple[str, Any]
    try:
        outcome = ("ok", function(item))
    except RRPArmError as exc:
        outcome = ("error", str(exc))
    except Exception:  # an internal error: the parent reports it (exit code 3)
        text = traceback.format_exc()
        outcome = ("crash", (text.strip().splitlines()[-1], text))
    send.send(outcome)
    send.close()
