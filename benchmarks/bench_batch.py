"""The sweeps against Pinocchio's raw parallel ABA, and the sweep and report commands' wall times.

Usage: ``python benchmarks/bench_batch.py [--threads N] [--skip-commands]``

1. For each sweep of the default ``[sweep]`` alone, and for the four together (what
   ``rrp-arm sweep`` integrates, one batch), the integration's cost per state evaluation (wall
   time over 4 RK4 stages × 2000 steps × columns) against the floor: one bare
   ``abaInParallel`` call on the nominal arm, N threads, over a batch of the same size (no
   controller, no integrator, one payload), best of 3. Their ratio is the overhead of
   everything else: controllers, RK4, payloads, processes.
   Then where the slowest process's share of each goes (each share run alone, here, on one
   thread, as a forked process runs it): its wall time split into the time inside
   Pinocchio's ABA (the simulated arms), inside the controllers' own Pinocchio calls (RNEA:
   gravity, computed torque, the adaptive law, the feed-forward), and the rest (numpy and
   Python: RK4, the controllers' arithmetic, the checks, the tip error), per RK4 step.
2. ``rrp-arm sweep`` and ``rrp-arm report`` as a user runs them (wall time of the command),
   ``report`` with the time of each stage; then ``rrp-arm sweep`` again beside two CPU-bound
   processes, against its quiet time.
"""

from __future__ import annotations

import argparse
import multiprocessing
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

from rrp_arm.arm.parallel import machine_threads
from rrp_arm.io.sweep_plots import sweep_figure_jobs
from rrp_arm.io.writers import run_jobs, study_jobs, write_noise_study
from rrp_arm.study.batch import Spec, process_shares, run_batch
from rrp_arm.study.config import RunConfig
from rrp_arm.study.identify_noise import noise_study
from rrp_arm.study.run import resolve_controllers, run_study
from rrp_arm.study.scenarios import prepare
from rrp_arm.study.sweep import run_sweeps, sweep_parts
from rrp_arm.verify.checker import run_check


