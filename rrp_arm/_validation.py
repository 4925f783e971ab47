"""Argument checks shared by the public functions: shapes and finiteness at the boundary."""

from __future__ import annotations

import math
from numbers import Real

import numpy as np
import numpy.typing as npt

from rrp_arm.exceptions import NonFiniteError, ParameterError, ShapeError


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


def as_real(
    name: str,
    value: object,
    expected: str,
    *,
    gt: float | None = None,
    ge: float | None = None,
    lt: float | None = None,
) -> float:
    """Return ``value`` as a float if it is a finite real number within the bounds.

    Args:
        name: Argument name, for the error message.
        value: The value (a bool is not a number here).
        expected: What is allowed, in words, e.g. ``"a duration > 0 [s]"``.
        gt: Exclusive lower bound.
        ge: Inclusive lower bound.
        lt: Exclusive upper bound.

    Returns:
        The value as a float.

    Raises:
        ParameterError: Not a real number, not finite, or out of bounds (naming ``expected``).
    """
    if isinstance(value, bool) or not isinstance(value, Real):
        raise ParameterError(name, value, expected)
    x = float(value)
    ok = math.isfinite(x)
    ok = ok and (gt is None or x > gt) and (ge is None or x >= ge) and (lt is None or x < lt)
    if not ok:
        raise ParameterError(name, value, expected)
    return x


def as_count(name: str, value: object, minimum: int) -> int:
    """Return ``value`` if it is an integer (not a bool) of at least ``minimum``.

    Raises:
        ParameterError: It is not (``"an integer >= minimum"``).
    """
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise ParameterError(name, value, f"an integer >= {minimum}")
    return value
