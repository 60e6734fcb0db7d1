"""The Gymnasium environment of the team's decision: ``gymnasium.make("gutopt/GUTTeam-v0")``.

Every decision period the agent picks the team's strategy path of the pursuit GUT (one
``Discrete`` action per path of the tree: ``circle > pp``, ``circle > cb``,
``semicircle > pp``, ``semicircle > cb``); the rest of the loop runs exactly as in
:func:`gutopt.run_episode` (formations, tactics, MPC tracking, the evader, the barrier
certificate, the arena), through :class:`~gutopt.episode.PursuitEpisode` with an injected
:class:`~gutopt.control.GUTPursuit` whose tree hands it the agent's path.

* Observation: :mod:`gutopt.envs.team_features` (the payoff model's distances and costs
  per path, speeds, the evader's estimated velocity and position, distances, time, the
  path in force). After the last step the payoff entries stay those of the last decision
  (none is taken at the end); the distances and the time are the final ones.
* Reward: ``-(elapsed simulated time) - path_weight * (growth of the pursuers' mean path
  length)`` per step [s]; with ``path_weight = 0`` the return is minus the time to
  capture (the step limit's time if uncaptured), the ``time_censored`` metric of the
  experiments.
* Termination at capture, truncation at ``max_steps``.
* Info: ``gut_action`` (the equilibrium's choice at this decision, the action
  :func:`gut_policy` returns; -1 if its games could not be solved), ``time`` [s],
  ``captured``, ``decision_failures`` (decisions whose games failed so far: the path in
  force was kept, as :class:`~gutopt.control.GUTPursuit` does).
* ``reset(seed=s)`` runs the episode of ``EpisodeConfig(seed=s)``: the GUT reference policy
  reproduces ``run_episode(EpisodeConfig(..., method="gut", seed=s))`` step for step.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any, ClassVar

import gymnasium
import numpy as np
from numpy.typing import NDArray

from gutopt._validation import check_instance, check_number, fail
from gutopt.control import GUTPursuit
from gutopt.envs.render import RENDER_MODES, ArenaPicture
from gutopt.envs.team_features import DIAGONAL, feature_bounds, feature_names, team_features
from gutopt.episode import EpisodeConfig, EpisodeResult, PursuitEpisode
from gutopt.episode.factory import make_tracker
from gutopt.games import SolverError
from gutopt.pursuit import (
    EvaderSettings,
    PursuitState,
    PursuitUtilityCoefficients,
    PursuitUtilityModel,
    build_pursuit_gut,
)
from gutopt.tree import Decision, GameNode, UtilityTree

__all__ = ["TEAM_ENV_ID", "GUTTeamEnv", "gut_policy", "team_paths"]

#: The Gymnasium id of :class:`GUTTeamEnv`.
TEAM_ENV_ID = "gutopt/GUTTeam-v0"
_SEED_LIMIT = 2**63 - 1


def team_paths(tree: UtilityTree) -> tuple[tuple[str, ...], ...]:
    """Every team strategy path of ``tree``, depth-first in label order (the action order).

    The order is that of :attr:`gutopt.tree.Decision.team_marginals`.
    """
    check_instance(tree, "tree", UtilityTree)

    def paths(node: GameNode) -> list[tuple[str, ...]]:
        out: list[tuple[str, ...]] = []
        for s in node.team_strategies:
            below: list[tuple[str, ...]] = []
            for a in node.adversary_strategies:
                child, _ = node.child(s, a)
                for p in [()] if child is None else paths(child):
                    if p not in below:
                        below.append(p)
            out += [(s, *p) for p in below]
        return out

    return tuple(paths(tree.root))


class _DecisionDue(BaseException):
    """Raised through the episode's step when a decision is due and no path was chosen.

    A ``BaseException``, so that code guarding solver calls with ``except Exception`` does
    not swallow it; nothing of the step has run yet, so the episode steps on as if it had
    not been called.
    """

    def __init__(self, state: PursuitState) -> None:
        super().__init__("a team decision is due")
        self.state = state


def _same_state(a: PursuitState, b: PursuitState) -> bool:
    return (
        a.time == b.time
        and np.array_equal(a.pursuers, b.pursuers)
        and np.array_equal(a.evader, b.evader)
        and np.array_equal(a.evader_velocity, b.evader_velocity)
    )


def _with_path(decision: Decision, path: tuple[str, ...], root: GameNode) -> Decision:
    """Return the decision with ``path`` chosen instead of the rule's (``rule`` ``"agent"``)."""
    if path == decision.team_path:
        return decision
    along = [p for p in decision.paths if p.team == path]
    best = along[int(np.argmax([round(p.probability, 9) for p in along]))]
    levels = {lev.context: lev for lev in decision.equilibria}
    chosen, context, node = [], (), root
    for s, a in zip(best.team, best.adversary, strict=True):
        chosen.append(levels[context])
        child, key = node.child(s, a)
        if child is None:
            break
        context = (*context, (s, a) if isinstance(key, tuple) else (s, None))
        node = child
    return replace(
        decision,
        team_path=path,
        probability=decision.team_marginals[path],
        adversary_path=best.adversary,
        chosen=tuple(chosen),
        rule="agent",
    )


