"""Argument checks shared by the public functions: shapes and finiteness at the boundary."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from rrp_arm.exceptions import NonFiniteError, ShapeError


def as_vector(value: npt.ArrayLike, size: int, name: str) -> np.ndarray:
    """Return ``value`` as a finite float vector of shape ``(size,)``.

    Args:
        value: Anything numpy can turn into an array.
        size: Required length.
        name: Argument name, for the error message.

    Returns:
        A float64 array of shape ``(size,)`` (a copy when a conversion was needed).

    Raises:
        ShapeError: The shape is not ``(size,)``.
        NonFiniteError: An entry is NaN or infinite.
    """
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ShapeError(name, (size,), f"a non-numeric {type(value).__name__}") from None
    if array.shape != (size,):
        raise ShapeError(name, (size,), array.shape)
    if not np.all(np.isfinite(array)):
        raise NonFiniteError(name, array)
    return array
