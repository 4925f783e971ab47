"""Sensitivity studies: the sweeps of ``[sweep]`` in one batch, and identification against noise."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from itertools import pairwise
from typing import Any, NamedTuple

import numpy as np

from rrp_arm.arm.dynamics import resolve_threads
from rrp_arm.arm.model import with_payload
from rrp_arm.motion.plan import plan_dynamics
from rrp_arm.sim.linearise import Linearisation, linearise
from rrp_arm.study.batch import BatchResult, Spec, run_batch
from rrp_arm.study.identify import Recording, identify_payload
from rrp_arm.study.scenarios import Setup
from rrp_arm.study.schema import SweepConfig

Progress = Callable[[str, int, int], None]  # called as progress(label, done, total)
ERRORS = ("final_ee_error_ratio", "max_ee_error_ratio")  # every table's, after its axes


def grid(low: float, high: float, count: int) -> np.ndarray:
    """``count`` evenly spaced values from low to high, rounded to 12 decimals (clean CSVs)."""
    return np.round(np.linspace(low, high, count), 12)


@dataclass(frozen=True)
class SweepResults:
    """The sweeps and the linearisation; columns controller-major, then M, then δz.

    Attributes:
        linearisation: Φ(t) along the plan.
        length: Length of the tip's path [m] (‖B − A‖ for a line).
        gamma: The adaptive controller's γ sweep on the ``gamma_M`` payload, or None without it.
        gamma_default: ``[control] gamma`` [kg²/J], which the other sweeps ran with.
    """

    config: SweepConfig
    dz: BatchResult
    M: BatchResult
    map: BatchResult
    linearisation: Linearisation
    length: float
    threads: int
    gamma: BatchResult | None = None
    gamma_default: float = float("nan")

    def gamma_table(self) -> np.ndarray:
        """γ [kg²/J], final and max error ratio, final M̂ [kg] and its relative error, per γ."""
        if self.gamma is None:
            return np.empty((0, 5))
        g, M = self.gamma, self.config.gamma_M
        M_hat = g.final_estimates["M_hat"]
        relative = np.abs(M_hat - M) / M if M > 0 else np.abs(M_hat)
        return np.column_stack(
            [[s.gamma for s in g.specs], g.final_error, g.max_error, M_hat, relative]
        )

    def gamma_margin(self) -> dict[str, Any]:
        """The γ range whose final error ratio is ≤ 1e-5 and M̂(T) within 1 %, the γ past it."""
        error, estimate = 1e-5, 0.01
        table = self.gamma_table()
        good = [*((table[:, 1] <= error) & (table[:, 4] <= estimate)), False]
        gammas = [*(float(g) for g in table[:, 0]), None]
        first = good.index(True) if True in good else len(table)
        end = good.index(False, first)  # the first failing γ after those meeting the targets
        return {
            "targets": {"final_ee_error_ratio": error, "M_hat_relative_error": estimate},
            "meets_targets_from": gammas[first],
            "meets_targets_up_to": gammas[end - 1] if end > first else None,
            "fails_again_at": gammas[end] if end > first else None,
        }

    @property
    def map_dz(self) -> np.ndarray:
        """The map's start offsets [m]."""
        return grid(self.config.dz_min, self.config.dz_max, self.config.map_dz_count)

    @property
    def map_M(self) -> np.ndarray:
        """The map's payloads [kg]."""
        return grid(self.config.M_min, self.config.M_max, self.config.map_M_count)

    def to_document(self) -> dict[str, Any]:
        """``sweep/summary.json``: the grids, worst cases per controller, the linearisation."""
        lin = self.linearisation
        worst = {
            c: {
                f"worst_final_ee_error_ratio_{key}": float(
                    sweep.final_error[sweep.columns(c)].max()
                )
                for key, sweep in (("dz", self.dz), ("M", self.M))
            }
            for c in self.config.controllers
        }
        return {
            "grids": self.config.model_dump(),
            "simulations": {
                "dz": len(self.dz.specs),
                "M": len(self.M.specs),
                "map": len(self.map.specs),
                "gamma": 0 if self.gamma is None else len(self.gamma.specs),
            },
            "wall_s": self.dz.wall_s,  # one batch for the three sweeps
            "threads": self.threads,
            "controllers": worst,
            **(
                {}
                if self.gamma is None
                else {"gamma": {"default": self.gamma_default, **self.gamma_margin()}}
            ),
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

    def tables(self) -> dict[str, tuple[tuple[str, ...], np.ndarray]]:
        """The sweeps as tables by file name: (columns, rows)."""
        tables: dict[str, tuple[tuple[str, ...], np.ndarray]] = {}
        for controller in self.config.controllers:
            for key, result in (("dz", self.dz), ("M", self.M)):
                columns: tuple[str, ...] = (key, *ERRORS, "limit_violation_time")
                tables[f"{key}_{controller}.csv"] = (columns, _rows(result, controller, key))
        for controller in self.config.map_controllers:
            rows = _rows(self.map, controller, "dz", "M")[:, :-1]  # no limit violation time
            tables[f"map_{controller}.csv"] = (("dz", "M", *ERRORS), rows)
        if self.gamma is not None:
            columns = ("gamma", *ERRORS, "M_hat_final", "M_hat_relative_error")
            tables["gamma_adaptive.csv"] = (columns, self.gamma_table())
        if "open-loop" in self.config.controllers:
            columns = ("dz", "predicted_final_ee_error_ratio", "final_ee_error_ratio")
            tables["linearisation.csv"] = (columns, self.linear_comparison())
        return tables

    def linear_comparison(self) -> np.ndarray:
        """Open loop: (δz, predicted final error ratio, simulated final error ratio) per δz."""
        table = _rows(self.dz, "open-loop", "dz")
        predicted = [
            self.linearisation.predicted_error_ratio(dz, self.length)[-1] for dz in table[:, 0]
        ]
        return np.column_stack([table[:, 0], predicted, table[:, 1]])

    def open_loop_histories(self, dz_values: tuple[float, ...]) -> dict[float, tuple]:
        """Simulated and predicted e(t) of the open loop at the swept δz nearest each value."""
        cols = self.dz.columns("open-loop")
        swept = np.array([self.dz.specs[i].dz for i in cols])
        out = {}
        for dz in dz_values:
            k = cols[int(np.argmin(np.abs(swept - dz)))]
            actual = self.dz.specs[k].dz
            out[actual] = (
                self.dz.ee_error_ratio[:, k],
                self.linearisation.predicted_error_ratio(actual, self.length),
            )
        return out


def _rows(result: BatchResult, controller: str, *keys: str) -> np.ndarray:
    """A controller's rows: the specs' ``keys``, final and max error ratio, violation time."""
    cols = result.columns(controller)
    values = [[getattr(result.specs[i], key) for i in cols] for key in keys]
    errors = (result.final_error[cols], result.max_error[cols], result.limit_violation_time[cols])
    return np.column_stack([*values, *errors])


def sweep_parts(c: SweepConfig, M0: float) -> tuple[list[Spec], ...]:
    """The simulations of each sweep: δz (on payload ``M0`` [kg]), M, map, γ (or none)."""
    dz_values, M_values = grid(c.dz_min, c.dz_max, c.dz_count), grid(c.M_min, c.M_max, c.M_count)
    map_dz, map_M = grid(c.dz_min, c.dz_max, c.map_dz_count), grid(c.M_min, c.M_max, c.map_M_count)
    gammas = np.geomspace(c.gamma_min, c.gamma_max, c.gamma_count)  # 6 digits: clean CSVs
    return (
        [Spec(k, float(v), M0) for k in c.controllers for v in dz_values],
        [Spec(k, 0.0, float(v)) for k in c.controllers for v in M_values],
        [Spec(k, float(d), float(m)) for k in c.map_controllers for m in map_M for d in map_dz],
        [Spec("adaptive", 0.0, c.gamma_M, float(f"{g:.6g}")) for g in gammas]
        if "adaptive" in c.controllers
        else [],
    )


def run_sweeps(
    setup: Setup, progress: Progress | None = None, threads: int | None = None
) -> SweepResults:
    """The sweeps of ``[sweep]`` as one batch on ``threads`` (None, 0: its own), and Φ(t)."""
    c = setup.config.sweep
    threads = resolve_threads(threads, c.threads)
    parts = sweep_parts(c, setup.config.arm.M)
    report = None if progress is None else (lambda k, n: progress("sweeps", k, n))
    batch = run_batch(setup, [s for part in parts for s in part], threads=threads, progress=report)
    ends = np.cumsum([0, *(len(part) for part in parts)])
    dz, M, plane, gamma = (batch.take(int(a), int(b)) for a, b in pairwise(ends))
    lin = linearise(setup.arm, setup.plan, setup.samples)
    gamma_sweep = gamma if parts[3] else None  # none without the adaptive controller
    return SweepResults(
        c, dz, M, plane, lin, setup.plan.length, threads, gamma_sweep, setup.config.control.gamma
    )


NOISE_COLUMNS = (
    "sigma_q",
    "sigma_tau",
    "mean_relative_error",
    "max_relative_error",
    "mean_relative_stderr",
    "coverage_2sigma",
)
"""The columns of :attr:`NoiseStudy.rows` (and of ``identify/noise.csv``)."""
M_IDENTIFIED = 0.6  # the payload the study's efforts carry [kg]: the heavy payload


class NoiseStudy(NamedTuple):
    """The payload estimate's accuracy at each noise level.

    Attributes:
        M: The payload that produced the efforts [kg].
        rows: One row per level, :data:`NOISE_COLUMNS` (σ_q [rad, m], σ_τ [N·m, N]), read-only.
    """

    M: float
    trials: int
    rows: np.ndarray

    def to_document(self) -> dict[str, Any]:
        """Plain data: ``M``, ``trials``, and ``levels``, one record per row keyed by column."""
        levels = [dict(zip(NOISE_COLUMNS, map(float, row), strict=True)) for row in self.rows]
        return {"M": self.M, "trials": self.trials, "levels": levels}


def noise_study(
    setup: Setup, sigmas: tuple[float, ...] = (1e-7, 1e-6, 1e-5, 1e-4), trials: int = 10
) -> NoiseStudy:
    """Identify the payload the plan's efforts carry under ``trials`` seeded noises per level.

    A level σ [rad, m] adds Gaussian noise of σ on q and 1000 σ on τ; ``[identify]`` applies.
    """
    M, s = M_IDENTIFIED, setup.samples
    tau = plan_dynamics(with_payload(setup.arm, M), s).tau
    rows = []
    for level, sigma in enumerate(sigmas):
        errors, stderrs, covered = [], [], 0
        for trial in range(trials):
            rng = np.random.default_rng([level, trial])
            q = s.q + rng.normal(0.0, sigma, s.q.shape)
            noisy_tau = tau + rng.normal(0.0, 1e3 * sigma, tau.shape)
            M_hat, stderr = identify_payload(
                setup.arm, Recording(s.t, q, noisy_tau), setup.config.identify
            )
            errors.append(abs(M_hat - M) / M)
            stderrs.append(stderr / M)
            covered += abs(M_hat - M) <= 2.0 * stderr
        # Rounded for the table only (0.0001, not 9.999999999999999e-05).
        sigma_tau = float(f"{1e3 * sigma:.12g}")
        rows.append(
            [sigma, sigma_tau, np.mean(errors), np.max(errors), np.mean(stderrs), covered / trials]
        )
    table = np.array(rows)
    table.setflags(write=False)
    return NoiseStudy(M, trials, table)
