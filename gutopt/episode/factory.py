"""Build an episode's components (controller, tracker, evader, safety filter) from its config."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from gutopt.control import (
    CBPursuit,
    GUTPursuit,
    MPCTracker,
    PPPursuit,
    ProportionalTracker,
    PursuitController,
    Tracker,
    VoronoiPursuit,
)
from gutopt.episode.config import EpisodeConfig
from gutopt.pursuit import (
    AUTHORS_WAYPOINT_SETTINGS,
    EvaderPolicy,
    EvaderSettings,
    PursuitUtilityCoefficients,
    RandomWaypointEvader,
    RandomWaypointSettings,
    ReactiveEvader,
    SwitchingEvader,
    build_pursuit_gut,
)
from safety import UnicycleBarrier, WheelLimits

__all__ = ["make_barrier", "make_controller", "make_evader", "make_tracker"]


def make_evader(config: EpisodeConfig) -> EvaderPolicy:
    """Build the evader policy named by ``config.evader``, at ``config.evader_speed``."""
    if config.evader == "waypoint":
        return RandomWaypointEvader(RandomWaypointSettings(speed=config.evader_speed))
    if config.evader == "authors-waypoint":
        return RandomWaypointEvader(replace(AUTHORS_WAYPOINT_SETTINGS, speed=config.evader_speed))
    settings = EvaderSettings(speed=config.evader_speed)
    if config.evader == "switching":
        return SwitchingEvader(settings)
    approach, perturbation = config.evader.split("+")
    return ReactiveEvader(approach, perturbation, settings)


def make_controller(config: EpisodeConfig) -> PursuitController:
    """Build the pursuit controller named by ``config.method``.

    The GUT's payoff model knows the evader's top speed and perturbation sizes (the
    team's model of its opponent) and the velocity estimator's lag. The ablations
    ``"gut-greedy"`` and ``"gut-maximin-pure"`` use the same tree and payoffs with the
    decision rules ``"uniform"`` and ``"maximin"`` of :mod:`gutopt.tree.rules`.
    """
    if config.method == "cb":
        return CBPursuit()
    if config.method == "pp":
        return PPPursuit()
    if config.method == "voronoi":
        return VoronoiPursuit()
    evader_model = EvaderSettings(speed=config.evader_speed)
    coefficients = PursuitUtilityCoefficients.from_evader_settings(
        evader_model, estimation_delay=config.velocity_time_constant
    )
    rule = _GUT_RULES[config.method]
    tree = build_pursuit_gut(coefficients=coefficients, evader_model=evader_model, rule=rule)
    return GUTPursuit(tree=tree, decision_period=config.decision_period, name=config.method)


#: Decision rule of the pursuit GUT per method (the ablations replace the equilibrium).
_GUT_RULES = {"gut": "path", "gut-greedy": "uniform", "gut-maximin-pure": "maximin"}


def make_tracker(config: EpisodeConfig) -> Tracker:
    """Build the tracking layer named by ``config.tracking``."""
    if config.tracking == "proportional":
        return ProportionalTracker()
    return MPCTracker(horizon=config.mpc_horizon)


def make_barrier(config: EpisodeConfig) -> UnicycleBarrier:
    """Build the Robotarium v2 unicycle barrier certificate over all robots, with wheel rows.

    Per-robot speed limits (pursuers ``config.pursuer_speed``, the evader
    ``config.evader_speed``) are rows of the QP, so the filter never pushes a robot above
    its own top speed; the wheel-speed rows keep every output executable.
    """
    limits = np.full(config.n_pursuers + 1, config.pursuer_speed)
    limits[-1] = config.evader_speed
    return UnicycleBarrier(magnitude_limit=limits, wheel_limits=WheelLimits())
