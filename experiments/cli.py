"""Command line: ``gutopt-experiments`` / ``python -m experiments``.

Commands
--------
``paper``   the paper's grid (1, 3, 5 pursuers x 0.8, 1.05, 1.5 x CB, PP, GUT, Voronoi x trials);
``run``     one configuration (optionally animated);
``plot``    figures from a results directory;
``report``  ``summary.csv`` / ``summary.md`` from a results directory;
``robustness`` the claims under varied settings (:mod:`experiments.robustness_cli`).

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
import math
import signal
import sys
import time
from collections.abc import Iterator, Sequence
from pathlib import Path

from experiments import robustness_cli
from experiments.backends import BACKENDS, Backend, TaskFailed, make_backend
from experiments.scenarios import SCENARIOS, scenario_overrides
from experiments.sweep import PAPER_SWEEP, QUICK_SWEEP, SweepConfig
from gutopt import constants
from gutopt.episode import CAPTURE_RULES, EVADERS, METHODS, TRACKERS

__all__ = ["build_parser", "main"]

EXIT_OK, EXIT_FAILED, EXIT_USAGE, EXIT_INTERRUPTED, EXIT_TERMINATED = 0, 1, 2, 130, 143


class UsageError(Exception):
    """A semantic argument error: reported like an argparse error, exit code 2."""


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


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {value}")
    return value


def _non_negative_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {value}")
    return value


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number > 0, got {text!r}") from None
    if not math.isfinite(value) or value <= 0:
        raise argparse.ArgumentTypeError(f"expected a finite number > 0, got {text}")
    return value


def _execution_options() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(add_help=False)
    g = p.add_argument_group("execution")
    g.add_argument(
        "--jobs",
        "-j",
        type=_positive_int,
        default=None,
        metavar="J",
        help="worker processes (default: every usable core)",
    )
    g.add_argument(
        "--backend",
        choices=BACKENDS,
        default="local",
        help="local worker processes (default) or a dask.distributed cluster",
    )
    g.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        default=None,
        help="Dask scheduler address (with --backend dask; default: a LocalCluster "
        "on 127.0.0.1 with --jobs workers)",
    )
    g.add_argument("--out", "-o", type=Path, default=None, metavar="DIR", help="results directory")
    g.add_argument(
        "--resume",
        action="store_true",
        help="continue DIR: skip the episodes already in results.csv",
    )
    g.add_argument("--no-figures", action="store_true", help="skip the figures at the end")
    g.add_argument(
        "--verbose",
        "-v",
        action="store_true",
        help="one summary line per finished (team size, ratio, method) cell",
    )
    g.add_argument("--no-progress", action="store_true", help="no progress bar")
    e = p.add_argument_group("episodes")
    e.add_argument(
        "--seed",
        type=_non_negative_int,
        default=None,
        metavar="S",
        help="base seed of the per-trial seeds (default 0)",
    )
    e.add_argument(
        "--tracking", choices=TRACKERS, default=None, help="tracking layer (default mpc)"
    )
    e.add_argument(
        "--max-steps",
        type=_positive_int,
        default=None,
        metavar="N",
        help=f"step limit per episode, 0.033 s per step (paper: {PAPER_SWEEP.max_steps}, "
        f"--quick: {QUICK_SWEEP.max_steps}, run: {PAPER_SWEEP.max_steps})",
    )
    e.add_argument("--evader", choices=EVADERS, default=None, help="evader policy")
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
    # Scenario presets and the capture distance (issue 11): experiments/scenarios.py.
    e.add_argument(
        "--scenario",
        choices=sorted(SCENARIOS),
        default="paper",
        help="preset of the settings above: paper (default) or authors (the authors' "
        "scripts: waypoint evader at 0.1 m/s, mean distance <= 0.33 m); explicit options win",
    )
    e.add_argument(
        "--capture-distance",
        type=_positive_float,
        default=None,
        metavar="D",
        help="capture distance in m (default 0.3; authors scenario 0.33)",
    )
    return p


def build_parser() -> argparse.ArgumentParser:
    """Build the argument parser of ``gutopt-experiments``."""
    parser = argparse.ArgumentParser(
        prog="gutopt-experiments",
        description="Reproduce and extend the GUT pursuit paper's evaluation.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    shared = _execution_options()

    paper = sub.add_parser(
        "paper",
        parents=[shared],
        help="the paper's grid of experiments",
        description="CB, PP, GUT and Voronoi with 1, 3, 5 pursuers at Vp:Ve = 0.8, "
        "1.05, 1.5, N trials each, then summary and figures.",
    )
    paper.add_argument(
        "--trials",
        type=_positive_int,
        default=None,
        metavar="N",
        help=f"trials per cell (default {PAPER_SWEEP.trials})",
    )
    paper.add_argument(
        "--quick", action="store_true", help="a reduced grid that finishes in about a minute"
    )
    paper.add_argument(
        "--pursuers",
        type=_positive_int,
        nargs="+",
        default=None,
        metavar="N",
        help="team sizes (default 1 3 5)",
    )
    paper.add_argument(
        "--ratios",
        type=_positive_float,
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

    run = sub.add_parser(
        "run",
        parents=[shared],
        help="one configuration",
        description="Trials of one (team size, ratio, method).",
    )
    run.add_argument(
        "--pursuers", type=_positive_int, default=3, metavar="N", help="team size (default 3)"
    )
    run.add_argument(
        "--ratio",
        type=_positive_float,
        default=1.05,
        metavar="R",
        help="speed ratio Vp:Ve (default 1.05)",
    )
    run.add_argument("--method", choices=METHODS, default="gut", help="method (default gut)")
    run.add_argument(
        "--trials", type=_positive_int, default=1, metavar="N", help="trials (default 1)"
    )
    run.add_argument(
        "--animate", type=Path, default=None, metavar="FILE", help="write a GIF of the first trial"
    )
    run.add_argument("--dry-run", action="store_true", help=argparse.SUPPRESS)

    plot = sub.add_parser("plot", help="figures from saved results")
    plot.add_argument("directory", type=Path, metavar="DIR")
    plot.add_argument(
        "--no-trajectories",
        action="store_true",
        help="skip re-running one episode per team size and method for path plots",
    )
    plot.add_argument(
        "--trajectory-ratio",
        type=_positive_float,
        default=None,
        metavar="R",
        help="speed ratio of the trajectory plots (default 1.05)",
    )
    plot.add_argument(
        "--jobs",
        "-j",
        type=_positive_int,
        default=1,
        metavar="J",
        help="processes for the trajectory re-runs (default 1)",
    )

    report = sub.add_parser("report", help="summary.csv and summary.md from saved results")
    report.add_argument("directory", type=Path, metavar="DIR")
    report.add_argument(
        "--confidence",
        type=float,
        default=0.95,
        help="confidence level of the intervals (default 0.95)",
    )
    robustness_cli.add_parser(sub)  # issue 11: experiments/robustness_cli.py
    return parser


def _overrides(args: argparse.Namespace) -> tuple[tuple[str, object], ...]:
    return scenario_overrides(
        args.scenario,
        evader=args.evader,
        initial_poses=args.initial_poses,
        capture_rule=args.capture_rule,
        capture_distance=args.capture_distance,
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


def _say(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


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
    _say(f"animation: {written}")


def _run_sweep_command(args: argparse.Namespace) -> int:
    from experiments.store import results_lock

    sweep = sweep_from_args(args)
    out = args.out if args.out is not None else _default_out(args)
    if args.dry_run:
        return _dry_run(sweep, out)
    if args.scheduler is not None and args.backend != "dask":
        raise UsageError("--scheduler needs --backend dask")
    with results_lock(out):  # the whole command: episodes, summary, figures
        return _sweep_locked(args, sweep, out)


def _sweep_locked(args: argparse.Namespace, sweep: SweepConfig, out: Path) -> int:
    from experiments.artifacts import write_figures
    from experiments.report import SUMMARY_MD, write_report
    from experiments.runner import ResultsExistError, run_sweep
    from experiments.stats import cell_line
    from experiments.store import RESULTS_FILE, load_results

    start = time.perf_counter()
    backend: Backend | None = None
    try:
        try:
            backend = make_backend(args.backend, args.jobs, args.scheduler)
        except (RuntimeError, ValueError) as exc:
            raise UsageError(str(exc)) from None
        try:
            run = run_sweep(
                sweep,
                out,
                backend=backend,
                resume=args.resume,
                progress=not args.no_progress,
                verbose=args.verbose,
                log=_say,
            )
        except ResultsExistError as exc:
            raise UsageError(str(exc)) from None
        if run.discarded_bytes:
            _say(
                f"discarded a partial last line ({run.discarded_bytes} bytes) of "
                f"{out / RESULTS_FILE}: that episode was run again"
            )
        if run.repaired_duplicates:
            _say(
                f"removed {run.repaired_duplicates} duplicate rows (an episode_key already in "
                f"the file) from {out / RESULTS_FILE}; the first row of each episode is kept"
            )
        summary = write_report(out)
        if not args.no_figures:
            figures = write_figures(out, backend=backend)
            for line in figures.mismatches:
                _say(f"warning: {line}")
        if args.command == "run" and args.animate is not None:
            _animate(sweep, args.animate)
    except BaseException:
        if backend is not None:  # an error, Ctrl-C or SIGTERM: stop the workers now
            backend.terminate()
            backend = None
        raise
    finally:
        if backend is not None:
            backend.close()
    if args.command == "run":
        rows = load_results(out)
        for cell in sorted({(r["n_pursuers"], r["speed_ratio"], r["method"]) for r in rows}):
            print(
                cell_line(
                    [r for r in rows if (r["n_pursuers"], r["speed_ratio"], r["method"]) == cell]
                )
            )
    workers = backend.workers if backend is not None else 1
    print(
        f"{summary.episodes} episodes in {out} ({run.completed} run now, {run.skipped} already "
        f"there; {run.steps} steps, {run.episode_time:.0f} s of episode time on {workers} "
        f"workers); summary: {out / SUMMARY_MD}"
        + ("" if args.no_figures else f"; figures: {out / 'figures'}")
        + f"; {time.perf_counter() - start:.1f} s"
    )
    return EXIT_OK


def _plot_command(args: argparse.Namespace) -> int:
    from experiments.artifacts import write_figures
    from experiments.backends import LocalBackend

    with LocalBackend(args.jobs) as backend:
        report = write_figures(
            args.directory,
            trajectories=not args.no_trajectories,
            trajectory_ratio=args.trajectory_ratio,
            backend=backend,
        )
    for line in report.mismatches:
        _say(f"warning: {line}")
    print(f"{len(report.paths)} files in {args.directory / 'figures'}")
    return EXIT_OK


def _report_command(args: argparse.Namespace) -> int:
    from experiments.report import SUMMARY_MD, write_report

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
