"""Maps between unicycle commands and single-integrator velocities of a projection point.

A unicycle at pose ``(x, y, theta)`` is represented by the point ``d`` metres ahead of its
centre, ``p = (x + d cos theta, y + d sin theta)``.  That point is fully actuated: its
velocity ``(vx, vy)`` [m/s] and the unicycle command ``(v, omega)`` [m/s, rad/s] are related by
the invertible map (for ``d > 0``)

    vx = cos(theta) v - d sin(theta) omega,   vy = sin(theta) v + d cos(theta) omega,
    v  = cos(theta) vx + sin(theta) vy,       omega = (-sin(theta) vx + cos(theta) vy) / d.

Since ``v`` is the heading component of ``(vx, vy)``, ``|v| <= ||(vx, vy)||``.

All arrays follow the Robotarium convention: one column per robot.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from safety._validation import as_finite_array, check_real, check_same_count

__all__ = ["projection_points", "si_to_uni", "uni_to_si"]


def _heading(poses: NDArray[np.float64]) -> NDArray[np.float64]:
    """Return the unit heading vectors ``(cos theta, sin theta)`` as a 2xN array."""
    h = np.empty((2, poses.shape[1]))
    np.cos(poses[2], out=h[0])
    np.sin(poses[2], out=h[1])
    return h


def _projection_points(
    poses: NDArray[np.float64], heading: NDArray[np.float64], d: float
) -> NDArray[np.float64]:
    p = heading * d
    p += poses[:2]
    return p


def _uni_to_si(
    dxu: NDArray[np.float64], heading: NDArray[np.float64], d: float
) -> NDArray[np.float64]:
    dw = d * dxu[1]
    out = heading * dxu[0]
    out[0] -= heading[1] * dw
    out[1] += heading[0] * dw
    return out


def _si_to_uni(
    dxi: NDArray[np.float64],
    heading: NDArray[np.float64],
    d: float,
    max_angular_speed: float | None,
) -> NDArray[np.float64]:
    out = np.empty_like(dxi)
    along = heading * dxi  # (cos vx, sin vy)
    np.add(along[0], along[1], out=out[0])
    across = heading[::-1] * dxi  # (sin vx, cos vy)
    np.subtract(across[1], across[0], out=out[1])
    out[1] /= d
    if max_angular_speed is not None:
        np.clip(out[1], -max_angular_speed, max_angular_speed, out=out[1])
    return out


def projection_points(poses: ArrayLike, projection_distance: float) -> NDArray[np.float64]:
    """Positions of the points ``projection_distance`` ahead of each unicycle.

    Parameters
    ----------
    poses : array_like, shape (3, N)
        Robot poses ``(x [m], y [m], theta [rad])``, one column per robot.
    projection_distance : float
        Distance ``d`` [m] from the robot centre to the projection point, ``d > 0``.

    Returns
    -------
    numpy.ndarray, shape (2, N)
        Projection point positions [m].

    Raises
    ------
    ValueError
        On a wrong shape, a non-finite entry or a non-positive distance.
    """
    x = as_finite_array(poses, "poses", 3)
    d = check_real(projection_distance, "projection_distance")
    return _projection_points(x, _heading(x), d)


def uni_to_si(dxu: ArrayLike, poses: ArrayLike, projection_distance: float) -> NDArray[np.float64]:
    """Velocity of the projection point produced by unicycle commands.

    Parameters
    ----------
    dxu : array_like, shape (2, N)
        Unicycle commands ``(v [m/s], omega [rad/s])``.
    poses : array_like, shape (3, N)
        Robot poses ``(x [m], y [m], theta [rad])``.
    projection_distance : float
        Distance ``d`` [m] of the projection point ahead of the centre, ``d > 0``.

    Returns
    -------
    numpy.ndarray, shape (2, N)
        Projection point velocities ``(vx, vy)`` [m/s].

    Raises
    ------
    ValueError
        On wrong shapes, mismatched robot counts, non-finite entries or ``d <= 0``.
    """
    u = as_finite_array(dxu, "dxu", 2)
    x = as_finite_array(poses, "poses", 3)
    check_same_count(u, "dxu", x, "poses")
    return _uni_to_si(u, _heading(x), check_real(projection_distance, "projection_distance"))


def si_to_uni(
    dxi: ArrayLike,
    poses: ArrayLike,
    projection_distance: float,
    max_angular_speed: float | None = None,
) -> NDArray[np.float64]:
    """Unicycle commands that move each projection point with the given velocity.

    This is also a plain tracking controller: feeding ``dxi = k (goal - p)`` gives a
    unicycle go-to-point law without any safety filter.

    Parameters
    ----------
    dxi : array_like, shape (2, N)
        Desired projection point velocities ``(vx, vy)`` [m/s].
    poses : array_like, shape (3, N)
        Robot poses ``(x [m], y [m], theta [rad])``.
    projection_distance : float
        Distance ``d`` [m] of the projection point ahead of the centre, ``d > 0``.
    max_angular_speed : float or None, optional
        If given, ``omega`` is clipped to ``[-max_angular_speed, max_angular_speed]`` [rad/s] (the
        Robotarium v1 map clips at pi).  Clipping changes the realised point velocity.

    Returns
    -------
    numpy.ndarray, shape (2, N)
        Unicycle commands ``(v [m/s], omega [rad/s])``.

    Raises
    ------
    ValueError
        On wrong shapes, mismatched robot counts, non-finite entries, ``d <= 0`` or a
        non-positive ``max_angular_speed``.
    """
    v = as_finite_array(dxi, "dxi", 2)
    x = as_finite_array(poses, "poses", 3)
    check_same_count(v, "dxi", x, "poses")
    d = check_real(projection_distance, "projection_distance")
    lim = None if max_angular_speed is None else check_real(max_angular_speed, "max_angular_speed")
    return _si_to_uni(v, _heading(x), d, lim)
