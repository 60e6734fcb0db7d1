"""Command line: ``gutopt-experiments`` / ``python -m experiments``.

Commands
--------
``paper``   the paper's grid (1, 3, 5 pursuers x 0.8, 1.05, 1.5 x CB, PP, GUT, Voronoi x trials);
``run``     one configuration (optionally animated);
``plot``    figures from a results directory;
``report``  ``summary.csv`` / ``summary.md`` from a results directory;
``robustness`` the claims under varied settings (:mod:`experiments.robustness_cli`);
``tune``    the GUT's payoff coefficients by Optuna, tested on held-out seeds
(:mod:`experiments.tune_cli`).
``multi``   several evaders, P + E <= 20 (:mod:`experiments.multi_cli`).

Exit codes: 0 success, 1 an episode failed (finished rows are kept; rerun with
``--resume``), 2 bad arguments or an unusable results directory (one message naming the
file and the problem: a file in the way, permission denied, a damaged ``results.csv``,
another run writing to the same ``--out``), 130 interrupted (Ctrl-C), 143 terminated
(SIGTERM). On an interrupt or SIGTERM the worker processes are stopped at once and every
finished episode stays saved; workers also exit by themselves if the command is killed.
"""

from __future__ import annotations

import argparse
import contextlib
import signal
import sys
import time
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from experiments import multi_cli, robustness_cli, tune_cli
from experiments.arguments import (
    EXIT_FAILED,
    EXIT_INTERRUPTED,
    EXIT_OK,
    EXIT_TERMINATED,
    EXIT_USAGE,
    UsageError,
    add_execution_options,
    add_run_settings,
    mpc_real_time,
    open_backend,
    positive_float,
    positive_int,
    say,
)
from experiments.backends import Backend, TaskFailed
from experiments.cells import cell_of
from experiments.scenarios import SCENARIOS, scenario_overrides
from experiments.sweep import PAPER_SWEEP, QUICK_SWEEP, SweepConfig
from gutopt import constants
from gutopt.episode import CAPTURE_RULES, EVADERS, METHODS

if TYPE_CHECKING:
    from experiments.runner import RunSummary
    from experiments.stats import Summary

__all__ = ["UsageError", "build_parser", "main"]


class Terminated(BaseException):
    """Raised in the main thread by SIGTERM, so that cleanup runs (exit code 143).

    A ``BaseException``, like ``KeyboardInterrupt``: code that guards solver calls with
    ``except Exception`` (an episode running in this process) must not swallow it.
    """


def _on_sigterm(signum: int, frame: object) -> None:
    raise Terminated


@contextlib.contextmanager
def _sigterm_raises() -> Iterator[None]:
    """Turn SIGTERM into :class:`Terminated` in the main thread while the command runs."""
    try:
        previous = signal.signal(signal.SIGTERM, _on_sigterm)
    except ValueError:  # not the main thread: leave signals alone
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _shared_options() -> argparse.ArgumentParser:
    """Build the options ``paper`` and ``run`` share: how to run, the episodes' settings."""
    p = argparse.ArgumentParser(add_help=False)
    add_execution_options(p.add_argument_group("execution"), figures=True)
    _add_episode_options(p.add_argument_group("episodes"))
    return p


def _add_episode_options(e: argparse._ArgumentGroup) -> None:
    add_run_settings(
        e,
        f"step limit per episode, 0.033 s per step (paper: {PAPER_SWEEP.max_steps}, "
        f"--quick: {QUICK_SWEEP.max_steps}, run: {PAPER_SWEEP.max_steps})",
    )
    e.add_argument("--evader", choices=EVADERS, default=None, help="evader policy")
    e.add_argument(
        "--evaders",
        type=positive_int,
        default=1,
        metavar="E",
        help="evaders (default 1); E > 1 runs the teams against E evaders with the "
        "multi-evader methods (cb, pp as greedy-cb, greedy-pp), as the multi command",
    )
    e.add_argument(
        "--initial-poses",
        choices=("paper", "random"),
        default=None,
        help="the paper's poses (1, 3, 5 pursuers) or random valid poses",
    )
    e.add_argument(
        "--capture-rule",
        choices=CAPTURE_RULES,
        default=None,
        help="all distances <= the capture distance (default), their sum, or their mean",
    )
    e.add_argument(
        "--scenario",
        choices=sorted(SCENARIOS),
        default="paper",
        help="preset of the settings above: paper (default) or authors (the authors' "
        "scripts: waypoint evader at 0.1 m/s, mean distance <= 0.33 m); explicit options win",
    )
    e.add_argument(
        "--capture-distance",
        type=positive_float,
        default=None,
        metavar="D",
        help="capture distance in m (default 0.3; authors scenario 0.33)",
    )


