"""Run the sweeps in a forked child process while the caller writes the rest of a report."""

from __future__ import annotations

import os

from rrp_arm._process import Child
from rrp_arm.app.progress import terminal_progress
from rrp_arm.study.config import RunConfig
from rrp_arm.study.scenarios import prepare
from rrp_arm.study.sweep import SweepResults, run_sweeps


class SweepsInBackground:
    """The sweeps in a forked child, overlapping the scenarios and their figures.

    The child is forked on entry, before this process has started any OpenMP thread (GNU OpenMP
    does not survive a fork once its threads exist). It dies with its parent, even on SIGKILL,
    and is killed when the ``with`` block is left early (an error, a signal).

    Args:
        config: The configuration.
        urdf: A URDF to use instead of rendering ``config.arm``.
        threads: Processes of the sweeps (the child and its own workers).
    """

    def __init__(
        self, config: RunConfig, urdf: str | os.PathLike[str] | None = None, threads: int = 1
    ) -> None:
        self.config = config
        self.urdf = urdf
        self.threads = threads

    def __enter__(self) -> SweepsInBackground:
        """Fork the child and start the sweeps."""
        self._child = Child(_sweeps, (self.config, self.urdf, self.threads))
        return self

    def result(self) -> SweepResults:
        """Wait for the sweeps.

        Raises:
            RRPArmError: The sweeps failed for a reason of the input (its message), or the
                child died.
            RuntimeError: The child failed otherwise (an internal error).
        """
        return self._child.result()

    def __exit__(self, *exc: object) -> None:
        """Kill the child if it is still running, and reap it."""
        self._child.stop()


def _sweeps(job: tuple[RunConfig, str | os.PathLike[str] | None, int]) -> SweepResults:
    config, urdf, threads = job
    return run_sweeps(prepare(config, urdf), terminal_progress(), threads=threads)
