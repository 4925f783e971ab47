"""Reading an input file (a configuration, a URDF) without trusting it to be small or regular."""

from __future__ import annotations

import os
import stat
from pathlib import Path

MAX_INPUT_BYTES = 16 * 2**20
"""Largest input file read [bytes]: far above any configuration or URDF of this arm."""


def read_input_text(path: str | os.PathLike[str]) -> str:
    """Read a regular UTF-8 text file of at most :data:`MAX_INPUT_BYTES`.

    Raises:
        OSError: It cannot be opened or read (``strerror`` says why).
        UnicodeDecodeError: It is not UTF-8 text.
        ValueError: It is a folder, not a regular file (a FIFO, a device such as /dev/zero),
            or too large; the message says which.
    """
    path = Path(path)
    st = path.stat()
    if stat.S_ISDIR(st.st_mode):
        raise ValueError("it is a folder")
    if not stat.S_ISREG(st.st_mode):
        raise ValueError("not a regular file")
    with path.open("rb") as fh:
        data = fh.read(MAX_INPUT_BYTES + 1)
    if len(data) > MAX_INPUT_BYTES:
        raise ValueError(f"larger than {MAX_INPUT_BYTES // 2**20} MiB")
    return data.decode("utf-8-sig")  # a byte-order mark is no part of the text
