"""The Optuna study of ``gutopt-experiments tune``: TPE (seeded) on an RDB (SQLite) storage.

The study lives in a database (``DIR/study.db`` by default, or any SQLAlchemy URL), so a
run that was interrupted resumes where it stopped (``--resume``: finished trials are kept,
a trial cut short is failed by the heartbeat or left aside) and several processes can
share one study (each with its own ``--out``, the same ``--storage``): every process stops
when the study holds ``trials`` finished trials. The objective's settings are stored in
the study; resuming with other settings is refused.

Reproducibility: the objective is a deterministic function of the parameters (seeded
episodes). An uninterrupted single-process run is deterministic given ``sampler_seed``;
after a resume the sampler is seeded again and continues from the stored trials, so the
later suggestions are deterministic given those trials but differ from an uninterrupted
run's.
"""

from __future__ import annotations

import json
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from experiments.backends import Backend
from experiments.tune import (
    DEFAULT_PARAMS,
    TuneConfig,
    objective_value,
    run_tune_task,
    suggest,
    tasks,
)
from experiments.worker import Row

__all__ = ["STUDY_NAME", "StudyError", "StudyOutcome", "run_study", "storage_url"]

#: Name of the study in its storage.
STUDY_NAME = "gutopt-gut-coefficients"
#: A running trial's heartbeat [s] and how long without one it is considered dead [s].
_HEARTBEAT, _GRACE = 10, 30
#: Attempts to open a database that another worker is creating.
_OPEN_ATTEMPTS = 10


class StudyError(ValueError):
    """The study cannot be used as asked (exists without ``--resume``, other settings)."""


@dataclass(frozen=True)
class StudyOutcome:
    """What the study holds after the run.

    Attributes
    ----------
    best_params : dict
        The best finished trial's parameters.
    best_value, default_value : float
        Its objective and the defaults' (the study's first trial) [s].
    best_trial : int
        Its trial number.
    finished, run_now, failed : int
        Finished trials in the study, trials finished by this process, failed trials.
    episodes : int
        Training episodes run by this process.
    """

    best_params: dict[str, Any]
    best_value: float
    default_value: float | None
    best_trial: int
    finished: int
    run_now: int
    failed: int
    episodes: int


def storage_url(storage: str | Path) -> str:
    """Return an SQLAlchemy URL: a URL as is, a path as ``sqlite:///<absolute path>``."""
    text = str(storage)
    if "://" in text:
        return text
    return f"sqlite:///{Path(text).resolve()}"


def _storage(url: str) -> Any:
    """Open the RDB storage; retry while another worker is creating the same new database.

    Two processes opening a fresh database at once race to create its tables (one of them
    fails on a unique constraint of the schema's version row); the loser waits and opens
    the finished database.
    """
    import optuna
    import sqlalchemy.exc

    for attempt in range(_OPEN_ATTEMPTS):
        try:
            with warnings.catch_warnings():  # the heartbeat is "experimental" in Optuna 4
                warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
                return optuna.storages.RDBStorage(
                    url, heartbeat_interval=_HEARTBEAT, grace_period=_GRACE
                )
        except (sqlalchemy.exc.IntegrityError, sqlalchemy.exc.OperationalError):
            if attempt == _OPEN_ATTEMPTS - 1:
                raise
            time.sleep(0.2 * (attempt + 1))
    raise AssertionError("unreachable")


def _open(config: TuneConfig, url: str, resume: bool) -> Any:
    import optuna

    optuna.logging.set_verbosity(optuna.logging.ERROR)
    storage = _storage(url)
    sampler = optuna.samplers.TPESampler(
        seed=config.sampler_seed, n_startup_trials=config.startup_trials
    )
    exists = STUDY_NAME in optuna.study.get_all_study_names(storage)
    study = optuna.create_study(
        study_name=STUDY_NAME,
        storage=storage,
        sampler=sampler,
        direction="minimize",
        load_if_exists=True,
    )
    settings = json.dumps(config.objective_settings(), sort_keys=True)
    if exists:
        stored = study.user_attrs.get("objective_settings")
        if stored != settings:
            raise StudyError(
                f"the study in {url} was made with other settings ({stored}); use the same "
                "settings, or another --storage / --out"
            )
        if len(study.trials) and not resume:
            raise StudyError(
                f"{url} already holds the study ({len(study.trials)} trials): pass --resume to "
                "continue it, or choose another --out / --storage"
            )
    else:
        study.set_user_attr("objective_settings", settings)
        study.enqueue_trial(DEFAULT_PARAMS, skip_if_exists=True)
    return study


def run_study(
    config: TuneConfig,
    url: str,
    backend: Backend,
    *,
    resume: bool = False,
    log: Callable[[str], None] = lambda _: None,
) -> StudyOutcome:
    """Run trials until the study holds ``config.trials`` finished ones; return its best.

    Each trial runs its training episodes on ``backend`` (in parallel) and reports ``J``.

    Raises
    ------
    StudyError
        If the study exists with other settings, or without ``resume``.
    """
    import optuna
    from optuna.trial import TrialState

    study = _open(config, url, resume)
    counts = {"run": 0, "episodes": 0}

    def finished() -> int:
        return len(study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,)))

    def objective(trial: optuna.Trial) -> float:
        params = suggest(trial)
        rows: list[Row] = [
            row for _, row in backend.map_unordered(run_tune_task, tasks(config, params, "train"))
        ]
        value = objective_value(rows, config.path_weight)
        captured = sum(bool(r["captured"]) for r in rows)
        trial.set_user_attr("captured", captured)
        trial.set_user_attr("episodes", len(rows))
        counts["run"] += 1
        counts["episodes"] += len(rows)
        done = study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
        best = min([value, *(t.value for t in done if t.value is not None)])
        log(
            f"trial {trial.number}: J = {value:.2f} s ({captured}/{len(rows)} captured); "
            f"best {best:.2f} s; {finished() + 1}/{config.trials} finished"
        )
        return value

    if finished() < config.trials:
        stop = optuna.study.MaxTrialsCallback(config.trials, states=(TrialState.COMPLETE,))
        study.optimize(objective, callbacks=[stop], gc_after_trial=False)
    best = study.best_trial
    default = next(
        (
            t.value
            for t in study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
            if t.params == DEFAULT_PARAMS
        ),
        None,
    )
    return StudyOutcome(
        best_params=dict(best.params),
        best_value=float(best.value),
        default_value=None if default is None else float(default),
        best_trial=best.number,
        finished=finished(),
        run_now=counts["run"],
        failed=len(study.get_trials(deepcopy=False, states=(TrialState.FAIL,))),
        episodes=counts["episodes"],
    )
