"""A headless re-creation of the Robotarium simulator (rps V2.0.0 semantics).

:class:`Arena` moves unicycle robots exactly as the public Robotarium simulator
does, with the same method names (``get_poses``, ``set_velocities``, ``step``,
``debug``; ``call_at_scripts_end`` is the older name) and the same call discipline,
so a script written against it runs on the Robotarium by swapping one import.  Unless
``skip_initialization``, the robots first drive from their chargers to
``initial_conditions`` (:mod:`gutopt.arena_init`), as on the Robotarium. Per step:

1. Validate the commanded velocities against the current poses and count
   boundary violations (a centre outside the arena), collisions (pairs whose
   centres, each shifted :data:`~gutopt.constants.COLLISION_OFFSET` forward
   along its heading, are within :data:`~gutopt.constants.COLLISION_DISTANCE`, ``<=``)
   and actuator-limit violations (a commanded wheel speed above
   :data:`~gutopt.constants.MAX_WHEEL_SPEED`).  Two tallies are kept: Arena's own
   (robots, pairs and robots per step; :class:`ArenaReport`) and rps V2's
   (:attr:`Arena.errors`: steps with a robot outside, colliding pairs summed over steps,
   steps with an actuator excess, under rps's keys).  Nothing is counted while
   initialising.
2. Threshold the commands through the wheels: each wheel speed is clipped to
   +-12.5 rad/s and mapped back to (v, omega).
3. Integrate with forward Euler using the old heading, then wrap the heading
   with ``atan2(sin, cos)``.
4. Pace to real time only if ``sim_in_real_time`` (off by default).
"""

from __future__ import annotations

import functools
import math
import time
import warnings
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gutopt import constants
from gutopt._validation import all_finite, check_flag, check_integer, check_positive
from gutopt.arena_init import charger_poses, drive_to_initial_conditions
from gutopt.geometry import ARENA, Box, check_box, wrap_angle
from gutopt.placement import random_initial_poses

__all__ = [
    "RPS_ERROR_KEYS",
    "Arena",
    "ArenaReport",
    "StepViolations",
    "random_initial_poses",
    "threshold_unicycle",
]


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

    @classmethod
    def none(cls) -> StepViolations:
        """Return the counts of a step without a violation (the drive to the start is unchecked)."""
        return cls(boundary=0, collisions=0, actuator=0)


@dataclass(frozen=True)
class ArenaReport:
    """End-of-script summary, as the Robotarium prints it.

    Attributes
    ----------
    iterations : int
        Steps taken.
    time : float
        Simulated time [s], ``iterations * dt``.
    boundary_violations : int
        Sum over steps of robots outside the arena (a hardware run would be rejected).
    collisions : int
        Sum over steps of colliding pairs (a hardware run would be rejected).
    actuator_violations : int
        Sum over steps of robots commanded beyond the wheel limit (a warning only).
    robots_too_close : int
        rps V2's ``robots_too_close``: colliding pairs summed over steps.
    robots_outside_boundaries : int
        rps V2's ``robots_outside_boundaries``: steps with a robot outside the arena.
    exceeded_actuator_limits : int
        rps V2's ``exceeded_actuator_limits``: steps with a wheel-speed excess.
    """

    iterations: int
    time: float
    boundary_violations: int
    collisions: int
    actuator_violations: int
    robots_too_close: int = 0
    robots_outside_boundaries: int = 0
    exceeded_actuator_limits: int = 0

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
        Commanded linear [m/s] and angular [rad/s] velocities.
    wheel_radius, base_length : float
        Wheel radius r [m] and base length L [m].
    max_wheel_speed : float
        Wheel speed limit [rad/s].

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
    # np.clip's value for every number (NaN propagates alike), without its Python wrapper.
    phi_left = np.minimum(np.maximum(phi_left, -max_wheel_speed), max_wheel_speed)
    phi_right = np.minimum(np.maximum(phi_right, -max_wheel_speed), max_wheel_speed)
    applied = np.empty((2, v.shape[0]))
    np.divide(wheel_radius * (phi_left + phi_right), 2.0, out=applied[0])
    np.divide(wheel_radius * (phi_right - phi_left), base_length, out=applied[1])
    return applied, exceeded


