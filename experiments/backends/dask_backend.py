"""Dask backend: a ``dask.distributed`` scheduler, remote or a LocalCluster on loopback."""

from __future__ import annotations

import logging
from collections.abc import Callable, Iterator, Sequence
from typing import Any, TypeVar

from experiments.backends.base import TaskFailed, check_jobs

__all__ = ["DaskBackend"]

T = TypeVar("T")

_MISSING = (
    "the dask backend needs dask.distributed, which is not installed; "
    "install it with `pip install 'gutopt[dask]'` (or `pip install dask distributed`), "
    "or use --backend local"
)


def _import_distributed() -> Any:
    try:
        import distributed
    except ImportError as exc:
        raise RuntimeError(_MISSING) from exc
    return distributed


class DaskBackend:
    """Run tasks on a Dask cluster.

    Parameters
    ----------
    scheduler : str, optional
        Address of a running scheduler (``"tcp://host:8786"``). Its workers must have
        ``gutopt`` and ``experiments`` importable (same version). Without an address a
        :class:`distributed.LocalCluster` is started on 127.0.0.1 (no dashboard) and shut
        down by :meth:`close`.
    n_workers : int, optional
        Workers of the LocalCluster (default every usable core), one thread each.
    processes : bool
        LocalCluster workers as processes (default) or as threads of this process
        (``False``: fast start, for tests; the episodes hold the GIL, so no speed-up).

    Raises
    ------
    RuntimeError
        If ``dask.distributed`` is not installed, or the scheduler cannot be reached.
    """

    name = "dask"

    def __init__(
        self, scheduler: str | None = None, n_workers: int | None = None, processes: bool = True
    ) -> None:
        distributed = _import_distributed()
        self._cluster = None
        if scheduler is None:
            workers = check_jobs(n_workers)
            self._cluster = distributed.LocalCluster(
                n_workers=workers,
                threads_per_worker=1,
                processes=processes,
                host="127.0.0.1",
                protocol="tcp",
                dashboard_address=None,  # no dashboard; its HTTP routes on a free loopback port
                scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
                silence_logs=logging.WARNING,
            )
            address: Any = self._cluster
        else:
            address = scheduler
        try:
            self._client = distributed.Client(address, timeout="20s")
        except (OSError, TimeoutError) as exc:
            self._close_cluster()
            raise RuntimeError(f"cannot reach the Dask scheduler at {scheduler}: {exc}") from exc
        self.workers = max(len(self._client.scheduler_info().get("workers", {})), 1)
        self._distributed = distributed

    def map_unordered(
        self, function: Callable[[T], Any], items: Sequence[T]
    ) -> Iterator[tuple[T, Any]]:
        """Yield ``(item, function(item))`` in completion order (see :class:`Backend`)."""
        items = list(items)
        if not items:
            return
        futures = self._client.map(function, items, pure=False)
        owner = {future.key: item for future, item in zip(futures, items, strict=True)}
        try:
            for future in self._distributed.as_completed(futures):
                item = owner[future.key]
                if future.status == "error":
                    exc = future.exception()
                    raise TaskFailed(item, exc) from exc
                yield item, future.result()
        finally:
            self._client.cancel(futures)

    def _close_cluster(self) -> None:
        if self._cluster is not None:
            self._cluster.close()
            self._cluster = None

    def close(self) -> None:
        """Close the client, and the LocalCluster if this backend started it."""
        client = getattr(self, "_client", None)
        if client is not None:
            client.close()
            self._client = None
        self._close_cluster()

    def terminate(self) -> None:
        """Stop at once (the same as :meth:`close` here: cancelling is immediate)."""
        self.close()

    def __enter__(self) -> DaskBackend:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
