"""The plan's time scalings: the path parameter s(τ) of normalised time τ = t / T, and its rates.

The quintic ``s(τ) = 10τ³ − 15τ⁴ + 6τ⁵`` starts and stops with zero velocity and acceleration;
the cubic ``s(τ) = 3τ² − 2τ³`` with zero velocity only. Outside [0, 1] the plan holds still. One
time at a time in plain floats (an integrator's hot path), or a whole array of times.
"""

from __future__ import annotations

from typing import TypeVar

import numpy as np

from rrp_arm.exceptions import UnknownNameError

PROFILES: tuple[str, ...] = ("quintic", "cubic")

X = TypeVar("X", float, np.ndarray)


def _polynomial(profile: str, tau: X) -> tuple[X, X, X]:
    # Arithmetic only: the same operations on a float and on each element of an array.
    if profile == "quintic":
        return (
            tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2),
            30.0 * tau**2 * (1.0 - tau) ** 2,
            60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau),
        )
    return tau**2 * (3.0 - 2.0 * tau), 6.0 * tau * (1.0 - tau), 6.0 - 12.0 * tau


def _check(profile: str) -> None:
    if profile not in PROFILES:
        raise UnknownNameError("profile", profile, PROFILES)


def time_scaling(profile: str, tau: float) -> tuple[float, float, float]:
    """Path parameter and its derivatives with respect to normalised time.

    Args:
        profile: ``"quintic"`` or ``"cubic"``.
        tau: Normalised time t/T. On [0, 1] (ends included, so that the cubic's acceleration at
            the ends is its one-sided value) the polynomial; outside, the plan holds still.

    Returns:
        (s, ds/dτ, d²s/dτ²).

    Raises:
        UnknownNameError: The profile is not one of :data:`PROFILES`.
    """
    _check(profile)
    if tau < 0.0:
        return 0.0, 0.0, 0.0
    if tau > 1.0:
        return 1.0, 0.0, 0.0
    return _polynomial(profile, tau)


def time_scalings(profile: str, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`time_scaling` at every element of ``tau``, each result of its shape.

    Raises:
        UnknownNameError: The profile is not one of :data:`PROFILES`.
    """
    _check(profile)
    held = (tau < 0.0) | (tau > 1.0)  # NaN is neither, and stays NaN, as in time_scaling
    # s(0) = 0 and s(1) = 1 exactly, so clipping holds s still outside; its rates are zero there.
    s, ds, dds = _polynomial(profile, np.clip(tau, 0.0, 1.0))
    return s, np.where(held, 0.0, ds), np.where(held, 0.0, dds)