def _wheel_map(
    dxu: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.bool_], bool]:
    """:func:`threshold_unicycle` at the default constants, and rps V2's actuator test.

    One pass over the wheel speeds for :meth:`Arena.step`: ``applied`` and ``exceeded`` are
    ``threshold_unicycle(dxu)``'s, the flag is whether rps's ``(1 / (2 r)) (2 v -+ L omega)``
    exceeds ``v_max / r`` for some robot (``_validate``'s rps arithmetic); the same operations
    on the same numbers, on both wheels at once (tested bit for bit).
    """
    if dxu.shape[1] <= _SCALAR_ROBOTS:
        return _wheel_map_scalar(dxu)
    r, base, top = constants.WHEEL_RADIUS, constants.BASE_LENGTH, constants.MAX_WHEEL_SPEED
    two_v = 2.0 * dxu[0]
    turn = base * dxu[1]
    sides = np.empty((2, two_v.shape[0]))  # 2 v - L omega (left), 2 v + L omega (right)
    np.subtract(two_v, turn, out=sides[0])
    np.add(two_v, turn, out=sides[1])
    # rps: (1 / (2 r)) * (2 v -+ L omega) against MAX_LINEAR_SPEED / r
    rps_wheels = np.abs((1 / (2 * r)) * sides)
    excess = True in (rps_wheels > constants.MAX_LINEAR_SPEED / r).ravel().tolist()
    phi = sides / (2.0 * r)
    over = np.abs(phi) > top
    exceeded = over[0] | over[1]
    np.minimum(np.maximum(phi, -top, out=phi), top, out=phi)
    applied = np.empty((2, two_v.shape[0]))
    np.divide(r * (phi[0] + phi[1]), 2.0, out=applied[0])
    np.divide(r * (phi[1] - phi[0]), base, out=applied[1])
    return applied, exceeded, excess


#: Up to this many robots :func:`_wheel_map` runs in Python floats (fewer array calls).
_SCALAR_ROBOTS = 24


def _wheel_map_scalar(
    dxu: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.bool_], bool]:
    """:func:`_wheel_map` robot by robot in Python floats (fewer array calls).

    The same operations, so the same numbers (np.maximum / np.minimum give their second
    argument on ties, as the conditionals here; tested).
    """
    r, base, top = constants.WHEEL_RADIUS, constants.BASE_LENGTH, constants.MAX_WHEEL_SPEED
    half, limit, diameter = 1 / (2 * r), constants.MAX_LINEAR_SPEED / r, 2.0 * r
    bottom = -top
    excess = False
    exceeded, linear, angular = [], [], []
    speeds, turns = dxu.tolist()
    for v, w in zip(speeds, turns, strict=True):
        two_v, turn = 2.0 * v, base * w
        left, right = two_v - turn, two_v + turn
        excess = excess or abs(half * left) > limit or abs(half * right) > limit
        left, right = left / diameter, right / diameter
        exceeded.append(abs(left) > top or abs(right) > top)
        left = left if left > bottom else bottom
        left = left if left < top else top
        right = right if right > bottom else bottom
        right = right if right < top else top
        linear.append(r * (left + right) / 2.0)
        angular.append(r * (right - left) / base)
    # (two lists of floats of one length: a (2, N) float64 array, N = 0 included)
    return np.array((linear, angular)), np.array(exceeded, dtype=bool), excess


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
    """Pairs whose offset centres are within the collision distance (v2 rule, ``<=``)."""
    n = poses.shape[1]
    if n < 2:
        return []
    centres = poses[:2] + constants.COLLISION_OFFSET * np.vstack(
        (np.cos(poses[2]), np.sin(poses[2]))
    )
    diff = centres[:, :, None] - centres[:, None, :]
    dist = np.hypot(diff[0], diff[1])
    i, j = np.nonzero(np.triu(dist <= constants.COLLISION_DISTANCE, k=1))
    return list(zip(i.tolist(), j.tolist(), strict=True))


RPS_ERROR_KEYS: tuple[str, ...] = (
    "robots_too_close",
    "robots_outside_boundaries",
    "exceeded_actuator_limits",
)
"""rps V2.0.0's error keys (``Robotarium._errors``), in its order."""


@functools.lru_cache(maxsize=8)
def _pairs(n: int) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    return np.triu_indices(n, 1)


