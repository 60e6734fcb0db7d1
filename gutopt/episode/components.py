"""Build an episode's controller and evader from its config (numpy + scipy only).

Kept apart from :mod:`gutopt.episode.factory` (which also builds the MPC tracker and the
OSQP safety filter) so that the hardware runner (:mod:`gutopt.robotarium`) uses the very
same builders on the Robotarium, where CasADi and OSQP are absent.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from gutopt.control.controllers.base import PursuitController
from gutopt.control.controllers.baselines import CBPursuit, PPPursuit
from gutopt.control.controllers.gut import GUTPursuit
from gutopt.control.controllers.voronoi import VoronoiPursuit
from gutopt.episode.config import EpisodeConfig
from gutopt.pursuit import (
    EvaderPolicy,
    EvaderSettings,
    PursuitUtilityCoefficients,
    RandomWaypointEvader,
    RandomWaypointSettings,
    ReactiveEvader,
    SwitchingEvader,
    build_pursuit_gut,
)
from gutopt.pursuit.evaders import AUTHORS_WAYPOINT_SETTINGS

__all__ = [
    "EVADER_PROJECTION_DISTANCE",
    "evader_unicycle_command",
    "evader_unicycle_floats",
    "is_captured",
    "make_controller",
    "make_evader",
]

#: Projection distance of the evader's go-to-velocity map [m], the Robotarium's default
#: (``create_si_to_uni_mapping``); the same in the simulated episodes and on the hardware.
EVADER_PROJECTION_DISTANCE: float = 0.05


def evader_unicycle_command(
    velocity: NDArray[np.float64], theta: float, projection_distance: float
) -> NDArray[np.float64]:
    """``safety.si_to_uni(velocity.reshape(2, 1), pose, projection_distance)`` of one robot.

    The closed loop's fast path for the evader's command (finite inputs, not validated): the
    unicycle command (2, 1) ``(v [m/s], omega [rad/s])`` that moves the point
    ``projection_distance`` [m] ahead of a robot at heading ``theta`` [rad] with ``velocity``
    (2,) [m/s]; the same operations in scalar arithmetic, so the same numbers (tested).
    """
    v, omega = evader_unicycle_floats(velocity, theta, projection_distance)
    return np.array(((v,), (omega,)))


def evader_unicycle_floats(
    velocity: NDArray[np.float64], theta: float, projection_distance: float
) -> tuple[float, float]:
    """:func:`evader_unicycle_command`'s two numbers ``(v [m/s], omega [rad/s])`` as floats."""
    c, s = math.cos(theta), math.sin(theta)
    vx, vy = float(velocity[0]), float(velocity[1])
    return c * vx + s * vy, (c * vy - s * vx) / projection_distance


def is_captured(config: EpisodeConfig, distances: NDArray[np.float64]) -> bool:
    """Whether the pursuer-to-evader ``distances`` [m] meet ``config``'s capture rule.

    ``"all"``: the largest within ``config.capture_distance``; ``"sum"``: their sum;
    ``"mean"``: their mean (the same test in the simulated episodes and on the hardware).
    """
    rule = config.capture_rule
    d = distances
    limit = config.capture_distance
    if d.ndim == 1 and 0 < d.size < _SMALL_SUM:
        # Python floats: numpy sums fewer than 8 numbers in order, as Python does; "all"
        # as every distance within (numpy's max is NaN where one is: not captured either)
        values = d.tolist()
        if rule == "all":
            return all(v <= limit for v in values)
        total = sum(values[1:], values[0])
        return bool((total if rule == "sum" else total / len(values)) <= limit)
    value = d.max() if rule == "all" else d.sum() if rule == "sum" else d.mean()
    return bool(value <= limit)


#: Below this many distances :func:`is_captured` reduces in Python floats (numpy's pairwise
#: summation is the plain sum in order below 8 numbers).
_SMALL_SUM = 8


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
