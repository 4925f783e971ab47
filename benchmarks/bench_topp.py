"""What TOPP-RA's discretisation costs: T, wall time and the limits between its stages.

Usage: ``python benchmarks/bench_topp.py``

For the default line (``[plan] profile = "time-optimal"``, margin 0.9) at several numbers of
stages: TOPP-RA's own T (before the plan is put on the 1 ms grid), the best of 5 wall times of
the parameterisation, and the worst ratio of a velocity or effort to its margined limit at the
samples of the 1 ms grid between the stages (above 1: the plan is stretched until it is not).
"""

from __future__ import annotations

import time

import numpy as np

from rrp_arm.arm.model import load_arm
from rrp_arm.motion import timing
from rrp_arm.study.config import RunConfig
from rrp_arm.study.planning import plan_paths


def main() -> None:
    config = RunConfig(plan={"profile": "time-optimal"})
    arm = load_arm(None, params=config.arm)
    (path,), _ = plan_paths(config)
    limits = timing.Limits.of(arm, config.plan.margin)
    print(f"{'stages':>6} {'T [s]':>10} {'wall [s]':>9} {'worst ratio on 1 ms':>20}")
    for stages in (100, 250, 500, 1000, 2000):
        grid = np.linspace(0.0, 1.0, stages + 1)
        walls = []
        for _ in range(5):
            start = time.perf_counter()
            solver = timing._toppra(path, arm, limits, grid)
            solver.compute_parameterization(0.0, 0.0)
            walls.append(time.perf_counter() - start)
        sd = np.maximum(np.asarray(solver.problem_data.sd_vec, dtype=float), 0.0)
        t = np.concatenate([[0.0], np.cumsum(2.0 * np.diff(grid) / (sd[:-1] + sd[1:]))])
        raw = timing.Tabulated(t, grid, sd)
        steps = round(raw.T / 1e-3)  # nearest whole ms: the ratio shows the stages' own error
        worst = timing.ratios_along(path, raw.stretched(steps * 1e-3), arm, limits, 1e-3).max()
        print(f"{stages:>6} {raw.T:>10.6f} {min(walls):>9.3f} {worst:>20.6f}")


if __name__ == "__main__":
    main()
