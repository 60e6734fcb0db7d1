"""Every figure of a results directory, written to ``DIR/figures/``."""

from __future__ import annotations

import contextlib
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from experiments.backends import Backend, LocalBackend
from experiments.figures import (
    FORMATS,
    capture_rate_figure,
    performance_figure,
    save_figure,
    trajectory_figure,
)
from experiments.stats import summarize
from experiments.store import DISPLAY_ORDER, ResultsError, load_results
from experiments.sweep import config_from_row
from experiments.trajectories import (
    figure_episodes,
    figure_ratio,
    load_trajectory,
    save_trajectory,
)
from experiments.worker import RecordedEpisode, run_recorded
from gutopt.episode import EpisodeConfig

__all__ = [
    "FIGURES_DIR",
    "FigureJob",
    "FigureReport",
    "draw_figure",
    "trajectory_configs",
    "write_figures",
]

#: Sub-directory of a results directory holding the figures.
FIGURES_DIR = "figures"


@dataclass(frozen=True)
class FigureReport:
    """What :func:`write_figures` wrote.

    Attributes
    ----------
    paths : tuple of pathlib.Path
        Every file written.
    mismatches : tuple of str
        Re-run trajectory episodes whose outcome differs from the saved row (should be
        empty: episodes are deterministic; a mismatch means another version or platform).
    """

    paths: tuple[Path, ...]
    mismatches: tuple[str, ...]


def trajectory_configs(
    rows: Sequence[dict[str, str]], n_pursuers: int, speed_ratio: float
) -> list[tuple[dict[str, str], EpisodeConfig]]:
    """Per method, the saved row and config of the lowest trial at this team size and ratio."""
    entries = [
        (int(r["n_pursuers"]), float(r["speed_ratio"]), r["method"], int(r["trial"]), r)
        for r in rows
    ]
    chosen = figure_episodes(entries, n_pursuers, speed_ratio)
    order = [m for m in DISPLAY_ORDER if m in chosen] + sorted(set(chosen) - set(DISPLAY_ORDER))
    return [(chosen[m], config_from_row(chosen[m])) for m in order]


def _mismatch(row: dict[str, str], result: RecordedEpisode) -> str | None:
    if int(row["steps"]) == result.steps and (row["captured"] == "True") == result.captured:
        return None
    return (
        f"episode {row['episode_key']} "
        f"({row['n_pursuers']}v1 {row['speed_ratio']} {row['method']}): "
        f"saved {row['steps']} steps captured={row['captured']}, re-run {result.steps} steps "
        f"captured={result.captured}"
    )


@dataclass(frozen=True, eq=False)
class FigureJob:
    """One figure to draw and save (a task of :func:`draw_figure`, picklable).

    Attributes
    ----------
    kind : str
        ``"performance"`` (``data``: the summary, ``n``: the team size), ``"capture_rate"``
        (``data``: the summary) or ``"trajectories"`` (``data``: the recorded episodes).
    stem : pathlib.Path
        Path without the extension.
    formats : tuple of str
        File formats (matplotlib names).
    data : object
        What the figure is drawn from.
    n : int
        Team size of a performance figure.
    """

    kind: str
    stem: Path
    formats: tuple[str, ...]
    data: Any = field(repr=False)
    n: int = 0


def draw_figure(job: FigureJob) -> list[Path]:
    """Draw ``job``'s figure and save it in every format; return the paths."""
    if job.kind == "performance":
        figure = performance_figure(job.data, job.n)
    elif job.kind == "capture_rate":
        figure = capture_rate_figure(job.data)
    else:
        figure = trajectory_figure(job.data)
    return save_figure(figure, job.stem, job.formats)


def write_figures(
    directory: str | os.PathLike[str],
    *,
    trajectories: bool = True,
    trajectory_ratio: float | None = None,
    backend: Backend | None = None,
    formats: Sequence[str] = FORMATS,
) -> FigureReport:
    """Write the performance, capture-rate and trajectory figures of ``DIR/results.csv``.

    Parameters
    ----------
    directory : str or path-like
        Results directory; figures go to ``DIR/figures/``.
    trajectories : bool
        Also plot the paths of one episode per team size and method (its lowest trial):
        its trajectory as the sweep stored it in ``DIR/trajectories/``
        (:mod:`experiments.trajectories`), else re-run with the trajectory recorded (and
        then stored there, when it ends as its row says).
    trajectory_ratio : float, optional
        Speed ratio of those episodes; default 1.05 if present, else the smallest ratio.
    backend : Backend, optional
        Where to re-run those not stored and to draw the figures, one figure per task
        (default: the calling process). The files are the same either way.
    formats : sequence of str
        File formats (matplotlib names).

    Returns
    -------
    FigureReport
    """
    out = Path(directory)
    rows = load_results(out)
    summary = summarize(rows)
    target = out / FIGURES_DIR
    formats = tuple(formats)
    figures = [
        FigureJob("performance", target / f"performance_{n}v1", formats, summary, n)
        for n in summary.team_sizes
    ]
    figures.append(FigureJob("capture_rate", target / "capture_rate", formats, summary))
    mismatches: list[str] = []
    if trajectories and rows:
        ratios = summary.speed_ratios
        ratio = figure_ratio(ratios, trajectory_ratio)
        jobs = [
            (n, pair) for n in summary.team_sizes for pair in trajectory_configs(rows, n, ratio)
        ]
        if not jobs:
            raise ValueError(f"no saved episode at speed ratio {ratio:g}; have {list(ratios)}")
        results: dict[str, RecordedEpisode] = {}  # by method + team size
        rerun: dict[str, dict[str, str]] = {}  # the rows of those not stored, by the same
        for n, (row, config) in jobs:
            stored = load_trajectory(out, row)
            if stored is None:
                rerun[config.method + str(n)] = row
            else:
                results[config.method + str(n)] = stored
        if rerun:  # not recorded by the sweep (or damaged): run again, then keep them
            runner = backend if backend is not None else LocalBackend(1)
            configs = [c for _, (_, c) in jobs if c.method + str(c.n_pursuers) in rerun]
            for config, result in runner.map_unordered(run_recorded, configs):
                row = rerun[config.method + str(config.n_pursuers)]
                results[config.method + str(config.n_pursuers)] = result
                if _mismatch(row, result) is None:
                    with contextlib.suppress(ResultsError):  # a cache: the figures go on
                        save_trajectory(out, row["episode_key"], result)
        for n in summary.team_sizes:
            group = [(row, cfg) for size, (row, cfg) in jobs if size == n]
            recorded = [results[cfg.method + str(n)] for _, cfg in group]
            mismatches += [
                m for (row, _), r in zip(group, recorded, strict=True) if (m := _mismatch(row, r))
            ]
            figures.append(
                FigureJob("trajectories", target / f"trajectories_{n}v1", formats, recorded)
            )
    # one figure per task: drawing is most of the time, and the sweep's workers are idle now
    drawer = backend if backend is not None else LocalBackend(1)
    drawn = {id(job): written for job, written in drawer.map_unordered(draw_figure, figures)}
    paths = [path for job in figures for path in drawn[id(job)]]
    return FigureReport(paths=tuple(paths), mismatches=tuple(mismatches))
