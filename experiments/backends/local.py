"""Local backend: the calling process, or a pool of worker processes.

Workers never outlive their parent.  Each worker starts a watchdog thread
(:func:`watch_parent`) that ends the worker as soon as the process that started it is gone:
killed by SIGKILL, crashed, or stopped without shutting the pool down.  The pool's queues
(and with them multiprocessing's resource tracker, which exits when its last client does)
go with the workers, so nothing is left running.  :meth:`LocalBackend.terminate` stops the
workers at once (the CLI calls it on SIGTERM and Ctrl-C); :meth:`LocalBackend.close` lets
running tasks finish.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import signal
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from typing import Any, TypeVar

from experiments.backends.base import TaskFailed, check_jobs

__all__ = ["WATCHDOG_PERIOD", "LocalBackend", "watch_parent"]

T = TypeVar("T")

#: How often a worker's watchdog checks that its parent is alive [s].
WATCHDOG_PERIOD = 0.2


def _parent_alive(parent: int) -> bool:
    """Whether the worker still has ``parent`` as its parent process."""
    return os.getppid() == parent  # an orphan is re-parented (to init or a subreaper)


def _worker_init(parent: int) -> None:
    """Pool initializer: leave Ctrl-C to the parent (which stops the pool), watch the parent."""
    with contextlib.suppress(ValueError, OSError):
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    watch_parent(parent)


def watch_parent(parent: int, period: float = WATCHDOG_PERIOD) -> threading.Thread:
    """Start a daemon thread that ends this process when ``parent`` is no longer its parent.

    Started in every worker before any task (the pool's initializer). The worker exits with
    ``os._exit(1)``, without cleanup, because its parent (which would collect the results)
    no longer exists.

    Parameters
    ----------
    parent : int
        Process id of the process that created the pool.
    period : float
        Check interval [s].

    Returns
    -------
    threading.Thread
        The watchdog (for tests).
    """

    def watch() -> None:
        while _parent_alive(parent):
            time.sleep(period)
        os._exit(1)

    thread = threading.Thread(target=watch, name="gutopt-parent-watchdog", daemon=True)
    thread.start()
    return thread


class LocalBackend:
    """Run tasks here (``jobs=1``) or on ``jobs`` local worker processes.

    Parameters
    ----------
    jobs : int, optional
        Worker processes; default every usable core. ``1`` runs in the calling process,
        in order, with no pool (easiest to debug and profile).
    start_method : str
        :mod:`multiprocessing` start method of the pool. ``"spawn"`` (default) starts clean
        interpreters: no state inherited from the parent (threads, open solvers), the same
        behaviour on Linux, macOS and Windows.

    Notes
    -----
    At most ``2 * jobs`` tasks are in flight, so a failure or an interrupt wastes little
    work and memory stays flat for large sweeps.
    """

    name = "local"

    def __init__(self, jobs: int | None = None, start_method: str = "spawn") -> None:
        self.workers = check_jobs(jobs)
        if start_method not in multiprocessing.get_all_start_methods():
            raise ValueError(
                f"start_method must be one of {multiprocessing.get_all_start_methods()}, "
                f"got {start_method!r}"
            )
        self._start_method = start_method
        self._pool: ProcessPoolExecutor | None = None

    def _executor(self) -> ProcessPoolExecutor:
        if self._pool is None:
            context = multiprocessing.get_context(self._start_method)
            self._pool = ProcessPoolExecutor(
                max_workers=self.workers,
                mp_context=context,
                initializer=_worker_init,
                initargs=(os.getpid(),),
            )
        return self._pool

    @property
    def worker_pids(self) -> tuple[int, ...]:
        """Process ids of the pool's live workers (empty without a pool)."""
        if self._pool is None:
            return ()
        processes = getattr(self._pool, "_processes", None) or {}
        return tuple(int(p) for p in processes)

    def map_unordered(
        self, function: Callable[[T], Any], items: Sequence[T]
    ) -> Iterator[tuple[T, Any]]:
        """Yield ``(item, function(item))`` in completion order (see :class:`Backend`)."""
        if self.workers == 1:
            for item in items:
                try:
                    result = function(item)
                except Exception as exc:
                    raise TaskFailed(item, exc) from exc
                yield item, result
            return
        pool = self._executor()
        pending: dict[Future[Any], T] = {}
        queue = iter(items)
        try:
            while True:
                while len(pending) < 2 * self.workers:
                    item = next(queue, _END)
                    if item is _END:
                        break
                    pending[pool.submit(function, item)] = item  # type: ignore[arg-type]
                if not pending:
                    return
                done, _ = wait(pending, return_when=FIRST_COMPLETED)
                for future in done:
                    item = pending.pop(future)
                    exc = future.exception()
                    if exc is not None:
                        raise TaskFailed(item, exc) from exc
                    yield item, future.result()
        finally:
            for future in pending:
                future.cancel()

    def close(self) -> None:
        """Shut the pool down, cancelling queued tasks (running tasks finish first)."""
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def terminate(self) -> None:
        """Stop at once: cancel queued tasks, end the workers (SIGTERM), release the pool."""
        pool, self._pool = self._pool, None
        if pool is None:
            return
        stop = getattr(pool, "terminate_workers", None)  # Python >= 3.14
        if stop is not None:
            stop()
        else:
            for process in list((getattr(pool, "_processes", None) or {}).values()):
                with contextlib.suppress(OSError, AttributeError, ValueError):
                    process.terminate()
        with contextlib.suppress(Exception):  # a broken pool is fine here
            pool.shutdown(wait=True, cancel_futures=True)

    def __enter__(self) -> LocalBackend:
        return self

    def __exit__(self, exc_type: object, *exc: object) -> None:
        if exc_type is None:
            self.close()
        else:  # an error or an interrupt: do not wait for the running tasks
            self.terminate()


_END: Any = object()
