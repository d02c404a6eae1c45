"""Run folders: the folder a command writes, held, identified and checked before any work.

This module owns :class:`RunFolder` (a folder held by one command: created, locked with ``flock`` and
checked), :class:`FolderLock`, :func:`create_folder` and :func:`check_output_dir`, which refuses a folder
that is not a folder or holds any file fwemu did not write: a folder's run marker (:data:`RUN_MARKER`)
lists the files fwemu wrote there, under the run's id. It imports nothing heavy, so that a command can
hold its folder, or be refused, before it loads Drake's systems.
"""

import contextlib
import datetime
import fcntl
import json
import os
import shutil
import socket
import sys
from pathlib import Path

from ..strict_yaml import ParameterError

PART_FOLDER = ".fwemu-part"
"""The hidden folder, inside the output folder, that files are written into before they replace their
predecessors."""


RUN_MARKER = ".fwemu-run.json"
"""The file that makes a folder a run folder: the run's id, the command that wrote it, its start, and every
file fwemu wrote there with its size and modification time (``files``); any other entry, or a listed file
changed since, makes the folder foreign."""
LOCK_FILE = ".fwemu-lock"
"""The file a command holds an exclusive lock on (``flock``) while it writes the folder; it names the holder."""
BOOKKEEPING = {RUN_MARKER: "file", LOCK_FILE: "file", PART_FOLDER: "folder"}
"""fwemu's own entries in a run folder besides the files the marker lists, and what each must be."""


def file_stamp(path: Path) -> dict:
    """What the run marker records of a file fwemu wrote: its size (bytes) and modification time (ns)."""
    status = os.stat(path, follow_symlinks=False)
    return {"size": status.st_size, "mtime_ns": status.st_mtime_ns}


def read_marker(out_dir: Path) -> dict | None:
    """The run marker of ``out_dir`` (:data:`RUN_MARKER`), or None where there is none or it is not one (a
    marker whose ``files`` do not map names to stamps, :func:`file_stamp`, is not one)."""
    path = Path(out_dir) / RUN_MARKER
    try:
        if path.is_symlink() or not path.is_file():
            return None
        marker = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    files = marker.get("files") if isinstance(marker, dict) else None
    if not (isinstance(marker, dict) and isinstance(marker.get("run_id"), str) and isinstance(files, dict)
            and all(isinstance(name, str) and isinstance(stamp, dict)
                    and all(isinstance(stamp.get(k), int) for k in ("size", "mtime_ns"))
                    for name, stamp in files.items())):
        return None
    return marker


def _foreign_entries(out_dir: Path, marker: dict | None) -> list[str]:
    """The entries of ``out_dir`` fwemu did not write: any not listed in the marker (a listed one changed
    since, or not a plain file), and fwemu's own names where they are not what fwemu makes."""
    listed = marker["files"] if marker else {}
    foreign = []
    for entry in sorted(out_dir.iterdir(), key=lambda p: p.name):
        name = entry.name
        if name in BOOKKEEPING:
            plain = not entry.is_symlink() and (entry.is_file() if BOOKKEEPING[name] == "file" else entry.is_dir())
            if not plain or (name == RUN_MARKER and marker is None):
                foreign.append(name)
            continue
        if name not in listed or entry.is_symlink() or not entry.is_file():
            foreign.append(name)
        elif file_stamp(entry) != listed[name]:
            foreign.append(f"{name}, changed since fwemu wrote it")
    return foreign


def check_output_dir(out_dir: Path, argument: str = "--out") -> dict | None:
    """Refuses an output folder that a command must not write into; returns the marker of the run it holds
    (None for a new or empty folder).

    ``argument`` names the folder in the messages (``--out``, or the folder
    ``fwemu render`` and ``fwemu replay`` write into).

    Raises:
        ParameterError: ``out_dir`` exists and is not a folder, holds entries
            without a run marker (:data:`RUN_MARKER`) or entries its marker
            does not list (or that changed since), whatever their names, or
            cannot be created or written.
    """
    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise ParameterError(f"{argument} {out_dir}: exists and is not a folder")
    marker = None
    if out_dir.is_dir():
        marker = read_marker(out_dir)
        foreign = _foreign_entries(out_dir, marker)
        if foreign:
            advice = "choose a new or empty folder" if argument == "--out" else "fwemu writes only into its own folders"
            why = "" if marker else f"; it has no run marker {RUN_MARKER}"
            raise ParameterError(f"{argument} {out_dir}: holds files that fwemu did not write ({'; '.join(foreign[:5])}"
                                 f"{'; …' if len(foreign) > 5 else ''}){why}; {advice}")
    existing = next(parent for parent in [out_dir, *out_dir.parents] if parent.exists())
    if not existing.is_dir():
        raise ParameterError(f"{argument} {out_dir}: cannot be created ({existing} is not a folder)")
    if not os.access(existing, os.W_OK):
        raise ParameterError(f"{argument} {out_dir}: cannot be {'written' if existing == out_dir else 'created'} "
                             f"({existing} is not writable)")
    return marker


