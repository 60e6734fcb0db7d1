"""A batch's compiled solve split over threads, each thread with its own instance of the library.

CasADi releases Python's GIL while it evaluates a function, so two threads can solve two
parts of a batch at once.  The compiled solver keeps working memory in static variables
of its shared library, so two threads must not run one loaded library: evaluating it
concurrently gave wrong numbers (and CasADi's own ``Function.map(..., "thread")`` of a
compiled solver aborted).  Each thread therefore gets its own instance: a copy of the
library file loaded on its own (:func:`mpc.codegen.load_instances`; a distinct file is a
distinct ``dlopen`` handle with its own static memory).

:class:`ThreadedWorkspace` looks like a :class:`mpc.workspace.Workspace` of the whole batch
(the same ``inputs`` / ``outputs`` / ``output_buffer`` arrays, one row per robot): robots
are split into contiguous row blocks, block ``t`` evaluated by instance ``t`` through a
workspace bound to those rows, block 0 in the calling thread and the others in persistent
worker threads.  Every robot's problem is solved by the same code on the same numbers as
in one serial call, so the answers are the same to the last bit (tested).

Worth it where a core is idle (one episode, a controller on a workstation); in a sweep
whose processes already use every core, the threads only compete with each other.
"""

from __future__ import annotations

from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor

import casadi as ca

from mpc.workspace import Workspace, _column_arrays

__all__ = ["AnyWorkspace", "ThreadedWorkspace", "split", "worker_pool"]


def split(m: int, parts: int) -> list[tuple[int, int]]:
    """Return ``min(parts, m)`` contiguous ``(start, stop)`` row blocks covering ``0..m``.

    The first ``m % parts`` blocks get one row more than the others.
    """
    if m < 1 or parts < 1:
        raise ValueError(f"m and parts must be >= 1, got m={m}, parts={parts}")
    parts = min(parts, m)
    size, extra = divmod(m, parts)
    blocks, start = [], 0
    for t in range(parts):
        stop = start + size + (t < extra)
        blocks.append((start, stop))
        start = stop
    return blocks


def worker_pool(blocks: int) -> ThreadPoolExecutor:
    """Return the worker threads for ``blocks`` row blocks (block 0 runs in the caller)."""
    return ThreadPoolExecutor(max_workers=max(1, blocks - 1), thread_name_prefix="mpc-block")


class ThreadedWorkspace:
    """The fused solver of M robots, evaluated in row blocks by several library instances.

    Parameters
    ----------
    instances : sequence of casadi.Function
        The one-robot function, once per thread, each from its own loaded library.
    m : int
        Robots in the batch (M >= 2); ``min(len(instances), m)`` threads are used.
    pool : concurrent.futures.ThreadPoolExecutor, optional
        The worker threads to use (shared, e.g. by one MPC's workspaces of every batch size;
        the caller shuts it down); None: the workspace starts and owns its own.

    Attributes
    ----------
    inputs, outputs, output_buffer
        As for :class:`mpc.workspace.Workspace` of the mapped function over M robots.
    blocks : list of (int, int)
        The row blocks, one per thread.
    """

    def __init__(
        self, instances: Sequence[ca.Function], m: int, pool: ThreadPoolExecutor | None = None
    ) -> None:
        if len(instances) < 1:
            raise ValueError("instances must hold at least one casadi.Function")
        self.instances = list(instances)
        self.m = m
        first = self.instances[0]
        # Input / output i of one robot is (rows, columns): mapped over M robots it is
        # (rows, columns * M), stored as a (columns * M, rows) array (Workspace's layout);
        # robots start..stop are its rows columns * start .. columns * stop.
        ins = [first.size_in(i) for i in range(first.n_in())]
        outs = [first.size_out(i) for i in range(first.n_out())]
        _, self.inputs = _column_arrays([(r, c * m) for r, c in ins])
        self.output_buffer, self.outputs = _column_arrays([(r, c * m) for r, c in outs])
        self.blocks = split(m, len(self.instances))

        def rows(arrays: list, sizes: list[tuple[int, int]], start: int, stop: int) -> list:
            return [a[c * start : c * stop] for a, (_, c) in zip(arrays, sizes, strict=True)]

        self._parts = [
            Workspace(
                function.map(stop - start) if stop - start > 1 else function,
                (rows(self.inputs, ins, start, stop), rows(self.outputs, outs, start, stop)),
            )
            for function, (start, stop) in zip(self.instances, self.blocks, strict=False)
        ]
        self._owns_pool = pool is None
        self._pool = pool or worker_pool(len(self._parts))

    def __reduce__(self) -> tuple[type[ThreadedWorkspace], tuple[list[ca.Function], int]]:
        """Pickle as the instances and M; unpickling binds fresh arrays and threads."""
        return (ThreadedWorkspace, (self.instances, self.m))

    def __call__(self) -> bool:
        """Evaluate every block on the current inputs; True if every block succeeded.

        A block that fails (or a pool that cannot run, e.g. at interpreter exit) makes the
        whole call False, as one failed serial evaluation would; the blocks that were
        started are always waited for, so no thread writes the arrays after the return.
        """
        futures, here = [], [self._parts[0]]
        for part in self._parts[1:]:
            try:
                futures.append(self._pool.submit(part))
            except RuntimeError:  # the pool is shut down: this thread evaluates the block
                here.append(part)
        ok = all([part() for part in here])  # (every block is evaluated: no short circuit)
        for future in futures:
            ok = bool(future.result()) and ok  # Workspace.__call__ returns, never raises
        return ok

    def stats(self) -> dict[str, object]:
        """Empty: compiled functions record no statistics."""
        return {}

    def close(self) -> None:
        """Stop the worker threads it owns (also done when it is garbage-collected)."""
        if self._owns_pool:
            self._pool.shutdown(wait=True)

    def __del__(self) -> None:
        if getattr(self, "_owns_pool", False):
            self._pool.shutdown(wait=False)


AnyWorkspace = Workspace | ThreadedWorkspace
"""What a solver call runs on: one workspace, or a threaded one (the same interface)."""