class _ChosenPathTree:
    """What :class:`GUTPursuit` calls as its tree: the real tree, with the agent's path.

    ``decide`` raises :class:`_DecisionDue` when no path is pending; with one, it returns
    the real tree's decision at the state (the one computed for the observation, reused)
    with the pending path chosen. A failed equilibrium raises the real tree's
    :class:`~gutopt.games.SolverError`, which the controller handles as in the episodes.
    """

    def __init__(self, tree: UtilityTree) -> None:
        self.tree = tree
        self.pending: tuple[str, ...] | None = None
        self._state: PursuitState | None = None
        self._decision: Decision | SolverError | None = None

    def equilibrium(self, state: PursuitState) -> Decision:
        """Return the real tree's decision at ``state`` (cached for the last state seen)."""
        if self._state is None or not _same_state(state, self._state):
            self._state = state
            try:
                self._decision = self.tree.decide(state)
            except SolverError as exc:
                self._decision = exc
        if isinstance(self._decision, SolverError):
            raise self._decision
        assert self._decision is not None
        return self._decision

    def decide(self, state: PursuitState) -> Decision:
        """Return the decision with the pending path, or raise :class:`_DecisionDue`."""
        if self.pending is None:
            raise _DecisionDue(state)
        path, self.pending = self.pending, None
        return _with_path(self.equilibrium(state), path, self.tree.root)


