"""A one-line progress bar on the terminal (and nothing when stderr is a log or a pipe)."""

from __future__ import annotations

import sys
from collections.abc import Callable

WIDTH = 30


def terminal_progress() -> Callable[[str, int, int], None] | None:
    """A ``progress(label, done, total)`` callback drawing on stderr, or None if not a TTY."""
    if not sys.stderr.isatty():
        return None

    def show(label: str, done: int, total: int) -> None:
        filled = round(WIDTH * done / total)
        bar = "#" * filled + "." * (WIDTH - filled)
        end = "\n" if done == total else ""
        print(f"\r{label:<13} [{bar}] {100 * done / total:3.0f} %", end=end, file=sys.stderr)

    return show
