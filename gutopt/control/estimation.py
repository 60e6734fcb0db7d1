"""Velocity estimation of the evader from its observed positions."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gutopt import constants

__all__ = ["VelocityEstimator"]


class VelocityEstimator:
    """First-order low-pass filter on finite differences of a tracked position.

    ``v_k = v_{k-1} + a (dp_k / dt - v_{k-1})`` with ``a = 1 - exp(-dt / tau)``: the
    estimate lags a true velocity change by about ``tau`` seconds, which is what the
    pursuit GUT's ``estimation_delay`` coefficient models.

    Parameters
    ----------
    time_constant : float
        Filter time constant tau (s); 0 means the raw one-step finite difference.
    dt : float
        Sampling period (s).
    """

    def __init__(self, time_constant: float = 0.25, dt: float = constants.DT) -> None:
        if not math.isfinite(time_constant) or time_constant < 0.0:
            raise ValueError(f"time_constant must be >= 0 s, got {time_constant}")
        if not math.isfinite(dt) or dt <= 0.0:
            raise ValueError(f"dt must be > 0 s, got {dt}")
        self.time_constant = time_constant
        self.dt = dt
        self._gain = 1.0 if time_constant == 0.0 else 1.0 - math.exp(-dt / time_constant)
        self._last: NDArray[np.float64] | None = None
        self._velocity = np.zeros(2)

    def reset(self) -> None:
        """Forget the history (the next update returns a zero velocity)."""
        self._last = None
        self._velocity = np.zeros(2)

    @property
    def velocity(self) -> NDArray[np.float64]:
        """The current estimate (m/s), shape (2,)."""
        return self._velocity.copy()

    def update(self, position: ArrayLike) -> NDArray[np.float64]:
        """Feed the newest position (m), shape (2,), and return the estimate (m/s)."""
        p = np.array(position, dtype=float).reshape(2)
        if not np.all(np.isfinite(p)):
            raise ValueError(f"position must be finite, got {p}")
        if self._last is not None:
            raw = (p - self._last) / self.dt
            self._velocity = self._velocity + self._gain * (raw - self._velocity)
        self._last = p
        return self._velocity.copy()
