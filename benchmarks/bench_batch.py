"""The batched integrator against Pinocchio's raw parallel ABA, and the 21 × 21 open-loop map.

Usage: ``python benchmarks/bench_batch.py [--threads 2]``

For each batch size n (open loop, start offsets spread over ±2 cm, one payload) it prints the
integrator's wall time for the 2 s motion, its cost per state evaluation (wall time divided by
4 RK4 stages × 2000 steps × n), the cost per state of one bare ``abaInParallel`` call on a batch
of the same size, and their ratio. Then it times the 21 × 21 open-loop map over (δz, M), which
needs 21 payloads and so 21 ``abaInParallel`` calls per stage.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import pinocchio as pin

from rrp_arm.study.batch import Spec, run_batch
from rrp_arm.study.config import RunConfig
from rrp_arm.study.scenarios import prepare


def raw_aba_per_state(model: pin.Model, n: int, threads: int, repeat: int = 400) -> float:
    """Seconds per state of one abaInParallel call on n random states (best of 3 rounds)."""
    rng = np.random.default_rng(0)
    pool = pin.ModelPool(model, threads)
    q, v, tau = (rng.uniform(-1.0, 1.0, (3, n)) for _ in range(3))
    a = np.empty((3, n))
    best = np.inf
    for _ in range(3):
        start = time.perf_counter()
        for _ in range(repeat):
            pin.abaInParallel(threads, pool, q, v, tau, a)
        best = min(best, (time.perf_counter() - start) / repeat)
    return best / n


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, default=2)
    args = parser.parse_args()

    setup = prepare(RunConfig())
    print(f"{'n':>5} {'wall [s]':>9} {'per eval [us]':>14} {'raw ABA [us]':>13} {'ratio':>6}")
    for n in (10, 100, 441, 1000):
        specs = [Spec("open-loop", dz, 0.5) for dz in np.linspace(-0.02, 0.02, n)]
        result = run_batch(setup, specs, threads=args.threads)
        per_eval = result.wall_s / (result.evaluations * n)
        raw = raw_aba_per_state(setup.arm.model, n, args.threads)
        print(
            f"{n:>5} {result.wall_s:>9.3f} {per_eval * 1e6:>14.3f} {raw * 1e6:>13.3f} "
            f"{per_eval / raw:>6.2f}"
        )
    dz, M = np.meshgrid(np.linspace(-0.02, 0.02, 21), np.linspace(0.3, 0.8, 21))
    specs = [
        Spec("open-loop", float(a), float(b)) for a, b in zip(dz.ravel(), M.ravel(), strict=True)
    ]
    result = run_batch(setup, specs, threads=args.threads)
    print(f"21 x 21 open-loop map (441 simulations of 2 s, 21 payloads): {result.wall_s:.2f} s")


if __name__ == "__main__":
    main()
