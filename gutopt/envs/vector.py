"""Several pursuit-evasion environments stepped together, every stage batched.

:class:`PursuitVectorEnv` holds ``E`` environments of one :class:`~gutopt.envs.PursuitEnvConfig`
as arrays and steps them with array actions; no stage of a step runs once per environment
in the common case:

* the arenas are one :class:`~gutopt.envs.arenas.BatchedArena` (the Robotarium step of
  :class:`gutopt.arena.Arena`, element-wise over the environments, its tallies per
  environment);
* the scripted evaders are one :class:`~gutopt.envs.evaders.BatchedEvader` (each
  environment's policy state and random stream, the heading arithmetic batched);
* with waypoint actions, every environment's robots are planned by **one**
  ``mpc.UnicycleMPC.solve_batch`` call per control step (warm starts keyed by
  ``(environment, robot)``);
* with the filter on, the barrier certificates of all environments are **one**
  block-diagonal QP (:class:`safety.batched.BatchedUnicycleBarrier`: the rows of each
  environment's own filter, pairs only within an environment), answered exactly robot by
  robot where the pair rows do not bind and by the environment's own filter where they do;
* observations, rewards, capture and truncation are array expressions.

Equal to the single environment: environment ``e`` behaves as a
:class:`~gutopt.envs.PursuitParallelEnv` reset with seed ``seed + e`` and given the same
actions. With ``joint_filter=False``, or with one environment, that holds to the bit
(tested: observations, rewards, infos, resets); with the joint filter (the default for
``E >= 2``) each environment's safe commands are its own QP's optimum within the solver's
tolerance (the filter's 1e-6 row tolerance; below 1e-14 in the tests), not the bits of its
own OSQP solve, so rollouts agree with the single environment to rounding over short
horizons and may drift apart over long ones, as two exact solvers' would (tested).

Arrays: actions ``(E, m, 2)``; observations ``(E, m, 4 n + 7)`` float32; rewards ``(E, m)``;
terminated / truncated ``(E,)`` (``m`` agents per environment, in
:attr:`PursuitParallelEnv.possible_agents` order). An environment whose episode ends is
reset at once (its next seed drawn from its own generator, as a seedless single-env reset
does); the step returns the new episode's first observation and puts the last one in
``infos[e]["final_observation"]``. ``infos[e]`` holds, for the episode that stepped (before
any reset), ``time`` [s], ``captured``, ``distances`` (the pursuers' distances to the evader
[m]) and this step's counts: ``violations`` (``boundary``, ``collisions``, ``actuator``),
``filter_fallbacks`` and ``tracking_failures``, as in the single environment's infos.
"""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
from numpy.typing import NDArray

from gutopt import constants
from gutopt._validation import check_flag, check_instance, check_integer, fail
from gutopt.envs.arenas import BatchedArena
from gutopt.envs.config import PursuitEnvConfig
from gutopt.envs.core import CENTRE, POSITION_SCALE
from gutopt.envs.evaders import BatchedEvader
from gutopt.envs.observations import observation_bounds, observations
from gutopt.episode.components import EVADER_PROJECTION_DISTANCE
from gutopt.episode.factory import make_barrier
from gutopt.scenarios import default_scenario, random_scenario
from safety.batched import BatchedUnicycleBarrier

__all__ = ["PursuitVectorEnv"]

_SEED_LIMIT = 2**63 - 1


def _columns(x: NDArray[np.float64]) -> NDArray[np.float64]:
    """(E, k, m) -> (k, E m): every environment's columns side by side, environment-major."""
    return x.transpose(1, 0, 2).reshape(x.shape[1], -1)


