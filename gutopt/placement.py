"""Random, well-separated initial poses (numpy only; used by the arena and the scenarios)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from gutopt.geometry import ARENA, Box

__all__ = ["random_initial_poses"]


def random_initial_poses(
    n: int,
    rng: np.random.Generator,
    box: Box = ARENA,
    spacing: float = 0.3,
    margin: float = 0.2,
    max_tries: int = 10_000,
) -> NDArray[np.float64]:
    """Draw random, well-separated poses inside the arena.

    Parameters
    ----------
    n : int
        Number of robots.
    rng : numpy.random.Generator
        Source of randomness.
    box : Box
        Arena [m].
    spacing : float
        Minimum distance between any two centres [m].
    margin : float
        Minimum distance from a centre to the walls [m].
    max_tries : int
        Rejection-sampling budget.

    Returns
    -------
    numpy.ndarray, shape (3, n)
        Poses [m, m, rad]; headings uniform in [-pi, pi).

    Raises
    ------
    ValueError
        If ``n`` robots cannot be placed with that spacing within ``max_tries`` draws.
    """
    inner = box.shrink(margin)
    points: list[NDArray[np.float64]] = []
    for _ in range(max_tries):
        if len(points) == n:
            break
        p = rng.uniform((inner.xmin, inner.ymin), (inner.xmax, inner.ymax))
        if all(np.hypot(*(p - q)) >= spacing for q in points):
            points.append(p)
    if len(points) < n:
        raise ValueError(f"could not place {n} robots {spacing} m apart in {inner}")
    xy = np.array(points).T
    theta = rng.uniform(-np.pi, np.pi, size=n)
    return np.vstack((xy, theta))
