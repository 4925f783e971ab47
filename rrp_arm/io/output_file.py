"""Files written whole and atomically: single-file outputs, and an output folder's records."""

from __future__ import annotations

import contextlib
import errno
import json
import os
import re
import stat
import tempfile
from pathlib import Path
from typing import Any

from rrp_arm.exceptions import OutputError

MAX_RECORD_BYTES = 64 * 2**20  # largest record read [bytes]: a manifest of a million files
STORAGE_ERRNOS = frozenset({errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EROFS})
"""The storage refusing data (full, over quota, a file-size limit, read-only), not a bad path."""
_FD_LINK = re.compile(r"/(?:proc/(?:self|thread-self|\d+)|dev)/fd/(\d+)")


def output_error(path: Any, exc: OSError) -> OutputError:
    """The one-line error of a failed write, marked as the storage's when it is."""
    reason = exc.strerror or str(exc)
    return OutputError(path, reason, storage=exc.errno in STORAGE_ERRNOS)


def _replace(path: Path, fd: int, tmp: Path, data: bytes, mode: int | None = None) -> None:
    """Write ``data`` durably into the new file ``tmp`` (open as ``fd``), then rename it to path."""
    try:
        with os.fdopen(fd, "wb") as fh:
            if mode is not None:
                os.fchmod(fd, mode)
            fh.write(data)
            fh.flush()
            os.fsync(fd)
        tmp.replace(path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    with contextlib.suppress(OSError):  # the rename is done: the folder's fsync is best effort
        folder = os.open(path.parent, os.O_RDONLY | os.O_CLOEXEC)
        try:
            os.fsync(folder)
        finally:
            os.close(folder)


def write_record(path: Path, document: dict[str, Any]) -> None:
    """Write JSON durably and atomically; an entry planted at the temporary name is replaced."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.unlink(missing_ok=True)  # a link planted there goes; its target is never written
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW | os.O_CLOEXEC, 0o644)
    _replace(path, fd, tmp, json.dumps(document, indent=1).encode("utf-8"))


def read_record(path: Path, shape: dict[str, type]) -> dict[str, Any] | None:
    """Read a record (None if absent): a regular file whose entries have ``shape``'s types."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_NOFOLLOW | os.O_CLOEXEC)
        with os.fdopen(fd, "rb") as fh:
            if not stat.S_ISREG(os.fstat(fd).st_mode):
                raise ValueError("not a regular file")
            data = fh.read(MAX_RECORD_BYTES + 1)
        if len(data) > MAX_RECORD_BYTES:
            raise ValueError(f"larger than {MAX_RECORD_BYTES // 2**20} MiB")
        document = json.loads(data.decode("utf-8"))
    except FileNotFoundError:
        return None
    except (OSError, ValueError, RecursionError) as exc:  # JSON nested too deep: RecursionError
        why = "a symbolic link" if getattr(exc, "errno", None) == errno.ELOOP else exc
        raise OutputError(path, f"rrp-arm's record is unreadable ({why}); remove it") from None
    valid = isinstance(document, dict) and all(
        isinstance(document.get(k), t) for k, t in shape.items()
    )
    if valid:
        entries = [document[k] for k in shape if k != "folders"]
        names = [*document["folders"], *(n for entry in entries for n in entry)]
        idents = [ident for entry in entries for ident in entry.values()]
        valid = all(map(_plain_name, names)) and all(map(_valid, idents))
    if not valid:
        raise OutputError(path, "rrp-arm's record is not as rrp-arm writes it; remove it")
    return document


def _plain_name(name: Any) -> bool:
    parts = Path(name).parts if isinstance(name, str) else ()
    return bool(parts) and not Path(name).is_absolute() and ".." not in parts


def _valid(ident: Any) -> bool:
    """A recorded file: [inode, size, mtime_ns], and its SHA-256 (older manifests have none)."""
    return (
        isinstance(ident, list)
        and len(ident) in (3, 4)
        and all(isinstance(x, int) for x in ident[:3])
        and all(isinstance(x, str) for x in ident[3:])
    )


def check_output_file(path: str | os.PathLike[str], *, force: bool = False) -> Path:
    """Refuse, before any work, a single-file output that cannot be written; return where it goes.

    Raises:
        OutputError: It is a folder, an existing file without ``force``, or cannot be written.
    """
    dest = Path(path)
    if _open_descriptor(dest) is not None:
        return dest
    try:
        real = Path(os.path.realpath(dest, strict=False))
        st = real.stat() if real.exists() else None
    except OSError as exc:
        raise output_error(dest, exc) from None
    if st is not None and stat.S_ISDIR(st.st_mode):
        raise OutputError(dest, "it is a folder")
    if st is None and dest.is_symlink() and not force:  # a link to nothing is an entry too
        raise OutputError(dest, "a symbolic link stands there (use --force to write through it)")
    if st is not None and stat.S_ISREG(st.st_mode) and not force:
        raise OutputError(dest, "the file exists (use --force to replace it)")
    if st is not None and not stat.S_ISREG(st.st_mode):
        if not os.access(real, os.W_OK):
            raise OutputError(dest, "it cannot be written")
    elif not real.parent.is_dir():
        raise OutputError(dest, f"the folder {real.parent} does not exist")
    elif not os.access(real.parent, os.W_OK | os.X_OK):
        raise OutputError(dest, f"the folder {real.parent} cannot be written")
    return real


def write_output_file(path: str | os.PathLike[str], text: str, *, force: bool = False) -> Path:
    """Write a UTF-8 text file where :func:`check_output_file` says; return the path written.

    A regular file is replaced atomically (keeping its permissions), an open descriptor such as
    ``/dev/stdout`` written through, a FIFO or a device written into.

    Raises:
        OutputError: It cannot be written (``storage`` set when the storage refused the data).
    """
    real = check_output_file(path, force=force)
    fd = _open_descriptor(real)
    try:
        if fd is not None:
            os.write(fd, text.encode("utf-8"))
        elif real.exists() and not real.is_file():
            with real.open("w", encoding="utf-8") as fh:
                fh.write(text)
        else:
            # A new file gets the permissions a plain open() would give it (mkstemp's are private).
            umask = os.umask(0)
            os.umask(umask)
            mode = stat.S_IMODE(real.stat().st_mode) if real.is_file() else 0o666 & ~umask
            fd, tmp = tempfile.mkstemp(dir=real.parent, prefix=".rrp-arm.", suffix=".tmp")
            _replace(real, fd, Path(tmp), text.encode("utf-8"), mode)
    except OSError as exc:
        raise output_error(path, exc) from None
    return real


def _open_descriptor(path: Path) -> int | None:
    """The descriptor behind ``/dev/stdout``, ``/dev/fd/N`` or ``/proc/self/fd/N``, if any."""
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