def _validate(
    poses: NDArray[np.float64],
    velocities: NDArray[np.float64],
    exceeded: NDArray[np.bool_],
    box: Box,
    heading: NDArray[np.float64] | None = None,
    excess: bool | None = None,
) -> tuple[StepViolations, tuple[int, int, int]]:
    """Count this step's violations: Arena's own, and what rps V2's ``_validate`` adds.

    rps's tally is ``(pairs too close, any robot outside, any wheel excess)`` with rps's own
    arithmetic (the norm ``sqrt(dx^2 + dy^2)`` of the offset centres' difference ``<=`` the
    collision diameter; ``(1 / (2 r)) (2 v -+ L omega)`` against ``v_max / r``), so that
    boundary cases count alike.  Arena's pair count uses ``hypot`` (as before), its
    actuator count the wheel map of :func:`threshold_unicycle`.  ``heading`` is
    ``(cos theta, sin theta)`` (2, N) of the poses if the caller has it, ``excess`` rps's actuator
    test (:func:`_wheel_map`'s flag) if the caller has made it.
    """
    x, y = poses[0], poses[1]
    xmin, xmax, ymin, ymax = box.xmin, box.xmax, box.ymin, box.ymax
    xs, ys = x.tolist(), y.tolist()
    # finite poses: Python's comparisons are numpy's
    n_outside = sum(
        1 for a, b in zip(xs, ys, strict=True) if not (xmin <= a <= xmax and ymin <= b <= ymax)
    )
    n = poses.shape[1]
    own_pairs = rps_pairs = 0
    if n > 1:
        i, j = _pairs(n)
        if heading is None:
            heading = np.vstack((np.cos(poses[2]), np.sin(poses[2])))
        if n > _SCALAR_PAIRS or _closest_squared(xs, ys, heading) <= _PRECHECK_SQUARED:
            # the offset centres (x + offset cos, y + offset sin) and their differences
            centres = poses[:2] + constants.COLLISION_OFFSET * heading
            cx, cy = centres[0], centres[1]
            dx = cx[i] - cx[j]
            dy = cy[i] - cy[j]
            distance = np.hypot(dx, dy)
            # rps's sqrt(dx^2 + dy^2) is within a few ulps of hypot: with every pair farther
            # than the collision distance by far more than that, neither rule counts a pair
            if float(distance.min()) <= constants.COLLISION_DISTANCE + _ROUNDING_MARGIN:
                own_pairs = int(np.count_nonzero(distance <= constants.COLLISION_DISTANCE))
                rps_pairs = int(
                    np.count_nonzero(np.sqrt(dx * dx + dy * dy) <= constants.COLLISION_DISTANCE)
                )
    if excess is None:
        r, base = constants.WHEEL_RADIUS, constants.BASE_LENGTH
        half = 1 / (2 * r)
        limit = constants.MAX_LINEAR_SPEED / r
        two_v, turn = 2 * velocities[0], base * velocities[1]
        # (``True in ... .tolist()``: ``.any()`` without a reduction's overhead)
        excess = (
            True in (np.abs(half * (two_v - turn)) > limit).tolist()
            or True in (np.abs(half * (two_v + turn)) > limit).tolist()
        )
    n_exceeded = int(np.count_nonzero(exceeded))
    own = (
        _NO_VIOLATION
        if not (n_outside or own_pairs or n_exceeded)
        else StepViolations(boundary=n_outside, collisions=own_pairs, actuator=n_exceeded)
    )
    return own, (rps_pairs, int(n_outside > 0), int(excess))


_NO_VIOLATION = StepViolations.none()

#: Up to this many robots :func:`_validate` first finds the closest pair in Python floats.
_SCALAR_PAIRS = 10


def _closest_squared(xs: list[float], ys: list[float], heading: NDArray[np.float64]) -> float:
    """Return the smallest squared distance between the offset centres [m^2], in Python floats.

    ``xs``, ``ys`` are the centres' coordinates as lists.  The offset centres are the array
    path's (``p + offset * (cos, sin)``: the same products and sums), their squared
    distances ``dx^2 + dy^2`` within a few ulps of ``hypot(dx, dy)^2``: compared with
    :data:`_PRECHECK_SQUARED`, a pre-check that hands every pair the array path looks at
    (``hypot <= COLLISION_DISTANCE + _ROUNDING_MARGIN``) over to it, with a margin of
    1e-9 m (some 1e-8 relative) against a rounding of some 1e-16.
    """
    offset = constants.COLLISION_OFFSET
    cos, sin = heading.tolist()
    cx = [a + offset * c for a, c in zip(xs, cos, strict=True)]
    cy = [b + offset * s for b, s in zip(ys, sin, strict=True)]
    closest = math.inf
    for k in range(1, len(cx)):
        xk, yk = cx[k], cy[k]
        for m in range(k):
            dx = cx[m] - xk
            dy = cy[m] - yk
            d = dx * dx + dy * dy
            if d < closest:
                closest = d
    return closest


