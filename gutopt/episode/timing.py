"""One stage timer for the closed loop: wall time per stage, lap by lap."""

from __future__ import annotations

import time

from gutopt.episode.result import StageTimings

__all__ = ["StageClock"]


class StageClock:
    """Charge the wall time between consecutive laps to the stage each lap names.

    ``start()`` at the top of a control step, ``lap(stage)`` after each stage (the time
    since the previous lap goes to ``stage``), ``stop()`` at the end (the step's whole time
    goes to :attr:`wall`). Stages are the fields of :class:`StageTimings`.
    """

    def __init__(self) -> None:
        self._totals = dict.fromkeys(StageTimings.STAGES, 0.0)
        self._start = self._last = 0.0
        self.wall = 0.0

    def start(self) -> None:
        """Begin a step."""
        self._start = self._last = time.perf_counter()

    def lap(self, stage: str) -> None:
        """Charge the time since the last lap (or the start) to ``stage``."""
        now = time.perf_counter()
        self._totals[stage] += now - self._last
        self._last = now

    def stop(self) -> None:
        """End a step: its time from :meth:`start` to the last lap is added to :attr:`wall`."""
        self.wall += self._last - self._start

    def timings(self) -> StageTimings:
        """Return the totals so far [s]."""
        return StageTimings(**self._totals)
