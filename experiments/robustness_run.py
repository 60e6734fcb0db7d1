"""Run a robustness study into a directory and write its tables (:mod:`experiments.robustness`)."""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import gutopt
from experiments.backends import Backend, LocalBackend
from experiments.claims import evaluate_claims
from experiments.claims_report import (
    CLAIMS_CSV,
    CLAIMS_MD,
    VERDICTS_CSV,
    claims_csv,
    claims_markdown,
    verdicts_csv,
)
from experiments.game_stats import (
    GAME_EPISODE_COLUMNS,
    GAMES_CSV,
    GAMES_MD,
    decision_statistics,
    games_csv,
    games_markdown,
    summarize_games,
)
from experiments.platform_info import platforms_of
from experiments.report import write_report
from experiments.robustness import RobustnessConfig
from experiments.runner import ResultsExistError, layout_error, pending_specs, run_sweep
from experiments.store import (
    RESULTS_FILE,
    ResultStore,
    load_results,
    results_lock,
    write_atomic,
)
from experiments.sweep import episode_key

__all__ = ["GAME_EPISODES_FILE", "PLAN_FILE", "RobustnessRun", "plan_lines", "run_robustness"]

#: The study's plan, written into the results directory.
PLAN_FILE = "robustness.json"
#: Per-episode counts of the game statistics (a ResultStore, resumable).
GAME_EPISODES_FILE = "game-episodes.csv"


@dataclass(frozen=True)
class RobustnessRun:
    """What :func:`run_robustness` did.

    Attributes
    ----------
    out_dir : pathlib.Path
        The study's directory.
    planned, skipped, completed : int
        Episodes of every variant: planned, already there, run now.
    game_episodes : int
        GUT episodes re-run now for the game statistics.
    steps : int
        Control steps simulated now.
    episode_time : float
        Sum of the episodes' own wall times [s].
    wall_time : float
        Wall time of the whole call, tables included [s].
    """

    out_dir: Path
    planned: int
    skipped: int
    completed: int
    game_episodes: int
    steps: int
    episode_time: float
    wall_time: float


def _check_fresh(config: RobustnessConfig, out: Path) -> None:
    found = []
    for variant, _ in config.sweeps:
        path = out / variant.name / RESULTS_FILE
        if path.exists() and len(ResultStore(path, writable=False)):
            found.append(variant.name)
    if (out / GAME_EPISODES_FILE).exists():
        found.append(GAME_EPISODES_FILE)
    if found:
        raise ResultsExistError(
            f"{out} already holds results ({', '.join(found)}); pass --resume to continue "
            "the study or choose another --out directory"
        )


def plan_lines(config: RobustnessConfig, out: Path) -> list[str]:
    """One line per variant: episodes planned and already in ``out`` (for ``--dry-run``)."""
    lines = []
    for variant, sweep in config.sweeps:
        store = ResultStore(out / variant.name / RESULTS_FILE, writable=False)
        todo = len(pending_specs(sweep.specs(), store))
        lines.append(
            f"  {variant.name}: {sweep.n_episodes} episodes, {sweep.n_episodes - todo} done "
            f"({variant.label})"
        )
    return lines


def _check_game_store(out: Path) -> None:
    """Refuse a game-statistics file of another version or layout, before anything runs."""
    path = out / GAME_EPISODES_FILE
    if not path.exists():
        return
    store = ResultStore(path, writable=False)
    if not len(store):
        return
    versions = {r.get("gutopt_version") for r in store.rows()}
    if versions - {gutopt.__version__}:
        raise ResultsExistError(
            f"{store.path} holds rows of gutopt {sorted(versions)}; use another --out"
        )
    if store.columns != list(GAME_EPISODE_COLUMNS):
        raise layout_error(store, GAME_EPISODE_COLUMNS)


def _game_statistics(
    config: RobustnessConfig, out: Path, backend: Backend
) -> tuple[int, list[dict[str, str]]]:
    configs = config.game_configs()
    store = ResultStore(out / GAME_EPISODES_FILE)
    todo = [c for c in configs if episode_key(c) not in store]
    with store:
        for cfg, counts in backend.map_unordered(decision_statistics, todo):
            store.append(
                {"episode_key": episode_key(cfg), "gutopt_version": gutopt.__version__, **counts}
            )
    wanted = {episode_key(c) for c in configs}
    rows = [r for r in store.rows() if r["episode_key"] in wanted]
    return len(todo), rows


