"""The tracker protocol and the tracking layer's default horizon."""

from __future__ import annotations

from typing import Protocol

import numpy as np
from numpy.typing import NDArray

__all__ = ["DEFAULT_HORIZON", "Tracker"]

#: MPC prediction horizon of the episodes and of :class:`~gutopt.control.MPCTracker` [steps]:
#: 10 steps (0.33 s) plus the DARE terminal cost track the pursuit references as well as 20
#: (the same captures, capture times and path lengths on 5v1 GUT episodes) at about half
#: the cost (the README's closed-loop benchmark).
DEFAULT_HORIZON: int = 10


class Tracker(Protocol):
    """What the closed loop needs from a tracking layer.

    Attributes
    ----------
    name : str
        The layer's name in results and logs.
    last_failures : int
        Robots whose last :meth:`track` call used a documented fallback instead of a solved
        command (0 for a law that cannot fail); the loop sums it into
        ``EpisodeResult.tracking_failures``.
    """

    name: str
    last_failures: int

    def reset(self) -> None:
        """Forget all state (warm starts, failure count) before a new episode."""
        ...

    def track(
        self,
        poses: NDArray[np.float64],
        references: NDArray[np.float64],
        max_speed: NDArray[np.float64],
    ) -> NDArray[np.float64]:
        """Unicycle commands, shape (2, N), driving each robot towards its reference.

        Parameters
        ----------
        poses : numpy.ndarray, shape (3, N)
            Robot poses (x [m], y [m], theta [rad]).
        references : numpy.ndarray, shape (2, N)
            Reference points [m].
        max_speed : numpy.ndarray, shape (N,)
            Each robot's linear speed limit [m/s], to be respected by the commands.

        Returns
        -------
        numpy.ndarray, shape (2, N)
            ``(v [m/s], omega [rad/s])`` per robot.
        """
        ...
