"""Small planar geometry helpers shared by the arena and the pursuit domain."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gutopt import constants
from gutopt._validation import check_instance, check_number, fail


def wrap_angle(theta: ArrayLike) -> NDArray[np.float64]:
    """Wrap angles to (-pi, pi] the way the Robotarium does, ``atan2(sin, cos)``.

    Parameters
    ----------
    theta : array_like
        Angles [rad].

    Returns
    -------
    numpy.ndarray
        The wrapped angles [rad], same shape as ``theta``.
    """
    th = np.asarray(theta, dtype=float)
    return np.arctan2(np.sin(th), np.cos(th))


def rotate(vector: NDArray[np.float64], angle: float) -> NDArray[np.float64]:
    """Rotate a planar vector counter-clockwise by ``angle`` [rad].

    Parameters
    ----------
    vector : numpy.ndarray, shape (2,)
        The vector (any unit).
    angle : float
        Rotation angle [rad].

    Returns
    -------
    numpy.ndarray, shape (2,)
        ``R(angle) @ vector``.
    """
    c, s = math.cos(angle), math.sin(angle)
    return np.array([c * vector[0] - s * vector[1], s * vector[0] + c * vector[1]])


@dataclass(frozen=True)
class Box:
    """An axis-aligned rectangle, the arena or a margin-shrunk copy of it.

    Parameters
    ----------
    xmin, xmax, ymin, ymax : float
        Limits [m], ``xmin < xmax`` and ``ymin < ymax``.
    """

    xmin: float = constants.ARENA_XMIN
    xmax: float = constants.ARENA_XMAX
    ymin: float = constants.ARENA_YMIN
    ymax: float = constants.ARENA_YMAX

    def __post_init__(self) -> None:
        for name in ("xmin", "xmax", "ymin", "ymax"):
            check_number(getattr(self, name), name, "m")
        if not (self.xmin < self.xmax and self.ymin < self.ymax):
            limits = (self.xmin, self.xmax, self.ymin, self.ymax)
            fail("Box limits (xmin, xmax, ymin, ymax)", "xmin < xmax and ymin < ymax", limits)

    @property
    def width(self) -> float:
        """Extent along x [m]."""
        return self.xmax - self.xmin

    @property
    def height(self) -> float:
        """Extent along y [m]."""
        return self.ymax - self.ymin

    def as_array(self) -> NDArray[np.float64]:
        """Return ``[xmin, xmax, ymin, ymax]`` [m], the Robotarium's ``boundary_points``."""
        return np.array([self.xmin, self.xmax, self.ymin, self.ymax])

    def shrink(self, margin: float) -> Box:
        """Return the box moved inwards by ``margin`` [m] on every side.

        Raises
        ------
        ValueError
            If the margin is negative, not finite, or leaves an empty box.
        """
        check_number(margin, "margin", "m", minimum=0.0)
        if 2.0 * margin >= min(self.width, self.height):
            half = min(self.width, self.height) / 2.0
            fail("margin", f"< {half:g} m (half the box's shorter side)", margin)
        return Box(self.xmin + margin, self.xmax - margin, self.ymin + margin, self.ymax - margin)

    def contains(self, points: ArrayLike) -> NDArray[np.bool_]:
        """Tell which points lie inside the closed box.

        Parameters
        ----------
        points : array_like, shape (2, N) or (2,)
            Positions [m], one column per point.

        Returns
        -------
        numpy.ndarray of bool, shape (N,) (or a 0-d array for one point)
        """
        p = np.asarray(points, dtype=float)
        return (p[0] >= self.xmin) & (p[0] <= self.xmax) & (p[1] >= self.ymin) & (p[1] <= self.ymax)

    def clip(self, points: ArrayLike) -> NDArray[np.float64]:
        """Project points onto the closed box (nearest point inside).

        Parameters
        ----------
        points : array_like, shape (2, N) or (2,)
            Positions [m].

        Returns
        -------
        numpy.ndarray
            Clipped positions [m], same shape as ``points``.
        """
        p = np.array(points, dtype=float)
        p[0] = np.clip(p[0], self.xmin, self.xmax)
        p[1] = np.clip(p[1], self.ymin, self.ymax)
        return p

    def wall_distances(self, point: ArrayLike) -> NDArray[np.float64]:
        """Distances [m] from a point to the four walls, ordered ``[xmin, xmax, ymin, ymax]``."""
        x, y = np.asarray(point, dtype=float)[:2]
        return np.array([x - self.xmin, self.xmax - x, y - self.ymin, self.ymax - y])


#: The Robotarium arena, 3.2 m x 2.0 m centred at the origin.
ARENA = Box()


@functools.lru_cache(maxsize=64)
def shrunk(box: Box, margin: float) -> Box:
    """Return ``box.shrink(margin)`` (``box`` itself for margin 0), cached: boxes are frozen.

    Parameters
    ----------
    box : Box
        The box [m].
    margin : float
        Inward offset on every side [m], >= 0.
    """
    return box.shrink(margin) if margin > 0.0 else box


def check_box(value: object, name: str = "box") -> Box:
    """Return ``value`` if it is a :class:`Box`, else raise ``ValueError`` naming ``name``."""
    return check_instance(value, name, Box, "a gutopt.geometry.Box")
