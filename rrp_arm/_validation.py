"""Argument checks at the boundary, and the declaration of a validated field.

``as_vector``, ``as_real`` and ``as_count`` check one argument of a public function. ``key``
declares a field of a pydantic model (the arm's parameters, the configuration's tables) once,
and ``expected`` words what it takes from that declaration, for every error and the docs.
"""

from __future__ import annotations

import math
from numbers import Real
from typing import Any, Literal, get_args, get_origin

import numpy as np
import numpy.typing as npt
from pydantic import Field, JsonValue
from pydantic.fields import FieldInfo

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


def key(
    default: Any, description: str, unit: str | None = None, noun: str | None = None, **bounds: Any
) -> Any:
    """Declare a field: its default (or a factory of it), meaning, unit and bounds.

    Args:
        default: The default value, or a function returning it.
        description: What the field means (the configuration file's comment).
        unit: Its unit in ASCII, e.g. ``"kg/m^3"``, shown as ``[kg/m^3]``.
        noun: What a value is, for the API's messages, e.g. ``"a length"``.
        **bounds: Pydantic's numeric bounds: ``gt``, ``ge``, ``lt``, ``le``.

    Returns:
        The pydantic field.
    """
    extra: dict[str, JsonValue] = {k: v for k, v in (("unit", unit), ("noun", noun)) if v}
    if callable(default):
        return Field(default_factory=default, description=description, json_schema_extra=extra)
    return Field(default, description=description, json_schema_extra=extra, **bounds)


def declared(model: Any) -> dict[str, FieldInfo]:
    """The fields a pydantic model or pydantic dataclass declares, by name, in order."""
    fields: dict[str, FieldInfo] = model.__pydantic_fields__
    return fields


_BOUNDS = {"gt": ">", "ge": ">=", "lt": "<", "le": "<="}


def expected(field: FieldInfo, noun: bool = False) -> str:
    """What a declared field takes, in words: its kind, bounds and unit.

    Args:
        field: The declaration (see :func:`key`).
        noun: Name the value by the field's noun (``"a length > 0 [m]"``, units with
            superscripts, as the API's errors do) instead of its kind (``"a finite number > 0
            [m]"``, as the configuration's errors and documentation do).

    Returns:
        The words, e.g. ``"a finite number in (0, 10000] [rad/s]"``.
    """
    extra = field.json_schema_extra if isinstance(field.json_schema_extra, dict) else {}
    words = str(extra["noun"]) if noun else _kind(field.annotation)
    bound = {b: getattr(m, b) for b in _BOUNDS for m in field.metadata if hasattr(m, b)}
    if len(bound) == 2:
        (low, lo), (high, hi) = bound.items()
        words += f" in {'(' if low == 'gt' else '['}{lo:g}, {hi:g}{')' if high == 'lt' else ']'}"
    elif bound:
        ((name, value),) = bound.items()
        words += f" {_BOUNDS[name]} {value:g}"
    if "unit" in extra:
        unit = str(extra["unit"])
        words += f" [{unit.replace('^2', '²').replace('^3', '³') if noun else unit}]"
    return words


def _kind(annotation: Any) -> str:
    args = get_args(annotation)
    if get_origin(annotation) is Literal:
        return "one of " + ", ".join(repr(a) for a in args)
    if get_origin(annotation) is tuple:
        return f"{len(args)} numbers"
    if get_origin(annotation) is list:
        return "a list of controller names"
    return {bool: "true or false", int: "an integer"}.get(annotation, "a finite number")
