"""The unit of work a backend runs: one episode in, one flat result row out.

:func:`run_spec` is a plain module-level function of a picklable argument, so it runs
unchanged in the calling process, in a local worker process or on a Dask worker.
:func:`run_specs` runs a few episodes as one task (:func:`batches` groups them), stepped
together by an :class:`~gutopt.episode.EpisodeBatch` so that one MPC solve per control step
serves all of them; every row equals the one :func:`run_spec` gives, except the wall-time
columns (:data:`TIMING_COLUMNS`; tested).
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

import gutopt
from experiments.sweep import EpisodeSpec
from gutopt._validation import check_integer, fail
from gutopt.control import MPCTracker, Tracker
from gutopt.episode import EpisodeBatch, EpisodeConfig, EpisodeResult, run_episode
from gutopt.episode.factory import make_tracker

__all__ = [
    "BATCH_SIZE",
    "TIMING_COLUMNS",
    "RecordedEpisode",
    "Row",
    "SweepTask",
    "TaskResult",
    "batches",
    "cached_tracker",
    "result_row",
    "run_recorded",
    "run_spec",
    "run_specs",
    "run_task",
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


#: Episodes per :func:`run_specs` task in a sweep: one (team size, ratio, method) cell of the
#: paper's grid. Larger batches share the solver call among more episodes but give a coarser
#: progress bar and ``--resume``, and a longer tail when the last tasks run.
BATCH_SIZE = 10

#: The shared MPC trackers of this process's batches, by (horizon, real-time iteration).
_SHARED: dict[tuple[int, bool], MPCTracker] = {}


def _batch_key(config: EpisodeConfig) -> tuple[str, int, bool]:
    """Episodes of one key can share a batch's MPC solve."""
    return (config.tracking, config.mpc_horizon, config.mpc_real_time)


def batches(specs: Sequence[EpisodeSpec], size: int = BATCH_SIZE) -> list[tuple[EpisodeSpec, ...]]:
    """Cut ``specs`` (in order) into tasks for :func:`run_specs`.

    Each task holds at most ``size`` consecutive specs of one tracking layer and MPC
    horizon (so that they can share one solver).

    Raises
    ------
    ValueError
        If ``size`` is not a positive integer.
    """
    size = check_integer(size, "size", minimum=1)
    out: list[tuple[EpisodeSpec, ...]] = []
    current: list[EpisodeSpec] = []
    for spec in specs:
        if current and (
            len(current) == size or _batch_key(current[0].config) != _batch_key(spec.config)
        ):
            out.append(tuple(current))
            current = []
        current.append(spec)
    if current:
        out.append(tuple(current))
    return out


def run_specs(specs: Sequence[EpisodeSpec]) -> list[Row]:
    """Run episodes stepped together; return their rows in ``specs`` order.

    One :class:`~gutopt.episode.EpisodeBatch` steps them in lockstep, the MPC episodes
    sharing this process's tracker of their horizon and scheme (one solve per step for all).
    Each row equals ``run_spec(spec)``'s except the wall-time columns
    (:data:`TIMING_COLUMNS`), which hold the episode's share of the batch's time.
    """
    return run_task(SweepTask(specs=tuple(specs))).rows


@dataclass(frozen=True, kw_only=True)
class SweepTask:
    """A sweep's unit of work: episodes stepped together, some with trajectories recorded.

    Attributes
    ----------
    specs : tuple of EpisodeSpec
        The episodes (see :func:`run_specs`).
    record : frozenset of str
        Episode keys (of ``specs``) whose trajectories to record and return.
    """

    specs: tuple[EpisodeSpec, ...]
    record: frozenset[str] = frozenset()


@dataclass(frozen=True, kw_only=True)
class TaskResult:
    """What :func:`run_task` returns.

    Attributes
    ----------
    rows : list of Row
        One row per spec, in ``specs`` order.
    recorded : dict of str to RecordedEpisode
        The recorded episodes, by episode key.
    """

    rows: list[Row]
    recorded: dict[str, RecordedEpisode]


def run_task(task: SweepTask) -> TaskResult:
    """Run a :class:`SweepTask`: the rows of :func:`run_specs`, and the recorded episodes.

    Recording a trajectory changes no number of its episode: every row equals the row of
    the same episode run unrecorded (its ``record_trajectory`` column included), but for the
    wall-time columns (tested).
    """
    specs = task.specs
    if not specs:
        return TaskResult(rows=[], recorded={})
    configs = [
        replace(spec.config, record_trajectory=True) if spec.key in task.record else spec.config
        for spec in specs
    ]
    scheme = EpisodeBatch.mpc_scheme(configs)
    tracker = None
    if scheme is not None:
        tracker = _SHARED.get(scheme)
        if tracker is None:
            tracker = _SHARED[scheme] = MPCTracker(horizon=scheme[0], real_time=scheme[1])
    try:
        results = EpisodeBatch(configs, tracker=tracker).run()
    finally:
        if tracker is not None:
            tracker.reset()  # the finished episodes' warm starts go
    rows, recorded = [], {}
    for spec, result in zip(specs, results, strict=True):
        row = result_row(spec, result)
        if spec.key in task.record:
            recorded[spec.key] = RecordedEpisode.from_result(result)
            row["record_trajectory"] = spec.config.record_trajectory  # as the sweep asked
        rows.append(row)
    return TaskResult(rows=rows, recorded=recorded)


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
