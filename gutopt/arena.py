"""A headless re-creation of the Robotarium simulator (v2 semantics).

:class:`Arena` moves unicycle robots exactly as the public Robotarium simulator
does, with the same method names (``get_poses``, ``set_velocities``, ``step``,
``call_at_scripts_end``) and the same call discipline, so a script written
against it runs on the Robotarium by swapping one import. Per step:

1. Validate the commanded velocities against the current poses and count
   boundary violations (a centre outside the arena), collisions (pairs whose
   centres, each shifted :data:`~gutopt.constants.COLLISION_OFFSET` forward
   along its heading, are closer than :data:`~gutopt.constants.COLLISION_DISTANCE`)
   and actuator-limit violations (a commanded wheel speed above
   :data:`~gutopt.constants.MAX_WHEEL_SPEED`).
2. Threshold the commands through the wheels: each wheel speed is clipped to
   +-12.5 rad/s and mapped back to (v, omega).
3. Integrate with forward Euler using the old heading, then wrap the heading
   with ``atan2(sin, cos)``.
4. Pace to real time only if ``sim_in_real_time`` (off by default).
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gutopt import constants
from gutopt.geometry import ARENA, Box, wrap_angle

__all__ = ["Arena", "ArenaReport", "StepViolations", "random_initial_poses", "threshold_unicycle"]


@dataclass(frozen=True)
class StepViolations:
    """What the validation of one step found (counts, not cumulative).

    Attributes
    ----------
    boundary : int
        Robots whose centre was outside the arena.
    collisions : int
        Robot pairs in collision under the offset-centre rule.
    actuator : int
        Robots with a commanded wheel speed above the limit.
    """

    boundary: int
    collisions: int
    actuator: int


@dataclass(frozen=True)
class ArenaReport:
    """End-of-script summary, as the Robotarium prints it.

    Attributes
    ----------
    iterations : int
        Steps taken.
    time : float
        Simulated time (s), ``iterations * dt``.
    boundary_violations : int
        Sum over steps of robots outside the arena (a hardware run would be rejected).
    collisions : int
        Sum over steps of colliding pairs (a hardware run would be rejected).
    actuator_violations : int
        Sum over steps of robots commanded beyond the wheel limit (a warning only).
    """

    iterations: int
    time: float
    boundary_violations: int
    collisions: int
    actuator_violations: int

    @property
    def accepted(self) -> bool:
        """Whether the Robotarium would accept this run on hardware (no collision, no boundary)."""
        return self.boundary_violations == 0 and self.collisions == 0


def threshold_unicycle(
    dxu: NDArray[np.float64],
    wheel_radius: float = constants.WHEEL_RADIUS,
    base_length: float = constants.BASE_LENGTH,
    max_wheel_speed: float = constants.MAX_WHEEL_SPEED,
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Clip unicycle commands through the differential-drive wheels.

    Parameters
    ----------
    dxu : numpy.ndarray, shape (2, N)
        Commanded linear (m/s) and angular (rad/s) velocities.
    wheel_radius, base_length : float
        Wheel radius r (m) and base length L (m).
    max_wheel_speed : float
        Wheel speed limit (rad/s).

    Returns
    -------
    applied : numpy.ndarray, shape (2, N)
        The (v, omega) the robots actually execute.
    exceeded : numpy.ndarray of bool, shape (N,)
        Robots whose commanded wheel speed exceeded the limit.
    """
    v, w = dxu[0], dxu[1]
    phi_left = (2.0 * v - base_length * w) / (2.0 * wheel_radius)
    phi_right = (2.0 * v + base_length * w) / (2.0 * wheel_radius)
    exceeded = (np.abs(phi_left) > max_wheel_speed) | (np.abs(phi_right) > max_wheel_speed)
    phi_left = np.clip(phi_left, -max_wheel_speed, max_wheel_speed)
    phi_right = np.clip(phi_right, -max_wheel_speed, max_wheel_speed)
    applied = np.vstack(
        (
            wheel_radius * (phi_left + phi_right) / 2.0,
            wheel_radius * (phi_right - phi_left) / base_length,
        )
    )
    return applied, exceeded


def _check_poses(poses: NDArray[np.float64], box: Box, name: str) -> None:
    """Raise ValueError unless ``poses`` are finite, inside ``box`` and not overlapping."""
    if poses.ndim != 2 or poses.shape[0] != 3 or poses.shape[1] < 1:
        raise ValueError(f"{name} must have shape (3, N) with N >= 1, got {poses.shape}")
    if not np.all(np.isfinite(poses)):
        raise ValueError(f"{name} contains NaN or inf")
    outside = np.flatnonzero(~box.contains(poses[:2]))
    if outside.size:
        raise ValueError(f"{name}: robots {outside.tolist()} start outside the arena {box}")
    pairs = _colliding_pairs(poses)
    if pairs:
        raise ValueError(f"{name}: robots overlap at start (pairs {pairs})")


