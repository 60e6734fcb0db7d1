"""Capture bookkeeping of a multi-evader episode: who is captured, when and where."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from gutopt._validation import as_array, check_integer, fail
from gutopt.episode.components import is_captured
from gutopt.episode.config import EpisodeConfig

__all__ = ["CaptureBook"]


class CaptureBook:
    """Per-evader capture state; an evader once captured stays captured.

    Evader ``j`` is captured when the ``capture_pursuers`` pursuers nearest to it meet the
    capture rule of ``config`` (:func:`gutopt.episode.components.is_captured`: all within,
    or the sum or the mean of their distances within, ``config.capture_distance``).

    Parameters
    ----------
    n_evaders : int
        E >= 1.
    config : EpisodeConfig
        Its ``capture_rule`` and ``capture_distance`` are used.
    capture_pursuers : int
        How many of the nearest pursuers take part (>= 1).
    """

    def __init__(self, n_evaders: int, config: EpisodeConfig, capture_pursuers: int = 1) -> None:
        self.n_evaders = check_integer(n_evaders, "n_evaders", minimum=1)
        self.config = config
        self.capture_pursuers = check_integer(capture_pursuers, "capture_pursuers", minimum=1)
        self.captured = np.zeros(self.n_evaders, dtype=bool)
        self.times: list[float | None] = [None] * self.n_evaders
        self.positions = np.full((3, self.n_evaders), np.nan)

    @property
    def all_captured(self) -> bool:
        """Whether every evader is captured."""
        return bool(self.captured.all())

    @property
    def n_captured(self) -> int:
        """Evaders captured so far."""
        return int(np.count_nonzero(self.captured))

    @property
    def time_all_captured(self) -> float | None:
        """Time the last evader was captured [s], ``None`` while one is free."""
        if not self.all_captured:
            return None
        return max(t for t in self.times if t is not None)

    def update(
        self, pursuer_positions: NDArray[np.float64], evader_poses: NDArray[np.float64], time: float
    ) -> list[int]:
        """Test every free evader; return the newly captured ones (ascending).

        Parameters
        ----------
        pursuer_positions : array_like, shape (2, P)
            Pursuer positions [m], P >= ``capture_pursuers``.
        evader_poses : array_like, shape (3, E)
            Evader poses; a captured evader's pose is stored where it was captured.
        time : float
            Episode time [s].
        """
        p = as_array(pursuer_positions, "pursuer_positions", (2, None), nonempty=True)
        e = as_array(evader_poses, "evader_poses", (3, self.n_evaders))
        k = self.capture_pursuers
        if p.shape[1] < k:
            fail("pursuer_positions", f"at least capture_pursuers = {k} pursuers", p.shape[1])
        return self.trusted_update(p, e, time)

    def trusted_update(
        self, pursuer_positions: NDArray[np.float64], evader_poses: NDArray[np.float64], time: float
    ) -> list[int]:
        """:meth:`update` on a closed loop's own arrays, without re-validating them.

        ``pursuer_positions`` (2, P) with P >= ``capture_pursuers`` and ``evader_poses``
        (3, E) must be finite float64 arrays; the same test and bookkeeping as
        :meth:`update` (tested).
        """
        p, e, k = pursuer_positions, evader_poses, self.capture_pursuers
        new: list[int] = []
        for j in np.flatnonzero(~self.captured).tolist():
            d = np.hypot(p[0] - e[0, j], p[1] - e[1, j])
            nearest = np.partition(d, k - 1)[:k] if k < d.size else d
            if is_captured(self.config, nearest):
                self.captured[j] = True
                self.times[j] = float(time)
                self.positions[:, j] = e[:, j]
                new.append(j)
        return new
