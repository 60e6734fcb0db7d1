"""Small planar geometry helpers shared by the arena and the pursuit domain."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gutopt import constants


def wrap_angle(theta: ArrayLike) -> NDArray[np.float64]:
    """Wrap angles to (-pi, pi] the way the Robotarium does, ``atan2(sin, cos)``.

    Parameters
    ----------
    theta : array_like
        Angles (rad).

    Returns
    -------
    numpy.ndarray
        The wrapped angles (rad), same shape as ``theta``.
    """
    th = np.asarray(theta, dtype=float)
    return np.arctan2(np.sin(th), np.cos(th))


@dataclass(frozen=True)
class Box:
    """An axis-aligned rectangle, the arena or a margin-shrunk copy of it.

    Parameters
    ----------
    xmin, xmax, ymin, ymax : float
        Limits (m), ``xmin < xmax`` and ``ymin < ymax``.
    """

    xmin: float = constants.ARENA_XMIN
    xmax: float = constants.ARENA_XMAX
    ymin: float = constants.ARENA_YMIN
    ymax: float = constants.ARENA_YMAX

    def __post_init__(self) -> None:
        values = (self.xmin, self.xmax, self.ymin, self.ymax)
        if not all(math.isfinite(v) for v in values):
            raise ValueError(f"Box limits must be finite, got {values}")
        if not (self.xmin < self.xmax and self.ymin < self.ymax):
            raise ValueError(
                f"Box needs xmin < xmax and ymin < ymax, got x [{self.xmin}, {self.xmax}], "
                f"y [{self.ymin}, {self.ymax}]"
            )

    @property
    def width(self) -> float:
        """Extent along x (m)."""
        return self.xmax - self.xmin

    @property
    def height(self) -> float:
        """Extent along y (m)."""
        return self.ymax - self.ymin

    def as_array(self) -> NDArray[np.float64]:
        """Return ``[xmin, xmax, ymin, ymax]`` (m), the Robotarium's ``boundary_points``."""
        return np.array([self.xmin, self.xmax, self.ymin, self.ymax])

    def shrink(self, margin: float) -> Box:
        """Return the box moved inwards by ``margin`` (m) on every side.

        Raises
        ------
        ValueError
            If the margin is negative, not finite, or leaves an empty box.
        """
        if not math.isfinite(margin) or margin < 0.0:
            raise ValueError(f"margin must be a finite non-negative distance (m), got {margin}")
        if 2.0 * margin >= min(self.width, self.height):
            raise ValueError(
                f"margin {margin} m leaves nothing of a {self.width} m x {self.height} m box"
            )
        return Box(self.xmin + margin, self.xmax - margin, self.ymin + margin, self.ymax - margin)

    def contains(self, points: ArrayLike) -> NDArray[np.bool_]:
        """Tell which points lie inside the closed box.

        Parameters
        ----------
        points : array_like, shape (2, N) or (2,)
            Positions (m), one column per point.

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
            Positions (m).

        Returns
        -------
        numpy.ndarray
            Clipped positions (m), same shape as ``points``.
        """
        p = np.array(points, dtype=float)
        p[0] = np.clip(p[0], self.xmin, self.xmax)
        p[1] = np.clip(p[1], self.ymin, self.ymax)
        return p

    def wall_distances(self, point: ArrayLike) -> NDArray[np.float64]:
        """Distances (m) from a point to the four walls, ordered ``[xmin, xmax, ymin, ymax]``."""
        x, y = np.asarray(point, dtype=float)[:2]
        return np.array([x - self.xmin, self.xmax - x, y - self.ymin, self.ymax - y])


#: The Robotarium arena, 3.2 m x 2.0 m centred at the origin.
ARENA = Box()
