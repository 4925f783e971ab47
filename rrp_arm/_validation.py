"""Checks of what comes in: a function's arguments, an input file, a validated pydantic field."""

from __future__ import annotations

import math
import os
from numbers import Real
from pathlib import Path
from typing import Any, Literal, get_args, get_origin

import numpy as np
import numpy.typing as npt
from pydantic import Field, JsonValue
from pydantic.fields import FieldInfo

from rrp_arm.exceptions import NonFiniteError, ParameterError, ShapeError

MAX_INPUT_BYTES = 16 * 2**20
"""Largest input file read [bytes]: far above any configuration or URDF of this arm."""


def read_input_text(path: str | os.PathLike[str], limit: int = MAX_INPUT_BYTES) -> str:
    """Read a UTF-8 text file of at most ``limit`` bytes (a device or FIFO too, never past it).

    Raises:
        OSError: It cannot be opened or read.
        UnicodeDecodeError: It is not UTF-8 text.
        ValueError: It is a folder, or too large; the message says which.
    """
    path = Path(path)
    if path.is_dir():
        raise ValueError("it is a folder")
    with path.open("rb") as fh:
        data = fh.read(limit + 1)
    if len(data) > limit:
        raise ValueError(f"larger than {limit // 2**20} MiB")
    return data.decode("utf-8-sig")  # a byte-order mark is no part of the text


def as_vector(value: npt.ArrayLike, size: int, name: str) -> np.ndarray:
    """Return ``value`` as a finite float vector of shape ``(size,)`` (``name`` for the errors).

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
    le: float | None = None,
) -> float:
    """Return ``value`` as a float if it is a finite real number (not a bool) within the bounds.

    ``expected`` says what is allowed, in words: ``"a duration > 0 [s]"``.

    Raises:
        ParameterError: Not a real number, not finite, or out of bounds (naming ``expected``).
    """
    if isinstance(value, bool) or not isinstance(value, Real):
        raise ParameterError(name, value, expected)
    try:
        x = float(value)
    except OverflowError:  # an int beyond floats
        x = math.inf
    in_bounds = (gt is None or x > gt) and (ge is None or x >= ge) and (lt is None or x < lt)
    in_bounds = in_bounds and (le is None or x <= le)
    if not (math.isfinite(x) and in_bounds):
        raise ParameterError(name, value, expected)
    return x


def as_count(name: str, value: object, minimum: int) -> int:
    """Return ``value`` if it is an integer (not a bool) >= ``minimum``; else ParameterError."""
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise ParameterError(name, value, f"an integer >= {minimum}")
    return value


def key(
    default: Any, description: str, unit: str | None = None, noun: str | None = None, **bounds: Any
) -> Any:
    """A pydantic field: default (or factory), meaning, ASCII unit, noun ("a length"), bounds."""
    extra: dict[str, JsonValue] = {k: v for k, v in (("unit", unit), ("noun", noun)) if v}
    if callable(default):
        return Field(default_factory=default, description=description, json_schema_extra=extra)
    return Field(default, description=description, json_schema_extra=extra, **bounds)


def declared(model: Any) -> dict[str, FieldInfo]:
    """The fields a pydantic model or pydantic dataclass declares, by name, in order."""
    return model.__pydantic_fields__


_BOUNDS = {"gt": ">", "ge": ">=", "lt": "<", "le": "<="}


def expected(field: FieldInfo, noun: bool = False) -> str:
    """What a field takes, in words: ``"a finite number in (0, 10000] [rad/s]"``.

    With ``noun``, as the API's errors say it: ``"a length > 0 [m]"``.
    """
    annotation = _given(field.annotation)
    words = meta(field, "noun") if noun else _kind(annotation)
    metadata = list(field.metadata)
    if get_origin(annotation) is list and get_origin(get_args(annotation)[0]) is tuple:
        annotation = get_args(annotation)[0]  # a list of triples: the bounds of their entries
    if get_origin(annotation) is tuple:  # a triple's bounds are its entries'
        metadata += getattr(get_args(annotation)[0], "__metadata__", ())
    bound = {b: getattr(m, b) for b in _BOUNDS for m in metadata if hasattr(m, b)}
    if len(bound) == 2:
        (low, lo), (high, hi) = bound.items()
        words += f" in {'(' if low == 'gt' else '['}{lo:g}, {hi:g}{')' if high == 'lt' else ']'}"
    elif bound:
        ((name, value),) = bound.items()
        words += f" {_BOUNDS[name]} {value:g}"
    if most := [m.max_length for m in metadata if getattr(m, "max_length", None)]:
        words += f" (at most {most[0]})"
    if unit := meta(field, "unit"):
        words += f" [{unit.replace('^2', '²').replace('^3', '³') if noun else unit}]"
    return words


def meta(field: FieldInfo, name: str) -> str:
    """The ``unit`` or ``noun`` that :func:`key` declared for a field, or ``""``."""
    extra = field.json_schema_extra
    return str(extra.get(name, "")) if isinstance(extra, dict) else ""


def _given(annotation: Any) -> Any:
    """The type of an optional field's value when it is given (``X | None`` -> ``X``)."""
    args = [a for a in get_args(annotation) if a is not type(None)]
    return args[0] if type(None) in get_args(annotation) and len(args) == 1 else annotation


def _kind(annotation: Any) -> str:
    args = get_args(annotation)
    if get_origin(annotation) is Literal:
        return "one of " + ", ".join(repr(a) for a in args)
    if get_origin(annotation) is tuple:
        return f"{len(args)} numbers"
    if get_origin(annotation) is list:
        (item,) = args
        if get_origin(item) is tuple:
            return f"a list of lists of {len(get_args(item))} numbers"
        if get_origin(item) is Literal:
            return "a list of " + ", ".join(repr(a) for a in get_args(item))
        return "a list of controller names"
    words = {bool: "true or false", int: "an integer", str: "a file name"}
    return words.get(annotation, "a finite number")
