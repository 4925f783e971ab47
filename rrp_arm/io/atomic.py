"""Single-file outputs (``--json-out``, ``urdf --out``): checked first, never swapped for another.

A regular file is replaced atomically (a temporary file beside it, then a rename), so a reader
never sees it half-written. A symbolic link is written through: its target is replaced, the link
stays. A FIFO or a device (``/dev/null``) is opened and written to, never replaced by a regular
file; ``/dev/stdout`` and ``/dev/fd/N`` are written through the descriptor already open (so
``>> log`` appends and a pipe works). A folder is refused.
"""

from __future__ import annotations

import os
import re
import stat
import tempfile
from pathlib import Path

from rrp_arm.exceptions import OutputError


def _default_mode(base: int = 0o666) -> int:
    # mkstemp creates private files; give the result the permissions a plain open() would.
    umask = os.umask(0)
    os.umask(umask)
    return base & ~umask


_FD_LINK = re.compile(r"/(?:proc/(?:self|thread-self|\d+)|dev)/fd/(\d+)")


def _open_descriptor(path: Path) -> int | None:
    """The descriptor behind ``/dev/stdout``, ``/dev/fd/N`` or ``/proc/self/fd/N``, if any.

    Such a path names a file this process already has open (perhaps in append mode, perhaps a
    pipe): it is written to through that descriptor, never reopened or replaced.
    """
    here = Path(path)
    for _ in range(40):  # the kernel's own limit on nested links
        name = here.as_posix()
        match = _FD_LINK.fullmatch(name)
        if match and (name.startswith("/dev") or "/self/" in name or f"/{os.getpid()}/" in name):
            return int(match.group(1))
        if not here.is_symlink():
            return None
        here = here.parent / here.readlink()
    return None


def check_output_file(path: str | os.PathLike[str]) -> Path:
    """Refuse, before any work, a file output that cannot be written.

    Args:
        path: The output file.

    Returns:
        Where the text will go: the path itself, or the target of a symbolic link.

    Raises:
        OutputError: It is a folder, its folder does not exist, or it cannot be written.
    """
    dest = Path(path)
    if _open_descriptor(dest) is not None:
        return dest
    try:
        real = Path(os.path.realpath(dest, strict=False))
        st = real.stat() if real.exists() else None
    except OSError as exc:
        raise OutputError(dest, exc.strerror or str(exc)) from None
    if st is not None and stat.S_ISDIR(st.st_mode):
        raise OutputError(dest, "it is a folder")
    if st is not None and not stat.S_ISREG(st.st_mode):
        if not os.access(real, os.W_OK):
            raise OutputError(dest, "it cannot be written")
        return real
    if not real.parent.is_dir():
        raise OutputError(dest, f"the folder {real.parent} does not exist")
    if not os.access(real.parent, os.W_OK | os.X_OK):
        raise OutputError(dest, f"the folder {real.parent} cannot be written")
    return real


def write_output_file(path: str | os.PathLike[str], text: str) -> Path:
    """Write a text file as the module docstring says (atomic, or written through).

    Args:
        path: Destination.
        text: Content (UTF-8).

    Returns:
        The path written (the link's target for a link).

    Raises:
        OutputError: It cannot be written.
    """
    real = check_output_file(path)
    fd = _open_descriptor(real)
    try:
        if fd is not None:  # /dev/stdout and the like: through the open descriptor
            os.write(fd, text.encode("utf-8"))
            return real
        if real.exists() and not real.is_file():  # a FIFO or a device: write into it
            with real.open("w", encoding="utf-8") as fh:
                fh.write(text)
            return real
        fd, tmp = tempfile.mkstemp(dir=real.parent, prefix=".rrp-arm.", suffix=".tmp")
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as fh:
                fh.write(text)
            # The replacement keeps the permissions of the file it replaces (a private file stays
            # private); a new file gets those a plain open() would give it.
            mode = stat.S_IMODE(real.stat().st_mode) if real.is_file() else _default_mode()
            Path(tmp).chmod(mode)
            Path(tmp).replace(real)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
    except OSError as exc:
        raise OutputError(path, exc.strerror or str(exc)) from None
    return real
