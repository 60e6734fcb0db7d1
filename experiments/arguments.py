"""What the commands of ``gutopt-experiments`` share: option types, option groups, the backend.

The option types are :mod:`gutopt._validation`'s checks as argparse types, so a bad option
reads like any other bad argument (``argument --ratio: must be a number > 0, got '0'``).
"""

from __future__ import annotations

import argparse
import contextlib
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from experiments.backends import BACKENDS, Backend, make_backend
from gutopt._validation import check_integer, check_positive, cli_type
from gutopt.episode import TRACKERS

__all__ = [
    "EXIT_FAILED",
    "EXIT_INTERRUPTED",
    "EXIT_OK",
    "EXIT_TERMINATED",
    "EXIT_USAGE",
    "MPC_SCHEMES",
    "UsageError",
    "add_execution_options",
    "add_run_settings",
    "mpc_real_time",
    "non_negative_int",
    "open_backend",
    "positive_float",
    "positive_int",
    "say",
]

EXIT_OK, EXIT_FAILED, EXIT_USAGE, EXIT_INTERRUPTED, EXIT_TERMINATED = 0, 1, 2, 130, 143

#: ``--trials 4``, ``--jobs 2``: an integer >= 1.
positive_int = cli_type(int, check_integer, minimum=1)
#: ``--seed 0``: an integer >= 0.
non_negative_int = cli_type(int, check_integer, minimum=0)
#: ``--ratio 1.05``, ``--capture-distance 0.3``: a finite number > 0.
positive_float = cli_type(float, check_positive)


def say(text: str) -> None:
    """Report progress or a warning on stderr (stdout is the command's result)."""
    print(text, file=sys.stderr, flush=True)


class UsageError(Exception):
    """A semantic argument error: reported like an argparse error, exit code 2."""


def add_execution_options(group: Any, *, figures: bool) -> None:
    """Add where and how a sweep runs: ``--jobs``, ``--backend``, ``--out``, ``--resume``, ...

    Parameters
    ----------
    group : argparse argument group (or parser)
        Where to add them.
    figures : bool
        Also add ``--no-figures`` (commands that draw figures at the end).
    """
    group.add_argument(
        "--jobs",
        "-j",
        type=positive_int,
        default=None,
        metavar="J",
        help="worker processes (default: every usable core)",
    )
    group.add_argument(
        "--backend",
        choices=BACKENDS,
        default="local",
        help="local worker processes (default) or a dask.distributed cluster",
    )
    group.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        default=None,
        help="Dask scheduler address (with --backend dask; default: a LocalCluster "
        "on 127.0.0.1 with --jobs workers)",
    )
    group.add_argument(
        "--out", "-o", type=Path, default=None, metavar="DIR", help="results directory"
    )
    group.add_argument(
        "--resume",
        action="store_true",
        help="continue DIR: skip the episodes already in results.csv",
    )
    if figures:
        group.add_argument("--no-figures", action="store_true", help="skip the figures at the end")
    group.add_argument(
        "--verbose",
        "-v",
        action="store_true",
        help="one summary line per finished (team size, ratio, method) cell",
    )
    group.add_argument("--no-progress", action="store_true", help="no progress bar")


def add_run_settings(group: Any, max_steps_help: str) -> None:
    """Add what every episode of a run shares: seed, tracking, step limit, MPC scheme."""
    group.add_argument(
        "--seed",
        type=non_negative_int,
        default=None,
        metavar="S",
        help="base seed of the per-trial seeds (default 0)",
    )
    group.add_argument(
        "--tracking", choices=TRACKERS, default=None, help="tracking layer (default mpc)"
    )
    group.add_argument(
        "--max-steps", type=positive_int, default=None, metavar="N", help=max_steps_help
    )
    group.add_argument(
        "--mpc-scheme",
        choices=MPC_SCHEMES,
        default=None,
        help="MPC solve per control step: one real-time SQP iteration (default rti) or "
        "SQP to the tolerance (converged, the solver before issue 13)",
    )


#: ``--mpc-scheme`` values, as ``EpisodeConfig.mpc_real_time``.
MPC_SCHEMES: dict[str, bool] = {"rti": True, "converged": False}


def mpc_real_time(args: argparse.Namespace) -> bool | None:
    """Return ``EpisodeConfig.mpc_real_time`` for ``--mpc-scheme`` (None: not given)."""
    scheme = getattr(args, "mpc_scheme", None)
    return None if scheme is None else MPC_SCHEMES[scheme]


@contextlib.contextmanager
def open_backend(args: argparse.Namespace) -> Iterator[Backend]:
    """Open the backend ``--backend`` / ``--jobs`` / ``--scheduler`` ask for, for one command.

    Closed when the block ends normally; on an error, Ctrl-C or SIGTERM the workers are
    stopped at once (``terminate``) before the exception goes on.

    Raises
    ------
    UsageError
        A backend that cannot start (``--scheduler`` without ``--backend dask``, no Dask).
    """
    try:
        backend = make_backend(args.backend, args.jobs, args.scheduler)
    except (RuntimeError, ValueError) as exc:
        raise UsageError(str(exc)) from None
    try:
        yield backend
    except BaseException:
        backend.terminate()
        raise
    backend.close()
