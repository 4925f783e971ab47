"""Sensitivity sweeps: how the start offset and the payload spoil tracking, per controller.

- start offset δz ∈ [−2, 2] cm (41 values), payload 0.5 kg, every controller;
- payload M ∈ [0.3, 0.8] kg (51 values), start on the plan, every controller;
- a 21 × 21 map over (δz, M) for the open loop and computed torque;
- the open loop's linearisation along the plan, against the δz sweep.

Each sweep is one batch of :class:`rrp_arm.batch.BatchSimulator`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from rrp_arm.batch import DEFAULT_THREADS, BatchResult, BatchSimulator, Spec
from rrp_arm.config import CONTROLLER_NAMES
from rrp_arm.linearise import Linearisation, linearise
from rrp_arm.scenarios import Setup

DZ_VALUES = np.round(np.linspace(-0.02, 0.02, 41), 12)  # [m]
M_VALUES = np.round(np.linspace(0.3, 0.8, 51), 12)  # [kg]
MAP_DZ = np.round(np.linspace(-0.02, 0.02, 21), 12)  # [m]
MAP_M = np.round(np.linspace(0.3, 0.8, 21), 12)  # [kg]
MAP_CONTROLLERS: tuple[str, ...] = ("open-loop", "computed-torque")

Progress = Callable[[str, int, int], None]
"""Called as ``progress(label, done, total)`` while a sweep runs."""


@dataclass(frozen=True)
class SweepResults:
    """The three sweeps and the linearisation.

    Attributes:
        dz: The start-offset sweep (columns: controller-major, then δz).
        M: The payload sweep (columns: controller-major, then M).
        map: The (δz, M) map (columns: controller-major, then M-major, then δz).
        linearisation: Φ(t) along the plan.
        length: Path length ‖B − A‖ [m].
    """

    dz: BatchResult
    M: BatchResult
    map: BatchResult
    linearisation: Linearisation
    length: float

    def summary(self) -> dict:
        """``sweep/summary.json``: sizes, wall times, and the linearised growth."""
        lin = self.linearisation
        return {
            "simulations": {
                "dz": len(self.dz.specs),
                "M": len(self.M.specs),
                "map": len(self.map.specs),
            },
            "wall_s": {"dz": self.dz.wall_s, "M": self.M.wall_s, "map": self.map.wall_s},
            "linearisation": {
                "sigma_max_position_block": lin.sigma_max,
                "direction_q": [float(v) for v in lin.direction],
                "sigma_max_tip": lin.sigma_max_task,
                "direction_tip": [float(v) for v in lin.direction_task],
                "predicted_final_error_ratio_per_cm": float(
                    lin.predicted_error_ratio(0.01, self.length)[-1]
                ),
                "phi_growth_last_second": lin.growth(1.0),
            },
        }


def run_sweeps(
    setup: Setup, progress: Progress | None = None, num_threads: int = DEFAULT_THREADS
) -> SweepResults:
    """Run the three sweeps as three batches, and linearise the open loop.

    Args:
        setup: The plan and the nominal arm (the configuration's ``[control]`` gains apply).
        progress: Progress callback.
        num_threads: Threads of Pinocchio's parallel algorithms.

    Returns:
        The results.
    """
    sim = BatchSimulator(setup, num_threads=num_threads)
    M0 = setup.config.arm.M

    def batch(label: str, specs: list[Spec]) -> BatchResult:
        report = None if progress is None else (lambda k, n: progress(label, k, n))
        return sim.run(specs, progress=report)

    dz = batch("start offset", [Spec(c, float(v), M0) for c in CONTROLLER_NAMES for v in DZ_VALUES])
    M = batch("payload", [Spec(c, 0.0, float(v)) for c in CONTROLLER_NAMES for v in M_VALUES])
    grid = batch(
        "map",
        [Spec(c, float(d), float(m)) for c in MAP_CONTROLLERS for m in MAP_M for d in MAP_DZ],
    )
    return SweepResults(dz, M, grid, linearise(setup), setup.plan.length)


def _rows(result: BatchResult, key: str) -> np.ndarray:
    values = np.array([getattr(s, key) for s in result.specs])
    return np.column_stack(
        [values, result.final_error, result.max_error, result.limit_violation_time]
    )


def _table(result: BatchResult, key: str, controller: str) -> np.ndarray:
    cols = [i for i, s in enumerate(result.specs) if s.controller == controller]
    return _rows(result, key)[cols]


def sweep_tables(results: SweepResults) -> dict[str, tuple[tuple[str, ...], np.ndarray]]:
    """The sweeps as tables, by file name: (columns, rows).

    ``dz_<controller>.csv`` and ``M_<controller>.csv``: the swept value, the final and max error
    ratio, and the first time out of the joint limits (NaN if never); ``map_<controller>.csv``:
    δz, M, final and max error ratio; ``linearisation.csv``: δz, the linear prediction of the
    open loop's final error ratio and the simulated one.
    """
    tables = {}
    header = ("final_ee_error_ratio", "max_ee_error_ratio", "limit_violation_time")
    for controller in CONTROLLER_NAMES:
        for key, result in (("dz", results.dz), ("M", results.M)):
            tables[f"{key}_{controller}.csv"] = ((key, *header), _table(result, key, controller))
    for controller in MAP_CONTROLLERS:
        cols = [i for i, s in enumerate(results.map.specs) if s.controller == controller]
        specs = [results.map.specs[i] for i in cols]
        rows = np.column_stack(
            [
                [s.dz for s in specs],
                [s.M for s in specs],
                results.map.final_error[cols],
                results.map.max_error[cols],
            ]
        )
        tables[f"map_{controller}.csv"] = (
            ("dz", "M", "final_ee_error_ratio", "max_ee_error_ratio"),
            rows,
        )
    tables["linearisation.csv"] = (
        ("dz", "predicted_final_ee_error_ratio", "final_ee_error_ratio"),
        linear_comparison(results),
    )
    return tables


def linear_comparison(results: SweepResults) -> np.ndarray:
    """Open loop: (δz, predicted final error ratio, simulated final error ratio) per δz."""
    table = _table(results.dz, "dz", "open-loop")
    predicted = np.array(
        [results.linearisation.predicted_error_ratio(dz, results.length)[-1] for dz in table[:, 0]]
    )
    return np.column_stack([table[:, 0], predicted, table[:, 1]])


def open_loop_histories(results: SweepResults, dz_values: tuple[float, ...]) -> dict:
    """Simulated and predicted e(t) of the open loop for some start offsets (for the figure)."""
    out = {}
    for dz in dz_values:
        k = next(
            i
            for i, s in enumerate(results.dz.specs)
            if s.controller == "open-loop" and abs(s.dz - dz) < 1e-12
        )
        out[dz] = (
            results.dz.ee_error_ratio[:, k],
            results.linearisation.predicted_error_ratio(dz, results.length),
        )
    return out
