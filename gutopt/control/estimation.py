"""Velocity estimation of the evader from its observed positions."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gutopt import constants
from gutopt._validation import as_array, check_positive

__all__ = ["VelocityEstimator"]


class VelocityEstimator:
    """First-order low-pass filter on finite differences of a tracked position.

    ``v_k = v_{k-1} + a (dp_k / dt - v_{k-1})`` with ``a = 1 - exp(-dt / tau)``: the
    estimate lags a true velocity change by about ``tau`` seconds, which is what the
    pursuit GUT's ``estimation_delay`` coefficient models.

    Parameters
    ----------
    time_constant : float
        Filter time constant tau [s]; 0 means the raw one-step finite difference.
    dt : float
        Sampling period [s].
    """

    def __init__(self, time_constant: float = 0.25, dt: float = constants.DT) -> None:
        self.time_constant = check_positive(time_constant, "time_constant", "s", allow_zero=True)
        self.dt = check_positive(dt, "dt", "s")
        tau = self.time_constant
        self._gain = 1.0 if tau == 0.0 else 1.0 - math.exp(-self.dt / tau)
        self._last: NDArray[np.float64] | None = None
        self._velocity = np.zeros(2)

    def reset(self) -> None:
        """Forget the history (the next update returns a zero velocity)."""
        self._last = None
        self._velocity = np.zeros(2)

    @property
    def gain(self) -> float:
        """The filter gain ``a = 1 - exp(-dt / tau)`` (1 for ``tau = 0``)."""
        return self._gain

    @property
    def velocity(self) -> NDArray[np.float64]:
        """The current estimate [m/s], shape (2,)."""
        return self._velocity.copy()

    def trusted_update(self, x: float, y: float) -> None:
        """:meth:`update` with the newest position ``(x, y)`` [m] as two finite floats.

        The closed loop's fast path: nothing is validated or returned; the same operations
        in scalar arithmetic, so the same estimate to the last bit (tested).
        """
        last = self._last
        if last is not None:
            lx, ly = last.tolist()
            vx, vy = self._velocity.tolist()
            dt, gain = self.dt, self._gain
            self._velocity = np.array(
                (vx + gain * ((x - lx) / dt - vx), vy + gain * ((y - ly) / dt - vy))
            )
        self._last = np.array((x, y))

    def update(self, position: ArrayLike) -> NDArray[np.float64]:
        """Feed the newest position [m], shape (2,), and return the estimate [m/s]."""
        p = as_array(position, "position", (2,))
        if self._last is not None:
            raw = (p - self._last) / self.dt
            self._velocity = self._velocity + self._gain * (raw - self._velocity)
        self._last = p
        return self._velocity.copy()
