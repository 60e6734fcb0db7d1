"""Validated configuration of one multi-evader pursuit episode (P pursuers, E evaders)."""

from __future__ import annotations

from dataclasses import asdict, dataclass

from gutopt._validation import check_choice, check_flag, check_integer, check_positive, fail
from gutopt.episode.config import CAPTURE_RULES, EVADERS, TRACKERS, EpisodeConfig
from gutopt.pursuit.evaders import DEFAULT_EVADER_SPEED

__all__ = ["MAX_GROUP", "MAX_ROBOTS", "MULTI_METHODS", "MultiConfig"]

#: Multi-evader methods: the three-level GUT (grouping game, then formation and tactic per
#: group), greedy nearest-evader assignment with constant bearing or pure pursuit, balanced
#: (Hungarian) assignment with pure pursuit, and the multi-evader Voronoi law of Pierson,
#: Wang and Schwager (RA-L 2017); and the ablation ``gut-split-pp``: the grouping game's
#: groups, every pursuer chasing its group's evader by pure pursuit (no formation level).
MULTI_METHODS: tuple[str, ...] = (
    "gut",
    "greedy-cb",
    "greedy-pp",
    "hungarian-pp",
    "voronoi",
    "gut-split-pp",
)
#: The Robotarium's robot count: pursuers plus evaders.
MAX_ROBOTS: int = 20
#: Default largest group on one evader. Formation slots keep 0.18 m between neighbours, so a
#: circle of n slots cannot shrink below 0.18 / (2 sin(pi / n)) m: 0.26 m for 6, above the
#: 0.3 m capture distance from 11 on.
MAX_GROUP: int = 6