class FolderLock:
    """An exclusive, non-waiting ``flock`` on a folder's :data:`LOCK_FILE`, which names the holder; a context
    manager. The OS releases it if the process dies. The lock file is opened without following a symlink, and
    a lock taken on a file that was removed or replaced meanwhile is taken again on the one in place.

    Raises (on entry):
        ParameterError: the lock file cannot be written, or another process holds the lock (naming it).
    """

    def __init__(self, path: Path, argument: str = "--out", holder: str = ""):
        self.path, self.argument = Path(path), argument
        self.holder = holder or " ".join(sys.argv)
        self._fd: int | None = None

    def __enter__(self) -> "FolderLock":
        where = f"{self.argument} {self.path}"
        for _ in range(10):
            try:
                fd = os.open(self.path / LOCK_FILE, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW, 0o644)
            except OSError as error:
                raise ParameterError(f"{where}: cannot be written ({error.strerror or error})") from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                holder = os.read(fd, 4096).decode(errors="replace").strip() or "another process"
                os.close(fd)
                raise ParameterError(f"{where}: in use by another fwemu command ({holder}); wait for it to finish "
                                     "or choose another folder") from None
            try:
                current = os.stat(self.path / LOCK_FILE, follow_symlinks=False).st_ino
            except OSError:
                current = None
            if current == os.fstat(fd).st_ino:
                break
            os.close(fd)  # its holder removed it as we locked it: lock the file now in place
        else:
            raise ParameterError(f"{where}: its lock file keeps changing; is another program writing the folder?")
        try:
            os.ftruncate(fd, 0)
            os.write(fd, f"pid {os.getpid()} on {socket.gethostname()}, `{self.holder}`, since "
                         f"{datetime.datetime.now(datetime.timezone.utc).isoformat(timespec='seconds')}\n".encode())
        except OSError as error:
            os.close(fd)
            raise ParameterError(f"{where}: cannot be written ({error.strerror or error})") from None
        self._fd = fd
        return self

    def __exit__(self, *exc_info) -> None:
        self.release()

    def release(self, remove: bool = False) -> None:
        """Releases the lock; with ``remove``, first removes the lock file, while still holding it (so that no
        other command can lock a file that is then removed)."""
        if self._fd is None:
            return
        if remove:
            with contextlib.suppress(OSError):
                os.unlink(self.path / LOCK_FILE)
        fcntl.flock(self._fd, fcntl.LOCK_UN)
        os.close(self._fd)
        self._fd = None


def create_folder(path: Path, argument: str) -> None:
    """Creates ``path`` and its parents unless it is a folder already; refuses, naming ``argument``, a path
    that cannot be created or written."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise ParameterError(f"{argument} {path}: exists and is not a folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise ParameterError(f"{argument} {path}: cannot be created ({error.strerror or error})") from None
    if not os.access(path, os.W_OK | os.X_OK):
        raise ParameterError(f"{argument} {path}: cannot be written (not writable)")


class RunFolder:
    """An output folder held by one command: created, locked and checked, before any work.

    Use it as a context manager. On entry it refuses (:class:`ParameterError`,
    by the folder's ``argument``) a folder that is not one or holds files
    fwemu did not write (:func:`check_output_dir`), creates it (a folder that
    cannot be created or written is refused), takes its :class:`FolderLock`
    (a folder another command holds is refused, naming the holder), and
    checks it again under the lock. The lock is released on exit.

    Attributes:
        path: the folder.
        previous: the marker of the run the folder held on entry (None for a new or empty folder).
    """

    def __init__(self, path: Path, *, argument: str = "--out", create: bool = True, holder: str = ""):
        self.path, self.argument, self.create = Path(path), argument, create
        self.previous: dict | None = None
        self._created: list[Path] = []
        self._lock = FolderLock(self.path, argument, holder)

    def __enter__(self) -> "RunFolder":
        check_output_dir(self.path, self.argument)
        if not self.path.is_dir() and not self.create:
            raise ParameterError(f"{self.argument} {self.path}: not a folder (it does not exist)")
        self._created = [folder for folder in [self.path, *self.path.parents] if not folder.exists()]
        create_folder(self.path, self.argument)
        self._lock.__enter__()
        try:
            self.previous = check_output_dir(self.path, self.argument)
        except ParameterError:
            self.__exit__()
            raise
        return self

    def __exit__(self, *exc_info) -> None:
        """Releases the lock. Where no run was written (no run marker), the lock file goes first, under the
        lock, and then the folder and its parents that this command created, where they are empty."""
        unused = read_marker(self.path) is None
        self._lock.release(remove=unused)
        if unused:
            for folder in self._created:  # deepest first; one that holds anything else stays
                with contextlib.suppress(OSError):
                    folder.rmdir()

    def part_folder(self) -> Path:
        """A fresh hidden part folder inside the folder, to write files into before they are published."""
        part = self.path / PART_FOLDER
        if part.exists():
            shutil.rmtree(part)
        part.mkdir()
        return part

    def publish(self, names: list[str], owned: tuple[str, ...], *, new_run: dict | None = None) -> list[Path]:
        """Moves ``names`` from the part folder over their predecessors, after removing the files of ``owned``
        that this write did not produce, and records them with their stamps (:func:`file_stamp`) in the run
        marker; returns the new paths.

        Args:
            names: the files this command wrote into :meth:`part_folder`.
            owned: the files this command replaces (those it did not write this time are removed).
            new_run: for a new run, its marker fields (``run_id``, ``command``, ``started``): the marker then
                lists only this run's files. Otherwise the marker keeps its run and gains ``names``.
        """
        marker = read_marker(self.path) or {}
        kept = {} if new_run is not None else {name: stamp for name, stamp in marker.get("files", {}).items()
                                               if name not in owned}
        part = self.path / PART_FOLDER
        for name in owned:
            if name not in names and (self.path / name).exists():
                (self.path / name).unlink()
        for name in names:
            os.replace(part / name, self.path / name)
        files = {**kept, **{name: file_stamp(self.path / name) for name in names}}
        record = {**({k: v for k, v in marker.items() if k != "files"} if new_run is None else new_run),
                  "files": dict(sorted(files.items()))}
        (part / RUN_MARKER).write_text(json.dumps(record, indent=1) + "\n")
        os.replace(part / RUN_MARKER, self.path / RUN_MARKER)
        part.rmdir()
        return [self.path / name for name in names]
