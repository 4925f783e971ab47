"""Wall times of the sweeps' batches and of the sweep and report commands.

Usage: ``python benchmarks/bench_batch.py [--threads N] [--repeat R] [--skip-commands]``

1. Each sweep of the default ``[sweep]`` alone, and the four together (what ``rrp-arm sweep``
   integrates, one batch), through ``run_batch`` on N processes: the best of R wall times.
2. ``rrp-arm sweep`` and ``rrp-arm report`` as a user runs them, each into a fresh temporary
   folder: the best of R wall times of the whole command.

It uses only what every release since the batch engine has (``run_batch``, ``sweep_parts``,
``prepare``), so the same file measures another checkout: run it with that checkout's Python.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from rrp_arm.study.batch import run_batch
from rrp_arm.study.config import RunConfig
from rrp_arm.study.scenarios import prepare
from rrp_arm.study.sweep import sweep_parts


def batches(threads: int, repeat: int) -> None:
    setup = prepare(RunConfig())
    names = ("start offset", "payload", "map", "adaptive gain")
    parts = dict(zip(names, sweep_parts(setup.config.sweep, setup.config.arm.M), strict=True))
    parts["all four (rrp-arm sweep)"] = [s for part in list(parts.values()) for s in part]
    print(f"sweep batches on {threads} processes, best of {repeat}")
    print(f"{'sweep':<26} {'sims':>5} {'payloads':>8} {'wall [s]':>9}")
    for name, specs in parts.items():
        wall = min(
            _timed(lambda s=specs: run_batch(setup, s, threads=threads)) for _ in range(repeat)
        )
        print(f"{name:<26} {len(specs):>5} {len({s.M for s in specs}):>8} {wall:>9.2f}")


def _timed(function) -> float:
    start = time.perf_counter()
    function()
    return time.perf_counter() - start


def command(*args: str) -> float:
    """Wall time of ``rrp-arm ARGS`` [s], its output in a fresh temporary folder."""
    with tempfile.TemporaryDirectory() as tmp:
        argv = [sys.executable, "-m", "rrp_arm", *args, "--out", str(Path(tmp) / "out")]
        start = time.perf_counter()
        # From the temporary folder: ``-m`` would import a checkout found in the current one
        # instead of the one this Python has installed.
        subprocess.run(argv, check=True, stdout=subprocess.DEVNULL, cwd=tmp)
        return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, default=len(os.sched_getaffinity(0)), metavar="N")
    parser.add_argument("--repeat", type=int, default=3, metavar="R", help="runs (default 3)")
    parser.add_argument("--skip-commands", action="store_true", help="the batches only")
    args = parser.parse_args()
    batches(args.threads, args.repeat)
    if args.skip_commands:
        return
    for name in ("sweep", "report"):
        wall = min(command(name) for _ in range(args.repeat))
        print(f"rrp-arm {name} (whole command, best of {args.repeat}): {wall:.1f} s")


if __name__ == "__main__":
    main()
