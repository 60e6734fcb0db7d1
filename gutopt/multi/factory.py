"""Build a multi-evader episode's controller and safety filter from its config."""

from __future__ import annotations

import numpy as np

from gutopt.episode.components import make_controller
from gutopt.multi.config import MultiConfig
from gutopt.multi.controllers import (
    GreedyPursuit,
    HungarianPursuit,
    MultiController,
    MultiGUTPursuit,
    MultiVoronoiPursuit,
)
from gutopt.multi.grouping import GroupingModel, GroupingSettings
from gutopt.pursuit import EvaderSettings

__all__ = ["barrier_limits", "make_multi_controller"]


def make_multi_controller(config: MultiConfig) -> MultiController:
    """Build the controller named by ``config.method`` (numpy + scipy only).

    The GUT's groups run the single-evader GUT of :func:`gutopt.episode.components.make_controller`
    (same payoff coefficients, evader model and decision period); its grouping model
    knows the capture distance, the group cap and the evaders' model.
    """
    m = config.method
    if m.startswith("greedy-"):
        return GreedyPursuit(m.split("-")[1])
    if m.startswith("hungarian-"):
        return HungarianPursuit(m.split("-")[1])
    if m == "voronoi":
        return MultiVoronoiPursuit()
    group = make_controller(config.base)
    settings = GroupingSettings(
        max_group=config.max_group, capture_distance=config.capture_distance
    )
    model = GroupingModel(settings, EvaderSettings(speed=config.evader_speed))
    return MultiGUTPursuit(
        group_tree=group.tree,  # type: ignore[attr-defined]
        model=model,
        decision_period=config.decision_period,
        regroup_threshold=config.regroup_threshold,
        regroup_fraction=config.regroup_fraction,
        formations=m == "gut",
        name=m,
    )


def barrier_limits(config: MultiConfig, n_free: int) -> np.ndarray:
    """Per-point speed limits [m/s] of the filter: P pursuers, then the E evaders.

    The first ``n_free`` evader entries are the free evaders; the rest belong to the
    captured evaders' static obstacle points, which the filter pins at zero velocity
    whatever their limit (it counts them among its points).
    """
    limits = np.full(config.n_pursuers + config.n_evaders, config.pursuer_speed)
    limits[config.n_pursuers :] = config.evader_speed
    return limits