def run_robustness(
    config: RobustnessConfig,
    out_dir: str | os.PathLike[str],
    *,
    backend: Backend | None = None,
    resume: bool = False,
    progress: bool = True,
    verbose: bool = False,
    log: Callable[[str], None] | None = None,
) -> RobustnessRun:
    """Run every variant not yet in ``out_dir``, then write the tables.

    Parameters
    ----------
    config : RobustnessConfig
        The study.
    out_dir : str or path-like
        Its directory: ``<variant>/`` per variant, the tables at the top.
    backend : Backend, optional
        Where episodes run (default ``LocalBackend()``); not closed here.
    resume : bool
        Continue a directory that holds results (finished episodes are skipped).
    progress, verbose, log :
        As for :func:`experiments.run_sweep`.

    Returns
    -------
    RobustnessRun

    Raises
    ------
    ResultsExistError
        Results exist and ``resume`` is false, or they come from other settings.
    experiments.store.ResultsLockedError
        Another process is running into ``out_dir`` (the whole study holds its lock).
    experiments.backends.TaskFailed
        When an episode raises; every finished row is saved, ``resume`` continues.
    """
    with results_lock(out_dir) as out:
        return _run_locked(config, out, backend, resume, progress, verbose, log)


def _run_locked(
    config: RobustnessConfig,
    out: Path,
    backend: Backend | None,
    resume: bool,
    progress: bool,
    verbose: bool,
    log: Callable[[str], None] | None,
) -> RobustnessRun:
    start = time.perf_counter()
    if not resume:
        _check_fresh(config, out)
    _check_game_store(out)  # (the variants' files are checked as each variant starts)
    say = log if log is not None else (lambda line: None)
    meta = {
        "gutopt_version": gutopt.__version__,
        "robustness": config.as_dict(),
        "platforms": platforms_of(out / PLAN_FILE),
    }
    write_atomic(out / PLAN_FILE, json.dumps(meta, indent=2) + "\n")
    own = backend is None
    backend = backend if backend is not None else LocalBackend()
    planned = skipped = completed = steps = 0
    episode_time = 0.0
    try:
        for k, (variant, sweep) in enumerate(config.sweeps, start=1):
            say(f"variant {k}/{len(config.sweeps)} {variant.name}: {variant.label}")
            run = run_sweep(
                sweep,
                out / variant.name,
                backend=backend,
                resume=True,  # freshness was checked above for the whole study
                progress=progress,
                verbose=verbose,
                log=log,
            )
            planned += run.planned
            skipped += run.skipped
            completed += run.completed
            steps += run.steps
            episode_time += run.episode_time
            write_report(out / variant.name)
        game_runs, game_rows = _game_statistics(config, out, backend)
    finally:
        if own:
            backend.close()
    cells = summarize_games(game_rows)
    write_atomic(out / GAMES_CSV, games_csv(cells))
    write_atomic(out / GAMES_MD, games_markdown(cells))
    rows = {}  # the configured study only: rows of more trials in the directory stay out
    for variant, sweep in config.sweeps:
        planned_keys = {spec.key for spec in sweep.specs()}
        found = load_results(out / variant.name)
        rows[variant.name] = [r for r in found if r["episode_key"] in planned_keys]
    tests, verdicts = evaluate_claims(rows, alpha=config.alpha, margin=config.margin)
    wall = time.perf_counter() - start
    design = "every combination" if config.factorial else "one factor at a time"
    intro = [
        f"{config.n_episodes} episodes: {len(config.variants)} variants x "
        f"{len(config.team_sizes)} team sizes x {len(config.speed_ratios)} ratios x "
        f"{len(config.methods)} methods ({', '.join(config.methods)}) x {config.trials} "
        f"trials, max {config.max_steps} steps each, {config.tracking} tracking, base seed "
        f"{config.base_seed}; {design}; "
        f"alpha {config.alpha:g} (Holm), equivalence margin {100 * config.margin:g} % of the mean. "
        f"Last invocation: {completed} episodes run in {wall:.0f} s ({skipped} already there).",
    ]
    write_atomic(out / CLAIMS_CSV, claims_csv(tests))
    write_atomic(out / VERDICTS_CSV, verdicts_csv(verdicts))
    labels = {v.name: v.label for v in config.variants}
    write_atomic(out / CLAIMS_MD, claims_markdown(tests, verdicts, labels, intro=intro))
    return RobustnessRun(
        out_dir=out,
        planned=planned,
        skipped=skipped,
        completed=completed,
        game_episodes=game_runs,
        steps=steps,
        episode_time=episode_time,
        wall_time=wall,
    )
