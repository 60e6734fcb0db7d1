"""Run a sweep into a results directory: skip finished episodes, append rows as they finish.

A results directory holds ``results.csv`` (one row per episode, see
:mod:`experiments.store`) and ``sweep.json`` (the last sweep run into it, for reference).
A run holds the directory's lock (:func:`experiments.store.results_lock`) from start to
end, so a second writer is refused instead of losing or duplicating rows.  A resumed run
first checks every saved row (:func:`experiments.rows.check_rows`), repairs duplicated
episode keys, and refuses rows of another version, other shared settings or another base
seed.
"""

from __future__ import annotations

import json
import os
import sys
import time
from collections import Counter
from collections.abc import Callable, Collection, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TypeVar

import gutopt
from experiments.backends import Backend, LocalBackend
from experiments.cells import cell_of
from experiments.platform_info import platforms_of
from experiments.rows import check_rows
from experiments.stats import cell_line
from experiments.store import (
    RESULTS_FILE,
    ResultsError,
    ResultStore,
    results_lock,
    write_atomic,
)
from experiments.sweep import (
    EpisodeSpec,
    SweepConfig,
    config_from_row,
    in_layout,
    shared_settings,
    trial_seed,
)
from experiments.trajectories import save_trajectory
from experiments.worker import (
    BATCH_SIZE,
    RecordedEpisode,
    SweepTask,
    batches,
    result_row,
    run_task,
)
from gutopt.episode import run_episode

__all__ = ["SWEEP_FILE", "ResultsExistError", "RunSummary", "pending_specs", "run_sweep"]

#: An episode configuration of either kind (single- or multi-evader), for :func:`layout_probe`.
_Config = TypeVar("_Config")

#: File name of the sweep description inside a results directory.
SWEEP_FILE = "sweep.json"


class ResultsExistError(RuntimeError):
    """The results directory already holds rows and ``resume`` was not asked for."""


@dataclass(frozen=True)
class RunSummary:
    """What :func:`run_sweep` did.

    Attributes
    ----------
    out_dir : pathlib.Path
        The results directory.
    planned : int
        Episodes in the sweep.
    skipped : int
        Episodes already in the results (``resume``).
    completed : int
        Episodes run and written now.
    discarded_bytes : int
        Bytes of a partial last line cut from the results file (an earlier kill).
    wall_time : float
        Wall time of the run [s].
    episode_time : float
        Sum of the episodes' own wall times [s]. On an idle machine ``episode_time /
        wall_time`` approaches the speed-up; under CPU contention each episode slows down
        and this ratio only measures concurrency.
    steps : int
        Control steps simulated now.
    repaired_duplicates : int
        Rows dropped from the results file because an earlier row had the same episode key
        (a resumed directory that two runs had written to at once).
    """

    out_dir: Path
    planned: int
    skipped: int
    completed: int
    discarded_bytes: int
    wall_time: float
    episode_time: float
    steps: int
    repaired_duplicates: int = 0


def pending_specs(specs: Sequence[EpisodeSpec], store: ResultStore) -> list[EpisodeSpec]:
    """Return the specs whose episode is not in ``store`` yet, in order (duplicates once)."""
    seen: set[str] = set(store.keys)
    todo = []
    for spec in specs:
        if spec.key not in seen:
            seen.add(spec.key)
            todo.append(spec)
    return todo


def _check_settings(store: ResultStore, sweep: SweepConfig) -> None:
    """Refuse to mix episodes of other shared settings (max_steps, tracking, ...) in one file."""
    wanted = sweep.shared_settings()
    for row in store.rows():
        found = shared_settings(config_from_row(row))
        if found != wanted:
            raise ResultsExistError(
                f"{store.path} holds episodes with other settings "
                f"({settings_diff(found, wanted)}); their statistics would mix, so resume "
                "with the same settings or use another --out directory"
            )


def settings_diff(found: dict[str, object], wanted: dict[str, object]) -> str:
    """``"key=<found> there, <wanted> now"`` for every setting of ``wanted`` that differs."""
    return ", ".join(
        f"{k}={found[k]!r} there, {wanted[k]!r} now" for k in wanted if found[k] != wanted[k]
    )


