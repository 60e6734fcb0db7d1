"""The per-environment state of the pursuit-evasion environment, apart from its solvers.

:class:`PursuitSimulation` holds what one environment owns: the arena, the scripted
evader and its random stream, the step counter, the last distances. It turns actions into
nominal commands and applies safe commands, but never calls a solver itself: the MPC
(waypoint actions) and the barrier filter are called by the single environment
(:class:`gutopt.envs.pursuit.PursuitParallelEnv`) that steps it. The vector env
(:class:`gutopt.envs.vector.PursuitVectorEnv`) keeps the same state as arrays of all its
environments instead (the same arithmetic, element-wise; tested to the bit). Robots are
ordered pursuers first, the evader last.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from gutopt import constants
from gutopt._validation import check_instance, fail
from gutopt.arena import Arena, StepViolations
from gutopt.envs.config import PursuitEnvConfig
from gutopt.episode.components import EVADER_PROJECTION_DISTANCE, is_captured, make_evader
from gutopt.geometry import ARENA
from gutopt.scenarios import Scenario, default_scenario, random_scenario
from gutopt.unicycle import si_to_uni

__all__ = ["PursuitSimulation", "StepOutcome"]

#: Position scale of the observations [m]: the arena's half extents (x, y).
POSITION_SCALE = np.array([ARENA.width / 2.0, ARENA.height / 2.0])
#: Centre of the arena [m].
CENTRE = np.array([(ARENA.xmin + ARENA.xmax) / 2.0, (ARENA.ymin + ARENA.ymax) / 2.0])


@dataclass(frozen=True)
class StepOutcome:
    """What one control step did.

    Attributes
    ----------
    distances_before, distances_after : numpy.ndarray, shape (n_pursuers,)
        Pursuer-to-evader distances before and after the step [m].
    violations : StepViolations
        What the arena's validation counted in the step.
    captured : bool
        Whether the capture rule holds after the step.
    """

    distances_before: NDArray[np.float64]
    distances_after: NDArray[np.float64]
    violations: StepViolations
    captured: bool


class PursuitSimulation:
    """One pursuit-evasion arena: poses, the scripted evader, counters (no solver calls).

    Parameters
    ----------
    config : PursuitEnvConfig
        The environment's settings.
    """

    def __init__(self, config: PursuitEnvConfig) -> None:
        self.config = config
        self._episode = config.episode_config
        n = config.n_pursuers
        limits = np.full(config.n_robots, config.pursuer_speed)
        limits[n] = config.evader_speed
        #: Each robot's top speed in the game [m/s], pursuers first.
        self.max_speed = limits
        self.evader = None if config.learn_evader else make_evader(self._episode)
        self.arena: Arena | None = None
        self.poses = np.zeros((3, config.n_robots))
        self.velocities = np.zeros((2, config.n_robots))
        self.steps = 0
        self.captured = False
        self._rng = np.random.default_rng(0)
        self._ids = np.arange(config.n_robots)

    # ------------------------------------------------------------------ episode
    def reset(self, seed: int, scenario: Scenario | None = None) -> None:
        """Start a new episode whose every random draw derives from ``seed`` (>= 0).

        One :class:`numpy.random.SeedSequence` is split into the initial poses' and the
        evader's streams, as in :class:`~gutopt.episode.PursuitEpisode`. ``scenario``
        replaces the configured initial poses (its pursuer count must match).
        """
        pose_seed, evader_seed = np.random.SeedSequence(seed).spawn(2)
        n = self.config.n_pursuers
        if scenario is not None:
            check_instance(scenario, "scenario", Scenario, "a gutopt.scenarios.Scenario")
            if scenario.n_pursuers != n:
                fail("scenario", f"a scenario of {n} pursuers", scenario)
        elif self.config.initial_poses == "paper":
            scenario = default_scenario(n)
        else:
            scenario = random_scenario(n, np.random.default_rng(pose_seed))
        self._rng = np.random.default_rng(evader_seed)
        if self.evader is not None:
            self.evader.reset()
        self.arena = Arena(
            self.config.n_robots, initial_conditions=scenario.poses(), skip_initialization=True
        )
        self.poses = self.arena.get_poses()
        self.velocities = np.zeros((2, self.config.n_robots))
        self.steps = 0
        self.captured = is_captured(self._episode, self.distances)

    @property
    def time(self) -> float:
        """Simulated time since the reset [s]."""
        return self.steps * constants.DT

    @property
    def truncated(self) -> bool:
        """Whether the step limit is reached without capture."""
        return not self.captured and self.steps >= self.config.max_steps

    @property
    def done(self) -> bool:
        """Whether the episode is over (captured or at the step limit)."""
        return self.captured or self.steps >= self.config.max_steps

    @property
    def distances(self) -> NDArray[np.float64]:
        """Pursuer-to-evader distances [m], shape (n_pursuers,)."""
        n = self.config.n_pursuers
        return np.hypot(*(self.poses[:2, :n] - self.poses[:2, n : n + 1]))

    # ------------------------------------------------------------------ actions
    @property
    def controlled(self) -> NDArray[np.intp]:
        """Robot indices the agents drive: the pursuers, and the evader if it learns."""
        m = self.config.n_robots if self.config.learn_evader else self.config.n_pursuers
        return self._ids[:m]

    def velocity_commands(self, actions: NDArray[np.float64]) -> NDArray[np.float64]:
        """Unicycle commands (2 x m) of normalised velocity actions (2 x m, in [-1, 1]).

        ``v = a_0 * max_speed``, ``omega = a_1 * MAX_ANGULAR_SPEED``; actions are clipped
        into [-1, 1] first.
        """
        a = np.clip(actions, -1.0, 1.0)
        limits = self.max_speed[self.controlled]
        return np.vstack((a[0] * limits, a[1] * constants.MAX_ANGULAR_SPEED))

    def waypoints(self, actions: NDArray[np.float64]) -> NDArray[np.float64]:
        """Arena points [m] (2 x m) of normalised waypoint actions (clipped into [-1, 1])."""
        return CENTRE[:, None] + POSITION_SCALE[:, None] * np.clip(actions, -1.0, 1.0)

    def tracking_problem(
        self, actions: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Return what the MPC needs for waypoint actions: poses, points [m], speeds [m/s]."""
        idx = self.controlled
        return self.poses[:, idx], self.waypoints(actions), self.max_speed[idx]

    def scripted_evader_command(self) -> NDArray[np.float64]:
        """Return the scripted evader's unicycle command (2 x 1), as in the episodes."""
        assert self.evader is not None
        n, poses = self.config.n_pursuers, self.poses
        assert self.arena is not None
        velocity = self.evader.velocity(
            poses[:, n], poses[:, :n], self.time, self.arena.box, self._rng
        )
        return si_to_uni(velocity.reshape(2, 1), poses[:, n : n + 1], EVADER_PROJECTION_DISTANCE)

    def nominal(self, agent_commands: NDArray[np.float64]) -> NDArray[np.float64]:
        """Every robot's nominal command (2 x N): the agents', then the scripted evader's."""
        if self.evader is None:
            return agent_commands
        return np.hstack((agent_commands, self.scripted_evader_command()))

    # ------------------------------------------------------------------ step
    def rewards(self, outcome: StepOutcome) -> NDArray[np.float64]:
        """Every agent's reward of one control step (pursuers, then a learnt evader).

        See :mod:`gutopt.envs.pursuit` ("Rewards") for the terms.
        """
        cfg = self.config
        closed = outcome.distances_before - outcome.distances_after
        v = outcome.violations
        penalty = cfg.violation_penalty * (v.boundary + v.collisions + v.actuator)
        bonus = cfg.capture_reward if outcome.captured else 0.0
        pursuers = cfg.progress_weight * closed - cfg.time_penalty + bonus - penalty
        if not cfg.learn_evader:
            return pursuers
        evader = -cfg.progress_weight * float(closed.mean()) + cfg.time_penalty - bonus - penalty
        return np.append(pursuers, evader)

    def advance(self, commands: NDArray[np.float64]) -> StepOutcome:
        """Send every robot's command (2 x N) to the arena, step it, test capture."""
        assert self.arena is not None and not self.done
        before = self.distances
        previous = self.poses
        self.arena.set_velocities(self._ids, commands)
        violations = self.arena.step()
        self.poses = self.arena.get_poses()
        self.velocities = (self.poses[:2] - previous[:2]) / constants.DT
        self.steps += 1
        after = self.distances
        self.captured = is_captured(self._episode, after)
        return StepOutcome(
            distances_before=before,
            distances_after=after,
            violations=violations,
            captured=self.captured,
        )
