"""An output folder that rrp-arm shares with its user: locked, journalled, and owned file by file.

The contract:

1. rrp-arm owns only what it wrote: ``.rrp-arm/manifest.json`` lists those files, each with its
   inode, size and modification time, and the folders it created. ``--force`` replaces exactly
   them; a file changed since (it is the user's now), or a user's file or folder where an
   output must go, is refused, naming it; every other user file stays where it is.
2. A whole run commits at once, with recovery: the new files are staged in ``.rrp-arm/stage``,
   a journal naming every move is written (the commit point), then the old outputs move to
   ``.rrp-arm/trash`` and the new ones into place. A run killed at any instant leaves either no
   journal (the old results, untouched) or a journal that the next rrp-arm command on the
   folder completes before anything else (the new results). Leftover staging and trash are
   removed then too.
3. One run at a time: ``.rrp-arm/lock`` is held (``flock``) from before any computation to the
   end; a second run is refused at once, never merged.
4. Signals are held back during the moves (they take milliseconds) and act right after.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import os
import shutil
import signal
from pathlib import Path
from typing import Any

from rrp_arm._process import pending_signal
from rrp_arm.exceptions import Interrupted, OutputError
from rrp_arm.io.records import read_record, write_record

INTERNAL = ".rrp-arm"
"""rrp-arm's own folder inside an output folder (lock, manifest, journal, staging)."""
_SIGNALS = {signal.SIGINT, signal.SIGTERM, signal.SIGHUP}


MANIFEST: dict[str, type] = {"files": dict, "folders": list}
JOURNAL: dict[str, type] = {"old": dict, "new": dict, "folders": list}


def _plain_path(root: Path, rel: str) -> bool:
    """Whether root/rel is reached without passing through a symbolic link to a folder."""
    here = root
    for part in Path(rel).parts[:-1]:
        here = here / part
        if here.is_symlink():
            return False
    return True


def _files_under(root: Path) -> tuple[list[str], list[str]]:
    """Files and folders below root, as sorted POSIX paths relative to it."""
    files, folders = [], []
    for folder, dirnames, filenames in os.walk(root):
        base = Path(folder).relative_to(root)
        folders += [(base / d).as_posix() for d in dirnames]
        files += [(base / f).as_posix() for f in filenames]
    return sorted(files), sorted(folders)


def _identity(path: Path) -> list[int]:
    """What tells a file rrp-arm wrote from one put in its place: inode, size, mtime [ns]."""
    st = path.lstat()
    return [st.st_ino, st.st_size, st.st_mtime_ns]


class OutputFolder:
    """Lock an output folder, stage a run's files, and commit them under the contract above.

    Use as a context manager; :meth:`commit` moves the staged files into place. Leaving the
    block without committing (an error, a signal) discards the staging and, if this run created
    the folder and nothing else is in it, the folder.

    Args:
        path: The output folder.
        force: Replace the outputs of an earlier run (refused without it if the folder holds
            anything).
    """

    def __init__(self, path: str | os.PathLike[str], *, force: bool = False) -> None:
        self.path = Path(path)
        self.force = force
        self.internal = self.path / INTERNAL
        self.stage = self.internal / "stage"
        self._lock_fd: int | None = None
        self._created = False
        self._created_internal = False
        self._staged = False
        self._committed = False

    def __enter__(self) -> OutputFolder:
        """Create (if needed) and lock the folder, recover an interrupted commit, stage."""
        parent = self.path.absolute().parent
        if not parent.is_dir():
            raise OutputError(self.path, f"the folder {parent} does not exist")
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
            raise OutputError(self.path, exc.strerror or str(exc)) from None
        try:
            try:
                self.internal.mkdir()
                self._created_internal = True
            except FileExistsError:
                pass
            if self.internal.is_symlink() or not self.internal.is_dir():
                raise OutputError(self.internal, "it is not rrp-arm's folder; move it away")
            self._lock()
            recover(self.path)
            read_record(self.internal / "manifest.json", MANIFEST)  # refused now, not at the end
            if not self.force and self._holds_anything():
                raise OutputError(
                    self.path, "the folder exists (use --force to replace what a run writes)"
                )
            self.stage.mkdir()
            self._staged = True
        except BaseException:
            self._discard()
            raise
        return self

    def _lock(self) -> None:
        try:
            self._lock_fd = os.open(self.internal / "lock", os.O_RDWR | os.O_CREAT, 0o644)
            fcntl.flock(self._lock_fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            if exc.errno in (errno.EWOULDBLOCK, errno.EAGAIN):
                raise OutputError(self.path, "another rrp-arm run is writing it") from None
            raise OutputError(self.path, exc.strerror or str(exc)) from None

    def _holds_anything(self) -> bool:
        return any(entry.name != INTERNAL for entry in self.path.iterdir())

    def commit(self) -> None:
        """Move the staged files into place, replacing exactly the previous run's outputs.

        Raises:
            OutputError: A user's file or folder stands where an output must go (nothing moved).
        """
        manifest = read_record(self.internal / "manifest.json", MANIFEST)
        manifest = manifest or {"files": {}, "folders": []}
        # Only files still as rrp-arm wrote them, where it wrote them, are its own: one changed
        # since, or reached now through a link the user made, is the user's.
        old = {
            rel: ident
            for rel, ident in manifest["files"].items()
            if _plain_path(self.path, rel)
            and (self.path / rel).is_file()
            and not (self.path / rel).is_symlink()
            and _identity(self.path / rel) == ident
        }
        new_files, new_folders = _files_under(self.stage)
        for rel in new_files:
            _check_target(self.path, rel, set(old))
        created = [d for d in new_folders if not (self.path / d).is_dir()]
        journal = {
            "old": old,
            "new": {rel: _identity(self.stage / rel) for rel in new_files},
            "folders": sorted(set(manifest["folders"]) | set(created)),
        }
        previous = signal.pthread_sigmask(signal.SIG_BLOCK, _SIGNALS)
        try:
            signum = pending_signal()
            if signum is not None:  # a signal whose exception Python swallowed: do not commit
                raise Interrupted(signum)
            write_record(self.internal / "journal.json", journal)  # the commit point
            self._committed = True
            _roll_forward(self.path, journal)
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, previous)

    def __exit__(self, *exc: object) -> None:
        """Discard what was not committed; release the lock."""
        self._discard()

    def _discard(self) -> None:
        if self._lock_fd is None:  # another run holds the folder: touch nothing of it
            return
        if (self.internal / "journal.json").exists():
            # Interrupted between the commit point and the end of the moves: finish them now
            # (or, if that fails too, leave the journal and the staging to the next run).
            with contextlib.suppress(Exception):
                recover(self.path)
        elif self._staged:
            shutil.rmtree(self.stage, ignore_errors=True)
        if (self.internal / "journal.json").exists():  # the next run completes the commit
            self._unlock()
            return
        nothing_written = not self._committed and not (self.internal / "manifest.json").exists()
        if self._created_internal and nothing_written:  # leave a user's folder as it was
            shutil.rmtree(self.internal, ignore_errors=True)
        if self._created and not self._holds_anything():
            shutil.rmtree(self.internal, ignore_errors=True)
            with contextlib.suppress(OSError):
                self.path.rmdir()
        self._unlock()

    def _unlock(self) -> None:
        if self._lock_fd is not None:
            os.close(self._lock_fd)
            self._lock_fd = None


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
    if (target.exists() or target.is_symlink()) and rel not in ours:
        owner = _owner(root, rel)
        if owner is not None:
            raise OutputError(target, f"it belongs to the rrp-arm output {owner} (listed in its "
                              "manifest); write this run elsewhere (--out)")  # fmt: skip
        raise OutputError(target, "a file rrp-arm did not write (or changed since) is in the way")


