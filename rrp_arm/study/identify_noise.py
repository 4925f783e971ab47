"""How identification degrades with noise: seeded trials on the planned motion, a known payload."""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from rrp_arm.arm.model import with_payload
from rrp_arm.motion.feedforward import plan_dynamics
from rrp_arm.study.identify import Recording, identify_payload
from rrp_arm.study.scenarios import Setup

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
