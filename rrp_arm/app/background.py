"""Run the sweeps in a forked child process while the caller writes the rest of a report."""

from __future__ import annotations

import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor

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
    does not survive a fork once its threads exist).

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
        self._pool = ProcessPoolExecutor(max_workers=1, mp_context=context)
        self._future = self._pool.submit(_sweeps_in_child, self.config, self.urdf)
        return self

    def result(self) -> SweepResults:
        """Wait for the sweeps.

        Raises:
            RRPArmError: The sweeps failed for a reason of the input (its message).
        """
        outcome = self._future.result()
        if isinstance(outcome, str):
            raise RRPArmError(outcome)
        return outcome

    def __exit__(self, *exc: object) -> None:
        """Stop the child (waiting for it, or cancelling it when the caller failed)."""
        self._pool.shutdown(wait=True, cancel_futures=exc[0] is not None)


def _sweeps_in_child(config: RunConfig, urdf: str | os.PathLike[str] | None) -> SweepResults | str:
    # Exceptions with their own constructors do not survive pickling; send the message.
    # One thread: the other core is the parent's, writing figures.
    try:
        return run_sweeps(prepare(config, urdf), terminal_progress(), threads=1)
    except RRPArmError as exc:
        return str(exc)
