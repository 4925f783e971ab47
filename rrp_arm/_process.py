"""Forked worker processes that die with their parent, and the signals that stop a run."""

from __future__ import annotations

import contextlib
import ctypes
import multiprocessing
import os
import pickle
import signal
import sys
import traceback
from collections.abc import Callable, Iterator, Sequence
from typing import Any, TypeVar

from rrp_arm.exceptions import Interrupted, RRPArmError

HANDLED = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
PR_SET_PDEATHSIG = 1  # <linux/prctl.h>

T = TypeVar("T")
R = TypeVar("R")

# Signals received while handled: Python swallows an exception raised in a weakref callback or a
# __del__, and such a signal must still stop the run (before an output folder commits).
_RECEIVED: list[int] = []


def pending_signal() -> int | None:
    """The first handled signal received since :func:`signals_raise` began, or None."""
    return _RECEIVED[0] if _RECEIVED else None


@contextlib.contextmanager
def signals_raise() -> Iterator[None]:
    """Turn SIGINT, SIGTERM and SIGHUP into :class:`~rrp_arm.exceptions.Interrupted`.

    Raises:
        Interrupted: A signal arrived, even one whose exception Python swallowed (then at the end).
    """

    def handler(signum: int, frame: object) -> None:
        _RECEIVED.append(signum)
        raise Interrupted(signum)

    def unraisable(u: Any) -> None:
        if not isinstance(u.exc_value, Interrupted):
            hook(u)

    _RECEIVED.clear()
    hook, sys.unraisablehook = sys.unraisablehook, unraisable
    previous = {s: signal.signal(s, handler) for s in HANDLED}
    try:
        yield
        if signum := pending_signal():
            raise Interrupted(signum)
    finally:
        for s, old in previous.items():
            signal.signal(s, old)
        sys.unraisablehook = hook
        _RECEIVED.clear()  # a later write outside this block was not interrupted


def die_with_parent(parent_pid: int) -> None:
    """First thing in a child process: die when the parent does (Linux), on signals by default."""
    for s in HANDLED:
        signal.signal(s, signal.SIG_DFL)
    with contextlib.suppress(OSError, AttributeError):
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
    if os.getppid() != parent_pid:
        os._exit(1)


class Worker:
    """``function(item)`` in a forked child (inheriting ``item``) that dies with this process."""

    def __init__(self, function: Callable[[T], R], item: T) -> None:
        context = multiprocessing.get_context("fork")
        self._receive, send = context.Pipe(duplex=False)
        # Not a daemon: a worker may have workers of its own. It still cannot outlive this
        # process (the kernel kills it), and stop() reaps it.
        self._process = context.Process(target=_child, args=(send, os.getpid(), function, item))
        self._process.start()
        send.close()

    def result(self) -> Any:
        """Wait for the child's result (it must pickle).

        Raises:
            Exception: The child's own exception, its traceback in a note.
            RRPArmError: The child died before it answered.
        """
        try:
            kind, payload = pickle.loads(self._receive.recv_bytes())
        except EOFError:
            self._process.join(5)
            raise RRPArmError(
                f"a worker process died (exit code {self._process.exitcode})"
            ) from None
        if kind == "error":
            raise payload
        return payload

    def stop(self) -> None:
        """Kill the child if it is still running, and reap it."""
        if self._process.is_alive():
            self._process.kill()
        self._process.join()
        self._receive.close()

    def __enter__(self) -> Worker:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()


def _child(send: Any, parent: int, function: Callable[[Any], Any], item: Any) -> None:
    die_with_parent(parent)
    try:
        outcome = pickle.dumps(("ok", function(item)))
    except Exception as exc:
        exc.add_note("in the worker process:\n" + traceback.format_exc())
        try:
            outcome = pickle.dumps(("error", exc))
            pickle.loads(outcome)  # an exception whose constructor takes other arguments
        except Exception:
            error = RuntimeError(f"{type(exc).__name__}: {exc}")
            error.__notes__ = exc.__notes__
            outcome = pickle.dumps(("error", error))
    send.send_bytes(outcome)
    send.close()


def fork_map(
    function: Callable[[T], R], items: Sequence[T], processes: int | None = None
) -> list[R]:
    """``[function(item) for item in items]`` on forked processes, this one among them.

    The forks inherit the items; the results must pickle. With ``processes``, that many each take
    the next item when free (put the longest first); by default, each item has a process.

    Raises:
        Exception: The first error of an item, as it was raised; no process takes a new item then.
    """
    workers = min(len(items) if processes is None else processes, len(items))
    if workers <= 1:
        return [function(item) for item in items]
    taken = multiprocessing.get_context("fork").Value("i", 0)  # shared by the forks

    def share(worker: int) -> dict[int, R]:
        if processes is None:
            return {worker: function(items[worker])}
        done: dict[int, R] = {}
        while True:
            with taken.get_lock():
                k = taken.value
                taken.value = k + 1
            if k >= len(items):
                return done
            try:
                done[k] = function(items[k])
            except BaseException:
                with taken.get_lock():  # the others take no new item: the call fails anyway
                    taken.value = len(items)
                raise

    children: list[Worker] = []
    try:
        children += [Worker(share, w) for w in range(1, workers)]
        results = share(0)
        for child in children:
            results |= child.result()
    finally:
        for child in children:
            child.stop()
    return [results[k] for k in range(len(items))]
