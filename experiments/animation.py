"""GIF animation of a recorded episode (matplotlib animation, Pillow writer)."""

from __future__ import annotations

import math
import os
from pathlib import Path

from matplotlib.animation import FuncAnimation, PillowWriter
from matplotlib.patches import Circle

from experiments.figures import draw_arena, new_figure
from experiments.worker import RecordedEpisode
from gutopt import constants
from gutopt._validation import check_integer

__all__ = ["animate_episode"]


def animate_episode(
    result: RecordedEpisode,
    path: str | os.PathLike[str],
    *,
    fps: int = 15,
    max_frames: int = 200,
    trail: int = 150,
    dpi: int = 80,
) -> Path:
    """Write a GIF of a recorded episode: robots as discs, recent paths as trails.

    Parameters
    ----------
    result : RecordedEpisode
        A recorded episode (:func:`experiments.worker.run_recorded`).
    path : str or path-like
        Output file (``.gif``).
    fps : int
        Frames per second of the GIF.
    max_frames : int
        At most this many frames: every ``ceil(steps / max_frames)``-th step is drawn.
    trail : int
        Length of the drawn trails (control steps).
    dpi : int
        Resolution (dots per inch; the frame is 6.4 x 4.4 inches).

    Returns
    -------
    pathlib.Path
        The file written.

    Raises
    ------
    ValueError
        If ``fps``, ``max_frames``, ``trail`` or ``dpi`` < 1.
    """
    for name, value in (("fps", fps), ("max_frames", max_frames), ("trail", trail), ("dpi", dpi)):
        check_integer(value, name, minimum=1)
    traj = result.trajectory
    n = result.config.n_pursuers
    stride = max(1, math.ceil((traj.shape[0] - 1) / max_frames))
    frames = list(range(0, traj.shape[0], stride))
    if frames[-1] != traj.shape[0] - 1:
        frames.append(traj.shape[0] - 1)
    figure = new_figure(6.4, 4.4, layout=None)  # a fixed layout: no re-layout per frame
    figure.subplots_adjust(left=0.12, right=0.98, bottom=0.11, top=0.93)
    ax = figure.add_subplot()
    draw_arena(ax)
    colors = [f"C{i}" for i in range(n)] + ["black"]
    radius = constants.ROBOT_DIAMETER / 2.0
    discs = [
        ax.add_patch(Circle(traj[0, :2, i], radius, color=c, alpha=0.8))
        for i, c in enumerate(colors)
    ]
    trails = [ax.plot([], [], lw=1.0, color=c)[0] for c in colors]
    clock = ax.text(0.02, 0.97, "", transform=ax.transAxes, va="top", fontsize=9)
    c = result.config
    ax.set_title(
        f"{c.method.upper()} {n}v1, Vp:Ve = {c.speed_ratio:g}:1, seed {c.seed}", fontsize=9
    )

    def draw(k: int) -> list[object]:
        start = max(0, k - trail)
        for i in range(n + 1):
            discs[i].center = (traj[k, 0, i], traj[k, 1, i])
            trails[i].set_data(traj[start : k + 1, 0, i], traj[start : k + 1, 1, i])
        clock.set_text(f"t = {k * constants.DT:.1f} s")
        return [*discs, *trails, clock]

    animation = FuncAnimation(figure, draw, frames=frames, blit=False, repeat=False)
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    animation.save(out, writer=PillowWriter(fps=fps), dpi=dpi)
    return out