@dataclass(frozen=True)
class MultiConfig:
    """One episode of the multi-evader pursuit game.

    Parameters
    ----------
    n_pursuers : int
        Pursuers P >= 1.
    n_evaders : int
        Evaders E >= 1; ``P + E <= 20`` (the Robotarium's robots).
    speed_ratio : float
        Vp : Ve; ``speed_ratio * evader_speed <= 0.2`` m/s.
    method : str
        One of :data:`MULTI_METHODS`.
    max_steps : int
        Step limit (one step = 0.033 s).
    capture_distance : float
        Capture threshold [m], > 0.
    capture_rule : str
        ``"all"``, ``"sum"`` or ``"mean"`` (as :class:`~gutopt.episode.EpisodeConfig`),
        applied to the distances of the ``capture_pursuers`` pursuers nearest to an evader.
    capture_pursuers : int
        How many of the nearest pursuers take part in a capture (>= 1). With the default 1
        and the rule ``"all"`` an evader is captured when any pursuer comes within
        ``capture_distance`` (the rule of Pierson et al.); the rule does not depend on the
        method, so every method is scored alike.
    seed : int
        Seed of every random draw (initial poses, one stream per evader).
    evader_speed : float
        Evaders' top speed [m/s].
    evader : str
        Evader policy (see :data:`gutopt.episode.EVADERS`); every evader runs its own
        instance with its own random stream, reacting to all pursuers.
    tracking : str
        ``"mpc"`` or ``"proportional"``.
    mpc_horizon : int
        MPC horizon [steps], >= 2.
    mpc_real_time : bool
        One real-time SQP iteration per control step (True, default) or the converged
        solve (False); :attr:`gutopt.episode.EpisodeConfig.mpc_real_time`.
    decision_period : float
        Time between decisions of the GUT (grouping and per-group levels) [s].
    velocity_time_constant : float
        Time constant of each evader's velocity estimator [s].
    max_group : int
        Largest group the grouping level forms on one evader (>= 1), unless the team
        outnumbers ``max_group`` times the evaders left.
    regroup_threshold : float
        Hysteresis of regrouping [m of predicted capture distance]: the groups in force are
        kept unless a new split is predicted better by more than this, or by more than
        ``regroup_fraction`` of the current prediction; a capture always regroups.
    regroup_fraction : float
        Relative hysteresis of regrouping, >= 0.
    record_trajectory : bool
        Keep every pose in the result.
    """

    n_pursuers: int = 6
    n_evaders: int = 2
    speed_ratio: float = 1.05
    method: str = "gut"
    max_steps: int = 3000
    capture_distance: float = 0.3
    capture_rule: str = "all"
    capture_pursuers: int = 1
    seed: int = 0
    evader_speed: float = DEFAULT_EVADER_SPEED
    evader: str = "switching"
    tracking: str = "mpc"
    mpc_horizon: int = 10
    mpc_real_time: bool = True
    decision_period: float = 1.0
    velocity_time_constant: float = 0.25
    max_group: int = MAX_GROUP
    regroup_threshold: float = 0.1
    regroup_fraction: float = 0.15
    record_trajectory: bool = False

    def __post_init__(self) -> None:
        for name, low in (
            ("n_pursuers", 1),
            ("n_evaders", 1),
            ("max_steps", 1),
            ("seed", 0),
            ("capture_pursuers", 1),
            ("max_group", 1),
            ("mpc_horizon", 2),
        ):
            object.__setattr__(self, name, check_integer(getattr(self, name), name, low))
        if self.n_pursuers + self.n_evaders > MAX_ROBOTS:
            fail(
                "n_pursuers + n_evaders",
                f"at most the Robotarium's {MAX_ROBOTS} robots",
                self.n_pursuers + self.n_evaders,
                shown=f"{self.n_pursuers} + {self.n_evaders}",
            )
        if self.capture_pursuers > self.n_pursuers:
            limit = f"at most n_pursuers = {self.n_pursuers}"
            fail("capture_pursuers", limit, self.capture_pursuers)
        for name, unit in (("regroup_threshold", "m"), ("regroup_fraction", "1")):
            value = check_positive(getattr(self, name), name, unit, allow_zero=True)
            object.__setattr__(self, name, value)
        for name in ("mpc_real_time", "record_trajectory"):
            object.__setattr__(self, name, check_flag(getattr(self, name), name))
        check_choice(self.method, "method", MULTI_METHODS)
        check_choice(self.capture_rule, "capture_rule", CAPTURE_RULES)
        check_choice(self.evader, "evader", EVADERS)
        check_choice(self.tracking, "tracking", TRACKERS)
        # The single-evader config validates and normalises every shared field.
        base = self.base
        for name in (
            "speed_ratio",
            "evader_speed",
            "capture_distance",
            "decision_period",
            "velocity_time_constant",
        ):
            object.__setattr__(self, name, getattr(base, name))

    @property
    def base(self) -> EpisodeConfig:
        """The shared settings as a one-evader :class:`EpisodeConfig` (for its builders).

        Its ``n_pursuers`` is the team size and ``capture_pursuers`` is not in it; the
        builders of :mod:`gutopt.episode` (tracker, evader policy, capture rule, payoff
        coefficients) read only the fields both share.
        """
        return EpisodeConfig(
            n_pursuers=min(self.n_pursuers, 20),
            speed_ratio=self.speed_ratio,
            method="gut",
            max_steps=self.max_steps,
            capture_distance=self.capture_distance,
            capture_rule=self.capture_rule,
            seed=self.seed,
            evader_speed=self.evader_speed,
            evader=self.evader,
            tracking=self.tracking,
            mpc_horizon=self.mpc_horizon,
            mpc_real_time=self.mpc_real_time,
            decision_period=self.decision_period,
            velocity_time_constant=self.velocity_time_constant,
            initial_poses="random",
        )

    @property
    def pursuer_speed(self) -> float:
        """``speed_ratio * evader_speed`` [m/s]."""
        return self.speed_ratio * self.evader_speed

    @property
    def n_robots(self) -> int:
        """P + E."""
        return self.n_pursuers + self.n_evaders

    def as_dict(self) -> dict[str, object]:
        """Return the fields as a plain dict (CSV rows, logs)."""
        return asdict(self)