def raw_aba_per_state(model: pin.Model, n: int, threads: int, evaluations: int) -> float:
    """Seconds per state of abaInParallel on n random states, as many calls as evaluations."""
    rng = np.random.default_rng(0)
    pool = pin.ModelPool(model, threads)
    q, v, tau = (rng.uniform(-1.0, 1.0, (3, n)) for _ in range(3))
    a = np.empty((3, n), order="F")
    calls = max(evaluations // 20, 20)  # a twentieth of the sweep's calls: the same per state
    best = np.inf
    for _ in range(3):
        start = time.perf_counter()
        for _ in range(calls):
            pin.abaInParallel(threads, pool, q, v, tau, a)
        best = min(best, (time.perf_counter() - start) / calls)
    return best / n


def sweep_specs(config: RunConfig) -> dict[str, list[Spec]]:
    """The default sweeps' simulations, each alone and all together (what run_sweeps runs)."""
    names = ("start offset", "payload", "map", "adaptive gain")
    parts = dict(zip(names, sweep_parts(config.sweep, config.arm.M), strict=True))
    parts["all four (rrp-arm sweep)"] = [s for part in list(parts.values()) for s in part]
    return parts


def ratios(threads: int) -> None:
    setup = prepare(RunConfig())
    print(f"sweep integration against raw abaInParallel, {threads} threads/processes")
    print(f"{'sweep':<26} {'sims':>5} {'payloads':>8} {'wall [s]':>9} {'per eval [us]':>14} "
          f"{'raw ABA [us]':>13} {'ratio':>6}")  # fmt: skip
    for name, specs in sweep_specs(setup.config).items():
        result = run_batch(setup, specs, threads=threads)
        n = len(specs)
        per_eval = result.wall_s / (result.evaluations * n)
        raw = raw_aba_per_state(setup.arm.model, n, threads, result.evaluations)
        payloads = len({s.M for s in specs})
        print(f"{name:<26} {n:>5} {payloads:>8} {result.wall_s:>9.2f} {per_eval * 1e6:>14.3f} "
              f"{raw * 1e6:>13.3f} {per_eval / raw:>6.2f}")  # fmt: skip


class _Timed:
    """A Pinocchio function that adds the time spent in it to a shared tally."""

    def __init__(self, function, tally: dict[str, float], key: str) -> None:
        self.function, self.tally, self.key = function, tally, key

    def __call__(self, *args, **kwargs):
        start = time.perf_counter()
        try:
            return self.function(*args, **kwargs)
        finally:
            self.tally[self.key] += time.perf_counter() - start


def _share_times(setup, specs: list[Spec]) -> tuple[int, float, float, float, int]:
    """Columns, wall time, time in ABA and in RNEA [s], and steps of a share run here."""
    names = {"abaInParallel": "aba", "aba": "aba", "rneaInParallel": "rnea", "rnea": "rnea"}
    tally = dict.fromkeys(("aba", "rnea"), 0.0)
    originals = {f: getattr(pin, f) for f in names}
    for f, key in names.items():
        setattr(pin, f, _Timed(originals[f], tally, key))
    try:
        result = run_batch(setup, specs, threads=1)
    finally:
        for f, function in originals.items():
            setattr(pin, f, function)
    return len(specs), result.wall_s, tally["aba"], tally["rnea"], result.evaluations // 4


def where_time_goes(threads: int) -> None:
    """Each sweep's slowest process share, run alone in this process, split by where it runs."""
    setup = prepare(RunConfig())
    print(f"the slowest process's share ({threads} processes): where its wall time goes [s]")
    print(f"{'sweep':<26} {'columns':>7} {'wall':>6} {'ABA':>6} {'ctrl RNEA':>9} "
          f"{'numpy+Py':>9} {'numpy+Py per step [us]':>23}")  # fmt: skip
    for name, specs in sweep_specs(setup.config).items():
        shares = [_share_times(setup, [specs[i] for i in cols])
                  for cols in process_shares(specs, threads)]  # fmt: skip
        n, wall, aba, rnea, steps = max(shares, key=lambda share: share[1])
        rest = wall - aba - rnea
        print(f"{name:<26} {n:>7} {wall:>6.2f} {aba:>6.2f} {rnea:>9.2f} {rest:>9.2f} "
              f"{rest / steps * 1e6:>23.0f}")  # fmt: skip


def command(*args: str) -> float:
    """Wall time of ``rrp-arm ARGS`` [s], output into a fresh temporary folder."""
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        subprocess.run(
            [sys.executable, "-m", "rrp_arm", *args, "--out", str(Path(tmp) / "out")],
            check=True, stdout=subprocess.DEVNULL,
        )  # fmt: skip
        return time.perf_counter() - start


def report_stages(threads: int) -> None:
    """The report's stages one after the other (the command overlaps the sweeps with them)."""
    config = RunConfig()
    stages = {}
    start = time.perf_counter()
    run_check(params=config.arm)
    stages["checker"] = time.perf_counter() - start
    start = time.perf_counter()
    results = run_study(config, None, resolve_controllers("all"))
    stages["scenarios × controllers (12 simulations)"] = time.perf_counter() - start
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        run_jobs(study_jobs(results, Path(tmp) / "study"), threads)
        stages[f"their tables, figures, animations ({threads} processes)"] = (
            time.perf_counter() - start
        )
        start = time.perf_counter()
        write_noise_study(noise_study(results.setup), Path(tmp) / "identify")
        stages["identification against noise (1 process)"] = time.perf_counter() - start
        start = time.perf_counter()
        sweeps = run_sweeps(prepare(config), threads=threads)
        stages[f"sweeps ({threads} processes)"] = time.perf_counter() - start
        start = time.perf_counter()
        run_jobs(sweep_figure_jobs(sweeps, Path(tmp) / "sweep"), threads)
        stages[f"sweep figures ({threads} processes)"] = time.perf_counter() - start
    for name, seconds in stages.items():
        print(f"  {name:<52} {seconds:>6.2f} s")
    print(f"  {'sum (the command overlaps the sweeps with the rest)':<52} "
          f"{sum(stages.values()):>6.2f} s")  # fmt: skip


def _busy() -> None:
    while True:
        pass


def beside_busy_processes(quiet: float) -> None:
    context = multiprocessing.get_context("spawn")
    hogs = [context.Process(target=_busy, daemon=True) for _ in range(2)]
    for hog in hogs:
        hog.start()
    try:
        busy = command("sweep")
    finally:
        for hog in hogs:
            hog.kill()
            hog.join()
    print(f"rrp-arm sweep beside two CPU-bound processes: {busy:.1f} s, {busy / quiet:.2f}x quiet")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--threads", type=int, default=machine_threads(), metavar="N",
        help="threads/processes (default: the cores this process may run on)",
    )  # fmt: skip
    parser.add_argument(
        "--skip-commands", action="store_true",
        help="only the ratios and where the time goes, not the commands",
    )  # fmt: skip
    args = parser.parse_args()

    ratios(args.threads)
    where_time_goes(args.threads)
    if args.skip_commands:
        return
    quiet = command("sweep")
    print(f"rrp-arm sweep (whole command, {args.threads} processes): {quiet:.1f} s")
    print(f"rrp-arm report (whole command): {command('report'):.1f} s; its stages:")
    report_stages(args.threads)
    beside_busy_processes(quiet)


if __name__ == "__main__":
    main()
