"""The path parameter s(τ) of normalised time τ = t / T, quintic or cubic, and its rates.

The quintic ``10τ³ − 15τ⁴ + 6τ⁵`` rests in velocity and acceleration at both ends, the cubic
``3τ² − 2τ³`` in velocity only.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from rrp_arm.exceptions import UnknownNameError

PROFILES: tuple[str, ...] = ("quintic", "cubic")


def time_scaling(profile: str, tau: npt.ArrayLike) -> tuple[Any, Any, Any]:
    """Path parameter and its derivatives with respect to normalised time, elementwise.

    Args:
        profile: ``"quintic"`` or ``"cubic"``.
        tau: Normalised times t/T, a number (floats out) or an array. The polynomial on [0, 1],
            ends included (the cubic's one-sided acceleration); held still outside; NaN stays.

    Returns:
        (s, ds/dτ, d²s/dτ²), each of the shape of ``tau``.

    Raises:
        UnknownNameError: The profile is not one of :data:`PROFILES`.
    """
    if profile not in PROFILES:
        raise UnknownNameError("profile", profile, PROFILES)
    if np.ndim(tau) == 0:  # plain floats: the continuous integrators ask one time at a time
        x = float(tau)  # type: ignore[arg-type]
        s, ds, dds = _polynomial(profile, min(max(x, 0.0), 1.0))
        return (s, 0.0, 0.0) if x < 0.0 or x > 1.0 else (s, ds, dds)
    tau = np.asarray(tau, dtype=float)
    held = (tau < 0.0) | (tau > 1.0)
    # s(0) = 0 and s(1) = 1 exactly, so clipping holds s still outside; its rates are zero there.
    s, ds, dds = _polynomial(profile, np.clip(tau, 0.0, 1.0))
    return s, np.where(held, 0.0, ds), np.where(held, 0.0, dds)


def _polynomial(profile: str, x: Any) -> tuple[Any, Any, Any]:
    # Arithmetic only: the same operations on a float and on each element of an array.
    if profile == "quintic":
        return (
            x**3 * (10.0 - 15.0 * x + 6.0 * x**2),
            30.0 * x**2 * (1.0 - x) ** 2,
            60.0 * x * (1.0 - x) * (1.0 - 2.0 * x),
        )
    return x**2 * (3.0 - 2.0 * x), 6.0 * x * (1.0 - x), 6.0 - 12.0 * x
