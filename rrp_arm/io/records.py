"""rrp-arm's own records in an output folder (the manifest, the journal): JSON, durably written.

They are read with suspicion: they sit in folders others may write, and rrp-arm also reads those
of the output folders around a run's (to say whose a file in its way is). A record must be a
regular file of at most :data:`MAX_RECORD_BYTES`, valid JSON of the expected shape, naming only
plain relative paths; anything else is refused with an :class:`~rrp_arm.exceptions.OutputError`.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from rrp_arm._files import read_regular_text
from rrp_arm.exceptions import OutputError

MAX_RECORD_BYTES = 64 * 2**20
"""Largest record read [bytes]: a manifest of a million files (rrp-arm's are kilobytes)."""


def write_record(path: Path, document: dict[str, Any]) -> None:
    """Write JSON durably and atomically: a temporary file, fsync, rename, fsync the folder."""
    tmp = path.with_name(path.name + ".tmp")
    with tmp.open("w", encoding="utf-8") as fh:
        json.dump(document, fh, indent=1)
        fh.flush()
        os.fsync(fh.fileno())
    tmp.replace(path)
    fd = os.open(path.parent, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def read_record(path: Path, shape: dict[str, type]) -> dict[str, Any] | None:
    """Read one of rrp-arm's records, refusing one that is not as rrp-arm writes it."""
    try:
        document = json.loads(read_regular_text(path, MAX_RECORD_BYTES))
    except FileNotFoundError:
        return None
    except (OSError, ValueError, RecursionError) as exc:  # JSON nested too deep: RecursionError
        raise OutputError(path, f"rrp-arm's record is unreadable ({exc}); remove it") from None
    ok = isinstance(document, dict) and all(
        isinstance(document.get(k), v) for k, v in shape.items()
    )
    if ok:
        names = [*document["new" if "new" in shape else "files"], *document["folders"]]
        if "old" in shape:
            names += list(document["old"])
        ok = all(isinstance(n, str) and plain_name(n) for n in names)
    if not ok:
        raise OutputError(path, "rrp-arm's record is not as rrp-arm writes it; remove it")
    return document


def plain_name(name: str) -> bool:
    """Whether a recorded name is a plain path below the output folder (no '..', not absolute)."""
    parts = Path(name).parts
    return bool(parts) and not Path(name).is_absolute() and ".." not in parts
