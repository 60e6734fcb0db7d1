"""The unit of work a backend runs: one episode in, one flat result row out.

:func:`run_spec` is a plain module-level function of a picklable argument, so it runs
unchanged in the calling process, in a local worker process or on a Dask worker.
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

import gutopt
from experiments.sweep import EpisodeSpec
from gutopt._validation import fail
from gutopt.control import Tracker
from gutopt.episode import EpisodeConfig, EpisodeResult, run_episode
from gutopt.episode.factory import make_tracker

__all__ = [
    "TIMING_COLUMNS",
    "RecordedEpisode",
    "Row",
    "cached_tracker",
    "result_row",
    "run_recorded",
    "run_spec",
]

#: A result row: column name -> scalar.
Row = dict[str, str | int | float | bool]

#: Columns measuring wall time: they differ from run to run; every other column of a row is
#: a deterministic function of the episode's configuration and the package version.
TIMING_COLUMNS: tuple[str, ...] = (
    "wall_time",
    "time_decision",
    "time_tracking",
    "time_safety",
    "time_arena",
    "time_other",
)


def _joined(values: tuple[float, ...] | list[float]) -> str:
    return ";".join(repr(float(v)) for v in values)


def result_row(spec: EpisodeSpec, result: EpisodeResult) -> Row:
    """Flatten one episode's result into a CSV row.

    The row holds the episode key, the trial index, ``gutopt.__version__``, every
    configuration field and metric of :meth:`EpisodeResult.summary`, the per-pursuer path
    lengths [m], actuation energies [m^2/s] and final distances [m] as ``;``-joined lists,
    the evader's actuation energy [m^2/s], its number of strategy changes, and the wall time
    per loop stage [s] (:data:`TIMING_COLUMNS`).
    """
    row: Row = {"episode_key": spec.key, "trial": spec.trial, "gutopt_version": gutopt.__version__}
    row.update(result.summary())
    timings = result.timings
    row.update(
        pursuer_path_lengths=_joined([e.path_length for e in result.pursuer_energy]),
        pursuer_actuation_energies=_joined([e.actuation_energy for e in result.pursuer_energy]),
        final_distances=_joined(result.final_distances),
        evader_actuation_energy=result.evader_energy.actuation_energy,
        evader_mode_changes=max(len(result.evader_modes) - 1, 0),
        time_decision=timings.decision,
        time_tracking=timings.tracking,
        time_safety=timings.safety,
        time_arena=timings.arena,
        time_other=timings.other,
    )
    wall = row.pop("wall_time")
    row["wall_time"] = wall
    return row


#: Trackers built in this process, by the configuration they were built from (see below).
_TRACKERS: OrderedDict[EpisodeConfig, Tracker] = OrderedDict()
_TRACKER_CACHE_SIZE = 16


def cached_tracker(config: EpisodeConfig) -> Tracker:
    """Return this process's tracker for ``config``, building it on first use.

    Building the MPC tracker transcribes its optimal control problem with CasADi, which costs
    more than a short episode; a worker reuses one tracker across the episodes it runs. The
    episode calls the tracker's ``reset()`` (the :class:`~gutopt.control.Tracker` contract:
    forget every warm start), so a reused tracker gives the same episode as a fresh one
    (tested). Trackers are keyed by every configuration field except the seed, the method and
    ``record_trajectory``, so a tracker is only shared by episodes that would build it from the
    same settings.
    """
    key = replace(config, seed=0, method="gut", record_trajectory=False)
    tracker = _TRACKERS.get(key)
    if tracker is None:
        tracker = make_tracker(config)
        _TRACKERS[key] = tracker
        while len(_TRACKERS) > _TRACKER_CACHE_SIZE:
            _TRACKERS.popitem(last=False)
    else:
        _TRACKERS.move_to_end(key)
    return tracker


def run_spec(spec: EpisodeSpec) -> Row:
    """Run one episode and return its result row (see :func:`result_row`)."""
    return result_row(spec, run_episode(spec.config, tracker=cached_tracker(spec.config)))


@dataclass(frozen=True)
class RecordedEpisode:
    """The picklable part of a recorded episode that plots and animations need.

    Attributes
    ----------
    config : EpisodeConfig
        The configuration (with ``record_trajectory=True``).
    captured : bool
        Whether the evader was captured.
    capture_time : float or None
        Simulated time of capture [s].
    steps : int
        Control steps taken.
    trajectory : numpy.ndarray
        Poses per step, shape (steps + 1, 3, n_pursuers + 1) [m, m, rad], evader last.
    """

    config: EpisodeConfig
    captured: bool
    capture_time: float | None
    steps: int
    trajectory: NDArray[np.float64]

    @classmethod
    def from_result(cls, result: EpisodeResult) -> RecordedEpisode:
        """Keep what plots need of a result recorded with ``record_trajectory=True``."""
        if result.trajectory is None:
            fail("result", "recorded with record_trajectory=True", result, shown="no trajectory")
        return cls(
            config=result.config,
            captured=result.captured,
            capture_time=result.capture_time,
            steps=result.steps,
            trajectory=result.trajectory,
        )


def run_recorded(config: EpisodeConfig) -> RecordedEpisode:
    """Run one episode with its trajectory recorded (for plots and animations)."""
    recorded = replace(config, record_trajectory=True)
    return RecordedEpisode.from_result(run_episode(recorded, tracker=cached_tracker(config)))
