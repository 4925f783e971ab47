"""The output folder, shared file by file with its user, under README.md's output contract."""

from __future__ import annotations

import contextlib
import errno
import fcntl
import hashlib
import os
import shutil
import signal
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from rrp_arm._process import HANDLED, pending_signal
from rrp_arm.exceptions import Interrupted, OutputError
from rrp_arm.io.output_file import STORAGE_ERRNOS, output_error, read_record, write_record

INTERNAL = ".rrp-arm"  # rrp-arm's own folder in an output folder: lock, manifest, journal, stage
_MANIFEST: dict[str, type] = {"files": dict, "folders": list}
_JOURNAL: dict[str, type] = {"old": dict, "new": dict, "folders": list}
_NOT_OURS = "a file rrp-arm did not write (or changed since) is in the way"


def _stat(path: Path) -> list[int]:
    st = path.lstat()
    return [st.st_ino, st.st_size, st.st_mtime_ns]


def _sha256(path: Path) -> str:
    with path.open("rb") as fh:
        return hashlib.file_digest(fh, "sha256").hexdigest()


def _plain_path(root: Path, rel: str) -> bool:
    """Whether root/rel is reached without passing through a symbolic link to a folder."""
    return not any((root / p).is_symlink() for p in Path(rel).parents[:-1])


def _plain_file(root: Path, rel: str) -> bool:
    """Whether root/rel is a regular file, reached and named without a symbolic link."""
    path = root / rel
    return _plain_path(root, rel) and path.is_file() and not path.is_symlink()


def _is_ours(root: Path, rel: str, ident: list[Any]) -> bool:
    """Whether root/rel is the recorded file: a plain file with the recorded content.

    Content, not the stat: a file system that keeps whole seconds gives an edit made in the
    second of the write the same stat, and a copy gives every file a new inode.
    """
    if not _plain_file(root, rel):
        return False
    if len(ident) < 4:  # recorded before content identity
        return _stat(root / rel) == ident[:3]
    return (root / rel).lstat().st_size == ident[1] and _sha256(root / rel) == ident[3]


def _remove(path: Path) -> None:
    """Remove a file, a link (never what it points to) or a whole folder, if there."""
    if path.is_symlink() or (path.exists() and not path.is_dir()):
        path.unlink(missing_ok=True)
    elif path.exists():
        shutil.rmtree(path, ignore_errors=True)  # it never follows a link inside


