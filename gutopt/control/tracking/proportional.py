"""The Robotarium's go-to-point law as a tracking layer (numpy only)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gutopt._validation import check_positive
from gutopt.unicycle import projection_points, si_to_uni

__all__ = ["ProportionalTracker", "clip_speeds"]


def clip_speeds(dxi: ArrayLike, max_speed: ArrayLike) -> NDArray[np.float64]:
    """Scale each column of ``dxi`` (2 x N, m/s) down to norm at most ``max_speed`` [m/s]."""
    v = np.array(dxi, dtype=float)
    norms = np.hypot(v[0], v[1])
    limit = np.broadcast_to(np.asarray(max_speed, dtype=float), norms.shape)
    scale = np.ones_like(norms)
    over = norms > limit
    scale[over] = limit[over] / norms[over]
    return v * scale


class ProportionalTracker:
    """The Robotarium's plain go-to-point law through a projection point.

    ``dxi = gain * (reference - p)`` for the point ``p`` a distance ``projection_distance``
    ahead of the robot, clipped to each robot's speed limit, then mapped to (v, omega) with
    :func:`gutopt.unicycle.si_to_uni` (the Robotarium's ``create_si_to_uni_mapping``; the
    same map as :func:`safety.si_to_uni`, on numpy alone). The speed limit
    holds for the projection point and hence for ``|v|``. The law steers the projection point,
    so the robot centre settles within ``projection_distance`` of a fixed reference.

    Parameters
    ----------
    gain : float
        Proportional gain [1/s].
    projection_distance : float
        Distance of the projection point ahead of the wheel axle [m].

    Attributes
    ----------
    last_failures : int
        Always 0: the law has no solver to fail.
    """

    name = "proportional"
    last_failures = 0

    def __init__(self, gain: float = 1.0, projection_distance: float = 0.05) -> None:
        self.gain = check_positive(gain, "gain", "1/s")
        self.projection_distance = check_positive(projection_distance, "projection_distance", "m")

    def reset(self) -> None:
        """Nothing to forget: the law is memoryless."""

    def track(
        self,
        poses: NDArray[np.float64],
        references: NDArray[np.float64],
        max_speed: NDArray[np.float64],
    ) -> NDArray[np.float64]:
        """Unicycle commands (2 x N: m/s, rad/s) towards the references (see class doc)."""
        points = projection_points(poses, self.projection_distance)
        dxi = clip_speeds(self.gain * (np.asarray(references) - points), max_speed)
        return si_to_uni(dxi, poses, self.projection_distance)
