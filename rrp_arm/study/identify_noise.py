"""How identification degrades with noise: seeded trials on a known motion and payload."""

from __future__ import annotations

import numpy as np

from rrp_arm.arm.model import ArmModel
from rrp_arm.study.identify import Recording, identify_payload
from rrp_arm.study.schema import IdentifyConfig


def noise_study(
    arm: ArmModel,
    t: np.ndarray,
    q: np.ndarray,
    tau: np.ndarray,
    M: float,
    sigmas: tuple[float, ...] = (1e-7, 1e-6, 1e-5, 1e-4),
    trials: int = 10,
    config: IdentifyConfig | None = None,
) -> np.ndarray:
    """How the payload estimate degrades with noise, seeded: one row per noise level.

    Gaussian noise of σ [rad, m] on q and 1000 σ [N·m, N] on τ (σ = 1e-5: the issue's case).

    Args:
        arm: The arm (links known).
        t: Times [s], shape (N,).
        q: Noise-free positions, shape (N, 3).
        tau: Noise-free efforts carrying payload M, shape (N, 3).
        M: The payload that produced tau [kg].
        sigmas: Position noise levels.
        trials: Seeded trials per level.
        config: The differentiator (defaults if None).

    Returns:
        Rows (σ_q, σ_τ, mean |M̂ − M| / M, max |M̂ − M| / M, mean stderr / M, 2σ coverage).
    """
    config = config or IdentifyConfig()
    rows = []
    for level, sigma in enumerate(sigmas):
        errors, stderrs, covered = [], [], 0
        for trial in range(trials):
            rng = np.random.default_rng([level, trial])
            rec = Recording(t, q + rng.normal(0.0, sigma, q.shape),
                            tau + rng.normal(0.0, 1e3 * sigma, tau.shape))  # fmt: skip
            M_hat, stderr = identify_payload(arm, rec, config)
            errors.append(abs(M_hat - M) / M)
            stderrs.append(stderr / M)
            covered += abs(M_hat - M) <= 2.0 * stderr
        # Rounded for the table only (0.0001, not 9.999999999999999e-05).
        sigma_tau = float(f"{1e3 * sigma:.12g}")
        rows.append([sigma, sigma_tau, np.mean(errors), np.max(errors), np.mean(stderrs),
                     covered / trials])  # fmt: skip
    return np.array(rows)
