"""Initial poses of the paper's scenarios (1, 3 and 5 pursuers against one evader).

The defaults are the poses of the authors' Robotarium scripts (docs/robotarium.md, "The
authors' scripts"); random valid poses are available for robustness studies.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from gutopt._validation import as_array, check_integer, fail
from gutopt.geometry import ARENA, Box
from gutopt.placement import random_initial_poses

__all__ = ["Scenario", "default_scenario", "random_scenario"]

_PURSUERS_3 = [(0.0, 0.8, 0.0), (-1.4, -0.8, 0.0), (1.4, -0.8, 0.0)]
_PURSUERS_5 = [*_PURSUERS_3, (-1.4, 0.0, 0.0), (1.4, 0.0, 0.0)]
_EVADER_MULTI = (-0.5, 0.121, 0.0)
_PURSUER_1 = (-1.4, -0.8, 0.0)
_EVADER_1 = (1.333, 0.830, 1.0)


@dataclass(frozen=True)
class Scenario:
    """Initial poses of one episode.

    Attributes
    ----------
    pursuers : numpy.ndarray, shape (3, N)
        Pursuer poses: x [m], y [m], theta [rad]; N >= 1.
    evader : numpy.ndarray, shape (3,)
        Evader pose: x [m], y [m], theta [rad].

    Raises
    ------
    ValueError
        If either is not a finite array of that shape (both are stored as float64 copies).
    """

    pursuers: NDArray[np.float64]
    evader: NDArray[np.float64]

    def __post_init__(self) -> None:
        pursuers = as_array(self.pursuers, "pursuers", (3, None), nonempty=True)
        object.__setattr__(self, "pursuers", pursuers)
        object.__setattr__(self, "evader", as_array(self.evader, "evader", (3,)))

    @property
    def n_pursuers(self) -> int:
        """Number of pursuers."""
        return int(self.pursuers.shape[1])

    def poses(self) -> NDArray[np.float64]:
        """All poses, shape (3, N + 1): pursuers first, the evader last."""
        return np.hstack((self.pursuers, self.evader.reshape(3, 1)))


def default_scenario(n_pursuers: int) -> Scenario:
    """Return the paper's initial poses for 1, 3 or 5 pursuers.

    Parameters
    ----------
    n_pursuers : int
        1, 3 or 5.

    Raises
    ------
    ValueError
        For any other team size (use :func:`random_scenario`).
    """
    if n_pursuers == 1:
        return Scenario(pursuers=np.array([_PURSUER_1], dtype=float).T, evader=np.array(_EVADER_1))
    if n_pursuers in (3, 5):
        table = _PURSUERS_3 if n_pursuers == 3 else _PURSUERS_5
        return Scenario(pursuers=np.array(table, dtype=float).T, evader=np.array(_EVADER_MULTI))
    fail("n_pursuers", "1, 3 or 5 (the paper's poses; random_scenario for others)", n_pursuers)


def random_scenario(
    n_pursuers: int,
    rng: np.random.Generator,
    box: Box = ARENA,
    spacing: float = 0.4,
) -> Scenario:
    """Draw random valid initial poses (inside the arena, ``spacing`` m apart).

    Parameters
    ----------
    n_pursuers : int
        Number of pursuers (>= 1).
    rng : numpy.random.Generator
        Source of randomness.
    box : Box
        Arena [m].
    spacing : float
        Minimum distance between any two robots [m].
    """
    check_integer(n_pursuers, "n_pursuers", minimum=1)
    poses = random_initial_poses(n_pursuers + 1, rng, box=box, spacing=spacing)
    return Scenario(pursuers=poses[:, :n_pursuers].copy(), evader=poses[:, n_pursuers].copy())
