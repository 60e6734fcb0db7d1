"""Several pursuit-evasion environments stepped together, the MPC batched over all robots.

:class:`PursuitVectorEnv` holds ``E`` :class:`~gutopt.envs.core.PursuitSimulation` s of one
:class:`~gutopt.envs.PursuitEnvConfig` and steps them with array actions. With waypoint
actions, every environment's robots are planned by **one** ``mpc.UnicycleMPC.solve_many``
call per control step (warm starts keyed by ``(environment, robot)``); each environment
keeps its own barrier filter (one QP per environment: the filter's public API solves one
arena at a time) and its own arena, evader and random streams. Environment ``e`` behaves
exactly as a :class:`~gutopt.envs.PursuitParallelEnv` reset with seed ``seed + e`` and
given the same actions (tested), so a vectorised rollout is a batch of single-env rollouts.

Arrays: actions ``(E, m, 2)``; observations ``(E, m, 4 n + 7)`` float32; rewards ``(E, m)``;
terminated / truncated ``(E,)`` (``m`` agents per environment, in
:attr:`PursuitParallelEnv.possible_agents` order). An environment whose episode ends is
reset at once (its next seed drawn from its own generator, as a seedless single-env reset
does); the step returns the new episode's first observation and puts the last one in
``infos[e]["final_observation"]``. ``infos[e]`` holds, for the episode that stepped (before
any reset), ``time`` [s], ``captured``, ``distances`` (the pursuers' distances to the evader
[m]) and this step's counts: ``violations`` (``boundary``, ``collisions``, ``actuator``),
``filter_fallbacks`` and ``tracking_failures``, as in the single environment's infos.

Why the filters are not one QP: the barrier certificate of every environment would be one
block-diagonal QP, but one OSQP solve of it is not the separate solves (its iterations and
stopping test are shared), so environment ``e`` would no longer be the single environment;
each environment keeps its own persistent-workspace barrier instead. The MPC's problems are
independent per robot in :meth:`mpc.UnicycleMPC.solve_many`, so batching them changes no
number.
"""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
from numpy.typing import NDArray

from gutopt._validation import check_instance, check_integer, fail
from gutopt.envs.config import PursuitEnvConfig
from gutopt.envs.core import PursuitSimulation
from gutopt.envs.observations import observation_bounds, observations
from gutopt.episode.factory import make_barrier

__all__ = ["PursuitVectorEnv"]

_SEED_LIMIT = 2**63 - 1