def _owner(root: Path, rel: str) -> Path | None:
    """Another output folder whose manifest lists file ``rel`` of ``root``, unchanged, if any.

    The candidates are the folders between ``root`` and the file (a sweep's output inside a
    report's folder), then the nearest output folder holding ``root`` (a report's, around its
    sweep/). An unreadable record claims nothing.
    """
    root = root.resolve()
    path = root / rel
    outer = next((f for f in root.parents if (f / INTERNAL).is_dir()), None)
    for folder in [*(root / p for p in Path(rel).parents[:-1]), *([outer] if outer else [])]:
        with contextlib.suppress(OSError):  # OutputError included
            files = read_record(folder / INTERNAL / "manifest.json", MANIFEST) or {"files": {}}
            if files["files"].get(path.relative_to(folder).as_posix()) == _identity(path):
                return folder
    return None


def _roll_forward(root: Path, journal: dict[str, Any]) -> None:
    """Finish a journalled commit; every step can be repeated after a kill."""
    internal = root / INTERNAL
    stage, trash = internal / "stage", internal / "trash"
    for rel, ident in journal["old"].items():
        source = root / rel
        # Only the old file itself: after a kill, the new one may already stand there.
        plain = _plain_path(root, rel) and source.is_file() and not source.is_symlink()
        if plain and _identity(source) == ident:
            (trash / rel).parent.mkdir(parents=True, exist_ok=True)
            source.replace(trash / rel)
    for rel in journal["new"]:
        source, target = stage / rel, root / rel
        # At the commit point every target was free or an old output (now in the trash): an
        # entry there now was made or edited by the user after a kill, and stays theirs.
        if source.exists() and _plain_path(root, rel) and not os.path.lexists(target):
            with contextlib.suppress(FileExistsError, NotADirectoryError):  # a file of theirs
                target.parent.mkdir(parents=True, exist_ok=True)
                source.replace(target)
    new = {rel: ident for rel, ident in journal["new"].items()
           if (root / rel).is_file() and _identity(root / rel) == ident}  # fmt: skip
    # Folders rrp-arm made and no longer uses go, if nothing of the user's is in them.
    for folder in sorted(journal["folders"], key=lambda f: -f.count("/")):
        here = root / folder
        if _plain_path(root, folder) and not here.is_symlink():
            with contextlib.suppress(OSError):
                here.rmdir()
    folders = [f for f in journal["folders"] if (root / f).is_dir()]
    write_record(internal / "manifest.json", {"files": new, "folders": folders})
    (internal / "journal.json").unlink(missing_ok=True)
    shutil.rmtree(trash, ignore_errors=True)


def recover(root: Path) -> None:
    """Complete an interrupted commit and remove an interrupted run's leftovers (under lock)."""
    internal = root / INTERNAL
    journal = read_record(internal / "journal.json", JOURNAL)
    if journal is not None:
        _roll_forward(root, journal)
    for leftover in ("stage", "trash"):
        shutil.rmtree(internal / leftover, ignore_errors=True)
    (internal / "manifest.json.tmp").unlink(missing_ok=True)
    (internal / "journal.json.tmp").unlink(missing_ok=True)
