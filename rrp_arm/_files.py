"""Reading an input file (a configuration, a URDF, a recording) without trusting it to be small."""

from __future__ import annotations

import os
from pathlib import Path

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
