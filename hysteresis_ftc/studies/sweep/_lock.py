"""One sweep per output folder at a time: the folder lock.

The lock is ``<out>/.sweep.lock``, held with ``fcntl.flock`` for the whole
sweep. The kernel releases a ``flock`` when its holder dies, even by
``kill -9``, so a lock left by a killed run is never an obstacle: the next
sweep takes it, and says so, since the file still names the dead owner.
The file records the owner (pid, host, start time, study name) for the
message of a sweep that finds the folder in use. It is emptied, never
removed, when released: removing a file that another process is about to
lock would let two sweeps each hold a lock on a different file.
"""

from __future__ import annotations

import fcntl
import json
import os
import socket
import time
from typing import Any

from ._notices import notify

__all__ = ["FolderLock", "FolderInUseError", "LOCK_NAME"]

LOCK_NAME = ".sweep.lock"


class FolderInUseError(OSError):
    """Another sweep holds the output folder; ``owner`` is its record."""

    def __init__(self, message: str, owner: dict[str, Any] | None = None) -> None:
        super().__init__(message)
        self.owner = owner or {}

    def __str__(self):
        return self.args[0]


def _describe(owner):
    if not owner:
        return "another sweep (its record is unreadable)"
    since = owner.get("started")
    when = (time.strftime(" since %Y-%m-%d %H:%M:%S", time.localtime(since))
            if isinstance(since, (int, float)) else "")
    name = owner.get("study")
    return (f"the sweep{'' if name is None else f' {name!r}'} of pid {owner.get('pid')} "
            f"on host {owner.get('host')!r}{when}")


class FolderLock:
    """The lock of one output folder (see the module docstring).

    Parameters
    ----------
    folder : path
        The output folder; it must exist.
    study : str, optional
        The study's name, recorded for the message of a sweep that waits.
    """

    def __init__(self, folder, *, study=None):
        self.path = os.path.join(os.fspath(folder), LOCK_NAME)
        self.study = study
        self._fd = None
        self.stale = None

    def _read(self, fd):
        os.lseek(fd, 0, os.SEEK_SET)
        data = b""
        while chunk := os.read(fd, 65536):
            data += chunk
        try:
            owner = json.loads(data.decode() or "null")
        except (ValueError, UnicodeDecodeError):
            owner = {}
        return owner if isinstance(owner, dict) or owner is None else {}

    def acquire(self):
        """Take the lock, or raise :class:`FolderInUseError` naming its owner.

        A record left by a sweep that died without releasing the lock is
        reported in one line (a :class:`~._notices.StudyNotice`) and replaced.
        """
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            owner = self._read(fd)
            os.close(fd)
            folder = os.path.dirname(self.path)
            raise FolderInUseError(
                f"The output folder {folder!r} is in use by {_describe(owner)}; "
                "wait for it to finish, or give another output folder.", owner) from None
        except BaseException:
            os.close(fd)
            raise
        previous = self._read(fd)
        if previous:
            self.stale = previous
            notify(f"The output folder {os.path.dirname(self.path)!r} held the lock of "
                   f"{_describe(previous)}, which ended without releasing it (killed?); "
                   "this sweep takes it over and resumes from the saved runs.")
        record = {"pid": os.getpid(), "host": socket.gethostname(),
                  "started": time.time(), "study": self.study}
        os.ftruncate(fd, 0)
        os.lseek(fd, 0, os.SEEK_SET)
        os.write(fd, (json.dumps(record) + "\n").encode())
        os.fsync(fd)
        self._fd = fd
        return self

    def release(self):
        """Empty the record and let the lock go (idempotent)."""
        if self._fd is None:
            return
        fd, self._fd = self._fd, None
        try:
            os.ftruncate(fd, 0)
        except OSError:  # pragma: no cover - a full or vanished disk: the lock goes anyway
            pass
        finally:
            fcntl.flock(fd, fcntl.LOCK_UN)
            os.close(fd)

    def __enter__(self):
        return self.acquire()

    def __exit__(self, *exc):
        self.release()
