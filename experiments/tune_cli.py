"""The ``tune`` command of ``gutopt-experiments`` (see :mod:`experiments.tune`).

Kept apart from :mod:`experiments.cli`, which only registers it: :func:`add_parser` adds the
sub-command, :func:`command` runs it and returns the exit code; argument errors raise
:class:`experiments.arguments.UsageError` (exit code 2).

Writes into ``--out`` (default ``results/tune``), under the results directory's lock:
``study.db`` (the Optuna study, unless ``--storage`` puts it elsewhere), ``best.json`` (the
best parameters, their coefficients and training objective, the defaults' objective),
``heldout.csv`` (every held-out episode of both arms), ``comparison.csv`` and
``comparison.md`` (:mod:`experiments.tune_report`).
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import asdict
from pathlib import Path
from typing import Any

from experiments.arguments import (
    EXIT_OK,
    MPC_SCHEMES,
    UsageError,
    add_execution_options,
    mpc_real_time,
    non_negative_int,
    open_backend,
    positive_float,
    positive_int,
    say,
)
from experiments.tune import (
    DEFAULT_ARM,
    DEFAULT_PARAMS,
    TUNE,
    TUNED_ARM,
    TuneConfig,
    coefficients_of,
    run_tune_task,
    tasks,
)
from gutopt._validation import check_positive, cli_type
from gutopt.episode import EpisodeConfig

__all__ = ["add_parser", "command", "config_from_args"]

_DEFAULT_OUT = Path("results") / "tune"
_STUDY_FILE = "study.db"
_BEST_JSON = "best.json"
non_negative_float = cli_type(float, check_positive, allow_zero=True)


def add_parser(sub: Any) -> argparse.ArgumentParser:
    """Add the ``tune`` sub-command to ``sub`` (an argparse sub-parsers action)."""
    d = TUNE
    p = sub.add_parser(
        "tune",
        help="tune the GUT's payoff coefficients with Optuna, then test them on held-out seeds",
        description="Search the pursuit GUT's payoff coefficients (alpha and beta ratios, "
        "Monte Carlo spreads, look-ahead, horizon, decision period, aggregate) with Optuna's "
        "seeded TPE sampler on training seeds, in an SQLite study that resumes and can be "
        "shared, then compare the best with the defaults on held-out seeds (paired tests).",
    )
    g = p.add_argument_group("study")
    g.add_argument(
        "--trials",
        type=positive_int,
        default=None,
        metavar="N",
        help=f"finished Optuna trials the study should hold (default {d.trials})",
    )
    g.add_argument(
        "--train-trials",
        type=positive_int,
        default=None,
        metavar="N",
        help=f"training episodes per cell and trial (default {d.train_trials})",
    )
    g.add_argument(
        "--test-trials",
        type=positive_int,
        default=None,
        metavar="N",
        help=f"held-out episodes per cell and arm, >= 2 (default {d.test_trials})",
    )
    g.add_argument(
        "--pursuers",
        type=positive_int,
        nargs="+",
        default=None,
        metavar="N",
        help=f"team sizes (default {' '.join(map(str, d.team_sizes))})",
    )
    g.add_argument(
        "--ratios",
        type=positive_float,
        nargs="+",
        default=None,
        metavar="R",
        help=f"speed ratios (default {' '.join(f'{r:g}' for r in d.speed_ratios)})",
    )
    g.add_argument(
        "--max-steps",
        type=positive_int,
        default=None,
        metavar="N",
        help=f"step cap of every episode, 0.033 s per step (default {d.max_steps})",
    )
    g.add_argument(
        "--path-weight",
        type=non_negative_float,
        default=None,
        metavar="W",
        help=f"objective weight of the path length in s/m (default {d.path_weight:g})",
    )
    g.add_argument(
        "--seed",
        type=non_negative_int,
        default=None,
        metavar="S",
        help=f"base seed of the episode seeds (default {d.base_seed})",
    )
    g.add_argument(
        "--sampler-seed",
        type=non_negative_int,
        default=None,
        metavar="S",
        help=f"seed of the TPE sampler (default {d.sampler_seed})",
    )
    g.add_argument(
        "--startup-trials",
        type=positive_int,
        default=None,
        metavar="N",
        help=f"random trials before TPE (default {d.startup_trials})",
    )
    g.add_argument(
        "--mpc-scheme",
        choices=MPC_SCHEMES,
        default=None,
        help="MPC solve per control step: rti (default) or converged",
    )
    g.add_argument(
        "--storage",
        default=None,
        metavar="PATH_OR_URL",
        help=f"the study's database: a file (SQLite) or an SQLAlchemy URL "
        f"(default DIR/{_STUDY_FILE}); give several processes the same one to share",
    )
    x = p.add_argument_group("execution")
    add_execution_options(x, figures=False)
    x.add_argument("--dry-run", action="store_true", help="print the plan and exit")
    return p


def config_from_args(args: argparse.Namespace) -> TuneConfig:
    """Build the :class:`TuneConfig` the arguments ask for (UsageError if invalid)."""
    given = {
        "trials": args.trials,
        "train_trials": args.train_trials,
        "test_trials": args.test_trials,
        "team_sizes": tuple(args.pursuers) if args.pursuers else None,
        "speed_ratios": tuple(args.ratios) if args.ratios else None,
        "max_steps": args.max_steps,
        "path_weight": args.path_weight,
        "base_seed": args.seed,
        "sampler_seed": args.sampler_seed,
        "startup_trials": args.startup_trials,
        "mpc_real_time": mpc_real_time(args),
    }
    try:
        return TUNE.with_changes(**{k: v for k, v in given.items() if v is not None})
    except ValueError as exc:
        raise UsageError(str(exc)) from None


def _best_record(outcome: Any, config: TuneConfig) -> dict[str, Any]:
    probe = EpisodeConfig()
    coefficients = coefficients_of(
        outcome.best_params, probe.evader_speed, probe.velocity_time_constant
    )
    return {
        "trial": outcome.best_trial,
        "value": outcome.best_value,
        "default_value": outcome.default_value,
        "finished": outcome.finished,
        "params": outcome.best_params,
        "decision_period": outcome.best_params["decision_period"],
        "coefficients": asdict(coefficients),
        "default_params": DEFAULT_PARAMS,
        "settings": config.as_dict(),
    }


def command(args: argparse.Namespace) -> int:
    """Run ``tune``; return the exit code."""
    from experiments.store import results_lock, write_atomic
    from experiments.tune_report import (
        COMPARISON_CSV,
        COMPARISON_MD,
        HELDOUT_CSV,
        comparison_csv,
        comparison_markdown,
        paired_comparisons,
        rows_csv,
    )
    from experiments.tune_study import StudyError, run_study, storage_url

    config = config_from_args(args)
    out = args.out if args.out is not None else _DEFAULT_OUT
    url = storage_url(args.storage if args.storage is not None else out / _STUDY_FILE)
    per_trial = config.cells * config.train_trials
    held_out = 2 * config.cells * config.test_trials
    if args.dry_run:
        print(
            f"{config.trials} trials x {per_trial} training episodes ({config.cells} cells x "
            f"{config.train_trials}), then {held_out} held-out episodes; max "
            f"{config.max_steps} steps each; study {url}; results in {out}"
        )
        return EXIT_OK
    if args.scheduler is not None and args.backend != "dask":
        raise UsageError("--scheduler needs --backend dask")
    start = time.perf_counter()
    log = (lambda _: None) if args.no_progress else say
    with results_lock(out), open_backend(args) as backend:
        try:
            outcome = run_study(config, url, backend, resume=args.resume, log=log)
        except StudyError as exc:
            raise UsageError(str(exc)) from None
        best = _best_record(outcome, config)
        write_atomic(out / _BEST_JSON, json.dumps(best, indent=2, sort_keys=True) + "\n")
        log(f"held-out: {held_out} episodes (defaults and trial {outcome.best_trial})")
        work = tasks(config, DEFAULT_PARAMS, DEFAULT_ARM, held_out=True) + tasks(
            config, outcome.best_params, TUNED_ARM, held_out=True
        )
        rows = [row for _, row in backend.map_unordered(run_tune_task, work)]
        rows.sort(key=lambda r: (r["n_pursuers"], r["speed_ratio"], r["method"], r["trial"]))
        paired = paired_comparisons(rows, config.path_weight)
        write_atomic(out / HELDOUT_CSV, rows_csv(rows))
        write_atomic(out / COMPARISON_CSV, comparison_csv(paired))
        text = comparison_markdown(rows, paired, config, best)
        write_atomic(out / COMPARISON_MD, text)
    pooled = {c.metric: c for c in paired if c.n_pursuers is None}
    value = outcome.default_value
    defaults = "not in the study" if value is None else f"{value:.3f} s"
    obj = pooled["objective"].difference
    print(
        f"{outcome.finished} trials in {url} ({outcome.run_now} run now, {outcome.episodes} "
        f"training episodes); best trial {outcome.best_trial}: J = {outcome.best_value:.3f} s "
        f"(defaults {defaults}); "
        f"held-out objective tuned - defaults = {obj.effect:+.3f} s (paired p = "
        f"{'n/a' if obj.p is None else f'{obj.p:.3g}'}); {out / COMPARISON_MD}; "
        f"{time.perf_counter() - start:.1f} s"
    )
    return EXIT_OK
