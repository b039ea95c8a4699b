"""Which paths may be opened for reading: regular files only, so that a FIFO (which
blocks until a writer comes) or a device such as /dev/zero (which never ends) is refused
before any read."""

from __future__ import annotations

import stat
from pathlib import Path


def is_regular_file(path: str | Path) -> bool:
    """True if ``path`` (followed through links) is a regular file; raises OSError if it
    cannot be looked up."""
    return stat.S_ISREG(Path(path).stat().st_mode)
