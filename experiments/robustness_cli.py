"""The ``robustness`` command of ``gutopt-experiments`` (see :mod:`experiments.robustness`).

Kept apart from :mod:`experiments.cli`, which only registers it: :func:`add_parser` adds the
sub-command, :func:`command` runs it and returns the exit code; argument errors raise
:class:`experiments.arguments.UsageError` (exit code 2).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

from experiments.arguments import (
    EXIT_OK,
    UsageError,
    add_execution_options,
    add_run_settings,
    mpc_real_time,
    non_negative_int,
    open_backend,
    positive_float,
    positive_int,
    say,
)
from experiments.robustness import QUICK_ROBUSTNESS, ROBUSTNESS, ROBUSTNESS_METHODS
from gutopt.episode import CAPTURE_RULES, EVADERS, METHODS

__all__ = ["add_parser", "command", "config_from_args"]

_DEFAULT_OUT = Path("results") / "robustness"


def add_parser(sub: Any) -> argparse.ArgumentParser:
    """Add the ``robustness`` sub-command to ``sub`` (an argparse sub-parsers action)."""
    d = ROBUSTNESS
    p = sub.add_parser(
        "robustness",
        help="how sensitive each of the paper's claims is (claims table)",
        description="The paper's grid for CB, PP, GUT, Voronoi and the GUT's two ablations "
        "under varied capture rules, evaders and capture distances (one factor at a time "
        "around the paper's setting, or --factorial), then the claims table "
        "(claims.md), per-variant summaries and the game statistics (games.md).",
    )
    g = p.add_argument_group("study")
    g.add_argument(
        "--trials",
        type=positive_int,
        default=None,
        metavar="N",
        help=f"trials per cell and variant (default {d.trials}; 30 for publication)",
    )
    g.add_argument(
        "--quick",
        action="store_true",
        help=f"{QUICK_ROBUSTNESS.trials} trials, {QUICK_ROBUSTNESS.max_steps}-step cap",
    )
    g.add_argument("--factorial", action="store_true", help="every combination of the levels")
    g.add_argument("--no-authors", action="store_true", help="leave out the authors' scenario")
    g.add_argument("--pursuers", type=positive_int, nargs="+", default=None, metavar="N")
    g.add_argument("--ratios", type=positive_float, nargs="+", default=None, metavar="R")
    g.add_argument(
        "--methods",
        choices=METHODS,
        nargs="+",
        default=None,
        help=f"methods (default {' '.join(ROBUSTNESS_METHODS)})",
    )
    g.add_argument(
        "--capture-rules",
        choices=CAPTURE_RULES,
        nargs="+",
        default=None,
        help=f"capture rule levels, the first is the centre (default {' '.join(d.capture_rules)})",
    )
    g.add_argument(
        "--evaders",
        choices=EVADERS,
        nargs="+",
        default=None,
        metavar="EVADER",
        help=f"evader levels (default {' '.join(d.evaders)}); choices: {', '.join(EVADERS)}",
    )
    g.add_argument(
        "--capture-distances",
        type=positive_float,
        nargs="+",
        default=None,
        metavar="D",
        help="capture distance levels in m "
        f"(default {' '.join(f'{x:g}' for x in d.capture_distances)})",
    )
    g.add_argument(
        "--game-trials",
        type=non_negative_int,
        default=None,
        metavar="N",
        help="GUT episodes per cell re-run for the game statistics (default: --trials)",
    )
    g.add_argument(
        "--alpha", type=float, default=d.alpha, help=f"family-wise level (default {d.alpha})"
    )
    g.add_argument(
        "--margin",
        type=float,
        default=d.margin,
        help=f"equivalence margin, fraction of the mean (default {d.margin})",
    )
    add_run_settings(
        g,
        f"step limit per episode, 0.033 s per step (default {d.max_steps}, "
        f"--quick: {QUICK_ROBUSTNESS.max_steps})",
    )
    x = p.add_argument_group("execution")
    add_execution_options(x, figures=False)
    x.add_argument("--dry-run", action="store_true", help="print the plan and exit")
    return p


def config_from_args(args: argparse.Namespace) -> Any:
    """Build the :class:`~experiments.robustness.RobustnessConfig` the arguments ask for.

    Raises
    ------
    UsageError
        If the combination is invalid.
    """
    base = QUICK_ROBUSTNESS if args.quick else ROBUSTNESS
    given = {
        "trials": args.trials,
        "team_sizes": tuple(args.pursuers) if args.pursuers else None,
        "speed_ratios": tuple(args.ratios) if args.ratios else None,
        "methods": tuple(args.methods) if args.methods else None,
        "capture_rules": tuple(args.capture_rules) if args.capture_rules else None,
        "evaders": tuple(args.evaders) if args.evaders else None,
        "capture_distances": tuple(args.capture_distances) if args.capture_distances else None,
        "game_trials": args.game_trials,
        "base_seed": args.seed,
        "tracking": args.tracking,
        "max_steps": args.max_steps,
        "mpc_real_time": mpc_real_time(args),
    }
    changes = {k: v for k, v in given.items() if v is not None}
    changes.update(
        factorial=args.factorial, authors=not args.no_authors, alpha=args.alpha, margin=args.margin
    )
    try:
        return base.with_changes(**changes)
    except ValueError as exc:
        raise UsageError(str(exc)) from None


def command(args: argparse.Namespace) -> int:
    """Run ``robustness``; return the exit code."""
    from experiments.claims_report import CLAIMS_MD
    from experiments.robustness_run import plan_lines, run_robustness
    from experiments.runner import ResultsExistError

    config = config_from_args(args)
    out = args.out if args.out is not None else _DEFAULT_OUT
    if args.dry_run:
        print(
            f"{config.n_episodes} episodes in {len(config.variants)} variants, "
            f"{len(config.game_configs())} GUT episodes re-run for the game statistics; "
            f"max {config.max_steps} steps each"
        )
        print("\n".join(plan_lines(config, out)))
        return EXIT_OK
    start = time.perf_counter()
    try:
        with open_backend(args) as backend:
            run = run_robustness(
                config,
                out,
                backend=backend,
                resume=args.resume,
                progress=not args.no_progress,
                verbose=args.verbose,
                log=say,
            )
    except ResultsExistError as exc:
        raise UsageError(str(exc)) from None
    print(
        f"{run.planned} episodes in {out} ({run.completed} run now, {run.skipped} already "
        f"there; {run.game_episodes} GUT episodes re-run for games.md; {run.steps} steps); "
        f"claims: {out / CLAIMS_MD}; {time.perf_counter() - start:.1f} s"
    )
    return EXIT_OK