class OutputFolder:
    """A context that locks an output folder, stages a run's files in :attr:`stage`, commits them.

    Leaving it uncommitted discards the staging (and a folder this run created); a storage
    :class:`OSError` (a full disk) leaving it becomes an :class:`OutputError` naming the folder.
    ``force`` replaces an earlier run's outputs; the ``expected`` paths are checked on entry.

    Raises:
        OutputError: On entry, the folder cannot be used (the message says why).
    """

    def __init__(
        self, path: str | os.PathLike[str], *, force: bool = False, expected: Iterable[str] = ()
    ) -> None:
        self.path = Path(path)
        self.force = force
        self.expected = tuple(expected)
        self.internal = self.path / INTERNAL
        self.stage = self.internal / "stage"
        self._fd: int | None = None
        self._created = self._created_internal = False

    def __enter__(self) -> OutputFolder:
        """Lock the folder (creating it if needed), recover, check, then stage."""
        self._lock()
        try:
            recover(self.path)
            manifest = read_record(self.internal / "manifest.json", _MANIFEST)
            if not self.force and any(e.name != INTERNAL for e in self.path.iterdir()):
                raise OutputError(
                    self.path, "the folder exists (use --force to replace what a run writes)"
                )
            files = (manifest or {"files": {}})["files"]
            for rel, ident in files.items():  # an output the user edited is theirs now
                if _plain_file(self.path, rel) and not _is_ours(self.path, rel, ident):
                    _refuse(self.path, rel)
            for rel in self.expected:
                _check_target(self.path, rel, set(files))
            self.stage.mkdir()
        except BaseException:
            self._discard()
            raise
        return self

    def _lock(self) -> None:
        """Create the folder and its lock as needed and take the lock, touching nothing else."""
        if not self.path.absolute().parent.is_dir():
            raise OutputError(self.path, f"the folder {self.path.absolute().parent} does not exist")
        for _ in range(10):  # again only if the lock taken was removed by its leaving owner
            try:
                self.path.mkdir()
                self._created = True
            except FileExistsError:
                if self.path.is_symlink():
                    raise OutputError(
                        self.path, "it is a symbolic link: give the folder it points to"
                    ) from None
                if not self.path.is_dir():
                    raise OutputError(self.path, "it exists and is not a folder") from None
            except OSError as exc:
                raise output_error(self.path, exc) from None
            lock = self.internal / "lock"
            try:
                with contextlib.suppress(FileExistsError):
                    self.internal.mkdir()
                    self._created_internal = True
                if self.internal.is_symlink() or not self.internal.is_dir():
                    raise OutputError(self.internal, "it is not rrp-arm's folder; move it away")
                fd = os.open(lock, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_CLOEXEC, 0o644)
            except OSError as exc:
                if exc.errno == errno.ELOOP:
                    raise OutputError(lock, "it is a symbolic link; remove it") from None
                raise output_error(self.internal, exc) from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:  # another run holds it
                os.close(fd)
                break
            except OSError as exc:  # a file system without locks, say
                os.close(fd)
                raise output_error(self.internal, exc) from None
            with contextlib.suppress(OSError):
                if os.path.samestat(os.fstat(fd), lock.lstat()):
                    self._fd = fd
                    return
            os.close(fd)
        raise OutputError(self.path, "another rrp-arm run is writing it")

    def commit(self) -> None:
        """Move the staged files into place, replacing exactly the previous run's outputs.

        Raises:
            OutputError: A user's entry stands where an output must go (nothing moved).
        """
        manifest = read_record(self.internal / "manifest.json", _MANIFEST)
        manifest = manifest or {"files": {}, "folders": []}
        old = {
            rel: ident
            for rel, ident in manifest["files"].items()
            if _is_ours(self.path, rel, ident)
        }
        files = sorted(p.relative_to(self.stage).as_posix() for p in self.stage.rglob("*"))
        new_files = [rel for rel in files if not (self.stage / rel).is_dir()]
        for rel in new_files:
            _check_target(self.path, rel, set(old))
        created = [d for d in files if (self.stage / d).is_dir() and not (self.path / d).is_dir()]
        journal = {
            "old": old,
            "new": {
                rel: [*_stat(self.stage / rel), _sha256(self.stage / rel)] for rel in new_files
            },
            "folders": sorted(set(manifest["folders"]) | set(created)),
        }
        previous = signal.pthread_sigmask(signal.SIG_BLOCK, HANDLED)
        try:
            signum = pending_signal()
            if signum is not None:  # a signal whose exception Python swallowed: do not commit
                raise Interrupted(signum)
            write_record(self.internal / "journal.json", journal)  # the commit point
            _roll_forward(self.path, journal)
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, previous)

    def __exit__(self, kind: object, exc: BaseException | None, tb: object) -> None:
        """Discard what was not committed; release the lock; name a storage error's folder."""
        self._discard()
        if isinstance(exc, OSError) and exc.errno in STORAGE_ERRNOS:  # an OutputError has none
            raise output_error(self.path, exc) from None

    def _discard(self) -> None:
        if self._fd is None:  # another run holds the folder: touch nothing of it
            return
        journal = self.internal / "journal.json"
        if os.path.lexists(journal):  # killed after the commit point: finish it now, or later
            with contextlib.suppress(Exception):
                recover(self.path)
        else:
            _remove(self.stage)
        if not os.path.lexists(journal) and not os.path.lexists(self.internal / "manifest.json"):
            if self._created_internal or self._created:  # leave a user's folder as it was
                _remove(self.internal)
            if self._created:
                with contextlib.suppress(OSError):
                    self.path.rmdir()
        os.close(self._fd)
        self._fd = None


