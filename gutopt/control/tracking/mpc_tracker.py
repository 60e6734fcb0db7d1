"""The default tracking layer: one CasADi MPC per pursuer, solved in one batched call."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from gutopt import constants
from gutopt.control.tracking.base import DEFAULT_HORIZON
from mpc import MPCSettings, Reference, UnicycleMPC

__all__ = ["MPCTracker"]


class MPCTracker:
    """Track each pursuer's reference point with its own unicycle MPC.

    All pursuers' problems are solved by one :meth:`mpc.UnicycleMPC.solve_many` call per
    control step, each warm-started from its own shifted previous plan. Each robot's
    speed limit is a runtime bound of its problem, so the pursuers' ``ratio * v_e`` is
    enforced here, before the safety filter, and never by rescaling afterwards.

    Parameters
    ----------
    horizon : int
        Prediction horizon [steps of ``dt``]; the episodes' default
        (:data:`~gutopt.control.tracking.DEFAULT_HORIZON`).
    settings : mpc.MPCSettings, optional
        Full settings; overrides ``horizon`` when given.

    Attributes
    ----------
    last_failures : int
        Robots whose last solve was not optimal (the MPC returned its documented
        fallback: the shifted previous plan or braking).
    """

    name = "mpc"

    def __init__(self, horizon: int = DEFAULT_HORIZON, settings: MPCSettings | None = None) -> None:
        self.settings = (
            settings if settings is not None else MPCSettings(horizon=horizon, dt=constants.DT)
        )
        self.mpc = UnicycleMPC(self.settings)
        self.last_failures = 0

    def reset(self) -> None:
        """Drop every robot's warm start before a new episode."""
        self.mpc.reset()
        self.last_failures = 0

    def track(
        self,
        poses: NDArray[np.float64],
        references: NDArray[np.float64],
        max_speed: NDArray[np.float64],
    ) -> NDArray[np.float64]:
        """Return the first MPC input (2 x N: m/s, rad/s) of every robot.

        Parameters
        ----------
        poses : numpy.ndarray, shape (3, N)
            Robot poses [m, m, rad].
        references : numpy.ndarray, shape (2, N)
            Reference points [m], held fixed over the horizon.
        max_speed : numpy.ndarray, shape (N,)
            Linear speed limit per robot [m/s].
        """
        refs = [Reference.point(references[:, i]) for i in range(references.shape[1])]
        plans = self.mpc.solve_many(poses, refs, max_speed=max_speed)
        self.last_failures = sum(not plan.solved for plan in plans)
        return np.column_stack([plan.u0 for plan in plans])