def _colliding_pairs(poses: NDArray[np.float64]) -> list[tuple[int, int]]:
    """Pairs whose offset centres are closer than the collision distance (v2 rule)."""
    n = poses.shape[1]
    if n < 2:
        return []
    centres = poses[:2] + constants.COLLISION_OFFSET * np.vstack(
        (np.cos(poses[2]), np.sin(poses[2]))
    )
    diff = centres[:, :, None] - centres[:, None, :]
    dist = np.hypot(diff[0], diff[1])
    i, j = np.nonzero(np.triu(dist < constants.COLLISION_DISTANCE, k=1))
    return list(zip(i.tolist(), j.tolist(), strict=True))


class Arena:
    """Robotarium-faithful simulator of unicycle robots (headless, unpaced by default).

    Parameters
    ----------
    number_of_robots : int
        Robots N (1 to 50, the Robotarium's maximum).
    initial_conditions : array_like, shape (3, N), optional
        Initial poses (x [m], y [m], theta [rad]). Must lie inside the arena and not
        overlap. If omitted, random valid poses are drawn from ``rng``.
    show_figure : bool
        Draw the robots live with matplotlib (see :mod:`gutopt.arena_view`).
    sim_in_real_time : bool
        Pace each step to ``dt`` of wall time, as the Robotarium's simulator does by default.
    rng : numpy.random.Generator, optional
        Source of the random initial poses; required when ``initial_conditions`` is omitted.
    box : Box
        Arena limits (m); the Robotarium's 3.2 m x 2.0 m by default.
    dt : float
        Control period (s).

    Notes
    -----
    As on the Robotarium, ``get_poses`` must be called exactly once before each
    ``step``; breaking that discipline raises :class:`RuntimeError` here just as it
    would make a hardware submission fail.
    """

    def __init__(
        self,
        number_of_robots: int,
        initial_conditions: ArrayLike | None = None,
        show_figure: bool = False,
        sim_in_real_time: bool = False,
        rng: np.random.Generator | None = None,
        box: Box = ARENA,
        dt: float = constants.DT,
    ) -> None:
        if not isinstance(number_of_robots, int | np.integer) or not 1 <= number_of_robots <= 50:
            raise ValueError(
                f"number_of_robots must be an integer in [1, 50], got {number_of_robots}"
            )
        if not np.isfinite(dt) or dt <= 0.0:
            raise ValueError(f"dt must be a positive number of seconds, got {dt}")
        self.number_of_robots = int(number_of_robots)
        self.box = box
        self.dt = float(dt)
        if initial_conditions is None:
            if rng is None:
                raise ValueError("initial_conditions omitted: pass rng to draw random valid poses")
            poses = random_initial_poses(self.number_of_robots, rng, box=box)
        else:
            poses = np.array(initial_conditions, dtype=float)
            if poses.shape != (3, self.number_of_robots):
                raise ValueError(
                    f"initial_conditions must have shape (3, {self.number_of_robots}), "
                    f"got {poses.shape}"
                )
        _check_poses(poses, box, "initial_conditions")
        self._poses = poses.copy()
        self._poses[2] = wrap_angle(self._poses[2])
        self._velocities = np.zeros((2, self.number_of_robots))
        self._applied = np.zeros((2, self.number_of_robots))
        self._checked_poses = False
        self.iterations = 0
        self._boundary = 0
        self._collisions = 0
        self._actuator = 0
        self.last_violations = StepViolations(0, 0, 0)
        self.sim_in_real_time = sim_in_real_time
        self._last_wall = time.perf_counter()
        self._view = None
        if show_figure:
            from gutopt.arena_view import ArenaView

            self._view = ArenaView(box, self.number_of_robots)
            self._view.draw(self._poses)

    @property
    def time(self) -> float:
        """Simulated time (s) since the start."""
        return self.iterations * self.dt

    @property
    def applied_velocities(self) -> NDArray[np.float64]:
        """The (v [m/s], omega [rad/s]) the robots executed in the last step, after thresholding."""
        return self._applied.copy()

    def get_poses(self) -> NDArray[np.float64]:
        """Return the current poses, shape (3, N): x (m), y (m), theta (rad).

        Raises
        ------
        RuntimeError
            If called twice without a ``step`` in between (as on the Robotarium).
        """
        if self._checked_poses:
            raise RuntimeError("get_poses() may be called only once per step()")
        self._checked_poses = True
        return self._poses.copy()

    def set_velocities(self, ids: ArrayLike, velocities: ArrayLike) -> None:
        """Command unicycle velocities for the given robots.

        Parameters
        ----------
        ids : array_like of int
            Robot indices the columns of ``velocities`` belong to.
        velocities : array_like, shape (2, len(ids))
            Linear (m/s) and angular (rad/s) velocity per robot.

        Raises
        ------
        ValueError
            On wrong shapes, unknown or repeated ids, or non-finite velocities.
        """
        idx = np.atleast_1d(np.asarray(ids))
        if idx.ndim != 1 or not np.issubdtype(idx.dtype, np.integer):
            raise ValueError(f"ids must be a 1-d sequence of integers, got {ids!r}")
        if idx.size and (idx.min() < 0 or idx.max() >= self.number_of_robots):
            raise ValueError(
                f"ids must lie in [0, {self.number_of_robots - 1}], got {idx.tolist()}"
            )
        if np.unique(idx).size != idx.size:
            raise ValueError(f"ids must not repeat, got {idx.tolist()}")
        vel = np.asarray(velocities, dtype=float)
        if vel.shape != (2, idx.size):
            raise ValueError(f"velocities must have shape (2, {idx.size}), got {vel.shape}")
        if not np.all(np.isfinite(vel)):
            raise ValueError("velocities contain NaN or inf")
        self._velocities[:, idx] = vel

    def step(self) -> StepViolations:
        """Advance the simulation by one control period ``dt``.

        Returns
        -------
        StepViolations
            What the pre-step validation counted (also accumulated for the report).

        Raises
        ------
        RuntimeError
            If ``get_poses`` was not called since the previous step.
        """
        if not self._checked_poses:
            raise RuntimeError("call get_poses() before each step(), as on the Robotarium")
        self._checked_poses = False
        poses = self._poses
        applied, exceeded = threshold_unicycle(self._velocities)
        violations = StepViolations(
            boundary=int(np.count_nonzero(~self.box.contains(poses[:2]))),
            collisions=len(_colliding_pairs(poses)),
            actuator=int(np.count_nonzero(exceeded)),
        )
        self._boundary += violations.boundary
        self._collisions += violations.collisions
        self._actuator += violations.actuator
        self.last_violations = violations
        theta = poses[2].copy()
        poses[0] += self.dt * applied[0] * np.cos(theta)
        poses[1] += self.dt * applied[0] * np.sin(theta)
        poses[2] = wrap_angle(theta + self.dt * applied[1])
        self._applied = applied
        self.iterations += 1
        if self._view is not None:
            self._view.draw(poses)
        if self.sim_in_real_time:
            remaining = self.dt - (time.perf_counter() - self._last_wall)
            if remaining > 0.0:
                time.sleep(remaining)
            self._last_wall = time.perf_counter()
        return violations

    def report(self) -> ArenaReport:
        """Return the cumulative violation counts so far."""
        return ArenaReport(
            iterations=self.iterations,
            time=self.time,
            boundary_violations=self._boundary,
            collisions=self._collisions,
            actuator_violations=self._actuator,
        )

    def call_at_scripts_end(self, strict: bool = False) -> ArenaReport:
        """Finish the run and report violations, as the Robotarium does.

        Parameters
        ----------
        strict : bool
            Raise :class:`RuntimeError` on collisions or boundary violations (the
            Robotarium rejects such a hardware submission); otherwise warn.

        Returns
        -------
        ArenaReport
        """
        report = self.report()
        if not report.accepted:
            message = (
                f"{report.collisions} collisions and {report.boundary_violations} boundary "
                f"violations in {report.iterations} steps: the Robotarium would reject this run"
            )
            if strict:
                raise RuntimeError(message)
            warnings.warn(message, RuntimeWarning, stacklevel=2)
        if report.actuator_violations:
            warnings.warn(
                f"{report.actuator_violations} actuator-limit violations (wheel speed > "
                f"{constants.MAX_WHEEL_SPEED} rad/s) were clipped",
                RuntimeWarning,
                stacklevel=2,
            )
        return report


