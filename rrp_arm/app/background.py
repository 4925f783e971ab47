"""Run the sweeps in a forked child process while the caller writes the rest of a report."""

from __future__ import annotations

import multiprocessing
import os
import traceback
from multiprocessing.connection import Connection
from typing import Any

from rrp_arm.app.lifecycle import die_with_parent
from rrp_arm.app.progress import terminal_progress
from rrp_arm.exceptions import RRPArmError
from rrp_arm.study.config import RunConfig
from rrp_arm.study.scenarios import prepare
from rrp_arm.study.sweep import SweepResults, run_sweeps


class SweepsInBackground:
    """The sweeps in a forked child, overlapping the scenarios' figures on the other core.

    The sweeps spend their time in Pinocchio's parallel ABA, the scenarios' figures in Python:
    on two cores the two overlap and ``make report`` takes the longer of them, not the sum. The
    child is forked on entry, before this process has started any OpenMP thread (GNU OpenMP
    does not survive a fork once its threads exist). It dies with its parent, even on SIGKILL,
    and is killed when the ``with`` block is left early (an error, a signal).

    Args:
        config: The configuration.
        urdf: A URDF to use instead of rendering ``config.arm``.
    """

    def __init__(self, config: RunConfig, urdf: str | os.PathLike[str] | None = None) -> None:
        self.config = config
        self.urdf = urdf

    def __enter__(self) -> SweepsInBackground:
        """Fork the child and start the sweeps."""
        context = multiprocessing.get_context("fork")
        self._receive, send = context.Pipe(duplex=False)
        self._child = context.Process(
            target=_sweeps_in_child, args=(send, os.getpid(), self.config, self.urdf), daemon=True
        )
        self._child.start()
        send.close()
        return self

    def result(self) -> SweepResults:
        """Wait for the sweeps.

        Raises:
            RRPArmError: The sweeps failed for a reason of the input (its message).
            RuntimeError: The child died or failed otherwise (an internal error).
        """
        try:
            kind, payload = self._receive.recv()
        except EOFError:
            raise RRPArmError(
                f"the sweep process died (exit code {self._child.exitcode})"
            ) from None
        if kind == "error":
            raise RRPArmError(payload)
        if kind == "crash":
            raise RuntimeError(payload)
        return payload

    def __exit__(self, *exc: object) -> None:
        """Kill the child if it is still running, and reap it."""
        if self._child.is_alive():
            self._child.kill()
        self._child.join()
        self._receive.close()


def _sweeps_in_child(
    send: Connection, parent: int, config: RunConfig, urdf: str | os.PathLike[str] | None
) -> None:
    die_with_parent(parent)
    # Exceptions with their own constructors do not survive pickling; send the message.
    # One thread: the other core is the parent's, writing figures.
    outcome: tuple[str, Any]
    try:
        outcome = ("ok", run_sweeps(prepare(config, urdf), terminal_progress(), threads=1))
    except RRPArmError as exc:
        outcome = ("error", str(exc))
    except Exception:  # an internal error: the parent reports it (exit code 3)
        outcome = ("crash", traceback.format_exc(limit=-3).strip().splitlines()[-1])
    send.send(outcome)
    send.close()
