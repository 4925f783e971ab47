"""Write files and folders so that a reader never sees them half-written."""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path

from rrp_arm.exceptions import OutputError


def _default_mode(base: int = 0o666) -> int:
    # mkstemp and mkdtemp create private entries; give the result the permissions a plain
    # open() or mkdir() would.
    umask = os.umask(0)
    os.umask(umask)
    return base & ~umask


def write_text_atomic(path: str | os.PathLike[str], text: str) -> Path:
    """Write a text file through a temporary file in the same folder and a rename.

    An interrupted write leaves the previous file (or no file) in place, never a partial one.

    Args:
        path: Destination file.
        text: Content to write (UTF-8).

    Returns:
        The destination path.
    """
    dest = Path(path)
    fd, tmp = tempfile.mkstemp(dir=dest.parent, prefix=f".{dest.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        Path(tmp).chmod(_default_mode())
        Path(tmp).replace(dest)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return dest


@contextlib.contextmanager
def staged_folder(dest: str | os.PathLike[str], *, force: bool) -> Iterator[Path]:
    """Stage a run's output in a temporary folder; move it into ``dest`` on success.

    Without ``force`` an existing ``dest`` is refused before anything is written. With it, each
    top-level entry the run wrote replaces the entry of the same name in ``dest``; nothing else
    in ``dest`` is touched.

    Args:
        dest: The output folder.
        force: Whether an existing folder may be written into.

    Yields:
        The staging folder to write into.

    Raises:
        OutputError: ``dest`` exists without ``force``, is not a folder, or cannot be written.
    """
    dest = Path(dest)
    if dest.exists() and not dest.is_dir():
        raise OutputError(dest, "it exists and is not a folder")
    if dest.exists() and not force:
        raise OutputError(dest, "the folder exists (use --force to replace what a run writes)")
    parent = dest.resolve().parent
    if not parent.is_dir():
        raise OutputError(dest, f"the folder {parent} does not exist")
    try:
        stage = Path(tempfile.mkdtemp(prefix=f".{dest.name}.", suffix=".tmp", dir=parent))
    except OSError as exc:
        raise OutputError(dest, exc.strerror or str(exc)) from None
    try:
        yield stage
        _commit(stage, dest)
    finally:
        shutil.rmtree(stage, ignore_errors=True)


def _commit(stage: Path, dest: Path) -> None:
    try:
        if not dest.exists():
            stage.chmod(_default_mode(0o777))
            stage.rename(dest)
            return
        for entry in sorted(stage.iterdir()):
            target = dest / entry.name
            if target.is_dir() and not target.is_symlink():
                # Swap folders by renames so that the target is never half-replaced.
                old = Path(tempfile.mkdtemp(prefix=f".{entry.name}.", suffix=".old", dir=dest))
                target.rename(old / entry.name)
                entry.rename(target)
                shutil.rmtree(old, ignore_errors=True)
            else:
                entry.replace(target)
    except OSError as exc:
        raise OutputError(dest, exc.strerror or str(exc)) from None
