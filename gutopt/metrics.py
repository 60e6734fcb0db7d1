"""Per-robot energy and distance accounting for an episode."""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from gutopt import constants

__all__ = ["EnergyMeter", "RobotEnergy", "pair_distances", "pairwise_min_distance"]


@dataclass(frozen=True)
class RobotEnergy:
    """Energy figures of one robot over an episode.

    Attributes
    ----------
    path_length : float
        Distance travelled by the robot's centre [m].
    actuation_energy : float
        Integral of ``v**2 + (L * omega / 2)**2`` over time [m^2/s]: proportional to the
        wheels' kinetic effort, ``(r**2 / 2) * (phi_L**2 + phi_R**2)``.
    """

    path_length: float
    actuation_energy: float


class EnergyMeter:
    """Accumulate path length and actuation energy for N robots.

    Parameters
    ----------
    initial_poses : numpy.ndarray, shape (3, N)
        Poses at the start [m, m, rad].
    dt : float
        Control period [s].
    base_length : float
        Wheel base L [m].
    """

    def __init__(
        self,
        initial_poses: NDArray[np.float64],
        dt: float = constants.DT,
        base_length: float = constants.BASE_LENGTH,
    ) -> None:
        self._last_xy = np.array(initial_poses[:2], dtype=float)
        self._path = np.zeros(self._last_xy.shape[1])
        self._energy = np.zeros(self._last_xy.shape[1])
        self._dt = dt
        self._half_base = base_length / 2.0
        self._weights = np.array([[1.0], [self._half_base]])

    def update(self, poses: NDArray[np.float64], applied: NDArray[np.float64]) -> None:
        """Add one step: the new poses (3 x N) and the applied (v, omega) that produced them."""
        xy = poses[:2]
        step = xy - self._last_xy
        self._path += np.hypot(step[0], step[1])
        self._last_xy = np.array(xy, dtype=float)
        # dt (v^2 + (L omega / 2)^2), both rows at once: (v, L omega / 2) squared
        effort = applied * self._weights
        effort *= effort
        self._energy += self._dt * (effort[0] + effort[1])

    def results(self) -> tuple[RobotEnergy, ...]:
        """One :class:`RobotEnergy` per robot."""
        return tuple(
            RobotEnergy(path_length=float(p), actuation_energy=float(e))
            for p, e in zip(self._path, self._energy, strict=True)
        )


def pairwise_min_distance(xy: NDArray[np.float64]) -> float:
    """Smallest distance between any two of the points [m]; ``inf`` for fewer than two.

    Parameters
    ----------
    xy : numpy.ndarray, shape (2, N)
        Positions [m] (finite).
    """
    if xy.shape[1] < 2:
        return float("inf")
    distances = pair_distances(xy)
    # min of finite floats in Python: numpy's value, without a reduction's overhead (on a
    # few numbers; numpy's reduction beyond)
    return min(distances.tolist()) if distances.size <= 32 else float(distances.min())


def pair_distances(xy: NDArray[np.float64]) -> NDArray[np.float64]:
    """Distance [m] of every pair ``i < j`` of the points, in ``numpy.triu_indices`` order.

    Parameters
    ----------
    xy : numpy.ndarray, shape (2, N)
        Positions [m] (finite).

    Returns
    -------
    numpy.ndarray, shape (N (N - 1) / 2,)
        ``hypot(x[i] - x[j], y[i] - y[j])`` for ``i, j = numpy.triu_indices(N, 1)``.
    """
    i, j = _pairs(xy.shape[1])
    x, y = xy[0], xy[1]
    return np.hypot(x[i] - x[j], y[i] - y[j])


@functools.lru_cache(maxsize=16)
def _pairs(n: int) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """Return the indices ``i < j`` of every pair of ``n`` points (cached; read-only)."""
    i, j = np.triu_indices(n, 1)
    i.setflags(write=False)
    j.setflags(write=False)
    return i, j
