"""The Robotarium's drive-to-initial-conditions phase (rps V2.0.0 ``Robotarium.initialize``).

On the Robotarium, ``initial_conditions`` are a target: the robots leave their chargers
(a pose drawn from 22 charger slots along the top and bottom edges, facing into the arena)
and drive there with rps's hybrid pose controller (approach, then rotate) filtered by its
unicycle barrier certificate, until every robot is within 0.05 m and 0.2 rad.  A robot
that has made no progress for 150 steps gets a random intermediate waypoint until it has
moved 0.1 m (rps's deadlock breaker).  Steps taken here count as iterations but not as
errors, as in rps.  Every random draw comes from the caller's ``numpy.random.Generator``
(rps uses the global ``random`` and ``numpy.random`` modules).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from gutopt import constants
from gutopt.arena_barrier import start_phase_barrier

if TYPE_CHECKING:
    from gutopt.arena import Arena

__all__ = ["charger_poses", "drive_to_initial_conditions", "random_poses"]

_DEADLOCK_STEPS = 5 * 30
_DEADLOCK_EPSILON = 0.1


def _wrap(a: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.arctan2(np.sin(a), np.cos(a))


def charger_poses(n: int, rng: np.random.Generator) -> NDArray[np.float64]:
    """Draw ``n`` of the 22 charger poses rps V2 starts its robots from.

    Parameters
    ----------
    n : int
        Robots (at most 22).
    rng : numpy.random.Generator
        Source of the draw.

    Returns
    -------
    numpy.ndarray, shape (3, n)
        Poses [m, m, rad]: x on 11 points across ``3.2 - 0.11`` m, y at
        ``+-(2.0 - 0.11) / 2`` m, heading pi/2 at the bottom and -pi/2 at the top.
    """
    width = constants.ARENA_XMAX - constants.ARENA_XMIN - constants.ROBOT_DIAMETER
    height = constants.ARENA_YMAX - constants.ARENA_YMIN - constants.ROBOT_DIAMETER
    xs = np.linspace(-width / 2, width / 2, 11, endpoint=True)
    slots = [
        [x, y, np.pi / 2 if y < 0 else -np.pi / 2] for x in xs for y in (-height / 2, height / 2)
    ]
    if n > len(slots):
        raise ValueError(f"the drive-to-start phase has {len(slots)} chargers, got {n} robots")
    return np.array(slots)[rng.choice(len(slots), size=n, replace=False)].T


def random_poses(
    n: int,
    rng: np.random.Generator,
    spacing: float = 0.5,
    width: float = 3.0,
    height: float = 1.8,
) -> NDArray[np.float64]:
    """Random poses ``spacing`` apart in a centred rectangle (rps's ``generate_random_poses``).

    Parameters
    ----------
    n : int
        Poses.
    rng : numpy.random.Generator
        Source of the draws.
    spacing, width, height : float
        Minimum distance [m] and rectangle size [m].

    Returns
    -------
    numpy.ndarray, shape (3, n)
        Poses [m, m, rad], headings uniform in [-pi, pi).

    Raises
    ------
    ValueError
        If rejection sampling fails within 10,000 draws.
    """
    accepted: list[NDArray[np.float64]] = []
    for _ in range(10_000):
        if len(accepted) == n:
            break
        candidate = (rng.random(2) - 0.5) * np.array([width, height])
        if not accepted or np.all(
            np.linalg.norm(np.array(accepted) - candidate, axis=1) >= spacing
        ):
            accepted.append(candidate)
    if len(accepted) < n:
        raise ValueError(f"could not place {n} poses {spacing} m apart in {width} x {height} m")
    poses = np.zeros((3, n))
    poses[:2] = np.array(accepted).T
    poses[2] = rng.random(n) * 2 * np.pi - np.pi
    return poses


class _HybridPoseController:
    """rps's ``create_pose_controller_hybrid`` as ``initialize`` configures it."""

    def __init__(self) -> None:
        self.gain, self.angular_limit, self.speed = 0.8, np.pi / 3.0, 0.15
        self.position_error, self.position_epsilon, self.rotation_error = 0.05, 0.03, 0.1
        self.approach: NDArray[np.float64] = np.ones(0)

    def _approach(self, dx: NDArray[np.float64], pose: NDArray[np.float64]) -> NDArray[np.float64]:
        c, s = np.cos(pose[2]), np.sin(pose[2])
        v = self.gain * (c * dx[0] + s * dx[1])
        w = (
            self.angular_limit
            * np.arctan2(-s * dx[0] + c * dx[1], c * dx[0] + s * dx[1])
            / (np.pi / 2)
        )
        return np.array([v, w])

    def __call__(
        self,
        states: NDArray[np.float64],
        goals: NDArray[np.float64],
        approach: NDArray[np.float64] | None = None,
    ) -> NDArray[np.float64]:
        n = states.shape[1]
        if approach is None:
            if self.approach.shape[0] != n:
                self.approach = np.ones(n)
            approach = self.approach
        dxu = np.zeros((2, n))
        for i in range(n):
            vec = goals[:2, i] - states[:2, i]
            dist = np.linalg.norm(vec)
            heading_err = _wrap(np.array(goals[2, i] - states[2, i]))
            if approach[i] and dist > self.position_error - self.position_epsilon:
                if dist > self.speed:
                    vec = self.speed * vec / dist
                dxu[:, i] = self._approach(vec, states[:, i])
            elif abs(heading_err) > self.rotation_error:
                approach[i] = 1 if dist > self.position_error else 0
                dxu[:, i] = (0.0, 2.0 * heading_err)
        return dxu


def _at_pose(states: NDArray[np.float64], goals: NDArray[np.float64]) -> NDArray[np.bool_]:
    close = np.linalg.norm(states[:2] - goals[:2], axis=0) <= 0.05
    return close & (np.abs(_wrap(states[2] - goals[2])) <= 0.2)


def _waypoint(x: NDArray[np.float64], rng: np.random.Generator) -> NDArray[np.float64]:
    b = (constants.ARENA_XMIN, constants.ARENA_XMAX, constants.ARENA_YMIN, constants.ARENA_YMAX)
    return np.array(
        [
            rng.uniform(low=min(x[0] + 0.25, b[1]), high=max(x[0] - 0.25, b[0])),
            rng.uniform(low=min(x[1] + 0.25, b[3]), high=max(x[1] - 0.25, b[2])),
            rng.uniform(low=-np.pi, high=np.pi),
        ]
    )


def drive_to_initial_conditions(
    arena: Arena,
    initial_conditions: NDArray[np.float64],
    rng: np.random.Generator,
    max_steps: int = 20_000,
) -> int:
    """Drive ``arena``'s robots to ``initial_conditions`` as rps V2 does; return the steps.

    Parameters
    ----------
    arena : Arena
        Arena in its initialising state (robots at the chargers).
    initial_conditions : numpy.ndarray, shape (3, N)
        Target poses [m, m, rad].
    rng : numpy.random.Generator
        Source of the deadlock waypoints.
    max_steps : int
        Give up after this many steps (rps would loop forever).

    Returns
    -------
    int
        Steps taken.

    Raises
    ------
    RuntimeError
        If the robots are not at their initial conditions after ``max_steps``.
    """
    n = arena.number_of_robots
    controller = _HybridPoseController()
    x = arena.get_poses()
    step = 0
    timers = np.zeros(n, dtype=int)
    last = x.copy()
    waypointing = np.zeros(n, dtype=bool)
    waypoints = random_poses(n, rng, spacing=0.4, width=2.75, height=1.75)
    arena.step()
    taken = 1
    while not _at_pose(x, initial_conditions).all():
        if taken >= max_steps:
            raise RuntimeError(f"robots not at their initial conditions after {max_steps} steps")
        x = arena.get_poses()
        dxu = controller(x, initial_conditions)
        for i in np.flatnonzero(~_at_pose(x, initial_conditions)):
            moved = np.linalg.norm(last[:2, i] - x[:2, i])
            if waypointing[i]:
                dxu[:, i] = controller(x[:, i : i + 1], waypoints[:, i : i + 1])[:, 0]
                if moved > 0.1:
                    waypointing[i] = False
                elif step - timers[i] > _DEADLOCK_STEPS:
                    waypoints[:, i] = _waypoint(x[:, i], rng)
                    timers[i] = step
            elif step - timers[i] > _DEADLOCK_STEPS and moved < _DEADLOCK_EPSILON:
                waypointing[i] = True
                waypoints[:, i] = _waypoint(x[:, i], rng)
                timers[i] = step
            elif (
                moved > _DEADLOCK_EPSILON
                or np.linalg.norm(
                    controller(x[:, i : i + 1], initial_conditions[:, i : i + 1])[:, 0]
                )
                <= 0.1
            ):
                timers[i] = step
                last[:, i] = x[:, i]
        step += 1
        arena.set_velocities(np.arange(n), start_phase_barrier(dxu, x))
        arena.step()
        taken += 1
    return taken
