"""Keep OSQP's unconditional polish notice out of stdout, and nothing else.

OSQP 1.x (1.1.3 here) prints ``Polishing not needed - no active set detected at optimal
point`` from its C polish routine whenever polishing is on and ADMM ends with an all-zero
dual iterate, even with ``verbose=False``.  In the filter that happens when the nominal
violates a row by less than about ``eps_abs`` (the filter calls OSQP only for an infeasible
nominal): re-filtering a filtered command, or a controller that already respects the rows up
to rounding.  It was seen in a few percent of such calls, in the exact QP, the tightened
re-solve and the relaxed fallback alike; OSQP has no switch for it.

The notice goes through ``PySys_WriteStdout``, i.e. to whatever ``sys.stdout`` is at that
moment, as one ``write`` call.  :data:`quiet_polish_notice` puts a thin stand-in there for
the duration of a solve that drops exactly that line and forwards every other write and
attribute to the real stream, so output of other threads (OSQP releases the GIL while it
solves) is not lost.  Cost: under 1 us per solve.  Nested or concurrent solves install
the stand-in once; it is removed only if it is still in place, so a ``sys.stdout`` set by
someone else meanwhile is left alone.
"""

from __future__ import annotations

import sys
import threading
from types import TracebackType
from typing import Any

__all__ = ["POLISH_NOTICE", "quiet_polish_notice"]

POLISH_NOTICE = "Polishing not needed"
"""Start of the line OSQP prints when polishing finds no active set."""


class _NoticeFilter:
    """``sys.stdout`` stand-in: drops OSQP's polish notice, forwards everything else."""

    def __init__(self, target: Any) -> None:
        self._target = target

    def write(self, text: str) -> int:
        if text.startswith(POLISH_NOTICE) or self._target is None:
            return len(text)
        return self._target.write(text)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._target, name)


class _QuietPolishNotice:
    """Reentrant, thread-safe context manager around OSQP solves (see the module doc)."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._depth = 0
        self._filter: _NoticeFilter | None = None

    def __enter__(self) -> None:
        with self._lock:
            if self._depth == 0:
                self._filter = _NoticeFilter(sys.stdout)
                sys.stdout = self._filter
            self._depth += 1

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        with self._lock:
            self._depth -= 1
            if self._depth == 0 and self._filter is not None:
                if sys.stdout is self._filter:
                    sys.stdout = self._filter._target
                self._filter = None


quiet_polish_notice = _QuietPolishNotice()
"""Use as ``with quiet_polish_notice: solver.solve()``."""
