"""Validated configuration of the pursuit-evasion environments (numpy only)."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING

from gutopt._validation import (
    check_choice,
    check_flag,
    check_integer,
    check_number,
    check_positive,
    check_speed,
)
from gutopt.control.tracking.base import DEFAULT_HORIZON
from gutopt.episode.config import (
    CAPTURE_RULES,
    EVADERS,
    MAX_CAPTURE_DISTANCE,
    MAX_PURSUERS,
    EpisodeConfig,
    check_paper_team,
    check_pursuer_speed,
)
from gutopt.pursuit.evaders import DEFAULT_EVADER_SPEED

if TYPE_CHECKING:
    from mpc import MPCSettings

__all__ = ["ACTION_MODES", "PursuitEnvConfig"]

#: How an agent's action becomes a command: ``"velocity"`` (the unicycle's own v and omega)
#: or ``"waypoint"`` (a point of the arena, tracked by the per-robot MPC).
ACTION_MODES: tuple[str, ...] = ("velocity", "waypoint")
_INITIAL = ("random", "paper")


@dataclass(frozen=True)
class PursuitEnvConfig:
    """One pursuit-evasion environment (:mod:`gutopt.envs.pursuit_v0`).

    Parameters
    ----------
    n_pursuers : int
        Pursuers, each an agent (``"pursuer_0"``, ...), 1 to 20.
    speed_ratio : float
        Vp : Ve; ``speed_ratio * evader_speed`` must not exceed the robots' 0.2 m/s.
    evader_speed : float
        The evader's top speed v_e [m/s].
    evader : str
        The scripted evader policy when ``learn_evader`` is False (one of
        :data:`gutopt.episode.EVADERS`, as in the episodes; default ``"switching"``).
    learn_evader : bool
        Make the evader an agent too (``"evader_0"``), with the pursuers' action type.
    action_mode : str
        ``"velocity"``: an action in [-1, 1]^2 is ``(v / v_max, omega / omega_max)``, with
        ``v_max`` the robot's top speed in the game and ``omega_max`` the Robotarium's
        3.64 rad/s. ``"waypoint"``: an action in [-1, 1]^2 is a point of the arena (-1 and 1
        are the walls), tracked by the per-robot MPC at the robot's top speed.
    safety_filter : bool
        Pass every robot's command through the barrier certificate (the Robotarium's,
        with per-robot speed limits and wheel rows; default True, as on the Robotarium).
        Off, commands reach the arena as they are: it thresholds the wheels and counts
        boundary, collision and actuator violations, which the infos report.
    violation_penalty : float
        Reward subtracted from every agent per violation the arena counts in a control
        step (a robot outside the arena, a colliding pair, a wheel-speed excess), >= 0.
    capture_reward : float
        Reward of every pursuer (and minus that of a learnt evader) at capture, >= 0.
    progress_weight : float
        Reward per metre a pursuer closed on the evader in a control step [1/m], >= 0
        (a learnt evader gets it for the mean distance it opened).
    time_penalty : float
        Reward subtracted from every pursuer (and added to a learnt evader) per control
        step, >= 0.
    max_steps : int
        Step limit in control steps of 0.033 s (truncation); 5,000 is the scripts' 165 s.
    action_repeat : int
        Control steps per environment step (the action is held; the MPC re-plans every
        control step), >= 1.
    capture_distance : float
        Capture threshold [m].
    capture_rule : str
        ``"all"`` (every pursuer within ``capture_distance``, the paper's words),
        ``"sum"`` or ``"mean"`` (:data:`gutopt.episode.CAPTURE_RULES`).
    initial_poses : str
        ``"random"`` (valid random poses, 0.4 m apart, drawn at every reset) or
        ``"paper"`` (the authors' poses; 1, 3 or 5 pursuers).
    mpc_horizon : int
        MPC horizon [steps] of the waypoint tracker, >= 2.
    mpc_real_time : bool
        Plan waypoints with the real-time iteration (``mpc.MPCSettings.real_time``: one
        line-searched SQP step per control step from the shifted previous plan, the
        compiled QP started warm, as :attr:`gutopt.episode.EpisodeConfig.mpc_real_time`)
        instead of the converged solve (default False here: random waypoint actions jump,
        and the environments' published numbers are the converged solve's). With random
        waypoint actions, which make the converged solve iterate, it measured 1.2-1.7x the
        environment steps/s at 5 pursuers (``benchmarks/bench_envs.py``, loaded machine; before
        the QP's warm start); a plan not yet stationary is still a feasible, improving one
        (``MPCSolution.status`` ``ITERATION_LIMIT``, not counted as a tracking failure).

    Notes
    -----
    Future fields (the number of evaders, say) keep their defaults' behaviour; the
    episode-side settings are shared with :class:`~gutopt.episode.EpisodeConfig` through
    :attr:`episode_config`.
    """

    n_pursuers: int = 3
    speed_ratio: float = 1.05
    evader_speed: float = DEFAULT_EVADER_SPEED
    evader: str = "switching"
    learn_evader: bool = False
    action_mode: str = "velocity"
    safety_filter: bool = True
    violation_penalty: float = 0.0
    capture_reward: float = 10.0
    progress_weight: float = 10.0
    time_penalty: float = 0.01
    max_steps: int = 5000
    action_repeat: int = 1
    capture_distance: float = 0.3
    capture_rule: str = "all"
    initial_poses: str = "random"
    mpc_horizon: int = DEFAULT_HORIZON
    mpc_real_time: bool = False

    def __post_init__(self) -> None:
        for name, low, high in (
            ("n_pursuers", 1, MAX_PURSUERS),
            ("max_steps", 1, None),
            ("action_repeat", 1, None),
            ("mpc_horizon", 2, None),
        ):
            object.__setattr__(self, name, check_integer(getattr(self, name), name, low, high))
        for name, unit in (("speed_ratio", "Vp/Ve"), ("capture_distance", "m")):
            object.__setattr__(self, name, check_positive(getattr(self, name), name, unit))
        for name in ("violation_penalty", "capture_reward", "progress_weight", "time_penalty"):
            value = check_positive(getattr(self, name), name, "1", allow_zero=True)
            object.__setattr__(self, name, value)
        object.__setattr__(self, "evader_speed", check_speed(self.evader_speed, "evader_speed"))
        for name in ("learn_evader", "safety_filter", "mpc_real_time"):
            object.__setattr__(self, name, check_flag(getattr(self, name), name))
        check_choice(self.evader, "evader", EVADERS)
        check_choice(self.action_mode, "action_mode", ACTION_MODES)
        check_choice(self.capture_rule, "capture_rule", CAPTURE_RULES)
        check_choice(self.initial_poses, "initial_poses", _INITIAL)
        check_number(self.capture_distance, "capture_distance", "m", maximum=MAX_CAPTURE_DISTANCE)
        check_pursuer_speed(self.speed_ratio, self.evader_speed)
        check_paper_team(self.n_pursuers, self.initial_poses)

    @property
    def pursuer_speed(self) -> float:
        """The pursuers' top speed ``speed_ratio * evader_speed`` [m/s]."""
        return self.speed_ratio * self.evader_speed

    @property
    def n_robots(self) -> int:
        """Robots in the arena: the pursuers, then the evader."""
        return self.n_pursuers + 1

    @property
    def episode_config(self) -> EpisodeConfig:
        """The same settings as an :class:`~gutopt.episode.EpisodeConfig` (seed 0).

        The environment builds its barrier, scripted evader and capture test from it with
        the episodes' own builders, so an environment and an episode of equal settings
        use the same components.
        """
        return EpisodeConfig(
            n_pursuers=self.n_pursuers,
            speed_ratio=self.speed_ratio,
            max_steps=self.max_steps,
            capture_distance=self.capture_distance,
            capture_rule=self.capture_rule,
            evader_speed=self.evader_speed,
            evader=self.evader,
            mpc_horizon=self.mpc_horizon,
            initial_poses=self.initial_poses,
        )

    def mpc_settings(self) -> MPCSettings:
        """Return the waypoint tracker's ``mpc.MPCSettings`` (horizon, dt, real-time iteration).

        The same settings as the episodes' tracker for these fields
        (:func:`gutopt.control.tracking.mpc_tracker.tracker_settings`).
        """
        from gutopt.control.tracking.mpc_tracker import tracker_settings

        return tracker_settings(self.mpc_horizon, self.mpc_real_time)

    def as_dict(self) -> dict[str, object]:
        """Return the fields as a plain dict."""
        return asdict(self)
