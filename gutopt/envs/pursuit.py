"""The PettingZoo ``ParallelEnv`` of pursuit-evasion on the Robotarium-faithful arena.

Built from the library's public components: :class:`gutopt.arena.Arena`
(``skip_initialization``), the episodes' barrier (:func:`gutopt.episode.factory.make_barrier`:
the Robotarium's certificate with per-robot speed rows and exact wheel rows), the MPC
tracker (:class:`gutopt.control.MPCTracker`) for waypoint actions, the scripted evader
policies and the capture rule of :mod:`gutopt.episode.components`.

Agents, actions, observations, rewards
--------------------------------------
* Agents: ``"pursuer_0"`` ... ``"pursuer_{n-1}"``, and ``"evader_0"`` with
  ``learn_evader=True`` (otherwise the evader follows ``config.evader``, as in the episodes).
* Actions: ``Box(-1, 1, (2,), float32)``. ``"velocity"``: ``(v / v_max, omega / omega_max)``
  with ``v_max`` the robot's top speed in the game and ``omega_max`` = 3.64 rad/s;
  ``"waypoint"``: a point of the arena (-1 and +1 are the walls) that the robot's MPC
  tracks at its top speed. An action is held for ``action_repeat`` control steps.
* Safety: with ``safety_filter`` (default) every robot's command passes the barrier
  certificate together, every control step, as on the Robotarium; without it commands go
  to the arena as they are, which thresholds the wheels and counts the violations.
* Observations: :mod:`gutopt.envs.observations` (relative positions and velocities,
  normalised; float32, ``4 n + 7`` entries); ``state()`` is the global state.
* Rewards, per control step, summed over the repeats (:class:`~gutopt.envs.PursuitEnvConfig`
  holds the weights): a pursuer gets ``progress_weight * (d_before - d_after)`` (the metres
  it closed on the evader) ``- time_penalty``, plus ``capture_reward`` at capture; a learnt
  evader gets ``progress_weight * mean(d_after - d_before) + time_penalty``, minus
  ``capture_reward`` at capture. Every agent loses ``violation_penalty`` per violation the
  arena counts (a robot outside, a colliding pair, a wheel-speed excess).
* Termination: the capture rule (``capture_rule``, ``capture_distance``) holds for every
  agent at once; truncation: ``max_steps`` control steps without capture. Then
  :attr:`agents` is empty.
* Infos per agent: ``time`` [s], ``captured``, ``distance`` (a pursuer's distance to the
  evader [m]), ``violations`` (the arena's counts in this environment step: ``boundary``,
  ``collisions``, ``actuator``), ``filter_fallbacks`` (control steps whose filter used its
  fallback), ``filter_correction`` (largest change the filter made to a command, m/s of the
  projection point; 0 with the filter off), ``tracking_failures`` (MPC fallbacks).
* Seeding: ``reset(seed=s)`` starts the episode of seed ``s`` (initial poses and the evader's
  draws from one ``SeedSequence(s)``, as in :class:`~gutopt.episode.PursuitEpisode`) and
  seeds the generator later seedless resets draw their episode seeds from.
"""

from __future__ import annotations

from typing import Any, ClassVar

import gymnasium
import numpy as np
from numpy.typing import NDArray
from pettingzoo import ParallelEnv

from gutopt._validation import check_instance, fail
from gutopt.envs.config import PursuitEnvConfig
from gutopt.envs.core import PursuitSimulation
from gutopt.envs.observations import observation_bounds, observations, state, state_bounds
from gutopt.envs.render import RENDER_MODES, ArenaPicture
from gutopt.episode.factory import make_barrier

__all__ = ["PursuitParallelEnv"]

_SEED_LIMIT = 2**63 - 1


