"""The run folder's lock: one ``train.py`` trains and reports in a folder at a time (``train.lock``), on POSIX and Windows.

The lock is the operating system's: ``fcntl.flock`` on POSIX, ``msvcrt.locking`` on Windows (one
byte far past the file's text, so the holder's pid written at its start stays readable). The
system releases it when the process ends, however it ends, so a killed run leaves no stale lock.
Neither module is imported unless it exists: ``attitude_gym.agents.runs`` imports everywhere, and a
platform with neither refuses to lock with a message saying so.
"""

from __future__ import annotations

import importlib
import os
import platform
import stat
from pathlib import Path
from types import ModuleType

from attitude_gym.agents.runs.files import RunFolderError

__all__ = ["LOCK_FILE", "RunFolderBusy", "RunLock", "RunLockError"]

LOCK_FILE = "train.lock"
#: the byte ``msvcrt.locking`` locks (past any pid text; Windows locks regions, also beyond the end of the file)
_WINDOWS_LOCK_OFFSET = 1 << 20


def _optional(name: str) -> ModuleType | None:
    """The module ``name`` if this platform has it (``fcntl``, ``msvcrt``), else None."""
    try:
        return importlib.import_module(name)
    except ImportError:
        return None


class RunFolderBusy(RuntimeError):
    """Another process is training in this run folder."""


class RunLockError(RunFolderError):
    """``train.lock`` is a symlink, a directory or another non-regular file: refused, never followed."""


def _try_lock(fd: int) -> bool:
    """Take the exclusive lock on ``fd`` without waiting; False if another process holds it."""
    if (fcntl := _optional("fcntl")) is not None:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            return False
        return True
    if (msvcrt := _optional("msvcrt")) is not None:
        os.lseek(fd, _WINDOWS_LOCK_OFFSET, os.SEEK_SET)
        try:
            msvcrt.locking(fd, msvcrt.LK_NBLCK, 1)
        except OSError:
            return False
        finally:
            os.lseek(fd, 0, os.SEEK_SET)
        return True
    raise RunFolderError(f"this platform ({platform.system()}) has neither fcntl nor msvcrt: train.py cannot lock a run folder.")


class RunLock:
    """An exclusive lock on a run folder while one ``train.py`` trains and reports in it (``train.lock``).

    Entering raises :class:`RunFolderBusy`, naming the holder's pid, if another process holds it,
    and :class:`RunLockError` if ``train.lock`` is a symlink (never followed: its target is never
    written), a directory or any other non-regular file.
    """

    def __init__(self, run_dir: str | Path) -> None:
        self.path = Path(run_dir) / LOCK_FILE
        self._fd: int | None = None

    def __enter__(self) -> RunLock:
        # never follow a symlink (O_NOFOLLOW) nor open a FIFO or device in a blocking way; only a regular file is a lock
        flags = os.O_RDWR | os.O_CREAT
        for name in ("O_NOFOLLOW", "O_NONBLOCK", "O_CLOEXEC", "O_BINARY"):  # the ones this platform has
            flags |= getattr(os, name, 0)
        if not hasattr(os, "O_NOFOLLOW") and self.path.is_symlink():  # Windows: no O_NOFOLLOW, refuse a link before opening
            raise RunLockError(
                f"{self.path} is a symlink; train.py's lock must be a regular file it owns: remove or rename it, then run again."
            )
        try:
            fd = os.open(self.path, flags, 0o644)
        except OSError as exc:
            if not (self.path.is_symlink() or self.path.is_dir()):
                raise  # e.g. a read-only folder: the caller reports it
            what = "a symlink" if self.path.is_symlink() else "a directory"
            raise RunLockError(
                f"{self.path} is {what} ({exc.strerror}); train.py's lock must be a regular file it owns: "
                "remove or rename it, then run again."
            ) from None
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            os.close(fd)
            raise RunLockError(f"{self.path} is not a regular file; remove or rename it, then run again.")
        try:
            locked = _try_lock(fd)
        except BaseException:
            os.close(fd)
            raise
        if not locked:
            holder = os.read(fd, 200).decode(errors="replace").strip() or "unknown"
            os.close(fd)
            raise RunFolderBusy(
                f"{self.path.parent} is in use by another train.py ({holder}); wait for it to end, or stop it "
                "(Ctrl-C or SIGTERM keeps a consistent checkpoint) before --resume."
            )
        os.ftruncate(fd, 0)
        os.write(fd, f"pid {os.getpid()} on {platform.node()}".encode())
        self._fd = fd
        return self

    def __exit__(self, *exc: object) -> None:
        if self._fd is not None:
            os.close(self._fd)  # releases the lock
            self._fd = None
