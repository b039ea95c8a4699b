"""Stopping on SIGINT and SIGTERM without tearing anything.

While a run is inside :func:`stop_requests`, both signals only note that a stop was
asked for; the time loop calls :func:`check` once per step and raises
:class:`~phasefield_vesicle.errors.Interrupted` there, between steps, never inside a
write: a result file being written when the signal lands is finished, the run writes
its checkpoint and summary, and the command line exits 128 + the signal number (130 for
SIGINT, 143 for SIGTERM). Outside a run, :func:`terminate_raises` makes SIGTERM end a
command like Ctrl-C does, with a message, instead of killing it silently.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator

from .errors import Interrupted

SIGNALS = (signal.SIGINT, signal.SIGTERM)
_pending: list[int] = []


def _note(signum: int, frame) -> None:
    _pending.append(signum)


def _raise(signum: int, frame) -> None:
    raise Interrupted(signum)


def check() -> None:
    """Raise :class:`Interrupted` if a stop signal arrived since :func:`stop_requests`
    was entered."""
    if _pending:
        raise Interrupted(_pending[0])


@contextlib.contextmanager
def _handlers(handler) -> Iterator[None]:
    if threading.current_thread() is not threading.main_thread():
        yield  # only the main thread may set handlers (e.g. a Dask worker's thread)
        return
    old = {s: signal.getsignal(s) for s in SIGNALS}
    for s in SIGNALS:
        signal.signal(s, handler)
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)


@contextlib.contextmanager
def stop_requests() -> Iterator[None]:
    """Within: SIGINT and SIGTERM are noted, for :func:`check` to act on."""
    _pending.clear()
    with _handlers(_note):
        yield
    _pending.clear()


@contextlib.contextmanager
def terminate_raises() -> Iterator[None]:
    """Within: SIGTERM raises :class:`Interrupted` like SIGINT raises KeyboardInterrupt."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.getsignal(signal.SIGTERM)
    signal.signal(signal.SIGTERM, _raise)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


__all__ = ["check", "stop_requests", "terminate_raises"]
