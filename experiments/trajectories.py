"""Recorded trajectories of a results directory, kept beside its rows for the figures.

The trajectory figures plot one episode per team size and method (its lowest trial at one
speed ratio, :func:`figure_episodes`). A sweep that will draw them records those episodes
while it runs them (:func:`experiments.runner.run_sweep`, ``record=``) and stores each in
``DIR/trajectories/<episode_key>.npz`` (:func:`save_trajectory`); the figures then load them
(:func:`load_trajectory`) instead of running the episodes again, and store the ones they did
have to re-run, so a later ``plot`` re-runs nothing. Recording changes no number of an
episode (tested), and a stored trajectory is used only if it ends as its row says (same
steps, same capture); anything else (no file, a damaged file, another outcome) is re-run.
Files are written atomically, so an interrupted write leaves no partial file.
"""

from __future__ import annotations

import io
import math
import os
import zipfile
from collections.abc import Iterable, Sequence
from dataclasses import replace
from pathlib import Path
from typing import TypeVar

import numpy as np

from experiments.store import write_atomic
from experiments.sweep import EpisodeSpec, config_from_row
from experiments.worker import RecordedEpisode

__all__ = [
    "TRAJECTORIES_DIR",
    "figure_episodes",
    "figure_ratio",
    "figure_trajectory_keys",
    "load_trajectory",
    "save_trajectory",
    "trajectory_path",
]

#: Sub-directory of a results directory holding the recorded trajectories.
TRAJECTORIES_DIR = "trajectories"

#: The speed ratio the trajectory figures prefer (the paper's middle ratio).
PREFERRED_RATIO = 1.05

T = TypeVar("T")


def figure_ratio(ratios: Sequence[float], requested: float | None = None) -> float:
    """Return the speed ratio of the trajectory figures.

    ``requested`` if given, else 1.05 if among ``ratios``, else the smallest of ``ratios``.
    """
    if requested is not None:
        return requested
    if any(math.isclose(r, PREFERRED_RATIO) for r in ratios):
        return PREFERRED_RATIO
    return min(ratios)


def figure_episodes(
    entries: Iterable[tuple[int, float, str, int, T]], n_pursuers: int, speed_ratio: float
) -> dict[str, T]:
    """Per method, the item of the lowest trial at this team size and speed ratio.

    Parameters
    ----------
    entries : iterable of (n_pursuers, speed_ratio, method, trial, item)
        Every episode (a saved row, a planned spec, ...).
    n_pursuers : int
        Team size.
    speed_ratio : float
        Speed ratio Vp:Ve (compared with :func:`math.isclose`).

    Returns
    -------
    dict
        method -> the chosen item.
    """
    chosen: dict[str, tuple[int, T]] = {}
    for n, ratio, method, trial, item in entries:
        if n != n_pursuers or not math.isclose(ratio, speed_ratio):
            continue
        best = chosen.get(method)
        if best is None or trial < best[0]:
            chosen[method] = (trial, item)
    return {method: item for method, (_, item) in chosen.items()}


def figure_trajectory_keys(
    specs: Sequence[EpisodeSpec], speed_ratio: float | None = None
) -> frozenset[str]:
    """Episode keys of the specs the trajectory figures of this sweep will plot.

    Parameters
    ----------
    specs : sequence of EpisodeSpec
        The sweep's episodes.
    speed_ratio : float, optional
        The figures' speed ratio (default as :func:`figure_ratio` chooses).
    """
    if not specs:
        return frozenset()
    ratio = figure_ratio(sorted({s.config.speed_ratio for s in specs}), speed_ratio)
    entries = [
        (s.config.n_pursuers, s.config.speed_ratio, s.config.method, s.trial, s.key) for s in specs
    ]
    sizes = sorted({s.config.n_pursuers for s in specs})
    return frozenset(k for n in sizes for k in figure_episodes(entries, n, ratio).values())


def trajectory_path(directory: str | os.PathLike[str], episode_key: str) -> Path:
    """``DIR/trajectories/<episode_key>.npz``."""
    return Path(directory) / TRAJECTORIES_DIR / f"{episode_key}.npz"


def save_trajectory(
    directory: str | os.PathLike[str], episode_key: str, recorded: RecordedEpisode
) -> Path:
    """Store a recorded episode (atomically) and return its path.

    Raises
    ------
    experiments.store.ResultsError
        If the file cannot be written (naming it and the reason).
    """
    buffer = io.BytesIO()
    np.savez(
        buffer,
        episode_key=np.str_(episode_key),
        trajectory=np.asarray(recorded.trajectory, dtype=np.float64),
        steps=np.int64(recorded.steps),
        captured=np.bool_(recorded.captured),
        capture_time=np.float64(
            math.nan if recorded.capture_time is None else recorded.capture_time
        ),
    )
    path = trajectory_path(directory, episode_key)
    write_atomic(path, buffer.getvalue())
    return path


def load_trajectory(
    directory: str | os.PathLike[str], row: dict[str, str]
) -> RecordedEpisode | None:
    """Return the stored trajectory of a saved row's episode, or None.

    None when there is no file, the file does not load, or it does not match the row (its
    key, its steps, its capture, or a trajectory of another shape): such an episode is
    to be run again.
    """
    path = trajectory_path(directory, row["episode_key"])
    try:
        with np.load(path, allow_pickle=False) as data:
            key = str(data["episode_key"])
            trajectory = np.array(data["trajectory"], dtype=np.float64)
            steps = int(data["steps"])
            captured = bool(data["captured"])
            capture_time = float(data["capture_time"])
    except (OSError, KeyError, ValueError, zipfile.BadZipFile, EOFError):
        return None
    config = replace(config_from_row(row), record_trajectory=True)
    expected = (steps + 1, 3, config.n_pursuers + 1)
    if (
        key != row["episode_key"]
        or steps != int(row["steps"])
        or captured != (row["captured"] == "True")
        or trajectory.shape != expected
        or not np.all(np.isfinite(trajectory))
    ):
        return None
    return RecordedEpisode(
        config=config,
        captured=captured,
        capture_time=None if math.isnan(capture_time) else capture_time,
        steps=steps,
        trajectory=trajectory,
    )
