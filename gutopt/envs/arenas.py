"""Many Robotarium arenas stepped as one array: :class:`gutopt.arena.Arena`'s step, batched.

:class:`BatchedArena` holds the poses of ``E`` arenas of ``N`` robots (``(E, 3, N)``) and
steps them together with :class:`~gutopt.arena.Arena`'s own arithmetic, element-wise over
the arenas: the validation against the poses before the step (robots outside, colliding
pairs of offset centres, ``<=``; wheel-speed excesses), the thresholding through the wheels
(:func:`gutopt.arena.threshold_unicycle`), forward Euler with the old heading and the
``atan2`` wrap. Each arena's poses, its per-step :class:`~gutopt.arena.StepViolations` and
its tallies (Arena's own and rps V2's :attr:`~gutopt.arena.Arena.errors`) are those of an
:class:`~gutopt.arena.Arena` given the same commands, to the bit (tested). Arenas start
exactly at their initial poses (``skip_initialization``), validated by
:class:`~gutopt.arena.Arena` itself; no drawing, no real-time pacing.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from gutopt import constants
from gutopt.arena import RPS_ERROR_KEYS, Arena, ArenaReport, threshold_unicycle
from gutopt.geometry import ARENA, wrap_angle

__all__ = ["BatchedArena"]


class BatchedArena:
    """``n_arenas`` headless arenas of ``number_of_robots`` robots, stepped together.

    Parameters
    ----------
    n_arenas : int
        Arenas E, >= 1.
    number_of_robots : int
        Robots N per arena (1 to 50).

    Attributes
    ----------
    poses : numpy.ndarray, shape (E, 3, N)
        Current poses [m, m, rad] (read them, never write them).
    iterations : numpy.ndarray of int, shape (E,)
        Steps each arena took since its reset.
    """

    def __init__(self, n_arenas: int, number_of_robots: int) -> None:
        self.n_arenas = int(n_arenas)
        self.number_of_robots = int(number_of_robots)
        self.box = ARENA
        self.dt = constants.DT
        shape = (self.n_arenas, self.number_of_robots)
        self.poses = np.zeros((self.n_arenas, 3, self.number_of_robots))
        self.iterations = np.zeros(self.n_arenas, dtype=np.intp)
        self._own = np.zeros((self.n_arenas, 3), dtype=np.intp)  # boundary, collisions, actuator
        self._rps = np.zeros((self.n_arenas, 3), dtype=np.intp)  # RPS_ERROR_KEYS' order
        self._i, self._j = np.triu_indices(shape[1], 1)

    def reset(self, index: int, initial_conditions: NDArray[np.float64]) -> None:
        """Start arena ``index`` at ``initial_conditions`` (3, N), validated as by Arena.

        Raises
        ------
        ValueError
            As :class:`~gutopt.arena.Arena` does: a wrong shape, poses outside or overlapping.
        """
        arena = Arena(
            self.number_of_robots, initial_conditions=initial_conditions, skip_initialization=True
        )
        self.poses[index] = arena.get_poses()
        self.iterations[index] = 0
        self._own[index] = 0
        self._rps[index] = 0

    def step(self, velocities: NDArray[np.float64], active: NDArray[np.bool_]) -> NDArray[np.intp]:
        """Step the ``active`` arenas with commands ``velocities`` (E, 2, N) [m/s, rad/s].

        Returns
        -------
        numpy.ndarray of int, shape (E, 3)
            Each arena's :class:`~gutopt.arena.StepViolations` of this step as
            ``(boundary, collisions, actuator)`` (zeros for the inactive ones).
        """
        idx = np.flatnonzero(active)
        counts = np.zeros((self.n_arenas, 3), dtype=np.intp)
        if idx.size == 0:
            return counts
        n = self.number_of_robots
        poses = self.poses[idx]  # (a, 3, n), a copy
        vel = np.ascontiguousarray(velocities[idx].transpose(1, 0, 2)).reshape(2, -1)
        applied, exceeded = threshold_unicycle(vel)
        theta = poses[:, 2].reshape(-1)  # contiguous copy, (a n,)
        cos, sin = np.cos(theta), np.sin(theta)
        x, y = poses[:, 0].reshape(-1), poses[:, 1].reshape(-1)
        box = self.box
        outside = ~((x >= box.xmin) & (x <= box.xmax) & (y >= box.ymin) & (y <= box.ymax))
        n_outside = outside.reshape(-1, n).sum(axis=1)
        own_pairs = rps_pairs = np.zeros(idx.size, dtype=np.intp)
        if n > 1:
            cx = (x + constants.COLLISION_OFFSET * cos).reshape(-1, n)
            cy = (y + constants.COLLISION_OFFSET * sin).reshape(-1, n)
            dx = cx[:, self._i] - cx[:, self._j]
            dy = cy[:, self._i] - cy[:, self._j]
            own_pairs = (np.hypot(dx, dy) <= constants.COLLISION_DISTANCE).sum(axis=1)
            rps_pairs = (np.sqrt(dx * dx + dy * dy) <= constants.COLLISION_DISTANCE).sum(axis=1)
        r, base = constants.WHEEL_RADIUS, constants.BASE_LENGTH
        half = 1 / (2 * r)
        limit = constants.MAX_LINEAR_SPEED / r
        two_v, turn = 2 * vel[0], base * vel[1]
        over = (np.abs(half * (two_v - turn)) > limit) | (np.abs(half * (two_v + turn)) > limit)
        excess = over.reshape(-1, n).any(axis=1)
        n_exceeded = exceeded.reshape(-1, n).sum(axis=1)
        own = np.column_stack((n_outside, own_pairs, n_exceeded))
        self._own[idx] += own
        self._rps[idx] += np.column_stack((rps_pairs, n_outside > 0, excess))
        counts[idx] = own
        dt = self.dt
        x += dt * applied[0] * cos
        y += dt * applied[0] * sin
        poses[:, 0] = x.reshape(-1, n)
        poses[:, 1] = y.reshape(-1, n)
        poses[:, 2] = wrap_angle(theta + dt * applied[1]).reshape(-1, n)
        self.poses[idx] = poses
        self.iterations[idx] += 1
        return counts

    def errors(self, index: int) -> dict[str, int]:
        """Arena ``index``'s rps V2 tally, as :attr:`gutopt.arena.Arena.errors`."""
        return {k: int(c) for k, c in zip(RPS_ERROR_KEYS, self._rps[index], strict=True) if c}

    def report(self, index: int) -> ArenaReport:
        """Arena ``index``'s cumulative counts, as :meth:`gutopt.arena.Arena.report`."""
        steps = int(self.iterations[index])
        b, c, a = (int(v) for v in self._own[index])
        too_close, outside, actuator = (int(v) for v in self._rps[index])
        return ArenaReport(
            iterations=steps,
            time=steps * self.dt,
            boundary_violations=b,
            collisions=c,
            actuator_violations=a,
            robots_too_close=too_close,
            robots_outside_boundaries=outside,
            exceeded_actuator_limits=actuator,
        )
