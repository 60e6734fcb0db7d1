"""The ``multi`` command of ``gutopt-experiments``: several evaders (:mod:`gutopt.multi`).

Kept apart from :mod:`experiments.cli`, which only registers it. ``multi`` runs the grid
of :data:`experiments.multi_sweep.MULTI_SWEEP` (teams (P, E) x the paper's ratios x the
multi-evader methods x trials) into a results directory with the same store, lock, resume
and exit codes as ``paper``, then writes ``summary.csv``, ``summary.md``, the bar figures
and a trajectory figure and GIF of one 12v4 GUT episode.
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
    open_backend,
    positive_float,
    positive_int,
    say,
)
from experiments.multi_sweep import MULTI_SWEEP, QUICK_MULTI_SWEEP, MultiSweep
from gutopt.episode import EVADERS
from gutopt.multi import MULTI_METHODS

__all__ = ["add_parser", "command", "parse_team", "sweep_from_args"]

_DEFAULT_OUT = Path("results") / "multi"


def parse_team(text: str) -> tuple[int, int]:
    """``"12x4"`` -> ``(12, 4)`` (argparse type; ValueError names the expectation)."""
    try:
        p, e = (int(x) for x in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"a team PxE such as 12x4, got {text!r}") from None
    if p < 1 or e < 1 or p + e > 20:
        raise argparse.ArgumentTypeError(f"P >= 1, E >= 1 and P + E <= 20, got {text!r}")
    return p, e


def add_parser(sub: Any) -> argparse.ArgumentParser:
    """Add the ``multi`` sub-command to ``sub`` (an argparse sub-parsers action)."""
    d = MULTI_SWEEP
    p = sub.add_parser(
        "multi",
        help="several evaders: the three-level GUT against greedy, Hungarian and Voronoi",
        description="Teams of P pursuers against E evaders (P + E <= 20) at the paper's "
        "speed ratios, the multi-evader GUT (grouping game over the paper's two levels) "
        "against greedy CB / PP, Hungarian PP and the Voronoi law of Pierson et al.; then "
        "summary, figures, a 12v4 trajectory figure and GIF.",
    )
    add_execution_options(p.add_argument_group("execution"), figures=True)
    g = p.add_argument_group("grid")
    g.add_argument(
        "--teams",
        type=parse_team,
        nargs="+",
        default=None,
        metavar="PxE",
        help="teams (default " + " ".join(f"{a}x{b}" for a, b in d.teams) + ")",
    )
    g.add_argument(
        "--pursuers",
        type=positive_int,
        nargs="+",
        default=None,
        metavar="P",
        help="with --evaders: the teams P x E of every pair (replaces --teams)",
    )
    g.add_argument(
        "--evaders",
        type=positive_int,
        nargs="+",
        default=None,
        metavar="E",
        help="evader counts (with --pursuers, or alone: the default teams with these E)",
    )
    g.add_argument(
        "--ratios",
        type=positive_float,
        nargs="+",
        default=None,
        metavar="R",
        help="speed ratios Vp:Ve (default 0.8 1.05 1.5)",
    )
    g.add_argument(
        "--methods", choices=MULTI_METHODS, nargs="+", default=None, help="methods (default all)"
    )
    g.add_argument(
        "--trials",
        type=positive_int,
        default=None,
        metavar="N",
        help=f"trials per cell (default {d.trials})",
    )
    g.add_argument("--quick", action="store_true", help="a reduced grid (about a minute)")
    g.add_argument("--dry-run", action="store_true", help="print the plan and exit")
    e = p.add_argument_group("episodes")
    add_run_settings(
        e, f"step limit per episode (default {d.max_steps}; --quick {QUICK_MULTI_SWEEP.max_steps})"
    )
    e.add_argument("--evader", choices=EVADERS, default=None, help="evader policy")
    e.add_argument(
        "--capture-distance",
        type=positive_float,
        default=None,
        metavar="D",
        help="capture distance in m (default 0.3)",
    )
    e.add_argument(
        "--capture-pursuers",
        type=positive_int,
        default=None,
        metavar="K",
        help="an evader is captured when its K nearest pursuers meet the rule (default 1: "
        "any pursuer within the capture distance)",
    )
    e.add_argument(
        "--no-trajectory", action="store_true", help="skip the 12v4 trajectory figure and GIF"
    )
    return p


def _teams(args: argparse.Namespace, base: MultiSweep) -> tuple[tuple[int, int], ...]:
    if args.pursuers and args.evaders:
        teams = tuple((p, e) for e in args.evaders for p in args.pursuers)
    elif args.pursuers:
        raise UsageError("--pursuers needs --evaders (or give --teams PxE)")
    elif args.evaders:
        teams = tuple(t for t in (args.teams or base.teams) if t[1] in args.evaders)
        if not teams:
            raise UsageError(f"no team of the grid has {args.evaders} evaders; use --pursuers")
    else:
        teams = tuple(args.teams) if args.teams else base.teams
    too_big = [t for t in teams if t[0] + t[1] > 20]
    if too_big:
        raise UsageError(f"teams {too_big} exceed the Robotarium's 20 robots")
    return teams


def sweep_from_args(args: argparse.Namespace) -> MultiSweep:
    """Build the :class:`MultiSweep` a ``multi`` command line asks for (UsageError if bad)."""
    base = QUICK_MULTI_SWEEP if args.quick else MULTI_SWEEP
    overrides = dict(base.overrides)
    if args.evader is not None:
        overrides["evader"] = args.evader
    if args.capture_distance is not None:
        overrides["capture_distance"] = args.capture_distance
    if mpc_real_time(args) is not None:
        overrides["mpc_real_time"] = mpc_real_time(args)
    if getattr(args, "capture_pursuers", None) is not None:
        overrides["capture_pursuers"] = args.capture_pursuers
    changes = {
        "teams": _teams(args, base),
        "speed_ratios": tuple(args.ratios) if args.ratios else base.speed_ratios,
        "methods": tuple(args.methods) if args.methods else base.methods,
        "trials": args.trials if args.trials is not None else base.trials,
        "base_seed": args.seed if args.seed is not None else base.base_seed,
        "tracking": args.tracking if args.tracking is not None else base.tracking,
        "max_steps": args.max_steps if args.max_steps is not None else base.max_steps,
        "overrides": tuple(overrides.items()),
    }
    try:
        return base.with_changes(**changes)
    except ValueError as exc:
        raise UsageError(str(exc)) from None


def _trajectory(sweep: MultiSweep, out: Path) -> list[Path]:
    """Record one 12v4 (else the largest team's) GUT episode: trajectory figure and GIF."""
    from experiments.figures import save_figure
    from experiments.multi_report import animate, trajectory_figure
    from experiments.multi_sweep import run_multi_recorded

    team = (12, 4) if (12, 4) in sweep.teams else max(sweep.teams, key=sum)
    ratio = 1.05 if 1.05 in sweep.speed_ratios else sweep.speed_ratios[0]
    method = "gut" if "gut" in sweep.methods else sweep.methods[0]
    result = run_multi_recorded(sweep.config(*team, ratio, method, 0))
    stem = out / "figures" / f"trajectory_{team[0]}v{team[1]}_{method}"
    paths = save_figure(trajectory_figure(result), stem)
    paths.append(animate(result, stem.with_suffix(".gif")))
    return paths


#: How ``paper`` / ``run`` methods map to multi-evader methods when ``--evaders E > 1``.
SINGLE_TO_MULTI = {"cb": "greedy-cb", "pp": "greedy-pp", "gut": "gut", "voronoi": "voronoi"}


def command_for_evaders(args: argparse.Namespace) -> int:
    """Run ``paper`` or ``run`` with ``--evaders E > 1`` as a ``multi`` grid; exit code.

    The team sizes become teams (P, E), the methods map by :data:`SINGLE_TO_MULTI` (the GUT
    ablations have no multi-evader form), and the results go to ``results/multi-...``
    unless ``--out`` is given; everything else is the ``multi`` command.
    """
    e = args.evaders
    if args.command == "paper":
        sizes = tuple(args.pursuers) if args.pursuers else (1, 3, 5)
        methods = tuple(args.methods) if args.methods else ("cb", "pp", "gut", "voronoi")
        ratios = args.ratios
    else:
        sizes, methods, ratios = (args.pursuers,), (args.method,), [args.ratio]
    unknown = [m for m in methods if m not in SINGLE_TO_MULTI]
    if unknown:
        raise UsageError(f"methods {unknown} have no multi-evader form (--evaders {e})")
    if args.capture_rule is not None or args.initial_poses is not None or args.scenario != "paper":
        raise UsageError(
            "--capture-rule, --initial-poses and --scenario are single-evader "
            f"options; with --evaders {e} use the multi command's"
        )
    multi = argparse.Namespace(**vars(args))
    multi.teams = [(p, e) for p in sizes]
    multi.pursuers, multi.evaders = None, None
    multi.methods = [SINGLE_TO_MULTI[m] for m in methods]
    multi.ratios = ratios
    multi.trials = getattr(args, "trials", None)
    multi.quick = getattr(args, "quick", False)
    multi.no_trajectory = True
    if multi.out is None:
        multi.out = Path("results") / f"multi-{args.command}-E{e}"
    return command(multi)


def is_multi_results(directory: Path) -> bool:
    """Whether ``directory`` holds ``multi`` results (its ``sweep.json`` says so)."""
    import json

    from experiments.multi_sweep import SWEEP_FILE

    try:
        meta = json.loads((Path(directory) / SWEEP_FILE).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    return isinstance(meta, dict) and "multi" in meta


def rereport(directory: Path) -> int:
    """``report DIR`` of a ``multi`` directory: rewrite and print its summary."""
    from experiments.multi_report import MULTI_SUMMARY_MD, write_multi_report

    write_multi_report(directory, figures=False)
    print((Path(directory) / MULTI_SUMMARY_MD).read_text(encoding="utf-8"))
    return EXIT_OK


def replot(directory: Path) -> int:
    """``plot DIR`` of a ``multi`` directory: rewrite its bar figures (and the summary)."""
    from experiments.multi_report import write_multi_report

    cells = write_multi_report(directory, figures=True)
    teams = {c.cell[:2] for c in cells}
    print(f"{len(teams)} team figures in {Path(directory) / 'figures'}")
    return EXIT_OK


def command(args: argparse.Namespace) -> int:
    """Run ``multi``; return the exit code."""
    from experiments.multi_report import MULTI_SUMMARY_MD, write_multi_report
    from experiments.multi_sweep import run_multi_sweep
    from experiments.runner import ResultsExistError
    from experiments.store import results_lock

    sweep = sweep_from_args(args)
    out = args.out if args.out is not None else _DEFAULT_OUT
    if args.dry_run:
        print(
            f"{sweep.n_episodes} episodes: {len(sweep.teams)} teams x "
            f"{len(sweep.speed_ratios)} ratios x {len(sweep.methods)} methods x "
            f"{sweep.trials} trials, max {sweep.max_steps} steps each, tracking "
            f"{sweep.tracking}"
        )
        return EXIT_OK
    if args.scheduler is not None and args.backend != "dask":
        raise UsageError("--scheduler needs --backend dask")
    start = time.perf_counter()
    with results_lock(out), open_backend(args) as backend:
        try:
            run = run_multi_sweep(
                sweep,
                out,
                backend=backend,
                resume=args.resume,
                progress=not args.no_progress,
                log=say,
            )
        except ResultsExistError as exc:
            raise UsageError(str(exc)) from None
        write_multi_report(out, figures=not args.no_figures)
        if not args.no_figures and not args.no_trajectory:
            for path in _trajectory(sweep, out):
                say(f"figure: {path}")
    print(
        f"{run.planned} episodes in {out} ({run.completed} run now, {run.skipped} already "
        f"there; {run.steps} steps, {run.episode_time:.0f} s of episode time on "
        f"{backend.workers} workers); summary: {out / MULTI_SUMMARY_MD}; "
        f"{time.perf_counter() - start:.1f} s"
    )
    return EXIT_OK
