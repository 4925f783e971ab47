"""Progress bars on the terminal (tqdm), and nothing when stderr is a log or a pipe."""

from __future__ import annotations

import sys
from collections.abc import Callable

from tqdm import tqdm


def terminal_progress() -> Callable[[str, int, int], None] | None:
    """A ``progress(label, done, total)`` callback drawing tqdm bars on stderr.

    Returns:
        The callback, or None when stderr is not a terminal (CI logs and pipes stay clean).
    """
    if not sys.stderr.isatty():
        return None
    bars: dict[str, tqdm] = {}

    def show(label: str, done: int, total: int) -> None:
        bar = bars.get(label)
        if bar is None:
            bar = bars[label] = tqdm(total=total, desc=f"{label:<13}", unit="step", leave=True)
        bar.update(done - bar.n)
        if done >= total:
            bar.close()

    return show
