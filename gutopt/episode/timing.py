"""One stage timer for the closed loop: wall time per stage, lap by lap."""

from __future__ import annotations

import time

from gutopt.episode.result import StageTimings

__all__ = ["StageClock"]


class StageClock:
    """Charge the wall time between consecutive laps to the stage each lap names.

    ``start()`` at the top of a control step, ``lap(stage)`` after each stage (the time
    since the previous lap goes to ``stage``), ``stop()`` at the end. A stage that ran
    elsewhere (one solver call shared by a batch of episodes) is added with
    ``charge(stage, seconds)``, after which ``resume()`` restarts the lap origin. Stages are
    the fields of :class:`StageTimings`; :attr:`wall` is the sum of everything charged.
    """

    def __init__(self) -> None:
        self._totals = dict.fromkeys(StageTimings.STAGES, 0.0)
        self._last = 0.0
        self.wall = 0.0

    def start(self) -> None:
        """Begin a step."""
        self._last = time.perf_counter()

    def lap(self, stage: str) -> None:
        """Charge the time since the last lap (or the start) to ``stage``."""
        now = time.perf_counter()
        elapsed = now - self._last
        self._totals[stage] += elapsed
        self.wall += elapsed
        self._last = now

    def charge(self, stage: str, seconds: float) -> None:
        """Charge ``seconds`` measured elsewhere to ``stage``."""
        self._totals[stage] += seconds
        self.wall += seconds

    def resume(self) -> None:
        """Restart the lap origin (after a pause that belongs to no stage of this step)."""
        self._last = time.perf_counter()

    def stop(self) -> None:
        """End a step (everything is already charged by the laps)."""

    def timings(self) -> StageTimings:
        """Return the totals so far [s]."""
        return StageTimings(**self._totals)