def _check_seeds(store: ResultStore, sweep: SweepConfig) -> None:
    """Refuse rows that were not seeded from this sweep's base seed (pairing would break)."""
    for row in store.rows():
        n, ratio, trial = int(row["n_pursuers"]), float(row["speed_ratio"]), int(row["trial"])
        expected = trial_seed(sweep.base_seed, n, ratio, trial)
        if int(row["seed"]) != expected:
            raise ResultsExistError(
                f"{store.path} holds episodes of another base seed (trial {trial} of "
                f"{n}v1 at ratio {ratio:g} has seed {row['seed']}, --seed {sweep.base_seed} "
                "gives it another); resume with the --seed of the first run or use another "
                "--out directory"
            )


def _check_layout(store: ResultStore, spec: EpisodeSpec) -> None:
    """Refuse a file whose header this build's rows would not fit, before any episode runs.

    The columns of this build's row for ``spec`` come from a one-step probe of its
    configuration with the proportional tracker (the same columns, no solver to build).
    """
    probe = layout_probe(spec.config)
    check_layout(store, result_row(replace(spec, config=probe), run_episode(probe)))


def layout_probe(config: _Config) -> _Config:
    """Return ``config`` cut to a one-step, proportional-tracker run: its row's columns, fast."""
    return replace(config, max_steps=1, tracking="proportional", record_trajectory=False)


def check_layout(store: ResultStore, row: dict[str, object]) -> None:
    """Raise :class:`ResultsExistError` unless ``row`` fits ``store``'s header.

    :func:`~experiments.sweep.in_layout` fits a legacy column first, as the appends do.
    """
    row = in_layout(row, store.columns)
    if list(row) != store.columns:
        raise layout_error(store, list(row))


def layout_error(store: ResultStore, columns: Sequence[str]) -> ResultsExistError:
    """Return the error for a file whose header is not this build's ``columns``."""
    header = store.columns or []
    missing = sorted(set(header) - set(columns))
    extra = sorted(set(columns) - set(header))
    return ResultsExistError(
        f"{store.path} has the columns of another gutopt build (this one's rows would "
        f"miss {missing} and add {extra}); resume into a new --out directory instead"
    )


def _check_versions(store: ResultStore) -> None:
    versions = {row.get("gutopt_version", "") for row in store.rows()}
    other = versions - {gutopt.__version__}
    if other:
        raise ResultsExistError(
            f"{store.path} holds rows of gutopt {sorted(other)}, this is gutopt "
            f"{gutopt.__version__}; resume into a new --out directory instead"
        )


def run_sweep(
    sweep: SweepConfig,
    out_dir: str | os.PathLike[str],
    *,
    backend: Backend | None = None,
    resume: bool = False,
    progress: bool = True,
    verbose: bool = False,
    log: Callable[[str], None] | None = None,
    record: Collection[str] = (),
) -> RunSummary:
    """Run every episode of ``sweep`` not yet in ``out_dir`` and append its row.

    Parameters
    ----------
    sweep : SweepConfig
        The grid.
    out_dir : str or path-like
        Results directory (created if needed).
    backend : Backend, optional
        Where to run the episodes; default ``LocalBackend()`` (every core). It is not
        closed here.
    resume : bool
        Continue a directory that already holds results (skip finished episodes). Without
        it, an existing non-empty results file raises :class:`ResultsExistError`.
    progress : bool
        Show a tqdm progress bar over the episodes (on stderr).
    verbose : bool
        Log a one-line summary of each (team size, ratio, method) cell when it completes.
    log : callable, optional
        Where to send lines (default: ``tqdm.write`` to stderr).
    record : collection of str
        Episode keys whose trajectories to record while running them, stored in
        ``out_dir/trajectories/`` (:mod:`experiments.trajectories`); the CLI passes the
        episodes its trajectory figures plot
        (:func:`experiments.trajectories.figure_trajectory_keys`). A trajectory that cannot
        be written is reported through ``log`` and skipped (the figures run it again); its
        episode's row is kept.

    Returns
    -------
    RunSummary

    Raises
    ------
    ResultsExistError
        Results exist and ``resume`` is false, or they were written by another version,
        with other shared settings (``max_steps``, ``tracking``, evader, ...) or from
        another base seed.
    experiments.store.ResultsLockedError
        Another process is running into ``out_dir``.
    experiments.store.ResultsError
        ``out_dir`` or its results file cannot be used (a file in the way, permission
        denied, a damaged ``results.csv``): the message names the file and the problem.
    experiments.backends.TaskFailed
        When an episode raises; every row finished before is saved, so ``resume`` continues.
    """
    with results_lock(out_dir) as out:
        return _run_locked(sweep, out, backend, resume, progress, verbose, log, frozenset(record))


