"""Build an episode's components (controller, tracker, evader, safety filter) from its config.

The controller and evader builders live in :mod:`gutopt.episode.components` (numpy + scipy
only, shared with the hardware runner) and are re-exported here.
"""

from __future__ import annotations

import numpy as np

from gutopt.control import MPCTracker, ProportionalTracker, Tracker
from gutopt.episode.components import make_controller, make_evader
from gutopt.episode.config import EpisodeConfig
from safety import SolverSettings, UnicycleBarrier, WheelLimits

__all__ = ["make_barrier", "make_controller", "make_evader", "make_tracker"]


def make_tracker(config: EpisodeConfig) -> Tracker:
    """Build the tracking layer named by ``config.tracking``."""
    if config.tracking == "proportional":
        return ProportionalTracker()
    return MPCTracker(horizon=config.mpc_horizon, real_time=config.mpc_real_time)


def make_barrier(config: EpisodeConfig) -> UnicycleBarrier:
    """Build the Robotarium v2 unicycle barrier certificate over all robots, with wheel rows.

    Per-robot speed limits (pursuers ``config.pursuer_speed``, the evader
    ``config.evader_speed``) are rows of the QP, so the filter never pushes a robot above
    its own top speed; the wheel-speed rows keep every output executable.  The QP is
    answered by the dense, KKT-certified shortcut (``SolverSettings(active_set=True)``,
    :mod:`safety.shortcut`) wherever it certifies an answer, by OSQP otherwise.
    """
    limits = np.full(config.n_pursuers + 1, config.pursuer_speed)
    limits[-1] = config.evader_speed
    settings = SolverSettings(active_set=True)
    return UnicycleBarrier(max_speed=limits, wheel_limits=WheelLimits(), solver_settings=settings)
