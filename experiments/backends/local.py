"""Local backend: the calling process, or a pool of worker processes."""

from __future__ import annotations

import multiprocessing
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from typing import Any, TypeVar

from experiments.backends.base import TaskFailed, check_jobs

__all__ = ["LocalBackend"]

T = TypeVar("T")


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
            self._pool = ProcessPoolExecutor(max_workers=self.workers, mp_context=context)
        return self._pool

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
        """Shut the pool down, cancelling queued tasks."""
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def __enter__(self) -> LocalBackend:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


_END: Any = object()
