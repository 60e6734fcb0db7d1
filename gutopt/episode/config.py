"""Validated configuration of one pursuit episode."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from gutopt import constants
from gutopt._validation import (
    check_choice,
    check_flag,
    check_integer,
    check_positive,
    check_speed,
    fail,
)
from gutopt.control.controllers.gut import check_decision_period
from gutopt.control.tracking.base import DEFAULT_HORIZON
from gutopt.pursuit import APPROACHES, PERTURBATIONS
from gutopt.pursuit.evaders import DEFAULT_EVADER_SPEED

__all__ = [
    "CAPTURE_RULES",
    "EVADERS",
    "MAX_CAPTURE_DISTANCE",
    "MAX_PURSUERS",
    "METHODS",
    "TRACKERS",
    "EpisodeConfig",
]

#: Pursuit methods: the GUT, the paper's two baselines, the cooperative Voronoi-partition
#: baseline, and two ablations of the GUT that choose from the same tree and payoffs without
#: an equilibrium (best payoff against a uniform adversary; best pure worst case).
METHODS: tuple[str, ...] = ("gut", "cb", "pp", "voronoi", "gut-greedy", "gut-maximin-pure")
#: Tracking layers: per-robot MPC, or the Robotarium's plain si-to-uni law (ablation).
TRACKERS: tuple[str, ...] = ("mpc", "proportional")
#: Capture rules: every distance <= d ("all"), the paper's literal sum <= d ("sum"), or the
#: authors' scripts' mean distance <= d ("mean").
CAPTURE_RULES: tuple[str, ...] = ("all", "sum", "mean")
#: Evader policies: the random switcher, random waypoints (inside the arena, or the authors'
#: scripts' region beyond the walls), or one fixed mode.
EVADERS: tuple[str, ...] = (
    "switching",
    "waypoint",
    "authors-waypoint",
    *(f"{a}+{p}" for a in APPROACHES for p in PERTURBATIONS),
)
#: Largest team in simulation (the Robotarium itself takes 19 pursuers and the evader).
MAX_PURSUERS: int = 20
#: Largest capture distance [m]: the arena's diagonal; no two robots are ever farther apart.
MAX_CAPTURE_DISTANCE: float = math.hypot(
    constants.ARENA_XMAX - constants.ARENA_XMIN, constants.ARENA_YMAX - constants.ARENA_YMIN
)
_INITIAL = ("paper", "random")


@dataclass(frozen=True)
class EpisodeConfig:
    """One episode of the pursuit game.

    Parameters
    ----------
    n_pursuers : int
        Pursuers against one evader (the paper uses 1, 3 and 5).
    speed_ratio : float
        Vp : Ve, the pursuers' top speed over the evader's (the paper: 0.8, 1.05, 1.5).
        ``speed_ratio * evader_speed`` must not exceed the robots' 0.2 m/s.
    method : str
        ``"gut"``, ``"cb"``, ``"pp"``, ``"voronoi"`` (Zhou et al. 2016), or the GUT ablations
        ``"gut-greedy"`` and ``"gut-maximin-pure"`` (see :data:`METHODS`).
    max_steps : int
        Step limit (one step = 0.033 s); 5,000 steps is 165 s, the scripts' cap.
    capture_distance : float
        Capture threshold [m], in (0, the arena's diagonal].
    capture_rule : str
        ``"all"``: every pursuer within ``capture_distance`` of the evader (the paper's
        words); ``"sum"``: the sum of distances within it (the paper's formula, literally);
        ``"mean"``: their mean within it (the authors' scripts, 0.33 m).
    seed : int
        Seed of every random draw of the episode (evader, random initial poses).
    evader_speed : float
        The evader's top speed v_e [m/s].
    evader : str
        Evader policy (see :data:`EVADERS`): ``"switching"`` (default: switches between the
        four approach/perturbation pairs at random), ``"waypoint"`` (the scripts' random
        waypoints, inside the arena), ``"authors-waypoint"`` (the scripts' law: a waypoint
        uniform in [-1.4, 1.4]^2, beyond the walls too, every 20 steps), or a fixed
        ``"approach+perturbation"`` such as ``"escape+change_speed"``.
    tracking : str
        ``"mpc"`` (per-robot CasADi MPC) or ``"proportional"`` (see :data:`TRACKERS`).
    mpc_horizon : int
        MPC prediction horizon [steps], >= 2; the default is
        :data:`gutopt.control.tracking.DEFAULT_HORIZON` (10 steps, 0.33 s; why: its notes),
        the same as :class:`~gutopt.control.MPCTracker`'s.
    mpc_real_time : bool
        Solve scheme of the MPC tracker: True (default) takes one real-time iteration per
        control step (one line-searched SQP step from the shifted previous plan, the
        compiled QP started warm; about 1.5x the 5v1 episode's steps/s), False iterates to
        the solver's tolerance (the closed loop's solver before issue 13; its rows carry
        ``mpc_real_time = False``). The paper's capture outcomes are the same within their
        intervals under both (``docs/performance.md``). Ignored by the proportional tracker.
    decision_period : float
        Time between GUT decisions [s].
    velocity_time_constant : float
        Time constant of the evader-velocity estimator [s]; also the lag the GUT's payoff
        model assumes for the CB tactic's estimate.
    initial_poses : str
        ``"paper"`` (the authors' poses for 1, 3 and 5 pursuers) or ``"random"``.
    record_trajectory : bool
        Keep every pose in the result (for plots and animations).
    """

    n_pursuers: int = 3
    speed_ratio: float = 1.05
    method: str = "gut"
    max_steps: int = 5000
    capture_distance: float = 0.3
    capture_rule: str = "all"
    seed: int = 0
    evader_speed: float = DEFAULT_EVADER_SPEED
    evader: str = "switching"
    tracking: str = "mpc"
    mpc_horizon: int = DEFAULT_HORIZON
    mpc_real_time: bool = True
    decision_period: float = 1.0
    velocity_time_constant: float = 0.25
    initial_poses: str = "paper"
    record_trajectory: bool = False

    def __post_init__(self) -> None:
        # Normalise as well as check: numpy integers become int and numbers become float,
        # so configs stay hashable, JSON-serialisable and equal to their CSV round trip.
        for name, low, high in (
            ("n_pursuers", 1, MAX_PURSUERS),
            ("max_steps", 1, None),
            ("mpc_horizon", 2, None),
            ("seed", 0, None),
        ):
            object.__setattr__(self, name, check_integer(getattr(self, name), name, low, high))
        for name, unit, zero in (
            ("speed_ratio", "Vp/Ve", False),
            ("evader_speed", "m/s", False),
            ("capture_distance", "m", False),
            ("velocity_time_constant", "s", True),
        ):
            value = check_positive(getattr(self, name), name, unit, allow_zero=zero)
            object.__setattr__(self, name, value)
        object.__setattr__(self, "decision_period", check_decision_period(self.decision_period))
        for name in ("mpc_real_time", "record_trajectory"):
            object.__setattr__(self, name, check_flag(getattr(self, name), name))
        if self.capture_distance > MAX_CAPTURE_DISTANCE:
            fail(
                "capture_distance",
                f"at most the arena's diagonal {MAX_CAPTURE_DISTANCE:.3f} m",
                self.capture_distance,
            )
        check_speed(self.evader_speed, "evader_speed")
        check_pursuer_speed(self.speed_ratio, self.evader_speed)
        check_choice(self.method, "method", METHODS)
        check_choice(self.capture_rule, "capture_rule", CAPTURE_RULES)
        check_choice(self.evader, "evader", EVADERS)
        check_choice(self.tracking, "tracking", TRACKERS)
        check_choice(self.initial_poses, "initial_poses", _INITIAL)
        check_paper_team(self.n_pursuers, self.initial_poses)

    @property
    def pursuer_speed(self) -> float:
        """The pursuers' top speed ``speed_ratio * evader_speed`` [m/s]."""
        return self.speed_ratio * self.evader_speed

    def as_dict(self) -> dict[str, object]:
        """Return the fields as a plain dict (for CSV rows and logs)."""
        return asdict(self)


def check_pursuer_speed(speed_ratio: float, evader_speed: float) -> None:
    """Refuse a pursuer top speed ``speed_ratio * evader_speed`` [m/s] above the robots'."""
    pursuer_speed = speed_ratio * evader_speed
    if pursuer_speed > constants.MAX_LINEAR_SPEED + 1e-12:
        fail(
            "speed_ratio x evader_speed",
            f"at most the robots' {constants.MAX_LINEAR_SPEED} m/s",
            pursuer_speed,
            shown=f"{speed_ratio} x {evader_speed} m/s = {pursuer_speed:.4f} m/s",
        )


def check_paper_team(n_pursuers: int, initial_poses: str) -> None:
    """Refuse the paper's initial poses for a team size the paper has none for (not 1, 3, 5)."""
    if initial_poses == "paper" and n_pursuers not in (1, 3, 5):
        fail(
            "n_pursuers",
            "1, 3 or 5 for the paper's initial poses (else initial_poses='random')",
            n_pursuers,
        )