def random_initial_poses(
    n: int,
    rng: np.random.Generator,
    box: Box = ARENA,
    spacing: float = 0.3,
    margin: float = 0.2,
    max_tries: int = 10_000,
) -> NDArray[np.float64]:
    """Draw random, well-separated poses inside the arena.

    Parameters
    ----------
    n : int
        Number of robots.
    rng : numpy.random.Generator
        Source of randomness.
    box : Box
        Arena (m).
    spacing : float
        Minimum distance between any two centres (m).
    margin : float
        Minimum distance from a centre to the walls (m).
    max_tries : int
        Rejection-sampling budget.

    Returns
    -------
    numpy.ndarray, shape (3, n)
        Poses (m, m, rad); headings uniform in [-pi, pi).

    Raises
    ------
    ValueError
        If ``n`` robots cannot be placed with that spacing within ``max_tries`` draws.
    """
    inner = box.shrink(margin)
    points: list[NDArray[np.float64]] = []
    for _ in range(max_tries):
        if len(points) == n:
            break
        p = rng.uniform((inner.xmin, inner.ymin), (inner.xmax, inner.ymax))
        if all(np.hypot(*(p - q)) >= spacing for q in points):
            points.append(p)
    if len(points) < n:
        raise ValueError(f"could not place {n} robots {spacing} m apart in {inner}")
    xy = np.array(points).T
    theta = rng.uniform(-np.pi, np.pi, size=n)
    return np.vstack((xy, theta))