class PursuitVectorEnv:
    """``n_envs`` pursuit environments stepped together (module notes).

    Parameters
    ----------
    n_envs : int
        Environments E, >= 1.
    config : PursuitEnvConfig, optional
        Their settings; keyword arguments build one when it is omitted.
    joint_filter : bool
        Filter all environments' commands as one QP
        (:class:`safety.batched.BatchedUnicycleBarrier`; default True, used from two
        environments on). False: each environment's own barrier, one call each (the single
        environment's numbers to the bit, slower).
    **fields
        :class:`PursuitEnvConfig` fields (only without ``config``).

    Attributes
    ----------
    n_envs, n_agents : int
        Environments E and agents m per environment.
    agents : list of str
        The agents of every environment, in the arrays' order (the single env's
        ``possible_agents``).
    observation_space, action_space : gymnasium.spaces.Box
        Of the whole batch: (E, m, 4 n + 7) float32 and (E, m, 2) float32 in [-1, 1].
    single_observation_space, single_action_space : gymnasium.spaces.Box
        Of one agent (the single env's spaces).
    arena : BatchedArena
        Every environment's arena (``arena.poses``: (E, 3, n + 1) [m, m, rad], pursuers
        first, the evader last).
    velocities : numpy.ndarray, shape (E, 2, n + 1)
        The robots' executed planar velocities over the last control step [m/s].
    steps : numpy.ndarray of int, shape (E,)
        Control steps of every environment's episode.
    captured : numpy.ndarray of bool, shape (E,)
        Whether the capture rule holds.
    barriers : list of safety.UnicycleBarrier or None
        Every environment's own filter (None with ``safety_filter=False``).
    joint : safety.batched.BatchedUnicycleBarrier or None
        The joint filter, when it is used.
    """

    def __init__(
        self,
        n_envs: int,
        config: PursuitEnvConfig | None = None,
        *,
        joint_filter: bool = True,
        **fields: Any,
    ) -> None:
        self.n_envs = check_integer(n_envs, "n_envs", minimum=1)
        if config is None:
            config = PursuitEnvConfig(**fields)
        elif fields:
            fail("config", "omitted when fields are given", config, shown=f"with {sorted(fields)}")
        self.config = check_instance(config, "config", PursuitEnvConfig)
        check_flag(joint_filter, "joint_filter")
        E, n, N = self.n_envs, config.n_pursuers, config.n_robots
        self._episode = config.episode_config
        limits = np.full(N, config.pursuer_speed)
        limits[n] = config.evader_speed
        self.max_speed = limits
        self.n_agents = N if config.learn_evader else n
        self.agents = [f"pursuer_{i}" for i in range(n)]
        if config.learn_evader:
            self.agents.append("evader_0")
        self._controlled = np.arange(self.n_agents)
        low, high = observation_bounds(n)
        self.single_observation_space = gymnasium.spaces.Box(low, high, dtype=np.float32)
        self.single_action_space = gymnasium.spaces.Box(-1.0, 1.0, (2,), dtype=np.float32)
        batch = (E, self.n_agents)
        self.observation_space = gymnasium.spaces.Box(
            np.broadcast_to(low, (*batch, low.size)),
            np.broadcast_to(high, (*batch, high.size)),
            dtype=np.float32,
        )
        self.action_space = gymnasium.spaces.Box(-1.0, 1.0, (*batch, 2), dtype=np.float32)
        self.arena = BatchedArena(E, N)
        self.evader = None if config.learn_evader else BatchedEvader(E, self._episode)
        self._rngs = [np.random.default_rng(0) for _ in range(E)]
        self.velocities = np.zeros((E, 2, N))
        self.steps = np.zeros(E, dtype=np.intp)
        self.captured = np.zeros(E, dtype=bool)
        self.barriers = (
            [make_barrier(self._episode) for _ in range(E)] if config.safety_filter else None
        )
        self.joint = (
            BatchedUnicycleBarrier(self.barriers)
            if self.barriers is not None and joint_filter and E > 1
            else None
        )
        self.mpc = None
        if config.action_mode == "waypoint":
            from gutopt.control import MPCTracker  # compiled where a C compiler is found

            self.mpc = MPCTracker(settings=config.mpc_settings()).mpc
        self._ids = [(e, i) for e in range(E) for i in range(self.n_agents)]
        self._seeds: list[np.random.Generator] = []

    # ------------------------------------------------------------------ state
    @property
    def poses(self) -> NDArray[np.float64]:
        """Every robot's pose, (E, 3, n + 1) [m, m, rad] (the arenas' array: do not write)."""
        return self.arena.poses

    def distances(self) -> NDArray[np.float64]:
        """Pursuer-to-evader distances [m], shape (E, n)."""
        n, p = self.config.n_pursuers, self.arena.poses
        return np.hypot(p[:, 0, :n] - p[:, 0, n : n + 1], p[:, 1, :n] - p[:, 1, n : n + 1])

    def _is_captured(self, distances: NDArray[np.float64]) -> NDArray[np.bool_]:
        """:func:`gutopt.episode.components.is_captured` of every row of ``distances``."""
        rule = self.config.capture_rule
        d = distances
        value = d.max(axis=1) if rule == "all" else d.sum(axis=1) if rule == "sum" else d.mean(1)
        return value <= self.config.capture_distance

    @property
    def truncated(self) -> NDArray[np.bool_]:
        """Whether each environment is at its step limit without capture."""
        return ~self.captured & (self.steps >= self.config.max_steps)

    @property
    def done(self) -> NDArray[np.bool_]:
        """Whether each environment's episode is over."""
        return self.captured | (self.steps >= self.config.max_steps)

    # ------------------------------------------------------------------ episodes
    def _reset_one(self, e: int, seed: int) -> None:
        """Start environment ``e``'s episode of ``seed``, as the single env's reset does."""
        pose_seed, evader_seed = np.random.SeedSequence(seed).spawn(2)
        n = self.config.n_pursuers
        if self.config.initial_poses == "paper":
            scenario = default_scenario(n)
        else:
            scenario = random_scenario(n, np.random.default_rng(pose_seed))
        self._rngs[e] = np.random.default_rng(evader_seed)
        if self.evader is not None:
            self.evader.reset(e)
        self.arena.reset(e, scenario.poses())
        self.velocities[e] = 0.0
        self.steps[e] = 0
        self.captured[e] = self._is_captured(self.distances()[e : e + 1])[0]
        if self.mpc is not None:
            self.mpc.reset(self._ids[e * self.n_agents : (e + 1) * self.n_agents])

    def reset(self, seed: int | None = None) -> NDArray[np.float32]:
        """Reset every environment (environment ``e`` with seed ``seed + e``); return obs.

        Without ``seed`` one is drawn from OS entropy. Each environment's later resets (at the
        end of its episodes) draw their seeds from ``numpy.random.default_rng(seed + e)``, as
        the single env's seedless resets after ``reset(seed=seed + e)`` do.
        """
        if seed is None:
            seed = int(np.random.default_rng().integers(0, _SEED_LIMIT - self.n_envs))
        check_integer(seed, "seed", minimum=0)
        self._seeds = [np.random.default_rng(seed + e) for e in range(self.n_envs)]
        for e in range(self.n_envs):
            self._reset_one(e, seed + e)
        return self._observations()

    def _observations(self) -> NDArray[np.float32]:
        """Every environment's observations in one (batched, element-wise) call."""
        fraction = self.steps / self.config.max_steps
        return observations(self.arena.poses, self.velocities, fraction, self._controlled)

    # ------------------------------------------------------------------ commands
    def _agent_commands(
        self, actions: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.intp]]:
        """Every agent's unicycle command (E, 2, m) and each environment's MPC failures."""
        a = np.clip(actions.transpose(0, 2, 1), -1.0, 1.0)  # (E, 2, m)
        limits = self.max_speed[self._controlled]
        if self.mpc is None:
            commands = np.empty_like(a)
            commands[:, 0] = a[:, 0] * limits
            commands[:, 1] = a[:, 1] * constants.MAX_ANGULAR_SPEED
            return commands, np.zeros(self.n_envs, dtype=np.intp)
        E, m = self.n_envs, self.n_agents
        points = CENTRE[:, None] + POSITION_SCALE[:, None] * a  # (E, 2, m)
        states = _columns(self.arena.poses[:, :, :m])
        batch = self.mpc.solve_batch(
            states, _columns(points), ids=self._ids, max_speed=np.tile(limits, E)
        )
        commands = batch.u0.reshape(2, E, m).transpose(1, 0, 2)
        return commands, batch.fallback.reshape(E, m).sum(axis=1)

    def _evader_commands(self, live: NDArray[np.bool_]) -> NDArray[np.float64]:
        """Return the scripted evaders' unicycle commands (E, 2), zero where not ``live``."""
        assert self.evader is not None
        n = self.config.n_pursuers
        envs = np.flatnonzero(live)
        out = np.zeros((self.n_envs, 2))
        if envs.size == 0:
            return out
        poses = self.arena.poses[envs]
        times = self.steps[envs] * constants.DT
        velocity = self.evader.velocities(
            poses[:, :, n], poses[:, :, :n], times, self.arena.box, self._rngs, envs
        )
        # gutopt.unicycle.si_to_uni through the evader's projection point, per environment
        theta = poses[:, 2, n].copy()
        cos, sin = np.cos(theta), np.sin(theta)
        command = np.empty((envs.size, 2))
        np.add(cos * velocity[:, 0], sin * velocity[:, 1], out=command[:, 0])
        np.subtract(cos * velocity[:, 1], sin * velocity[:, 0], out=command[:, 1])
        command[:, 1] /= EVADER_PROJECTION_DISTANCE
        out[envs] = command
        return out

    def _filter(
        self, nominal: NDArray[np.float64], live: NDArray[np.bool_]
    ) -> tuple[NDArray[np.float64], NDArray[np.intp]]:
        """Safe commands (E, 2, N) and each environment's filter fallbacks (0 or 1)."""
        fallbacks = np.zeros(self.n_envs, dtype=np.intp)
        if self.barriers is None:
            return nominal, fallbacks
        poses = self.arena.poses
        if self.joint is not None:
            safe = self.joint(nominal, poses)
            report = self.joint.last_report
            assert report is not None
            return safe, report.fallback_used.astype(np.intp)
        safe = nominal.copy()
        for e in np.flatnonzero(live):
            barrier = self.barriers[e]
            safe[e] = barrier(nominal[e], poses[e])
            assert barrier.last_report is not None
            fallbacks[e] = int(barrier.last_report.fallback_used)
        return safe, fallbacks

    def _rewards(
        self,
        before: NDArray[np.float64],
        after: NDArray[np.float64],
        violations: NDArray[np.intp],
        captured: NDArray[np.bool_],
    ) -> NDArray[np.float64]:
        """:meth:`PursuitSimulation.rewards` of every environment at once, (E, m)."""
        cfg = self.config
        closed = before - after
        penalty = (cfg.violation_penalty * violations.sum(axis=1))[:, None]
        bonus = np.where(captured, cfg.capture_reward, 0.0)[:, None]
        pursuers = cfg.progress_weight * closed - cfg.time_penalty + bonus - penalty
        if not cfg.learn_evader:
            return pursuers
        mean = closed.mean(axis=1)[:, None]
        evader = -cfg.progress_weight * mean + cfg.time_penalty - bonus - penalty
        return np.hstack((pursuers, evader))

    # ------------------------------------------------------------------ step
    def step(
        self, actions: NDArray[np.floating]
    ) -> tuple[
        NDArray[np.float32],
        NDArray[np.float64],
        NDArray[np.bool_],
        NDArray[np.bool_],
        list[dict[str, Any]],
    ]:
        """Apply ``actions`` (E, m, 2) for ``action_repeat`` control steps in every env.

        Returns
        -------
        observations : numpy.ndarray, (E, m, 4 n + 7) float32
            After the step; a finished environment's are its next episode's first.
        rewards : numpy.ndarray, (E, m)
            Summed over the repeats, as in the single env.
        terminated, truncated : numpy.ndarray of bool, (E,)
            Capture; the step limit without capture.
        infos : list of dict
            Per environment (module notes).

        Raises
        ------
        ValueError
            If ``actions`` is not finite numbers of shape (E, m, 2).
        RuntimeError
            Before the first :meth:`reset`.
        """
        if not self._seeds:
            raise RuntimeError("call reset() first")
        a = np.asarray(actions, dtype=float)
        if a.shape != (self.n_envs, self.n_agents, 2) or not np.all(np.isfinite(a)):
            fail(
                "actions",
                f"finite numbers of shape ({self.n_envs}, {self.n_agents}, 2)",
                a,
                shown=f"an array of shape {a.shape}",
            )
        E, m = self.n_envs, self.n_agents
        rewards = np.zeros((E, m))
        counts = np.zeros((E, 5), dtype=np.intp)  # the infos' five counters
        live = np.ones(E, dtype=bool)
        for _ in range(self.config.action_repeat):
            commands, failures = self._agent_commands(a)
            if self.evader is None:
                nominal = commands
            else:
                nominal = np.concatenate((commands, self._evader_commands(live)[:, :, None]), 2)
            safe, fallbacks = self._filter(nominal, live)
            before = self.distances()
            previous = self.arena.poses[:, :2].copy()
            violations = self.arena.step(safe, live)
            after = self.distances()
            moved = (self.arena.poses[:, :2] - previous) / constants.DT
            self.velocities[live] = moved[live]
            self.steps[live] += 1
            self.captured[live] = self._is_captured(after)[live]
            step_rewards = self._rewards(before, after, violations, self.captured)
            rewards[live] += step_rewards[live]
            counts[live, :3] += violations[live]
            counts[live, 3] += fallbacks[live]
            counts[live, 4] += failures[live]
            live &= ~self.done
            if not live.any():
                break
        terminated = self.captured.copy()
        truncated = self.truncated
        obs = self._observations()
        distances = self.distances()
        infos = [self._info(e, counts[e], distances[e]) for e in range(E)]
        done = np.flatnonzero(self.done)
        for e in done:
            infos[e]["final_observation"] = obs[e].copy()
            self._reset_one(int(e), int(self._seeds[e].integers(0, _SEED_LIMIT)))
        if done.size:
            obs = self._observations()
        return obs, rewards, terminated, truncated, infos

    def _info(
        self, e: int, counts: NDArray[np.intp], distances: NDArray[np.float64]
    ) -> dict[str, Any]:
        return {
            "time": int(self.steps[e]) * constants.DT,
            "captured": bool(self.captured[e]),
            "distances": distances,
            "violations": {
                "boundary": int(counts[0]),
                "collisions": int(counts[1]),
                "actuator": int(counts[2]),
            },
            "filter_fallbacks": int(counts[3]),
            "tracking_failures": int(counts[4]),
        }
