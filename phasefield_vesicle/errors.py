"""Exceptions that the command line turns into one-line messages and exit codes.

Exit codes: 2 bad input (config, command line, unreadable result), 3 a run that failed
(blow-up, repeated step rejection, constraint drift, a solver that did not converge),
130 / 143 a run stopped by SIGINT / SIGTERM (128 + the signal number).
"""

from __future__ import annotations


def printable(text: str) -> str:
    """``text`` on one line: control characters (a newline in a key or section name a
    user wrote) escaped as in Python literals."""
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


class VesicleError(Exception):
    """Base class of the errors the command line reports without a traceback."""

    exit_code = 1


class ConfigError(VesicleError):
    """A scene file or an override is malformed, unknown, of the wrong type or range."""

    exit_code = 2

    def __init__(self, source: str, key: str | None, message: str):
        self.source, self.key, self.message = source, key, message
        where = f"{source}: {key}: " if key else f"{source}: "
        super().__init__(printable(where + message))


class UsageError(VesicleError):
    """The command line asks for something inconsistent."""

    exit_code = 2


class ResultError(VesicleError):
    """A result directory or file is missing, truncated or corrupt."""

    exit_code = 2


class RunFailed(VesicleError):
    """A simulation stopped because it could not continue (the last checkpoint is kept)."""

    exit_code = 3


class Interrupted(VesicleError):
    """A run stopped by SIGINT or SIGTERM (exit 128 + the signal number: 130, 143)."""

    def __init__(self, signum: int, message: str = ""):
        import signal

        self.signum = signum
        self.name = signal.Signals(signum).name
        self.exit_code = 128 + signum
        self.detailed = bool(message)  # says where the run stopped and what to do
        super().__init__(message or f"interrupted by {self.name}")