class PursuitParallelEnv(ParallelEnv):
    """Pursuers (and optionally the evader) as PettingZoo agents on the Robotarium arena.

    Parameters
    ----------
    config : PursuitEnvConfig, optional
        The settings; keyword arguments build one when it is omitted.
    render_mode : str or None
        ``None``, ``"rgb_array"`` (``render()`` returns an H x W x 3 uint8 image) or
        ``"human"`` (a matplotlib window, redrawn every step).
    **fields
        :class:`PursuitEnvConfig` fields (only without ``config``).
    """

    metadata: ClassVar[dict[str, Any]] = {
        "name": "pursuit_v0",
        "render_modes": list(RENDER_MODES),
        "render_fps": 30,
        "is_parallelizable": True,
    }

    def __init__(
        self,
        config: PursuitEnvConfig | None = None,
        render_mode: str | None = None,
        **fields: Any,
    ) -> None:
        if config is None:
            config = PursuitEnvConfig(**fields)
        elif fields:
            fail("config", "omitted when fields are given", config, shown=f"with {sorted(fields)}")
        self.config = check_instance(config, "config", PursuitEnvConfig)
        if render_mode is not None and render_mode not in RENDER_MODES:
            fail("render_mode", f"None or one of {RENDER_MODES}", render_mode)
        self.render_mode = render_mode
        n = config.n_pursuers
        self.possible_agents = [f"pursuer_{i}" for i in range(n)]
        if config.learn_evader:
            self.possible_agents.append("evader_0")
        self.agents: list[str] = []
        self.sim = PursuitSimulation(config)
        low, high = observation_bounds(n)
        self._observation_spaces = {
            a: gymnasium.spaces.Box(low, high, dtype=np.float32) for a in self.possible_agents
        }
        self._action_spaces = {
            a: gymnasium.spaces.Box(-1.0, 1.0, (2,), dtype=np.float32) for a in self.possible_agents
        }
        s_low, s_high = state_bounds(config.n_robots)
        self.state_space = gymnasium.spaces.Box(s_low, s_high, dtype=np.float32)
        self.barrier = make_barrier(config.episode_config) if config.safety_filter else None
        self.tracker = None
        if config.action_mode == "waypoint":
            from gutopt.control import MPCTracker  # CasADi, only for waypoint actions

            self.tracker = MPCTracker(settings=config.mpc_settings())
        self._seeds: np.random.Generator | None = None
        self._picture: ArenaPicture | None = None
        self._waypoints: NDArray[np.float64] | None = None

    # ------------------------------------------------------------------ spaces
    def observation_space(self, agent: str) -> gymnasium.spaces.Box:
        """Return the agent's observation space (the same object on every call)."""
        return self._observation_spaces[agent]

    def action_space(self, agent: str) -> gymnasium.spaces.Box:
        """Return the agent's action space (the same object on every call)."""
        return self._action_spaces[agent]

    # ------------------------------------------------------------------ episode
    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, NDArray[np.float32]], dict[str, dict[str, Any]]]:
        """Start an episode; return every agent's observation and info.

        Parameters
        ----------
        seed : int, optional
            Episode seed (>= 0); without it the next seed is drawn from the generator the
            last seeded reset created (from OS entropy if there was none).
        options : dict, optional
            ``{"scenario": gutopt.scenarios.Scenario(...)}`` starts at those poses instead
            of the configured ones; other keys are ignored.
        """
        if seed is not None:
            if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
                fail("seed", "None or an integer >= 0", seed)
            self._seeds = np.random.default_rng(int(seed))
            episode_seed = int(seed)
        else:
            if self._seeds is None:
                self._seeds = np.random.default_rng()
            episode_seed = int(self._seeds.integers(0, _SEED_LIMIT))
        scenario = (options or {}).get("scenario")
        self.sim.reset(episode_seed, scenario)
        if self.tracker is not None:
            self.tracker.reset()
        self.agents = list(self.possible_agents)
        self._waypoints = None
        zero = {"boundary": 0, "collisions": 0, "actuator": 0}
        infos = self._infos(zero, 0, 0.0, 0)
        if self.render_mode == "human":
            self.render()
        return self._observations(), infos

    def step(
        self, actions: dict[str, Any]
    ) -> tuple[
        dict[str, NDArray[np.float32]],
        dict[str, float],
        dict[str, bool],
        dict[str, bool],
        dict[str, dict[str, Any]],
    ]:
        """Apply one action per live agent for ``action_repeat`` control steps.

        Raises
        ------
        ValueError
            If an agent's action is missing, unknown or not two finite numbers.
        RuntimeError
            If the episode is over (call :meth:`reset`).
        """
        if not self.agents:
            raise RuntimeError("the episode is over (or was never started): call reset()")
        a = self._action_matrix(actions)
        cfg = self.config
        rewards = np.zeros(len(self.agents))
        counts = {"boundary": 0, "collisions": 0, "actuator": 0}
        fallbacks = tracking = 0
        correction = 0.0
        for _ in range(cfg.action_repeat):
            commands, failures = self._agent_commands(a)
            tracking += failures
            nominal = self.sim.nominal(commands)
            if self.barrier is not None:
                safe = self.barrier(nominal, self.sim.poses)
                report = self.barrier.last_report
                fallbacks += int(report.fallback_used)
                correction = max(correction, report.max_correction)
            else:
                safe = nominal
            outcome = self.sim.advance(safe)
            rewards += self.sim.rewards(outcome)
            v = outcome.violations
            counts["boundary"] += v.boundary
            counts["collisions"] += v.collisions
            counts["actuator"] += v.actuator
            if self.sim.done:
                break
        agents = self.agents
        obs = self._observations()
        infos = self._infos(counts, fallbacks, correction, tracking)
        reward = {agent: float(r) for agent, r in zip(agents, rewards, strict=True)}
        terminated = dict.fromkeys(agents, self.sim.captured)
        truncated = dict.fromkeys(agents, self.sim.truncated)
        if self.sim.done:
            self.agents = []
        if self.render_mode == "human":
            self.render()
        return obs, reward, terminated, truncated, infos

    # ------------------------------------------------------------------ pieces
    def _action_matrix(self, actions: dict[str, Any]) -> NDArray[np.float64]:
        if not isinstance(actions, dict):
            fail("actions", "a dict agent -> action", actions)
        unknown = sorted(set(actions) - set(self.agents))
        missing = [a for a in self.agents if a not in actions]
        if unknown or missing:
            fail(
                "actions",
                f"one action for each live agent {self.agents}",
                actions,
                shown=f"missing {missing}, unknown {unknown}",
            )
        a = np.empty((2, len(self.agents)))
        for j, agent in enumerate(self.agents):
            value = np.asarray(actions[agent], dtype=float)
            if value.shape != (2,) or not np.all(np.isfinite(value)):
                fail(f"actions[{agent!r}]", "two finite numbers in [-1, 1]", actions[agent])
            a[:, j] = value
        return a

    def _agent_commands(self, a: NDArray[np.float64]) -> tuple[NDArray[np.float64], int]:
        """Return the agents' unicycle commands (2 x m) and the MPC's failures this step."""
        if self.tracker is None:
            return self.sim.velocity_commands(a), 0
        poses, points, speeds = self.sim.tracking_problem(a)
        self._waypoints = points
        commands = self.tracker.track(poses, points, speeds)
        return commands, int(self.tracker.last_failures)

    def _observations(self) -> dict[str, NDArray[np.float32]]:
        sim = self.sim
        fraction = sim.steps / self.config.max_steps
        rows = observations(sim.poses, sim.velocities, fraction, sim.controlled)
        return {agent: rows[j] for j, agent in enumerate(self.possible_agents)}

    def _infos(
        self, counts: dict[str, int], fallbacks: int, correction: float, tracking: int
    ) -> dict[str, dict[str, Any]]:
        sim = self.sim
        distances = sim.distances
        infos = {}
        for j, agent in enumerate(self.possible_agents):
            info: dict[str, Any] = {
                "time": sim.time,
                "captured": sim.captured,
                "violations": dict(counts),
                "filter_fallbacks": fallbacks,
                "filter_correction": float(correction),
                "tracking_failures": tracking,
            }
            if j < self.config.n_pursuers:
                info["distance"] = float(distances[j])
            infos[agent] = info
        return infos

    def state(self) -> NDArray[np.float32]:
        """Return the global state (:mod:`gutopt.envs.observations`)."""
        sim = self.sim
        return state(sim.poses, sim.velocities, sim.steps / self.config.max_steps)

    # ------------------------------------------------------------------ rendering
    def render(self) -> NDArray[np.uint8] | None:
        """Draw the arena (see ``render_mode``); ``None`` without a render mode or in "human"."""
        if self.render_mode is None:
            gymnasium.logger.warn("render() called without a render_mode; nothing drawn")
            return None
        if self._picture is None:
            self._picture = ArenaPicture(
                self.config.n_pursuers,
                self.config.capture_distance,
                human=self.render_mode == "human",
            )
        caption = f"t = {self.sim.time:5.2f} s" + ("  captured" if self.sim.captured else "")
        return self._picture.draw(self.sim.poses, caption, self._waypoints)

    def close(self) -> None:
        """Close the render window or canvas."""
        if self._picture is not None:
            self._picture.close()
            self._picture = None
