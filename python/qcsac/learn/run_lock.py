"""One process at a time in a run folder: an ``flock`` on ``RUN/.lock`` holding the owner's pid.

Two trainers in one folder would interleave checkpoints, metrics and TensorBoard events, so
the process that trains in a folder holds an exclusive lock on its ``.lock`` file; a second
one is refused with the owner's pid. The kernel drops an ``flock`` when its process dies,
however it dies, so a ``.lock`` left by a killed run holds no lock and the next run simply
takes it over. ``release`` removes the file; the inode check in ``acquire`` makes that safe
against a process that opened the old file just before it was removed.
"""

from __future__ import annotations

import fcntl
import os
from pathlib import Path

from qcsac.run_folder import RunFolderError

LOCK = ".lock"


class RunFolderBusyError(RunFolderError):
    """Another live process trains in this run folder."""


class RunLock:
    """The exclusive lock of one run folder, held until :meth:`release` (or the process ends)."""

    def __init__(self, folder: Path) -> None:
        self.path = folder / LOCK
        self._fd: int | None = None

    @property
    def held(self) -> bool:
        """Whether this object holds the lock."""
        return self._fd is not None

    def acquire(self) -> None:
        """Takes the lock (the folder must exist); a live owner is a :class:`RunFolderBusyError`."""
        while self._fd is None:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                owner = os.read(fd, 32).decode(errors="replace").strip() or "?"
                os.close(fd)
                raise RunFolderBusyError(
                    f"{self.path.parent} is in use by process {owner} (another train in this run folder); "
                    "wait for it to end or stop it first"
                ) from None
            try:
                same_file = os.fstat(fd).st_ino == os.stat(self.path).st_ino
            except FileNotFoundError:
                same_file = False
            if not same_file:  # released and removed by its owner while we waited: try the new one
                os.close(fd)
                continue
            os.ftruncate(fd, 0)
            os.write(fd, f"{os.getpid()}\n".encode())
            self._fd = fd

    def release(self) -> None:
        """Removes the lock file and drops the lock; does nothing when not held."""
        if self._fd is None:
            return
        self.path.unlink(missing_ok=True)
        os.close(self._fd)
        self._fd = None


def check_free(folder: Path) -> None:
    """A :class:`RunFolderBusyError` naming the owner where a live process trains in
    ``folder`` (checked before anything else is said of the run, so that a resume of a run
    still before its first checkpoint names its owner rather than the missing checkpoint)."""
    if folder.is_dir():
        probe = RunLock(folder)
        probe.acquire()
        probe.release()
