"""Initial poses for any team: P pursuers and E evaders, P + E <= 20."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from gutopt._validation import check_integer, fail
from gutopt.geometry import ARENA, Box
from gutopt.multi.config import MAX_ROBOTS
from gutopt.placement import random_initial_poses
from gutopt.scenarios import default_scenario

__all__ = ["INITIAL_SPACING", "initial_poses"]

#: Smallest distance between two robots at the start [m] (the single-evader default).
INITIAL_SPACING: float = 0.4


def initial_poses(
    n_pursuers: int, n_evaders: int, rng: np.random.Generator, box: Box = ARENA
) -> NDArray[np.float64]:
    """Return initial poses, shape (3, P + E): pursuers first, then the evaders.

    One evader against 1, 3 or 5 pursuers starts at the paper's poses (the authors'
    scripts); every other team is drawn from ``rng``: uniform positions at least
    :data:`INITIAL_SPACING` apart and 0.2 m from the walls, uniform headings.

    Parameters
    ----------
    n_pursuers, n_evaders : int
        P >= 1 and E >= 1 with P + E <= 20.
    rng : numpy.random.Generator
        Source of the draw (unused for the paper's poses).
    box : Box
        The arena [m].

    Raises
    ------
    ValueError
        On counts out of range.
    """
    p = check_integer(n_pursuers, "n_pursuers", minimum=1)
    e = check_integer(n_evaders, "n_evaders", minimum=1)
    if p + e > MAX_ROBOTS:
        fail("n_pursuers + n_evaders", f"at most {MAX_ROBOTS}", p + e, shown=f"{p} + {e}")
    if e == 1 and p in (1, 3, 5) and box == ARENA:
        return default_scenario(p).poses()
    return random_initial_poses(p + e, rng, box=box, spacing=INITIAL_SPACING)
