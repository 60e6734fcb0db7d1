"""Unicycle <-> projection-point maps on numpy alone (the hardware has no OSQP).

The same maps as :mod:`safety.transforms` (tested bit for bit equal), kept here so that the
tracking layer imports where only numpy and scipy exist.  A unicycle at ``(x, y, theta)`` is
steered through the point ``d`` ahead of its centre, whose velocity ``(vx, vy)`` maps to

    v = cos(theta) vx + sin(theta) vy,   omega = (-sin(theta) vx + cos(theta) vy) / d.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["projection_points", "si_to_uni"]


def projection_points(
    poses: NDArray[np.float64], projection_distance: float
) -> NDArray[np.float64]:
    """Positions [m], shape (2, N), of the points ``projection_distance`` [m] ahead of the robots.

    Parameters
    ----------
    poses : numpy.ndarray, shape (3, N)
        Poses (x [m], y [m], theta [rad]).
    projection_distance : float
        ``d`` [m].

    Returns
    -------
    numpy.ndarray, shape (2, N)
    """
    poses = np.asarray(poses, dtype=np.float64)
    h = np.empty((2, poses.shape[1]))
    np.cos(poses[2], out=h[0])
    np.sin(poses[2], out=h[1])
    p = h * projection_distance
    p += poses[:2]
    return p


def si_to_uni(
    dxi: NDArray[np.float64], poses: NDArray[np.float64], projection_distance: float
) -> NDArray[np.float64]:
    """Unicycle commands ``(v [m/s], omega [rad/s])`` moving each projection point with ``dxi``.

    Parameters
    ----------
    dxi : numpy.ndarray, shape (2, N)
        Projection point velocities [m/s].
    poses : numpy.ndarray, shape (3, N)
        Poses (x [m], y [m], theta [rad]).
    projection_distance : float
        ``d`` [m].

    Returns
    -------
    numpy.ndarray, shape (2, N)
    """
    dxi = np.asarray(dxi, dtype=np.float64)
    poses = np.asarray(poses, dtype=np.float64)
    h = np.empty((2, poses.shape[1]))
    np.cos(poses[2], out=h[0])
    np.sin(poses[2], out=h[1])
    out = np.empty_like(dxi)
    along = h * dxi
    np.add(along[0], along[1], out=out[0])
    np.subtract(h[0] * dxi[1], h[1] * dxi[0], out=out[1])
    out[1] /= projection_distance
    return out
