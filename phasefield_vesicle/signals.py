"""Stopping on SIGINT and SIGTERM without tearing anything.

While a run is inside :func:`stop_requests`, both signals only note that a stop was
asked for; the time loop calls :func:`check` once per step and raises
:class:`~phasefield_vesicle.errors.Interrupted` there, between steps, never inside a
write: a result file being written when the signal lands is finished, the run writes
its checkpoint and summary, and the command line exits 128 + the signal number (130 for
SIGINT, 143 for SIGTERM). Outside a run, :func:`signals_raise` makes SIGTERM end a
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
def _handlers(sigint, sigterm) -> Iterator[None]:
    if threading.current_thread() is not threading.main_thread():
        yield  # only the main thread may set handlers (e.g. a Dask worker's thread)
        return
    old = {s: signal.getsignal(s) for s in SIGNALS}
    signal.signal(signal.SIGINT, sigint)
    signal.signal(signal.SIGTERM, sigterm)
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)


@contextlib.contextmanager
def stop_requests() -> Iterator[None]:
    """Within: SIGINT and SIGTERM are noted, for :func:`check` to act on."""
    _pending.clear()
    with _handlers(_note, _note):
        yield
    _pending.clear()


@contextlib.contextmanager
def signals_raise() -> Iterator[None]:
    """Within: SIGINT raises KeyboardInterrupt and SIGTERM :class:`Interrupted` (a
    command outside a run ends with a message; ``python -m`` ignores both before and
    after the command, so that its end is never cut short)."""
    with _handlers(signal.default_int_handler, _raise):
        yield


@contextlib.contextmanager
def deferred() -> Iterator[None]:
    """Within (a write, io/atomic.py): SIGINT and SIGTERM wait for the block to end, then
    act as the handlers around it do (raised at once after it, or noted inside
    :func:`stop_requests`). A signal raised inside a write would abandon it half-way, or
    land in a cleanup callback of h5py's, where Python prints "Exception ignored" and
    swallows it."""
    if signal.getsignal(signal.SIGINT) is _note:
        yield  # a run's time loop only notes them anyway
        return
    held: list[int] = []

    def hold(signum: int, frame) -> None:
        held.append(signum)

    try:
        with _handlers(hold, hold):
            yield
    finally:
        if held:
            signal.raise_signal(held[0])


__all__ = ["check", "deferred", "signals_raise", "stop_requests"]
