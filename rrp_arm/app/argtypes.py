"""Argument types of the command line: bounded integers, positive numbers, schema choices.

Each parses one argument or raises ``argparse.ArgumentTypeError`` with the words of the
one-line error (``expected ..., got ...``).
"""

from __future__ import annotations

import argparse
import math
import typing

from pydantic import BaseModel


def int_at_least(minimum: int, maximum: int | None = None):
    """A parser of integers in ``[minimum, maximum]`` (no upper bound if ``maximum`` is None)."""
    expected = f"an integer >= {minimum}" if maximum is None else (
        f"an integer in [{minimum}, {maximum}]"
    )  # fmt: skip

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}") from None
        if value < minimum or (maximum is not None and value > maximum):
            raise argparse.ArgumentTypeError(f"expected {expected}, got {value}")
        return value

    return parse


def positive_float(text: str) -> float:
    """A finite number > 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number > 0, got {text!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"expected a number > 0, got {text}")
    return value


def choices(table: type[BaseModel], key: str) -> tuple[str, ...]:
    """The values a ``Literal`` key of the schema takes."""
    return typing.get_args(table.model_fields[key].annotation)
