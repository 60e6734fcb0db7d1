"""Tuning the pursuit GUT's payoff coefficients: search space, objective, episodes.

What is searched (:data:`SEARCH_SPACE`)
---------------------------------------
The coefficients of :class:`~gutopt.pursuit.PursuitUtilityCoefficients` that change a
decision, and the decision period:

=========================  ===============================  ================================
parameter                  range                            notes
=========================  ===============================  ================================
``alpha_escape``           0.25 .. 4, log                   ``alpha_infiltrate`` stays 1
``beta_direction_mean``    0.25 .. 4, log                   ``beta_speed_mean`` stays 1
``beta_samples``           0, 1 or 8                        0: the means; k: mean of k draws
``beta_direction_std``     0 .. 0.5 (if ``beta_samples``)   the spreads of the draws
``beta_speed_std``         0 .. 0.5 (if ``beta_samples``)
``formation_lookahead``    0.5 .. 5 s                       level 1's prediction horizon
``horizon``                5 .. 40 s, log                   level 2's distance cap
``decision_period``        0.33 .. 3 s, log                 time between decisions
``aggregate``              ``"mean"`` or ``"max"``          over the pursuers
=========================  ===============================  ================================

Each level is a zero-sum game whose equilibrium is unchanged when all its payoffs are
scaled by the same positive factor, so only the ratios ``alpha_escape / alpha_infiltrate``
and ``beta_direction_mean / beta_speed_mean`` matter (with draws: and the spreads relative
to ``beta_speed_mean``); the other coefficient of each pair stays at its default, 1.
``aggregate="sum"`` is ``n`` times ``"mean"`` and so decides alike: it is not searched.
The defaults (``alpha_escape`` 1, ``beta_direction_mean`` 1.2, no draws, look-ahead 2 s,
horizon 20 s, period 1 s, mean) are the study's first trial, so the best trial is never
worse than them on the training seeds.

Objective (minimised)
---------------------
Over the training episodes (``train_trials`` per cell of team sizes x speed ratios, the
paper's initial poses and switching evader, the ``max_steps`` cap):
``J = mean(time to capture, an uncaptured episode at its cap [s]) + path_weight x
mean(the pursuers' mean path length [m])``. Training trial ``k`` of a cell has the seed
:func:`experiments.sweep.trial_seed` ``(base_seed, n, r, k)``; the held-out trials are
``k = HELD_OUT_OFFSET + j``, seeds no training episode uses, the same for the defaults and
the tuned coefficients (common random numbers: the comparison is paired).

Draws: with ``beta_samples > 0`` the GUT's Monte Carlo betas come from child 2 of the
episode's ``SeedSequence(seed)`` (children 0 and 1 are the initial poses and the evader).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace
from typing import Any

import numpy as np

from experiments.sweep import EpisodeSpec, SweepConfig, scheme_overrides
from experiments.worker import Row, cached_tracker, result_row
from gutopt._validation import check_distinct, check_flag, check_integer, check_positive, fail
from gutopt.constants import DT
from gutopt.control import GUTPursuit
from gutopt.episode import EpisodeConfig, run_episode
from gutopt.pursuit import EvaderSettings, PursuitUtilityCoefficients, build_pursuit_gut

__all__ = [
    "DEFAULT_ARM",
    "DEFAULT_PARAMS",
    "HELD_OUT_OFFSET",
    "SEARCH_SPACE",
    "TUNE",
    "TUNED_ARM",
    "TuneConfig",
    "TuneTask",
    "coefficients_of",
    "objective_value",
    "run_tune_task",
    "suggest",
    "tasks",
    "tuned_controller",
]

#: Held-out trial ``j`` of a cell is trial index ``HELD_OUT_OFFSET + j`` of its seeds.
HELD_OUT_OFFSET = 1_000_000
#: The ``method`` of the held-out rows: the defaults, and the tuned coefficients.
DEFAULT_ARM, TUNED_ARM = "gut", "gut-tuned"
#: Child of the episode's SeedSequence that feeds the GUT's Monte Carlo betas.
_BETA_STREAM = 2

#: name -> (kind, low, high, log) or (kind, choices); ``"std"`` ones only with draws.
SEARCH_SPACE: dict[str, tuple[Any, ...]] = {
    "alpha_escape": ("float", 0.25, 4.0, True),
    "beta_direction_mean": ("float", 0.25, 4.0, True),
    "beta_samples": ("categorical", (0, 1, 8)),
    "beta_direction_std": ("float", 0.0, 0.5, False),
    "beta_speed_std": ("float", 0.0, 0.5, False),
    "formation_lookahead": ("float", 0.5, 5.0, False),
    "horizon": ("float", 5.0, 40.0, True),
    "decision_period": ("float", 0.33, 3.0, True),
    "aggregate": ("categorical", ("mean", "max")),
}
_SPREADS = ("beta_direction_std", "beta_speed_std")
_COEFFICIENTS = {f.name for f in fields(PursuitUtilityCoefficients)}

_c, _e = PursuitUtilityCoefficients(), EpisodeConfig()
#: The library's defaults as search parameters (the study's first trial).
DEFAULT_PARAMS: dict[str, Any] = {
    "alpha_escape": _c.alpha_escape / _c.alpha_infiltrate,
    "beta_direction_mean": _c.beta_direction_mean / _c.beta_speed_mean,
    "beta_samples": _c.beta_samples,
    "formation_lookahead": _c.formation_lookahead,
    "horizon": _c.horizon,
    "decision_period": _e.decision_period,
    "aggregate": _c.aggregate,
}
del _c, _e


def suggest(trial: Any) -> dict[str, Any]:
    """Draw one parameter set from an Optuna trial (define-by-run: spreads only with draws)."""
    params: dict[str, Any] = {}
    for name, spec in SEARCH_SPACE.items():
        if name in _SPREADS and not params.get("beta_samples"):
            continue
        if spec[0] == "categorical":
            params[name] = trial.suggest_categorical(name, list(spec[1]))
        else:
            _, low, high, log = spec
            params[name] = trial.suggest_float(name, low, high, log=log)
    return params


def coefficients_of(
    params: dict[str, Any], evader_speed: float, estimation_delay: float
) -> PursuitUtilityCoefficients:
    """Return the coefficients of a parameter set (the evader's perturbation sizes too)."""
    chosen = {k: v for k, v in params.items() if k in _COEFFICIENTS}
    return PursuitUtilityCoefficients.from_evader_settings(
        EvaderSettings(speed=evader_speed), estimation_delay=estimation_delay, **chosen
    )


def tuned_controller(config: EpisodeConfig, params: dict[str, Any]) -> GUTPursuit:
    """Build the GUT controller of ``params`` for one episode (``config.decision_period`` used).

    With :data:`DEFAULT_PARAMS` it decides as :func:`gutopt.run_episode`'s ``"gut"`` (tested).
    """
    coefficients = coefficients_of(params, config.evader_speed, config.velocity_time_constant)
    rng = None
    if coefficients.beta_samples > 0:
        stream = np.random.SeedSequence(config.seed, spawn_key=(_BETA_STREAM,))
        rng = np.random.default_rng(stream)
    tree = build_pursuit_gut(
        coefficients=coefficients, evader_model=EvaderSettings(speed=config.evader_speed), rng=rng
    )
    return GUTPursuit(tree=tree, decision_period=config.decision_period)


@dataclass(frozen=True)
class TuneTask:
    """One episode of a tuning run: its config, trial index, parameters and arm.

    Attributes
    ----------
    config : EpisodeConfig
        The episode (the seed is in it; ``decision_period`` is replaced by the parameter).
    trial : int
        Trial index within its cell (held-out ones from :data:`HELD_OUT_OFFSET`).
    params : tuple of (str, object)
        The parameter set (hashable and picklable).
    arm : str
        The row's ``method``: a training trial's name, :data:`DEFAULT_ARM` or :data:`TUNED_ARM`.
    """

    config: EpisodeConfig
    trial: int
    params: tuple[tuple[str, Any], ...]
    arm: str


def run_tune_task(task: TuneTask) -> Row:
    """Run one tuning episode; return its result row (``method`` = the task's arm)."""
    params = dict(task.params)
    config = replace(task.config, decision_period=float(params["decision_period"]))
    controller = tuned_controller(config, params)
    result = run_episode(config, controller=controller, tracker=cached_tracker(config))
    row = result_row(EpisodeSpec(config=config, trial=task.trial), result)
    row["method"] = task.arm
    return row


def objective_value(rows: list[Row], path_weight: float) -> float:
    """``J`` of the module notes over ``rows`` [s] (summed in a fixed order)."""
    if not rows:
        fail("rows", "at least one episode row", rows)
    ordered = sorted(rows, key=lambda r: (r["n_pursuers"], r["speed_ratio"], r["trial"]))
    times = [float(r["capture_time"]) if r["captured"] else int(r["steps"]) * DT for r in ordered]
    paths = [float(r["mean_path_length"]) for r in ordered]
    return float(math.fsum(times) / len(times) + path_weight * math.fsum(paths) / len(paths))


@dataclass(frozen=True)
class TuneConfig:
    """A tuning run (``gutopt-experiments tune``).

    Parameters
    ----------
    trials : int
        Optuna trials the study should hold when done (finished ones count, also those of
        an earlier, interrupted run or of other workers on the same storage), >= 1.
    train_trials : int
        Training episodes per (team size, ratio) cell and Optuna trial, >= 1.
    test_trials : int
        Held-out episodes per cell for each of the defaults and the best parameters, >= 2.
    team_sizes : tuple of int
        Team sizes of the grid (the paper's poses: 1, 3 or 5).
    speed_ratios : tuple of float
        Vp : Ve values of the grid.
    max_steps : int
        Step cap of every tuning and held-out episode (one step = 0.033 s).
    path_weight : float
        Weight of the mean path length in the objective [s/m], >= 0.
    base_seed : int
        Seed of the episode seeds (:func:`experiments.sweep.trial_seed`).
    sampler_seed : int
        Seed of the TPE sampler.
    startup_trials : int
        Random trials before TPE models the results (the defaults' trial included), >= 1.
    mpc_real_time : bool
        The MPC's solve scheme in every episode
        (:attr:`gutopt.episode.EpisodeConfig.mpc_real_time`).
    """

    trials: int = 25
    train_trials: int = 3
    test_trials: int = 10
    team_sizes: tuple[int, ...] = (3, 5)
    speed_ratios: tuple[float, ...] = (0.8, 1.05, 1.5)
    max_steps: int = 2000
    path_weight: float = 5.0
    base_seed: int = 0
    sampler_seed: int = 0
    startup_trials: int = 10
    mpc_real_time: bool = True

    def __post_init__(self) -> None:
        for name, low in (
            ("trials", 1),
            ("train_trials", 1),
            ("test_trials", 2),
            ("max_steps", 1),
            ("base_seed", 0),
            ("sampler_seed", 0),
            ("startup_trials", 1),
        ):
            object.__setattr__(self, name, check_integer(getattr(self, name), name, low))
        check_positive(self.path_weight, "path_weight", "s/m", allow_zero=True)
        object.__setattr__(self, "mpc_real_time", check_flag(self.mpc_real_time, "mpc_real_time"))
        sizes = tuple(
            check_integer(n, "team_sizes", 1) for n in check_distinct(self.team_sizes, "team_sizes")
        )
        ratios = tuple(
            check_positive(r, "speed_ratios", "Vp/Ve")
            for r in check_distinct(self.speed_ratios, "speed_ratios")
        )
        object.__setattr__(self, "team_sizes", sizes)
        object.__setattr__(self, "speed_ratios", ratios)
        self.sweep(self.train_trials)  # validates every cell (speeds, initial poses)

    def sweep(self, trials: int) -> SweepConfig:
        """Return the grid as a GUT sweep of ``trials`` per cell (seeds of :func:`trial_seed`)."""
        return SweepConfig(
            team_sizes=self.team_sizes,
            speed_ratios=self.speed_ratios,
            methods=("gut",),
            trials=trials,
            base_seed=self.base_seed,
            max_steps=self.max_steps,
            overrides=scheme_overrides(self.mpc_real_time),
        )

    @property
    def cells(self) -> int:
        """(team size, ratio) cells of the grid."""
        return len(self.team_sizes) * len(self.speed_ratios)

    def objective_settings(self) -> dict[str, Any]:
        """Return what defines the objective (a study resumes only with the same values)."""
        return {
            "team_sizes": list(self.team_sizes),
            "speed_ratios": list(self.speed_ratios),
            "train_trials": self.train_trials,
            "max_steps": self.max_steps,
            "path_weight": self.path_weight,
            "base_seed": self.base_seed,
            "search_space": {k: list(v) for k, v in SEARCH_SPACE.items()},
            # absent for the converged MPC, so studies from before the field still resume
            **({"mpc_real_time": True} if self.mpc_real_time else {}),
        }

    def as_dict(self) -> dict[str, Any]:
        """Plain-JSON description."""
        out = asdict(self)
        out["team_sizes"], out["speed_ratios"] = list(self.team_sizes), list(self.speed_ratios)
        return out

    def with_changes(self, **changes: Any) -> TuneConfig:
        """Return a copy with some fields replaced (validated again)."""
        return replace(self, **changes)


#: ``gutopt-experiments tune``'s defaults (sized to finish within 15 minutes on 2 cores).
TUNE = TuneConfig()


def tasks(
    config: TuneConfig, params: dict[str, Any], arm: str, *, held_out: bool = False
) -> list[TuneTask]:
    """Return the episodes of one parameter set: the training trials, or the held-out ones."""
    count = config.test_trials if held_out else config.train_trials
    offset = HELD_OUT_OFFSET if held_out else 0
    sweep = config.sweep(1)
    frozen = tuple(sorted(params.items()))
    return [
        TuneTask(
            config=sweep.episode_config(n, r, "gut", trial=offset + k),
            trial=offset + k,
            params=frozen,
            arm=arm,
        )
        # Longest first (more pursuers, slower ones), so that the workers finish together.
        for n in sorted(config.team_sizes, reverse=True)
        for r in sorted(config.speed_ratios)
        for k in range(count)
    ]
