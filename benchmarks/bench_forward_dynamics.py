"""Time the nominal forward simulation both ways: exact feed-forward vs the report's method.

Usage: ``python benchmarks/bench_forward_dynamics.py [--repeat N]``

Exact: τ(t) from the plan at every solver time, DOP853, rtol 1e-10, atol 1e-12. Report: τ
sampled every 1 ms and linearly interpolated, RK45, rtol 1e-8, max step 1e-4 s. Each is run N
times and the fastest wall time is kept (the least disturbed by the rest of the machine).
"""

from __future__ import annotations

import argparse

from rrp_arm.study.config import RunConfig
from rrp_arm.study.scenarios import prepare, run_scenario


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5, help="runs per method (default 5)")
    args = parser.parse_args()

    rows = {}
    for interp in ("exact", "linear"):
        setup = prepare(RunConfig().with_changes(solver={"torque_interp": interp}))
        runs = [run_scenario(setup, "nominal") for _ in range(args.repeat)]
        best = min(runs, key=lambda r: r.simulation.wall_s)
        rows[interp] = best
    print(f"{'method':<8} {'wall [s]':>10} {'evaluations':>12} {'max error ratio':>16}")
    for interp, r in rows.items():
        print(
            f"{interp:<8} {r.simulation.wall_s:>10.4f} {r.simulation.nfev:>12d} "
            f"{r.ee_error_ratio.max():>16.3e}"
        )
    speedup = rows["linear"].simulation.wall_s / rows["exact"].simulation.wall_s
    print(f"speed-up of exact over the report's method: {speedup:.0f}x")


if __name__ == "__main__":
    main()
