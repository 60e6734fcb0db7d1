"""Optional live matplotlib view of an :class:`~gutopt.arena.Arena`."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from gutopt import constants
from gutopt.geometry import Box

__all__ = ["ArenaView", "place_robots"]


class ArenaView:
    """Draw robots as discs with a heading tick, updated every step.

    Parameters
    ----------
    box : Box
        Arena limits [m].
    number_of_robots : int
        Robots to draw.
    colors : sequence of str, optional
        One matplotlib colour per robot.
    """

    def __init__(self, box: Box, number_of_robots: int, colors: list[str] | None = None) -> None:
        import matplotlib.pyplot as plt
        from matplotlib.patches import Circle, Rectangle

        self._plt = plt
        self.figure, self.axes = plt.subplots(figsize=(8, 5))
        self.axes.add_patch(
            Rectangle((box.xmin, box.ymin), box.width, box.height, fill=False, linewidth=2)
        )
        self.axes.set_xlim(box.xmin - 0.1, box.xmax + 0.1)
        self.axes.set_ylim(box.ymin - 0.1, box.ymax + 0.1)
        self.axes.set_aspect("equal")
        colors = colors or [f"C{i % 10}" for i in range(number_of_robots)]
        radius = constants.ROBOT_DIAMETER / 2.0
        self._discs = [Circle((0.0, 0.0), radius, color=c, alpha=0.7) for c in colors]
        for disc in self._discs:
            self.axes.add_patch(disc)
        (self._ticks,) = self.axes.plot([], [], "k-", linewidth=1.5)

    def draw(self, poses: NDArray[np.float64]) -> None:
        """Redraw the robots at ``poses`` (3 x N: m, m, rad)."""
        place_robots(self._discs, self._ticks, poses)
        self.figure.canvas.draw_idle()
        self._plt.pause(1e-3)


def place_robots(discs: Sequence[Any], ticks: Any, poses: NDArray[np.float64]) -> None:
    """Move each robot's disc to its pose and draw its heading tick (matplotlib artists).

    Parameters
    ----------
    discs : sequence of matplotlib.patches.Circle
        One disc per robot (column of ``poses``).
    ticks : matplotlib.lines.Line2D
        One line holding every robot's heading tick, a robot radius long.
    poses : numpy.ndarray, shape (3, N)
        ``(x [m], y [m], theta [rad])`` per robot.
    """
    radius = constants.ROBOT_DIAMETER / 2.0
    xs: list[float] = []
    ys: list[float] = []
    for disc, (x, y, th) in zip(discs, poses.T, strict=True):
        disc.center = (x, y)
        xs += [x, x + radius * np.cos(th), np.nan]
        ys += [y, y + radius * np.sin(th), np.nan]
    ticks.set_data(xs, ys)
