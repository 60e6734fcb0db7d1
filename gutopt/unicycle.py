"""Unicycle <-> projection-point maps on numpy alone (the hardware has no OSQP).

The same maps as :mod:`safety.transforms` (tested bit for bit equal), kept here so that the
tracking layer imports where only numpy and scipy exist.  A unicycle at ``(x, y, theta)`` is
steered through the point ``d`` ahead of its centre, whose velocity ``(vx, vy)`` maps to

    v = cos(theta) vx + sin(theta) vy,   omega = (-sin(theta) vx + cos(theta) vy) / d.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from gutopt import constants

__all__ = ["projection_points", "si_to_uni", "wheel_factors"]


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


def wheel_factors(
    dxu: NDArray[np.float64],
    max_wheel_speed: float = constants.MAX_WHEEL_SPEED,
    wheel_radius: float = constants.WHEEL_RADIUS,
    base_length: float = constants.BASE_LENGTH,
) -> NDArray[np.float64]:
    """Largest factors in (0, 1], one per robot, that bring each command within the wheels.

    The wheel speeds ``(2 v -+ L omega) / (2 r)`` are both within ``+-phi_max`` iff
    ``2 |v| + L |omega| <= 2 r phi_max``; scaling ``(v, omega)`` keeps the direction of
    motion.  The bound holds for every base length up to ``base_length`` (rps v1's robot has
    0.105 m, V2's 0.11 m).

    Parameters
    ----------
    dxu : numpy.ndarray, shape (2, N)
        Commands ``(v [m/s], omega [rad/s])``.
    max_wheel_speed : float
        ``phi_max`` [rad/s] (kept a relative 1e-9 inside).
    wheel_radius, base_length : float
        ``r`` and ``L`` [m].

    Returns
    -------
    numpy.ndarray, shape (N,)
    """
    need = 2.0 * np.abs(dxu[0]) + base_length * np.abs(dxu[1])
    room = 2.0 * wheel_radius * max_wheel_speed * (1.0 - 1e-9)
    return np.minimum(1.0, room / np.maximum(need, 1e-300))