#: Far more than the difference of ``hypot`` and ``sqrt(dx^2 + dy^2)`` near the collision
#: distance [m] (a few 1e-17 m).
_ROUNDING_MARGIN = 1e-9

#: Where the Python pre-check hands over to the exact pair counts [m]: above the array
#: path's own test (``COLLISION_DISTANCE + _ROUNDING_MARGIN``) by another margin, far more
#: than ``math.hypot`` and ``numpy.hypot`` can differ (a few 1e-17 m), so every pair the
#: array path would look at is handed over.
_PRECHECK_DISTANCE = constants.COLLISION_DISTANCE + 2.0 * _ROUNDING_MARGIN
#: The pre-check on squared distances [m^2] (:func:`_closest_squared`).
_PRECHECK_SQUARED = _PRECHECK_DISTANCE * _PRECHECK_DISTANCE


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
        Source of the random initial poses, the charger poses and the deadlock waypoints
        of the drive-to-start phase; required when ``initial_conditions`` is omitted or
        the phase runs.
    box : Box
        Arena limits [m]; the Robotarium's 3.2 m x 2.0 m by default.
    dt : float
        Control period [s].
    skip_initialization : bool
        False (default, as rps V2): the robots start at chargers drawn from ``rng`` and
        drive to ``initial_conditions`` first (:mod:`gutopt.arena_init`; those steps count
        as :attr:`iterations`, not as errors).  True: they start exactly at
        ``initial_conditions``.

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
        *,
        skip_initialization: bool = False,
    ) -> None:
        self.number_of_robots = check_integer(number_of_robots, "number_of_robots", 1, 50)
        self.box = check_box(box)
        self.dt = check_positive(dt, "dt", "s")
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
        check_flag(skip_initialization, "skip_initialization")
        if not skip_initialization and rng is None:
            raise ValueError(
                "the drive-to-initial-conditions phase draws charger poses and waypoints: pass "
                "rng, or skip_initialization=True to start exactly at initial_conditions"
            )
        target = poses.copy()
        if not skip_initialization:
            assert rng is not None
            poses = charger_poses(self.number_of_robots, rng)
        self._poses = poses.copy()
        self._poses[2] = wrap_angle(self._poses[2])
        self._errors: dict[str, int] = {}
        self.initializing = not skip_initialization
        self.initialization_steps = 0
        self._velocities = np.zeros((2, self.number_of_robots))
        self._applied = np.zeros((2, self.number_of_robots))
        self._checked_poses = False
        self.iterations = 0
        self._boundary = 0
        self._collisions = 0
        self._actuator = 0
        self.last_violations = StepViolations.none()
        self.sim_in_real_time = sim_in_real_time
        self._last_wall = time.perf_counter()
        self._view = None
        if show_figure:
            from gutopt.arena_view import ArenaView

            self._view = ArenaView(box, self.number_of_robots)
            self._view.draw(self._poses)
        if self.initializing:
            assert rng is not None
            self.initialization_steps = drive_to_initial_conditions(self, target, rng)
            self.initializing = False

    @property
    def time(self) -> float:
        """Simulated time [s] since the start."""
        return self.iterations * self.dt

    @property
    def applied_velocities(self) -> NDArray[np.float64]:
        """The (v [m/s], omega [rad/s]) the robots executed in the last step, after thresholding."""
        return self._applied.copy()

    def get_poses(self) -> NDArray[np.float64]:
        """Return the current poses, shape (3, N): x [m], y [m], theta [rad].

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
            Linear [m/s] and angular [rad/s] velocity per robot.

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

    def set_all_velocities(self, velocities: NDArray[np.float64]) -> None:
        """Command every robot at once: column ``i`` of ``velocities`` is robot ``i``'s.

        The closed loop's fast path of :meth:`set_velocities` (``ids = 0..N-1``), with the
        same checks on ``velocities``.

        Parameters
        ----------
        velocities : numpy.ndarray, shape (2, N)
            Linear [m/s] and angular [rad/s] velocity per robot.

        Raises
        ------
        ValueError
            On a wrong shape or non-finite velocities.
        """
        vel = np.asarray(velocities, dtype=float)
        if vel.shape != self._velocities.shape:
            raise ValueError(
                f"velocities must have shape {self._velocities.shape}, got {vel.shape}"
            )
        if not all_finite(vel):
            raise ValueError("velocities contain NaN or inf")
        self._velocities[...] = vel

    def step(self, *, heading: NDArray[np.float64] | None = None) -> StepViolations:
        """Advance the simulation by one control period ``dt``.

        Parameters
        ----------
        heading : numpy.ndarray, shape (2, N), optional
            ``(numpy.cos(theta), numpy.sin(theta))`` of the current poses, if the caller has
            computed them already (a closed loop does, for its barrier): they are used as
            given, unchecked, instead of being computed again. Without it, ``step()`` is
            rps's call.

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
        applied, exceeded, excess = _wheel_map(self._velocities)
        theta = poses[2]  # read before row 2 is written (the new angles are a new array)
        if heading is None:
            heading = np.empty((2, theta.shape[0]))
            np.cos(theta, out=heading[0])
            np.sin(theta, out=heading[1])
        if self.initializing:
            violations = StepViolations.none()
        else:
            violations, rps_counts = _validate(
                poses, self._velocities, exceeded, self.box, heading, excess
            )
            if violations is not _NO_VIOLATION:
                self._boundary += violations.boundary
                self._collisions += violations.collisions
                self._actuator += violations.actuator
            if any(rps_counts):
                for key, count in zip(RPS_ERROR_KEYS, rps_counts, strict=True):
                    if count:
                        self._errors[key] = self._errors.get(key, 0) + count
        self.last_violations = violations
        poses[:2] += (self.dt * applied[0]) * heading  # x += dt v cos, y += dt v sin
        # wrap_angle: atan2(sin, cos) of the new angles, written into row 2
        turned = theta + self.dt * applied[1]
        np.arctan2(np.sin(turned), np.cos(turned), out=poses[2])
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

    @property
    def errors(self) -> dict[str, int]:
        """The rps V2 error tally (``Robotarium._errors``): only keys with a nonzero count."""
        return dict(self._errors)

    def report(self) -> ArenaReport:
        """Return the cumulative violation counts so far."""
        return ArenaReport(
            iterations=self.iterations,
            time=self.time,
            boundary_violations=self._boundary,
            collisions=self._collisions,
            actuator_violations=self._actuator,
            robots_too_close=self._errors.get("robots_too_close", 0),
            robots_outside_boundaries=self._errors.get("robots_outside_boundaries", 0),
            exceeded_actuator_limits=self._errors.get("exceeded_actuator_limits", 0),
        )

    def debug(self, strict: bool = False) -> ArenaReport:
        """Finish the run: print rps V2's end-of-script summary and report violations.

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
        hard = report.robots_too_close + report.robots_outside_boundaries
        print(
            f"Your simulation took approximately {self.iterations * self.dt:.2f} real seconds "
            "to execute.\n"
        )
        if hard == 0 and report.exceeded_actuator_limits == 0:
            print(
                "No errors or warnings in your simulation!  "
                "Your script will run on the Robotarium!\n"
            )
        elif hard == 0:
            print("No hard errors detected, your script will run on the Robotarium!\n")
            print(
                f"WARNING: {report.exceeded_actuator_limits} out of {self.iterations} timesteps "
                "had velocity command(s) exceed actuator limits."
            )
        else:
            print("Errors detected, your script will NOT run on the Robotarium!\n")
            for key in RPS_ERROR_KEYS[:2]:
                if self._errors.get(key):
                    print(f"\t {key}: {self._errors[key]}")
        return self._finish(report, strict)

    def call_at_scripts_end(self, strict: bool = False) -> ArenaReport:
        """Older name of :meth:`debug` (rps before V2.0.0)."""
        return self.debug(strict)

    def _finish(self, report: ArenaReport, strict: bool) -> ArenaReport:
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