def _check_target(root: Path, rel: str, ours: set[str]) -> None:
    """Refuse to put an output where a user's entry stands (or under one that is not a folder)."""
    parts = Path(rel).parts
    for depth in range(1, len(parts)):
        here = root.joinpath(*parts[:depth])
        if here.is_symlink() or (here.exists() and not here.is_dir()):
            raise OutputError(here, "an entry rrp-arm did not make stands where it puts a folder")
    target = root / rel
    if target.is_dir() and not target.is_symlink():
        raise OutputError(target, "a folder stands where rrp-arm writes a file")
    if os.path.lexists(target) and rel not in ours:
        _refuse(root, rel)


def _refuse(root: Path, rel: str) -> None:
    """Refuse root/rel, naming the output (inside ``root`` or nearest around it) that wrote it."""
    real = root.resolve()
    outer = next((f for f in real.parents if (f / INTERNAL).is_dir()), None)
    owner = None
    for folder in [*(real / p for p in Path(rel).parents[:-1]), *([outer] if outer else [])]:
        with contextlib.suppress(OSError):  # an unreadable record (OutputError) claims nothing
            files = read_record(folder / INTERNAL / "manifest.json", _MANIFEST) or {}
            name = (real / rel).relative_to(folder).as_posix()
            if name in files.get("files", {}) and _is_ours(folder, name, files["files"][name]):
                owner = folder
                break
    if owner is None:
        raise OutputError(root / rel, _NOT_OURS)
    raise OutputError(
        root / rel,
        f"it belongs to the rrp-arm output {owner} (listed in "
        "its manifest); write this run elsewhere (--out)",
    )


def _roll_forward(root: Path, journal: dict[str, Any]) -> None:
    """Finish a journalled commit; every step can be repeated after a kill."""
    internal = root / INTERNAL
    for rel, ident in journal["old"].items():
        # Only the old file itself: once its new one has left the stage, that is what stands.
        moved = rel in journal["new"] and not (internal / "stage" / rel).is_file()
        if not moved and _is_ours(root, rel, ident):
            (root / rel).unlink()
    for rel in journal["new"]:
        source, target = internal / "stage" / rel, root / rel
        # At the commit point every target was free or an old output (now gone): an entry
        # there now was made or edited by the user after a kill, and stays theirs.
        if source.is_file() and _plain_path(root, rel) and not os.path.lexists(target):
            with contextlib.suppress(FileExistsError, NotADirectoryError):  # a file of theirs
                target.parent.mkdir(parents=True, exist_ok=True)
                source.replace(target)
    new = {
        rel: [*_stat(root / rel), ident[3]]
        for rel, ident in journal["new"].items()
        if _is_ours(root, rel, ident)
    }
    # Folders rrp-arm made and no longer uses go, if nothing of the user's is in them.
    for folder in sorted(journal["folders"], key=lambda f: -f.count("/")):
        if _plain_path(root, folder) and not (root / folder).is_symlink():
            with contextlib.suppress(OSError):
                (root / folder).rmdir()
    folders = [f for f in journal["folders"] if (root / f).is_dir()]
    write_record(internal / "manifest.json", {"files": new, "folders": folders})
    (internal / "journal.json").unlink(missing_ok=True)
    _remove(internal / "stage")


def recover(root: Path) -> None:
    """Complete an interrupted commit and remove an interrupted run's leftovers (under lock)."""
    internal = root / INTERNAL
    journal = read_record(internal / "journal.json", _JOURNAL)
    if journal is not None:
        _roll_forward(root, journal)
    for leftover in ("stage", "trash", "manifest.json.tmp", "journal.json.tmp"):
        _remove(internal / leftover)
