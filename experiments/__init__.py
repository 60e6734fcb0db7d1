"""experiments: the paper's evaluation with one command -- sweeps, statistics, figures.

Run ``gutopt-experiments paper`` (or ``python -m experiments paper``), and
``gutopt-experiments robustness`` for the claims under varied settings; from Python::

    from experiments import LocalBackend, SweepConfig, run_sweep, write_figures, write_report

    sweep = SweepConfig(team_sizes=(3,), speed_ratios=(1.05,), trials=4, tracking="proportional")
    with LocalBackend(jobs=2) as backend:
        run_sweep(sweep, "results/mine", backend=backend)
    summary = write_report("results/mine")         # summary.csv, summary.md
    write_figures("results/mine")                  # figures/*.png, *.pdf

Names are imported lazily, so a worker process that only runs episodes never imports
matplotlib or scipy.stats. Nothing in :mod:`gutopt` imports this package.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from experiments.artifacts import FigureReport, write_figures
    from experiments.backends import DaskBackend, LocalBackend, TaskFailed, make_backend
    from experiments.claims import evaluate_claims
    from experiments.report import write_report
    from experiments.robustness import ROBUSTNESS, RobustnessConfig
    from experiments.robustness_run import run_robustness
    from experiments.runner import ResultsExistError, RunSummary, run_sweep
    from experiments.stats import CellSummary, Comparison, Estimate, Summary, describe, summarize
    from experiments.store import ResultStore, load_results
    from experiments.sweep import PAPER_SWEEP, QUICK_SWEEP, EpisodeSpec, SweepConfig, trial_seed
    from experiments.worker import (
        TIMING_COLUMNS,
        RecordedEpisode,
        run_recorded,
        run_spec,
        run_specs,
    )

_HOME = {
    "FigureReport": "artifacts",
    "write_figures": "artifacts",
    "DaskBackend": "backends",
    "LocalBackend": "backends",
    "TaskFailed": "backends",
    "make_backend": "backends",
    "evaluate_claims": "claims",
    "write_report": "report",
    "ROBUSTNESS": "robustness",
    "RobustnessConfig": "robustness",
    "run_robustness": "robustness_run",
    "ResultsExistError": "runner",
    "RunSummary": "runner",
    "run_sweep": "runner",
    "CellSummary": "stats",
    "Comparison": "stats",
    "Estimate": "stats",
    "Summary": "stats",
    "describe": "stats",
    "summarize": "stats",
    "ResultStore": "store",
    "load_results": "store",
    "PAPER_SWEEP": "sweep",
    "QUICK_SWEEP": "sweep",
    "EpisodeSpec": "sweep",
    "SweepConfig": "sweep",
    "trial_seed": "sweep",
    "TIMING_COLUMNS": "worker",
    "RecordedEpisode": "worker",
    "run_recorded": "worker",
    "run_spec": "worker",
    "run_specs": "worker",
}

__all__ = [
    "PAPER_SWEEP",
    "QUICK_SWEEP",
    "ROBUSTNESS",
    "TIMING_COLUMNS",
    "CellSummary",
    "Comparison",
    "DaskBackend",
    "EpisodeSpec",
    "Estimate",
    "FigureReport",
    "LocalBackend",
    "RecordedEpisode",
    "ResultStore",
    "ResultsExistError",
    "RobustnessConfig",
    "RunSummary",
    "Summary",
    "SweepConfig",
    "TaskFailed",
    "describe",
    "evaluate_claims",
    "load_results",
    "make_backend",
    "run_recorded",
    "run_robustness",
    "run_spec",
    "run_specs",
    "run_sweep",
    "summarize",
    "trial_seed",
    "write_figures",
    "write_report",
]


def __getattr__(name: str) -> Any:
    module = _HOME.get(name)
    if module is None:
        raise AttributeError(f"module 'experiments' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"experiments.{module}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted([*globals(), *__all__])
