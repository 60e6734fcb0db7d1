"""Execution backends: where the independent episodes of a sweep run.

Every backend maps a picklable function over items and yields ``(item, result)`` pairs
in completion order; a failing item raises :class:`TaskFailed` naming it. The results do
not depend on the backend or the number of workers, because each episode is a
deterministic function of its configuration (the seed is part of it); only the order in
which rows are written and the wall-time columns differ.

* :class:`LocalBackend` -- the calling process (``jobs=1``) or a
  :class:`concurrent.futures.ProcessPoolExecutor`;
* :class:`DaskBackend` -- a ``dask.distributed`` cluster (optional dependency).
"""

from __future__ import annotations

from experiments.backends.base import Backend, TaskFailed, default_jobs
from experiments.backends.dask_backend import DaskBackend
from experiments.backends.local import LocalBackend

__all__ = [
    "BACKENDS",
    "Backend",
    "DaskBackend",
    "LocalBackend",
    "TaskFailed",
    "default_jobs",
    "make_backend",
]

#: Backend names accepted by :func:`make_backend` and ``--backend``.
BACKENDS: tuple[str, ...] = ("local", "dask")


def make_backend(name: str, jobs: int | None = None, scheduler: str | None = None) -> Backend:
    """Build the backend called ``name`` (``"local"`` or ``"dask"``).

    Parameters
    ----------
    name : str
        Backend name (see :data:`BACKENDS`).
    jobs : int, optional
        Worker processes (default: every usable core). For Dask with ``scheduler``, ignored.
    scheduler : str, optional
        Address of a running Dask scheduler, e.g. ``"tcp://10.0.0.5:8786"`` (Dask only).

    Raises
    ------
    ValueError
        For an unknown name, ``jobs < 1``, or a scheduler given to the local backend.
    """
    if name == "local":
        if scheduler is not None:
            raise ValueError("--scheduler needs --backend dask")
        return LocalBackend(jobs)
    if name == "dask":
        return DaskBackend(scheduler=scheduler, n_workers=jobs)
    raise ValueError(f"backend must be one of {list(BACKENDS)}, got {name!r}")
