"""Exceptions raised by rrp_arm: one base, :class:`RRPArmError`; each pickles as it is."""

from __future__ import annotations

from typing import Any

import numpy as np


class RRPArmError(Exception):
    """Base class of every error raised by rrp_arm."""

    def __reduce__(self) -> tuple[Any, ...]:
        """Pickle the attributes as they are (the subclasses' constructors take other args)."""
        return _rebuild, (type(self), self.args, self.__dict__)


def _rebuild(cls: type[RRPArmError], args: tuple[Any, ...], state: dict[str, Any]) -> RRPArmError:
    error = cls.__new__(cls)
    error.args = args
    error.__dict__.update(state)
    return error


class _SourceReason:
    """The constructor of an error about an input: its ``source`` (a file, ...) and ``reason``."""

    args: tuple[Any, ...]

    def __init__(self, source: str, reason: str) -> None:
        self.source = source
        self.reason = reason
        self.args = (f"{source}: {reason}",)  # the message, as Exception.__init__ stores it


class ParameterError(RRPArmError, ValueError):
    """A physical parameter ``field`` (e.g. ``"l1"``) has a ``value`` that is not ``expected``."""

    def __init__(self, field: str, value: Any, expected: str) -> None:
        self.field = field
        self.value = value
        self.expected = expected
        super().__init__(f"invalid parameter {field}={value!r}: expected {expected}")


class ShapeError(RRPArmError, ValueError):
    """An array argument ``name`` has the shape ``got`` instead of ``expected``, e.g. ``(3,)``."""

    def __init__(self, name: str, expected: tuple[int, ...], got: tuple[int, ...] | str) -> None:
        self.name = name
        self.expected = expected
        self.got = got
        super().__init__(f"expected {name} of shape {expected}, got {got}")


class NonFiniteError(RRPArmError, ValueError):
    """An array argument ``name`` holds NaN or infinite entries (``value``, the array)."""

    def __init__(self, name: str, value: Any) -> None:
        self.name = name
        self.value = value
        super().__init__(f"expected finite values in {name}, got {value}")


class ModelError(_SourceReason, RRPArmError, ValueError):
    """A robot description (``source``: a path, or ``"<rendered>"``) cannot be the RRP arm."""


class UnknownNameError(RRPArmError, KeyError):
    """A ``name`` of a ``kind`` (frame, scenario, config key, ...) is not one of ``valid``."""

    def __init__(self, kind: str, name: str, valid: list[str] | tuple[str, ...]) -> None:
        self.kind = kind
        self.name = name
        self.valid = tuple(valid)
        super().__init__(kind, name)

    def __str__(self) -> str:
        """One-line message listing the valid names (KeyError would quote the args)."""
        return f"unknown {self.kind} {self.name!r}: expected one of {', '.join(self.valid)}"


class OutputError(RRPArmError, OSError):
    """An output file or folder ``path`` cannot be written, for ``reason``.

    ``storage``: the storage refused the data (full disk or quota, file-size limit, read-only).
    """

    def __init__(self, path: Any, reason: str, *, storage: bool = False) -> None:
        self.path = path
        self.reason = reason
        self.storage = storage
        super().__init__(f"cannot write {path}: {reason}")


class ConfigError(_SourceReason, RRPArmError, ValueError):
    """A configuration file (``source``) cannot be used; ``reason`` names the table and key."""


class DataError(_SourceReason, RRPArmError, ValueError):
    """A recorded data file or folder (``source``) cannot be used (missing columns, ...)."""


class PlanError(RRPArmError, ValueError):
    """A plan cannot be followed: ``reason`` names the unreachable end, or the limit crossed."""

    def __init__(self, reason: str) -> None:
        self.reason = reason
        super().__init__(reason)


class ReachError(RRPArmError, ValueError):
    """A task-space ``point`` [m] cannot be reached within the joint limits, for ``reason``."""

    def __init__(self, point: Any, reason: str) -> None:
        self.point = tuple(float(c) for c in np.asarray(point, dtype=float).ravel())
        self.reason = reason
        shown = ", ".join(f"{c:.4f}" if abs(c) < 1e6 else f"{c:.4g}" for c in self.point)
        super().__init__(f"point ({shown}) m is not reachable: {reason}")


class ViewerError(RRPArmError):
    """The live viewer cannot start: a busy port, a server that does not answer, no meshcat."""


class Interrupted(KeyboardInterrupt):
    """A signal (its number in ``signum``) asked the run to stop; it passes ``except Exception``."""

    def __init__(self, signum: int) -> None:
        self.signum = signum
        super().__init__(signum)
