"""A lock held on a result directory for the life of the run that writes it, so that a
second run started into the same directory is refused instead of writing beside it."""

from __future__ import annotations

import os
from pathlib import Path

from ..errors import ResultError

try:
    import fcntl
except ImportError:  # not POSIX: no lock, as before
    fcntl = None


class DirectoryLock:
    """An exclusive ``flock`` on ``DIR/.lock``; the operating system releases it when
    the process ends, also by kill -9, so a stale lock never blocks a resume."""

    def __init__(self, directory: Path):
        self.fd: int | None = None
        if fcntl is None:
            return
        path = Path(directory) / ".lock"
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            raise ResultError(f"{directory}: another run is writing there (it holds "
                              f"{path.name}); wait for it or choose another --out") from None
        self.fd = fd

    def release(self) -> None:
        if self.fd is not None:
            os.close(self.fd)
            self.fd = None

    def __del__(self):
        self.release()