def build_parser() -> argparse.ArgumentParser:
    """Build the argument parser of ``gutopt-experiments``."""
    parser = argparse.ArgumentParser(
        prog="gutopt-experiments",
        description="Reproduce and extend the GUT pursuit paper's evaluation.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    shared = _shared_options()
    _add_paper_command(sub, shared)
    _add_run_command(sub, shared)
    _add_plot_command(sub)
    _add_report_command(sub)
    robustness_cli.add_parser(sub)
    tune_cli.add_parser(sub)
    multi_cli.add_parser(sub)
    return parser


def _add_paper_command(sub: Any, shared: argparse.ArgumentParser) -> None:
    paper = sub.add_parser(
        "paper",
        parents=[shared],
        help="the paper's grid of experiments",
        description="CB, PP, GUT and Voronoi with 1, 3, 5 pursuers at Vp:Ve = 0.8, "
        "1.05, 1.5, N trials each, then summary and figures.",
    )
    paper.add_argument(
        "--trials",
        type=positive_int,
        default=None,
        metavar="N",
        help=f"trials per cell (default {PAPER_SWEEP.trials})",
    )
    paper.add_argument(
        "--quick", action="store_true", help="a reduced grid that finishes in about a minute"
    )
    paper.add_argument(
        "--pursuers",
        type=positive_int,
        nargs="+",
        default=None,
        metavar="N",
        help="team sizes (default 1 3 5)",
    )
    paper.add_argument(
        "--ratios",
        type=positive_float,
        nargs="+",
        default=None,
        metavar="R",
        help="speed ratios Vp:Ve (default 0.8 1.05 1.5)",
    )
    paper.add_argument(
        "--methods",
        choices=METHODS,
        nargs="+",
        default=None,
        help=f"methods (default {' '.join(PAPER_SWEEP.methods)})",
    )
    paper.add_argument(
        "--dry-run", action="store_true", help="print the plan (episodes, already done) and exit"
    )


def _add_run_command(sub: Any, shared: argparse.ArgumentParser) -> None:
    run = sub.add_parser(
        "run",
        parents=[shared],
        help="one configuration",
        description="Trials of one (team size, ratio, method).",
    )
    run.add_argument(
        "--pursuers", type=positive_int, default=3, metavar="N", help="team size (default 3)"
    )
    run.add_argument(
        "--ratio",
        type=positive_float,
        default=1.05,
        metavar="R",
        help="speed ratio Vp:Ve (default 1.05)",
    )
    run.add_argument("--method", choices=METHODS, default="gut", help="method (default gut)")
    run.add_argument(
        "--trials", type=positive_int, default=1, metavar="N", help="trials (default 1)"
    )
    run.add_argument(
        "--animate", type=Path, default=None, metavar="FILE", help="write a GIF of the first trial"
    )
    run.add_argument("--dry-run", action="store_true", help=argparse.SUPPRESS)


def _add_plot_command(sub: Any) -> None:
    plot = sub.add_parser("plot", help="figures from saved results")
    plot.add_argument("directory", type=Path, metavar="DIR")
    plot.add_argument(
        "--no-trajectories",
        action="store_true",
        help="skip re-running one episode per team size and method for path plots",
    )
    plot.add_argument(
        "--trajectory-ratio",
        type=positive_float,
        default=None,
        metavar="R",
        help="speed ratio of the trajectory plots (default 1.05)",
    )
    plot.add_argument(
        "--jobs",
        "-j",
        type=positive_int,
        default=1,
        metavar="J",
        help="processes for the trajectory re-runs (default 1)",
    )


def _add_report_command(sub: Any) -> None:
    report = sub.add_parser("report", help="summary.csv and summary.md from saved results")
    report.add_argument("directory", type=Path, metavar="DIR")
    report.add_argument(
        "--confidence",
        type=float,
        default=0.95,
        help="confidence level of the intervals (default 0.95)",
    )


def _overrides(args: argparse.Namespace) -> tuple[tuple[str, object], ...]:
    return scenario_overrides(
        args.scenario,
        evader=args.evader,
        initial_poses=args.initial_poses,
        capture_rule=args.capture_rule,
        capture_distance=args.capture_distance,
        mpc_real_time=mpc_real_time(args),
    )


def sweep_from_args(args: argparse.Namespace) -> SweepConfig:
    """Build the :class:`SweepConfig` a ``paper`` or ``run`` command line asks for.

    Raises
    ------
    UsageError
        If the combination is invalid (e.g. a speed ratio the robots cannot reach).
    """
    if args.command == "paper":
        base = QUICK_SWEEP if args.quick else PAPER_SWEEP
        grid: dict[str, object] = {
            "team_sizes": tuple(args.pursuers) if args.pursuers else base.team_sizes,
            "speed_ratios": tuple(args.ratios) if args.ratios else base.speed_ratios,
            "methods": tuple(args.methods) if args.methods else base.methods,
            "trials": args.trials if args.trials is not None else base.trials,
        }
    else:
        base = PAPER_SWEEP
        grid = {
            "team_sizes": (args.pursuers,),
            "speed_ratios": (args.ratio,),
            "methods": (args.method,),
            "trials": args.trials,
        }
    changes = {
        "base_seed": args.seed if args.seed is not None else base.base_seed,
        "tracking": args.tracking if args.tracking is not None else base.tracking,
        "max_steps": args.max_steps if args.max_steps is not None else base.max_steps,
        "overrides": _overrides(args),
    }
    try:
        return SweepConfig(**grid, **changes)  # type: ignore[arg-type]
    except ValueError as exc:
        raise UsageError(str(exc)) from None


def _default_out(args: argparse.Namespace) -> Path:
    suffix = "" if args.scenario == "paper" else f"-{args.scenario}"
    if args.command == "paper":
        return Path("results") / (("quick" if args.quick else "paper") + suffix)
    return Path("results") / f"run-{args.pursuers}v1-{args.ratio:g}-{args.method}{suffix}"


def _dry_run(sweep: SweepConfig, out: Path) -> int:
    from experiments.runner import pending_specs
    from experiments.store import RESULTS_FILE, ResultStore

    store = ResultStore(out / RESULTS_FILE, writable=False)
    todo = pending_specs(sweep.specs(), store)
    print(
        f"{sweep.n_episodes} episodes: {len(sweep.team_sizes)} team sizes x "
        f"{len(sweep.speed_ratios)} ratios x {len(sweep.methods)} methods x {sweep.trials} trials, "
        f"max {sweep.max_steps} steps ({sweep.max_steps * constants.DT:.0f} s) each, tracking "
        f"{sweep.tracking}; {sweep.n_episodes - len(todo)} already in {out}, {len(todo)} to run"
    )
    return EXIT_OK


def _animate(sweep: SweepConfig, path: Path) -> None:
    from experiments.animation import animate_episode
    from experiments.worker import run_recorded

    spec = sweep.specs()[0]
    written = animate_episode(run_recorded(spec.config), path)
    say(f"animation: {written}")


def _run_sweep_command(args: argparse.Namespace) -> int:
    """``paper`` / ``run``: the sweep, its summary and figures, in one locked directory."""
    from experiments.report import SUMMARY_MD
    from experiments.store import results_lock

    if args.evaders > 1:  # several evaders: the multi command's machinery
        return multi_cli.command_for_evaders(args)
    sweep = sweep_from_args(args)
    out = args.out if args.out is not None else _default_out(args)
    if args.dry_run:
        return _dry_run(sweep, out)
    if args.scheduler is not None and args.backend != "dask":  # before the lock makes DIR
        raise UsageError("--scheduler needs --backend dask")
    start = time.perf_counter()
    with results_lock(out), open_backend(args) as backend:  # episodes, summary, figures
        run = _run_episodes(args, sweep, out, backend)
        summary = _write_outputs(args, sweep, out, backend)
    if args.command == "run":
        _print_cells(out)
    print(
        f"{summary.episodes} episodes in {out} ({run.completed} run now, {run.skipped} already "
        f"there; {run.steps} steps, {run.episode_time:.0f} s of episode time on "
        f"{backend.workers} workers); summary: {out / SUMMARY_MD}"
        + ("" if args.no_figures else f"; figures: {out / 'figures'}")
        + f"; {time.perf_counter() - start:.1f} s"
    )
    return EXIT_OK


def _run_episodes(
    args: argparse.Namespace, sweep: SweepConfig, out: Path, backend: Backend
) -> RunSummary:
    """Run the sweep's pending episodes into ``out``; say what a resume repaired."""
    from experiments.runner import ResultsExistError, run_sweep
    from experiments.store import RESULTS_FILE
    from experiments.trajectories import figure_trajectory_keys

    # The trajectory figures' episodes are recorded as they run (not run again afterwards).
    record = frozenset() if args.no_figures else figure_trajectory_keys(sweep.specs())
    try:
        run = run_sweep(
            sweep,
            out,
            backend=backend,
            resume=args.resume,
            progress=not args.no_progress,
            verbose=args.verbose,
            log=say,
            record=record,
        )
    except ResultsExistError as exc:
        raise UsageError(str(exc)) from None
    if run.discarded_bytes:
        say(
            f"discarded a partial last line ({run.discarded_bytes} bytes) of "
            f"{out / RESULTS_FILE}: that episode was run again"
        )
    if run.repaired_duplicates:
        say(
            f"removed {run.repaired_duplicates} duplicate rows (an episode_key already in "
            f"the file) from {out / RESULTS_FILE}; the first row of each episode is kept"
        )
    return run


def _write_outputs(
    args: argparse.Namespace, sweep: SweepConfig, out: Path, backend: Backend
) -> Summary:
    """Write the summary, the figures (unless ``--no-figures``) and the animation."""
    from experiments.artifacts import write_figures
    from experiments.report import write_report

    summary = write_report(out)
    if not args.no_figures:
        for line in write_figures(out, backend=backend).mismatches:
            say(f"warning: {line}")
    if args.command == "run" and args.animate is not None:
        _animate(sweep, args.animate)
    return summary


def _print_cells(out: Path) -> None:
    """One line per (team size, ratio, method) cell of the results in ``out``."""
    from experiments.stats import cell_line
    from experiments.store import load_results

    cells: dict[tuple[int, float, str], list[dict[str, str]]] = {}
    for row in load_results(out):
        cells.setdefault(cell_of(row), []).append(row)
    for cell in sorted(cells):
        print(cell_line(cells[cell]))


def _plot_command(args: argparse.Namespace) -> int:
    from experiments.artifacts import write_figures
    from experiments.backends import LocalBackend

    if multi_cli.is_multi_results(args.directory):  # a ``multi`` directory: its own figures
        return multi_cli.replot(args.directory)

    with LocalBackend(args.jobs) as backend:
        report = write_figures(
            args.directory,
            trajectories=not args.no_trajectories,
            trajectory_ratio=args.trajectory_ratio,
            backend=backend,
        )
    for line in report.mismatches:
        say(f"warning: {line}")
    print(f"{len(report.paths)} files in {args.directory / 'figures'}")
    return EXIT_OK


def _report_command(args: argparse.Namespace) -> int:
    from experiments.report import SUMMARY_MD, write_report

    if multi_cli.is_multi_results(args.directory):  # a ``multi`` directory: its own summary
        return multi_cli.rereport(args.directory)

    if not 0.0 < args.confidence < 1.0:
        raise UsageError(f"--confidence must be in (0, 1), got {args.confidence}")
    write_report(args.directory, confidence=args.confidence)
    print((args.directory / SUMMARY_MD).read_text(encoding="utf-8"))
    return EXIT_OK


_COMMANDS = {
    "paper": _run_sweep_command,
    "run": _run_sweep_command,
    "plot": _plot_command,
    "report": _report_command,
    "robustness": robustness_cli.command,
    "tune": tune_cli.command,
    "multi": multi_cli.command,
}


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit code (see the module notes).

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments without the program name (default ``sys.argv[1:]``).
    """
    from experiments.store import ResultsError

    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse: --help (0) or a parse error (2)
        return int(exc.code or 0)
    prog = f"{parser.prog} {args.command}"
    try:
        with _sigterm_raises():
            return _COMMANDS[args.command](args)
    except (UsageError, ResultsError) as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except (FileNotFoundError, ValueError) as exc:
        if args.command in ("plot", "report"):
            print(f"{prog}: error: {exc}", file=sys.stderr)
            return EXIT_USAGE
        raise
    except TaskFailed as exc:
        cause = exc.__cause__
        print(
            f"{prog}: error: an episode failed: {type(cause).__name__}: {cause}\n"
            f"  episode: {exc.item!r}\n  every finished episode is saved; fix the cause and "
            "rerun the same command with --resume",
            file=sys.stderr,
        )
        return EXIT_FAILED
    except KeyboardInterrupt:
        print(
            f"\n{prog}: interrupted; every finished episode is saved, rerun the same "
            "command with --resume to continue",
            file=sys.stderr,
        )
        return EXIT_INTERRUPTED
    except Terminated:
        print(
            f"{prog}: terminated (SIGTERM); every finished episode is saved, rerun the same "
            "command with --resume to continue",
            file=sys.stderr,
        )
        return EXIT_TERMINATED
