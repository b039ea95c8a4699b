"""Where tasks run: local processes (concurrent.futures, the default) or a Dask
distributed cluster (``--scheduler tcp://HOST:PORT`` or a scheduler file).

Both yield ``(task, records)`` as tasks finish, or ``(task, error)`` when a task could
not be computed at all (a worker died); the sweep goes on with the others. Dask is an
optional extra (``pip install ".[dask]"``) imported only here, only when asked for.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from typing import Any

from ..errors import UsageError
from .tasks import THREAD_VARIABLES, pin_threads

Outcome = tuple[Any, Any]


@contextlib.contextmanager
def _one_thread_environment() -> Iterator[None]:
    """Processes started inside inherit one BLAS / numba thread (set before they import
    numpy); the caller's environment is restored afterwards."""
    saved = {k: os.environ.get(k) for k in THREAD_VARIABLES}
    os.environ.update({k: "1" for k in THREAD_VARIABLES})
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


class LocalEngine:
    """``workers`` processes on this machine (default: all cores); one worker runs the
    tasks in this process, in order."""

    def __init__(self, workers: int | None = None):
        self.workers = workers or os.cpu_count() or 1
        self.label = f"{self.workers} local process{'es' if self.workers > 1 else ''}"

    def run(self, fn: Callable, tasks: Sequence, *args) -> Iterator[Outcome]:
        if self.workers == 1:
            for task in tasks:
                yield task, fn(task, *args)
            return
        import multiprocessing

        with _one_thread_environment(), ProcessPoolExecutor(
            self.workers, mp_context=multiprocessing.get_context("spawn"),
            initializer=pin_threads,
        ) as pool:
            pending = {pool.submit(fn, task, *args): task for task in tasks}
            try:
                while pending:
                    done, _ = wait(pending, return_when=FIRST_COMPLETED)
                    for future in done:
                        task = pending.pop(future)
                        error = future.exception()
                        yield task, (error if error is not None else future.result())
            finally:
                for future in pending:
                    future.cancel()


class DaskEngine:
    """Tasks on a Dask distributed cluster through a ``distributed.Client``."""

    def __init__(self, client):
        self.client = client
        workers = client.scheduler_info().get("workers", {})
        self.label = f"Dask scheduler {client.scheduler.address} ({len(workers)} workers)"

    @classmethod
    def connect(cls, address: str | None = None, scheduler_file: str | None = None,
                timeout: float = 30.0) -> DaskEngine:
        """A client of a running scheduler (UsageError if Dask is absent or unreachable)."""
        try:
            from distributed import Client
        except ImportError:
            raise UsageError("--scheduler needs Dask distributed: pip install "
                             "'phasefield-vesicle[dask]'") from None
        try:
            client = (Client(scheduler_file=scheduler_file, timeout=timeout) if scheduler_file
                      else Client(address, timeout=timeout))
        except (OSError, TimeoutError, ValueError) as err:
            where = scheduler_file or address
            raise UsageError(f"cannot reach the Dask scheduler at {where}: "
                             f"{' '.join(str(err).split())[:200]}") from None
        return cls(client)

    def run(self, fn: Callable, tasks: Sequence, *args) -> Iterator[Outcome]:
        from distributed import as_completed

        self.client.run(pin_threads)
        futures = {self.client.submit(fn, task, *args, pure=False): task for task in tasks}
        done = as_completed(futures)
        try:
            for future in done:
                task = futures[future]
                if future.status == "error":
                    yield task, future.exception()
                else:
                    yield task, future.result()
        finally:
            for future in futures:
                future.cancel()