def _save_trajectories(
    out: Path, recorded: dict[str, RecordedEpisode], emit: Callable[[str], None]
) -> None:
    """Store a task's recorded trajectories; one that cannot be written is reported."""
    for key, episode in recorded.items():
        try:
            save_trajectory(out, key, episode)
        except ResultsError as exc:
            emit(f"warning: trajectory of episode {key} not kept ({exc}); the figures re-run it")


def _run_locked(
    sweep: SweepConfig,
    out: Path,
    backend: Backend | None,
    resume: bool,
    progress: bool,
    verbose: bool,
    log: Callable[[str], None] | None,
    record: frozenset[str],
) -> RunSummary:
    from tqdm import tqdm

    start = time.perf_counter()
    store = ResultStore(out / RESULTS_FILE, repair=resume)
    if len(store) and not resume:
        raise ResultsExistError(
            f"{store.path} already holds {len(store)} episodes; pass --resume to continue "
            "it or choose another --out directory"
        )
    if len(store):
        check_rows(store.rows(), store.path)
        _check_versions(store)
        _check_settings(store, sweep)
        _check_seeds(store, sweep)
    specs = sweep.specs()
    todo = pending_specs(specs, store)
    if len(store) and todo:
        _check_layout(store, todo[0])
    meta = {
        "gutopt_version": gutopt.__version__,
        "sweep": sweep.as_dict(),
        "platforms": platforms_of(out / SWEEP_FILE),
    }
    write_atomic(out / SWEEP_FILE, json.dumps(meta, indent=2) + "\n")
    emit = log if log is not None else (lambda line: tqdm.write(line, file=sys.stderr))
    remaining = Counter(spec.cell for spec in todo)
    own_backend = backend is None
    backend = backend if backend is not None else LocalBackend()
    episode_time, steps = 0.0, 0
    bar = tqdm(
        total=len(todo),
        unit="episode",
        disable=None if progress and todo else True,
        file=sys.stderr,
    )
    try:
        with store:
            # A task is a few episodes stepped together (experiments.worker.run_specs), at
            # least two tasks per worker; the largest teams (the longest tasks) go first, so
            # that no long task is left to run alone at the end.
            size = max(1, min(BATCH_SIZE, len(todo) // (2 * max(1, backend.workers))))
            tasks = [
                SweepTask(specs=specs, record=record.intersection(s.key for s in specs))
                for specs in sorted(batches(todo, size), key=lambda t: -t[0].config.n_pursuers)
            ]
            for task, result in backend.map_unordered(run_task, tasks):
                _save_trajectories(out, result.recorded, emit)
                for spec, row in zip(task.specs, result.rows, strict=True):
                    store.append(in_layout(row, store.columns))
                    episode_time += float(row["wall_time"])
                    steps += int(row["steps"])
                    bar.update(1)
                    remaining[spec.cell] -= 1
                    if verbose and remaining[spec.cell] == 0:
                        cell_rows = [r for r in store.rows() if cell_of(r) == spec.cell]
                        emit(cell_line(cell_rows))
    finally:
        bar.close()
        if own_backend:
            backend.close()
    return RunSummary(
        out_dir=out,
        planned=len(specs),
        skipped=len(specs) - len(todo),
        completed=len(todo),
        discarded_bytes=store.discarded_bytes,
        wall_time=time.perf_counter() - start,
        episode_time=episode_time,
        steps=steps,
        repaired_duplicates=store.dropped_duplicates,
    )
