"""Figures of a sweep (matplotlib, Agg canvas, no pyplot state): PNG and PDF.

* ``performance_<n>v1``: like the paper's Figs. 3-5 (b, c) -- for one team size, grouped
  bars of the pursuers' average path length per round ("energy") and of the time to
  capture, across the speed ratios, one bar per method, with confidence-interval error bars;
  the time bars carry the number of captured episodes they average.
* ``capture_rate``: captured fraction per cell with Wilson intervals, one panel per team size.
* ``trajectories_<n>v1``: the paths of one seeded episode per method (re-run with the
  saved configuration).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Rectangle

from experiments.stats import Estimate, Summary
from experiments.worker import RecordedEpisode
from gutopt import constants
from gutopt.geometry import ARENA

__all__ = [
    "FORMATS",
    "METHOD_COLORS",
    "capture_rate_figure",
    "draw_arena",
    "new_figure",
    "performance_figure",
    "save_figure",
    "trajectory_figure",
]

#: File formats written for every figure.
FORMATS: tuple[str, ...] = ("png", "pdf")
#: One colour per method, the same in every figure.
METHOD_COLORS: dict[str, str] = {
    "cb": "#4c72b0",
    "pp": "#dd8452",
    "gut": "#55a868",
    "voronoi": "#8172b3",
    "gut-greedy": "#937860",
    "gut-maximin-pure": "#da8bc3",
}
_LABELS = {
    "cb": "CB",
    "pp": "PP",
    "gut": "GUT",
    "voronoi": "Voronoi",
    "gut-greedy": "GUT greedy",
    "gut-maximin-pure": "GUT maximin",
}


def new_figure(width: float, height: float, layout: str | None = "constrained") -> Figure:
    """Create a figure (size in inches) on an Agg canvas, independent of pyplot."""
    figure = Figure(figsize=(width, height), layout=layout)
    FigureCanvasAgg(figure)
    return figure


def save_figure(
    figure: Figure, stem: str | os.PathLike[str], formats: Sequence[str] = FORMATS
) -> list[Path]:
    """Save ``figure`` as ``stem.<format>`` for each format; return the paths."""
    paths = []
    for fmt in formats:
        path = Path(f"{os.fspath(stem)}.{fmt}")
        path.parent.mkdir(parents=True, exist_ok=True)
        figure.savefig(path, dpi=150)
        paths.append(path)
    return paths


def _color(method: str) -> str:
    return METHOD_COLORS.get(method, "0.5")


def _bars(
    ax: Axes,
    summary: Summary,
    n_pursuers: int,
    estimate_of: str,
    ylabel: str,
    annotate_captures: bool = False,
) -> None:
    ratios, methods = summary.speed_ratios, summary.methods
    width = 0.8 / max(len(methods), 1)
    x = np.arange(len(ratios))
    for j, method in enumerate(methods):
        means, low, high, notes = [], [], [], []
        for r in ratios:
            cell = summary.cell(n_pursuers, r, method)
            e = Estimate.empty()
            if cell is not None:
                e = (
                    cell.capture_rate
                    if estimate_of == "capture_rate"
                    else cell.estimate(estimate_of)
                )
            mean = e.mean if e.mean is not None else np.nan
            means.append(mean)
            low.append(mean - e.ci_low if e.ci_low is not None else 0.0)
            high.append(e.ci_high - mean if e.ci_high is not None else 0.0)
            notes.append("" if cell is None else f"{cell.captured}/{cell.episodes}")
        offset = x + (j - (len(methods) - 1) / 2) * width
        ax.bar(
            offset,
            np.nan_to_num(means),
            width,
            yerr=[low, high],
            capsize=3,
            color=_color(method),
            label=_LABELS.get(method, method),
            edgecolor="black",
            linewidth=0.5,
        )
        if annotate_captures:
            for xo, m, h, note in zip(offset, means, high, notes, strict=True):
                y = (0.0 if np.isnan(m) else m) + h
                ax.annotate(
                    note,
                    (xo, y),
                    ha="center",
                    va="bottom",
                    fontsize=7,
                    xytext=(0, 2),
                    textcoords="offset points",
                )
    ax.set_xticks(x, [f"{r:g}:1" for r in ratios])
    ax.set_xlabel("speed ratio Vp:Ve")
    ax.set_ylabel(ylabel)
    ax.grid(axis="y", alpha=0.3)
    ax.set_axisbelow(True)


def _legend(figure: Figure, ax: Axes) -> None:
    handles, labels = ax.get_legend_handles_labels()
    figure.legend(handles, labels, loc="outside lower center", ncols=len(labels), frameon=False)


def performance_figure(summary: Summary, n_pursuers: int) -> Figure:
    """Energy per round and time to capture for one team size (the paper's Figs. 3-5 b, c)."""
    figure = new_figure(9.0, 3.6)
    energy, time = figure.subplots(1, 2)
    pct = f"{100 * summary.confidence:g} % CI"
    _bars(energy, summary, n_pursuers, "mean_path_length", "pursuer path length per round (m)")
    energy.set_title(f"(a) pursuer average energy per round ({pct})")
    _bars(time, summary, n_pursuers, "capture_time", "time to capture (s)", annotate_captures=True)
    time.set_title(f"(b) time to capture, captured episodes ({pct})")
    for ax in (energy, time):  # both quantities are >= 0; an interval may reach below
        ax.set_ylim(0.0, 1.08 * ax.get_ylim()[1])  # headroom for the capture counts
    _legend(figure, energy)
    figure.suptitle(f"{n_pursuers} pursuer{'s' if n_pursuers > 1 else ''} vs 1 evader")
    return figure


def capture_rate_figure(summary: Summary) -> Figure:
    """Plot the captured fraction per cell with Wilson intervals, one panel per team size."""
    sizes = summary.team_sizes
    figure = new_figure(3.4 * max(len(sizes), 1), 3.2)
    axes = np.atleast_1d(figure.subplots(1, max(len(sizes), 1), sharey=True))
    for ax, n in zip(axes, sizes, strict=False):
        _bars(ax, summary, n, "capture_rate", "capture rate")
        ax.set_ylim(0.0, 1.08)
        ax.set_title(f"{n}v1")
    _legend(figure, axes[0])
    return figure


def draw_arena(ax: Axes) -> None:
    """Draw the Robotarium arena's boundary [m] on ``ax`` with equal axes."""
    ax.add_patch(Rectangle((ARENA.xmin, ARENA.ymin), ARENA.width, ARENA.height, fill=False, lw=1.5))
    ax.set_xlim(ARENA.xmin - 0.05, ARENA.xmax + 0.05)
    ax.set_ylim(ARENA.ymin - 0.05, ARENA.ymax + 0.05)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")


def _outcome(result: RecordedEpisode) -> str:
    if result.capture_time is not None:
        return f"captured at {result.capture_time:.1f} s"
    return f"not captured in {result.steps * constants.DT:.0f} s"


def trajectory_figure(results: Sequence[RecordedEpisode]) -> Figure:
    """Plot the paths of a few recorded episodes, one panel each (pursuers coloured).

    Parameters
    ----------
    results : sequence of RecordedEpisode
        Episodes from :func:`experiments.worker.run_recorded` (or
        ``RecordedEpisode.from_result`` of a result recorded with ``record_trajectory=True``).
    """
    figure = new_figure(4.6 * max(len(results), 1), 3.3)
    axes = np.atleast_1d(figure.subplots(1, max(len(results), 1)))
    for ax, result in zip(axes, results, strict=False):
        traj = result.trajectory
        n = result.config.n_pursuers
        draw_arena(ax)
        for i in range(n):
            ax.plot(traj[:, 0, i], traj[:, 1, i], lw=1.0, color=f"C{i}", label=f"pursuer {i + 1}")
            ax.plot(traj[0, 0, i], traj[0, 1, i], "o", ms=4, color=f"C{i}")
        ax.plot(traj[:, 0, n], traj[:, 1, n], "--", lw=1.0, color="black", label="evader")
        ax.plot(traj[0, 0, n], traj[0, 1, n], "o", ms=4, color="black")
        end = traj[-1, :2, n]
        ax.plot(*end, "x", ms=7, color="black")
        if result.captured:
            ax.add_patch(
                Circle(end, result.config.capture_distance, fill=False, ls=":", color="red")
            )
        method = result.config.method
        ax.set_title(f"{_LABELS.get(method, method)}: {_outcome(result)}", fontsize=9)
    if len(results):
        c = results[0].config
        figure.suptitle(
            f"{c.n_pursuers}v1 at Vp:Ve = {c.speed_ratio:g}:1 (seed {c.seed})", fontsize=9
        )
    return figure