class GUTTeamEnv(gymnasium.Env):
    """Choose the GUT's team path every decision period (module notes).

    Parameters
    ----------
    config : EpisodeConfig, optional
        The episode settings (``method`` must be ``"gut"``; the seed is replaced by the
        reset's). Keyword arguments build one when it is omitted.
    coefficients : PursuitUtilityCoefficients, optional
        The payoff model's coefficients; by default those :func:`gutopt.run_episode` uses
        (the evader's perturbation sizes, ``estimation_delay = velocity_time_constant``).
    path_weight : float
        Reward per metre of the pursuers' mean path length [s/m], >= 0.
    render_mode : str or None
        ``None``, ``"rgb_array"`` or ``"human"`` (matplotlib).
    **fields
        :class:`~gutopt.episode.EpisodeConfig` fields (only without ``config``).
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": list(RENDER_MODES), "render_fps": 4}

    def __init__(
        self,
        config: EpisodeConfig | None = None,
        *,
        coefficients: PursuitUtilityCoefficients | None = None,
        path_weight: float = 0.0,
        render_mode: str | None = None,
        **fields: Any,
    ) -> None:
        if config is None:
            config = EpisodeConfig(**fields)
        elif fields:
            fail("config", "omitted when fields are given", config, shown=f"with {sorted(fields)}")
        check_instance(config, "config", EpisodeConfig)
        if config.method != "gut":
            fail("config.method", "'gut' (the agent takes the GUT's decisions)", config.method)
        if render_mode is not None and render_mode not in RENDER_MODES:
            fail("render_mode", f"None or one of {RENDER_MODES}", render_mode)
        self.render_mode = render_mode
        self.config = replace(config, record_trajectory=render_mode is not None)
        self.path_weight = check_number(path_weight, "path_weight", "s/m", minimum=0.0)
        evader_model = EvaderSettings(speed=config.evader_speed)
        if coefficients is None:
            coefficients = PursuitUtilityCoefficients.from_evader_settings(
                evader_model, estimation_delay=config.velocity_time_constant
            )
        check_instance(coefficients, "coefficients", PursuitUtilityCoefficients)
        self.coefficients = coefficients
        self._evader_model = evader_model
        self._tracker = make_tracker(config)
        self._build(None)
        self.paths = team_paths(self._tree.tree)
        self.feature_names = feature_names(config.n_pursuers, len(self.paths))
        size = len(self.feature_names)
        self.action_space = gymnasium.spaces.Discrete(len(self.paths))
        low, high = feature_bounds(config.n_pursuers, len(self.paths))
        self.observation_space = gymnasium.spaces.Box(low, high, dtype=np.float32)
        self._episode: PursuitEpisode | None = None
        self._due: PursuitState | None = None
        self._observation = np.zeros(size, dtype=np.float32)
        self._picture: ArenaPicture | None = None

    def _build(self, rng: np.random.Generator | None) -> None:
        """Build the payoff model, the tree and the controller (``rng``: Monte Carlo betas)."""
        self._model = PursuitUtilityModel(
            self.coefficients, evader_model=self._evader_model, rng=rng
        )
        self._tree = _ChosenPathTree(build_pursuit_gut(model=self._model))
        self._controller = GUTPursuit(
            tree=self._tree,  # type: ignore[arg-type]  (it has the tree's decide)
            decision_period=self.config.decision_period,
            name="gut-team-env",
        )

    # ------------------------------------------------------------------ episode
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        """Start the episode of ``seed`` (drawn from the env's generator if None)."""
        super().reset(seed=seed)
        if seed is not None:
            if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
                fail("seed", "None or an integer >= 0", seed)
            episode_seed = int(seed)
        else:
            episode_seed = int(self.np_random.integers(0, _SEED_LIMIT))
        if self.coefficients.beta_samples > 0:
            beta_seed = np.random.SeedSequence(episode_seed, spawn_key=(2,))
            self._build(np.random.default_rng(beta_seed))
        config = replace(self.config, seed=episode_seed)
        self._episode = PursuitEpisode(config, controller=self._controller, tracker=self._tracker)
        self._elapsed = 0.0
        self._path_length = 0.0
        self._run_to_decision()
        return self._observation.copy(), self._info()

    def step(self, action: int) -> tuple[NDArray[np.float32], float, bool, bool, dict[str, Any]]:
        """Follow team path ``action`` until the next decision is due or the episode ends."""
        if self._episode is None or self._due is None:
            raise RuntimeError("the episode is over (or was never started): call reset()")
        if not self.action_space.contains(action):
            fail("action", f"an integer in [0, {len(self.paths)})", action)
        self._tree.pending = self.paths[int(action)]
        self._run_to_decision()
        result = self._episode.result()
        elapsed = self._episode.arena.time
        path_length = result.mean_path_length
        reward = -(elapsed - self._elapsed) - self.path_weight * (path_length - self._path_length)
        self._elapsed, self._path_length = elapsed, path_length
        done = self._episode.done
        terminated = done and result.captured
        truncated = done and not result.captured
        if self.render_mode == "human":
            self.render()
        return self._observation.copy(), float(reward), terminated, truncated, self._info()

    def _run_to_decision(self) -> None:
        """Step the episode until a decision is due (its state kept) or the episode ends."""
        episode = self._episode
        assert episode is not None
        self._due = None
        try:
            while not episode.step():
                pass
        except _DecisionDue as due:
            self._due = due.state
        self._observation = self._features()

    def _features(self) -> NDArray[np.float32]:
        assert self._episode is not None
        index = self.path_in_force
        if self._due is not None:
            limit = self.config.max_steps * self._episode.arena.dt
            return team_features(self._model, self._due, limit, index, len(self.paths))
        # The end: no decision state; distances and time are the final ones.
        names = self.feature_names
        out = self._observation.copy()
        n = self.config.n_pursuers
        first = names.index("distance/0")
        out[first : first + n] = np.asarray(self._episode.distances) / DIAGONAL
        out[names.index("time")] = min(
            self._episode.arena.time / (self.config.max_steps * self._episode.arena.dt), 1.0
        )
        return out

    def _info(self) -> dict[str, Any]:
        assert self._episode is not None
        return {
            "gut_action": self.equilibrium_action(),
            "time": self._episode.arena.time,
            "captured": self._episode.done and self._episode.result().captured,
            "decision_failures": len(self._controller.failures),
        }

    # ------------------------------------------------------------------ the GUT's choice
    def equilibrium_action(self) -> int:
        """Return the GUT's own choice at the pending decision (-1 at the end or if it failed)."""
        if self._due is None:
            return -1
        try:
            decision = self._tree.equilibrium(self._due)
        except SolverError:
            return -1
        return self.paths.index(decision.team_path)

    @property
    def path_in_force(self) -> int | None:
        """Action index of the team path in force (None before the first decision)."""
        current = self._controller.current
        return None if current is None else self.paths.index((current.formation, current.tactic))

    def result(self) -> EpisodeResult:
        """Return the episode's result so far (final once it is over)."""
        if self._episode is None:
            raise RuntimeError("no episode yet: call reset()")
        return self._episode.result()

    # ------------------------------------------------------------------ rendering
    def render(self) -> NDArray[np.uint8] | None:
        """Draw the arena at the current step (``render_mode``)."""
        if self.render_mode is None:
            gymnasium.logger.warn("render() called without a render_mode; nothing drawn")
            return None
        if self._episode is None:
            raise RuntimeError("no episode yet: call reset()")
        if self._picture is None:
            self._picture = ArenaPicture(
                self.config.n_pursuers,
                self.config.capture_distance,
                human=self.render_mode == "human",
            )
        trajectory = self._episode.result().trajectory
        assert trajectory is not None
        current = self._controller.current
        path = "" if current is None else f"  {current.formation} > {current.tactic}"
        caption = f"t = {self._episode.arena.time:5.2f} s{path}"
        return self._picture.draw(trajectory[-1], caption)

    def close(self) -> None:
        """Close the render window or canvas."""
        if self._picture is not None:
            self._picture.close()
            self._picture = None


def gut_policy(env: gymnasium.Env) -> int:
    """Return the GUT's choice (the reference policy) at ``env``'s pending decision.

    Parameters
    ----------
    env : gymnasium.Env
        A :class:`GUTTeamEnv` (wrappers allowed: its ``unwrapped`` is used).

    Returns
    -------
    int
        The action of the path :func:`gutopt.run_episode` with ``method="gut"`` would take
        (exact: computed from the env's decision state, not from the float32 observation).
    """
    inner = env.unwrapped
    if not isinstance(inner, GUTTeamEnv):
        fail("env", "a GUTTeamEnv (gymnasium.make('gutopt/GUTTeam-v0'))", env)
    action = inner.equilibrium_action()
    if action < 0:
        # No equilibrium (the episode is over, or the games failed): keep the path in force.
        current = inner.path_in_force
        return 0 if current is None else current
    return action
