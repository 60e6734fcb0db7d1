"""What every execution backend provides."""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator, Sequence
from typing import Any, Protocol, TypeVar

from gutopt._validation import check_integer

__all__ = ["Backend", "TaskFailed", "check_jobs", "default_jobs"]

T = TypeVar("T")


class TaskFailed(RuntimeError):
    """An item's task raised; ``item`` is the item, ``__cause__`` the original exception."""

    def __init__(self, item: object, cause: BaseException) -> None:
        super().__init__(f"task failed for {item!r}: {type(cause).__name__}: {cause}")
        self.item = item


class Backend(Protocol):
    """Runs independent tasks and yields their results as they finish."""

    name: str
    #: Number of workers (for messages).
    workers: int

    def map_unordered(
        self, function: Callable[[T], Any], items: Sequence[T]
    ) -> Iterator[tuple[T, Any]]:
        """Yield ``(item, function(item))`` for every item, in completion order.

        Raises
        ------
        TaskFailed
            When one task raises (remaining tasks are cancelled).
        """
        ...

    def close(self) -> None:
        """Release workers and connections (idempotent)."""
        ...

    def terminate(self) -> None:
        """Stop every worker now, without waiting for running tasks (idempotent)."""
        ...

    def __enter__(self) -> Backend: ...

    def __exit__(self, *exc: object) -> None: ...


def default_jobs() -> int:
    """Usable cores: the process's CPU affinity where the OS reports it, else ``os.cpu_count()``."""
    try:
        return max(len(os.sched_getaffinity(0)), 1)
    except AttributeError:  # not on Linux
        return max(os.cpu_count() or 1, 1)


def check_jobs(jobs: int | None) -> int:
    """Validate a worker count (``None`` means :func:`default_jobs`)."""
    if jobs is None:
        return default_jobs()
    return check_integer(jobs, "jobs", minimum=1)
