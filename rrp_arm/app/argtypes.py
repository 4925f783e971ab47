"""Arguments of the command line: bounded numbers, and flags that do not apply.

Each type parses one argument or raises ``argparse.ArgumentTypeError`` (``expected ..., got ...``).
"""

from __future__ import annotations

import argparse
import math


def int_at_least(minimum: int, maximum: int | None = None):
    """A parser of integers in ``[minimum, maximum]`` (no upper bound if ``maximum`` is None)."""
    expected = f"an integer in [{minimum}, {maximum}]"
    if maximum is None:
        expected = f"an integer >= {minimum}"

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


def not_applying(args: argparse.Namespace) -> str | None:
    """Why a flag given means nothing with the rest of the command line, if it does not."""
    if args.command == "run" and args.torque_interp and args.controller not in ("open-loop", "all"):
        return "argument --torque-interp: applies to the open loop only, not to --controller " + (
            args.controller
        )
    file = {"check": "json_out", "urdf": "out"}.get(args.command)
    if file is not None and args.force and getattr(args, file) is None:
        return f"argument --force: applies to --{file.replace('_', '-')} FILE, not given"
    if args.command == "view":
        if args.zmq_url is not None and args.port is not None:
            return "argument --port: the server at --zmq-url has its own port"
        for flag in ("controller", "speed"):
            if args.scenario is None and getattr(args, flag) is not None:
                return f"argument --{flag}: applies to a scenario's motion: name a SCENARIO"
        args.controller = args.controller or "open-loop"
        args.speed = args.speed or 1.0
    return None
