"""Matplotlib pictures of the pursuit-evasion arena for the environments' ``render()``.

``"rgb_array"`` draws on an off-screen Agg canvas (no window, no pyplot). ``"human"``
draws the same picture on a pyplot figure and lets the GUI process its events; under a
non-interactive backend (Agg, as in headless tests and CI) nothing is shown and nothing
waits.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from gutopt import constants
from gutopt.arena_view import place_robots
from gutopt.geometry import ARENA

__all__ = ["RENDER_MODES", "ArenaPicture"]

#: The render modes of the environments.
RENDER_MODES: tuple[str, ...] = ("human", "rgb_array")
#: Backends that never open a window (``"human"`` then draws and returns at once).
_NON_INTERACTIVE = {"agg", "cairo", "pdf", "pgf", "ps", "svg", "template"}


class ArenaPicture:
    """A picture of the arena: robots, the evader's capture circle, waypoints, a caption.

    Pursuers are blue, the evader red, each with a heading tick.

    Parameters
    ----------
    n_pursuers : int
        Pursuers (robots ``0 .. n-1``; robot ``n`` is the evader).
    capture_distance : float
        Radius of the circle drawn around the evader [m].
    human : bool
        Draw on a pyplot window (``"human"``) instead of an off-screen canvas.
    """

    def __init__(self, n_pursuers: int, capture_distance: float, human: bool = False) -> None:
        from matplotlib.patches import Circle, Rectangle

        if human:
            import matplotlib.pyplot as plt

            self._plt = plt
            self.figure = plt.figure(figsize=(6.4, 4.4))
        else:
            from matplotlib.backends.backend_agg import FigureCanvasAgg
            from matplotlib.figure import Figure

            self._plt = None
            self.figure = Figure(figsize=(6.4, 4.4), dpi=80)
            FigureCanvasAgg(self.figure)
        ax = self.figure.add_subplot(1, 1, 1)
        self.axes = ax
        box = ARENA
        ax.add_patch(
            Rectangle((box.xmin, box.ymin), box.width, box.height, fill=False, linewidth=2)
        )
        ax.set_xlim(box.xmin - 0.1, box.xmax + 0.1)
        ax.set_ylim(box.ymin - 0.1, box.ymax + 0.1)
        ax.set_aspect("equal")
        ax.set_xticks([])
        ax.set_yticks([])
        radius = constants.ROBOT_DIAMETER / 2.0
        colors = ["tab:blue"] * n_pursuers + ["tab:red"]
        self._discs = [Circle((0.0, 0.0), radius, color=c, alpha=0.8) for c in colors]
        for disc in self._discs:
            ax.add_patch(disc)
        self._capture = Circle(
            (0.0, 0.0), capture_distance, fill=False, linestyle="--", color="tab:red"
        )
        ax.add_patch(self._capture)
        (self._ticks,) = ax.plot([], [], "k-", linewidth=1.5)
        (self._waypoints,) = ax.plot([], [], "x", color="tab:blue", markersize=6)
        self._caption = ax.set_title("")
        self.figure.tight_layout()

    def draw(
        self,
        poses: NDArray[np.float64],
        caption: str = "",
        waypoints: NDArray[np.float64] | None = None,
    ) -> NDArray[np.uint8] | None:
        """Draw ``poses`` (3 x N: m, m, rad); return an RGB image (H x W x 3) off screen.

        In ``"human"`` mode the window is updated and ``None`` returned.
        """
        place_robots(self._discs, self._ticks, poses)
        self._capture.center = (poses[0, -1], poses[1, -1])
        if waypoints is None:
            self._waypoints.set_data([], [])
        else:
            self._waypoints.set_data(waypoints[0], waypoints[1])
        self._caption.set_text(caption)
        canvas = self.figure.canvas
        if self._plt is None:
            canvas.draw()
            return np.asarray(canvas.buffer_rgba())[:, :, :3].copy()
        canvas.draw_idle()
        if self._plt.get_backend().lower() not in _NON_INTERACTIVE:
            self._plt.pause(1e-3)
        return None

    def close(self) -> None:
        """Release the figure (closes the window in ``"human"`` mode)."""
        if self._plt is not None:
            self._plt.close(self.figure)