class PursuitVectorEnv:
    """``n_envs`` pursuit environments stepped together (module notes).

    Parameters
    ----------
    n_envs : int
        Environments E, >= 1.
    config : PursuitEnvConfig, optional
        Their settings; keyword arguments build one when it is omitted.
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
    sims : list of PursuitSimulation
        Every environment's state (poses, steps, capture).
    """

    def __init__(self, n_envs: int, config: PursuitEnvConfig | None = None, **fields: Any) -> None:
        self.n_envs = check_integer(n_envs, "n_envs", minimum=1)
        if config is None:
            config = PursuitEnvConfig(**fields)
        elif fields:
            fail("config", "omitted when fields are given", config, shown=f"with {sorted(fields)}")
        self.config = check_instance(config, "config", PursuitEnvConfig)
        self.sims = [PursuitSimulation(config) for _ in range(self.n_envs)]
        self.n_agents = len(self.sims[0].controlled)
        self.agents = [f"pursuer_{i}" for i in range(config.n_pursuers)]
        if config.learn_evader:
            self.agents.append("evader_0")
        low, high = observation_bounds(config.n_pursuers)
        self.single_observation_space = gymnasium.spaces.Box(low, high, dtype=np.float32)
        self.single_action_space = gymnasium.spaces.Box(-1.0, 1.0, (2,), dtype=np.float32)
        batch = (self.n_envs, self.n_agents)
        self.observation_space = gymnasium.spaces.Box(
            np.broadcast_to(low, (*batch, low.size)),
            np.broadcast_to(high, (*batch, high.size)),
            dtype=np.float32,
        )
        self.action_space = gymnasium.spaces.Box(-1.0, 1.0, (*batch, 2), dtype=np.float32)
        self.barriers = (
            [make_barrier(config.episode_config) for _ in range(self.n_envs)]
            if config.safety_filter
            else None
        )
        self.mpc = None
        if config.action_mode == "waypoint":
            from gutopt.control import MPCTracker  # compiled where a C compiler is found

            self.mpc = MPCTracker(settings=config.mpc_settings()).mpc
        self._seeds: list[np.random.Generator] = []

    def _ids(self, e: int) -> list[tuple[int, int]]:
        return [(e, i) for i in range(self.n_agents)]

    def _reset_one(self, e: int, seed: int) -> None:
        self.sims[e].reset(seed)
        if self.mpc is not None:
            self.mpc.reset(self._ids(e))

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
        sims = self.sims
        return observations(
            np.stack([s.poses for s in sims]),
            np.stack([s.velocities for s in sims]),
            np.array([s.steps for s in sims]) / self.config.max_steps,
            sims[0].controlled,
        )

    def _commands(
        self, actions: NDArray[np.float64]
    ) -> tuple[list[NDArray[np.float64]], NDArray[np.intp]]:
        """Every environment's agent commands, and its MPC failures (one batched MPC call)."""
        if self.mpc is None:
            commands = [s.velocity_commands(actions[e].T) for e, s in enumerate(self.sims)]
            return commands, np.zeros(self.n_envs, dtype=np.intp)
        from mpc import Reference

        problems = [s.tracking_problem(actions[e].T) for e, s in enumerate(self.sims)]
        states = np.hstack([p[0] for p in problems])
        refs = [Reference.point(point) for p in problems for point in p[1].T]
        speeds = np.concatenate([p[2] for p in problems])
        ids = [i for e in range(self.n_envs) for i in self._ids(e)]
        plans = self.mpc.solve_many(states, refs, ids=ids, max_speed=speeds)
        u = np.column_stack([plan.u0 for plan in plans])
        failed = np.array([not plan.solved for plan in plans]).reshape(self.n_envs, -1)
        m = self.n_agents
        commands = [u[:, e * m : (e + 1) * m] for e in range(self.n_envs)]
        return commands, failed.sum(axis=1)

    @staticmethod
    def _info(sim: PursuitSimulation, counts: NDArray[np.intp]) -> dict[str, Any]:
        return {
            "time": sim.time,
            "captured": sim.captured,
            "distances": sim.distances.copy(),
            "violations": {
                "boundary": int(counts[0]),
                "collisions": int(counts[1]),
                "actuator": int(counts[2]),
            },
            "filter_fallbacks": int(counts[3]),
            "tracking_failures": int(counts[4]),
        }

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
        rewards = np.zeros((self.n_envs, self.n_agents))
        counts = np.zeros((self.n_envs, 5), dtype=np.intp)  # the infos' five counters
        live = [True] * self.n_envs
        for _ in range(self.config.action_repeat):
            commands, failures = self._commands(a)
            for e, sim in enumerate(self.sims):
                if not live[e]:
                    continue
                nominal = sim.nominal(commands[e])
                if self.barriers is None:
                    safe = nominal
                else:
                    safe = self.barriers[e](nominal, sim.poses)
                    counts[e, 3] += int(self.barriers[e].last_report.fallback_used)
                outcome = sim.advance(safe)
                rewards[e] += sim.rewards(outcome)
                v = outcome.violations
                counts[e, :3] += (v.boundary, v.collisions, v.actuator)
                counts[e, 4] += failures[e]
                live[e] = not sim.done
            if not any(live):
                break
        terminated = np.array([s.captured for s in self.sims])
        truncated = np.array([s.truncated for s in self.sims])
        obs = self._observations()
        infos = [self._info(sim, row) for sim, row in zip(self.sims, counts, strict=True)]
        for e, sim in enumerate(self.sims):
            if sim.done:
                infos[e]["final_observation"] = obs[e].copy()
                self._reset_one(e, int(self._seeds[e].integers(0, _SEED_LIMIT)))
        if any(s.steps == 0 for s in self.sims):
            obs = self._observations()
        return obs, rewards, terminated, truncated, infos
