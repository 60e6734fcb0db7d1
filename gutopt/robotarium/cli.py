"""``gutopt-robotarium``: export a pursuit experiment for the Robotarium, or run one locally.

``gutopt-robotarium export --pursuers 3 --ratio 1.05 --method gut --seed 0 --out DIR``
writes ``DIR/main.py`` and the modules it needs (flat, plain files generated from this
package, importing only the standard library, numpy, scipy and rps; see
:mod:`gutopt.robotarium.bundle`).  Upload every file of ``DIR`` with ``main.py`` as the main
file.

``gutopt-robotarium run DIR [--rps PATH]`` runs such a folder on the rps installed here (or
the checkout at ``PATH``), headless (matplotlib's Agg backend, no real-time pacing), in a
subprocess where casadi, osqp, highspy, qpsolvers, daqp and control are blocked as on the
hardware (and this project's packages, so the folder must be self-contained), and prints
the script's result (its last line, JSON).

Bad arguments exit with status 2 and a message naming the argument.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path

from gutopt import constants
from gutopt._validation import check_integer, check_positive, cli_type
from gutopt.episode.config import METHODS
from gutopt.robotarium.bundle import BundleError, export
from gutopt.robotarium.entry import HEADLESS_VARIABLE

__all__ = ["HARDWARE_ABSENT", "main"]

#: Packages the Robotarium's servers do not have (blocked in ``run``).
HARDWARE_ABSENT = ("casadi", "osqp", "highspy", "qpsolvers", "daqp", "control")
#: This project's own packages, blocked too: the folder must be self-contained.
_OWN = ("gutopt", "safety", "mpc", "experiments")
#: The testbed runs at most this many robots.
MAX_ROBOTS = 20
#: Longest export: 10 minutes of iterations, well inside the testbed's 15 [steps].
MAX_STEPS = int(600 / constants.DT)

_BOOT = """
import runpy, sys
for name in {blocked!r}:
    sys.modules[name] = None
sys.path.insert(0, {folder!r})
sys.argv = ["main.py"]
runpy.run_path({main!r}, run_name="__main__")
"""


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="gutopt-robotarium",
        description="Put a GUT / CB / PP / Voronoi pursuit experiment on the Robotarium.",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    ex = sub.add_parser("export", help="write main.py and its modules into a flat folder")
    ex.add_argument(
        "--pursuers",
        type=cli_type(int, check_integer, minimum=1, maximum=MAX_ROBOTS - 1),
        default=3,
        help=f"pursuers (1-{MAX_ROBOTS - 1}: the testbed runs at most {MAX_ROBOTS} robots, "
        "one is the evader; default 3)",
    )
    ex.add_argument(
        "--ratio",
        type=cli_type(float, check_positive),
        default=1.05,
        help="speed ratio Vp:Ve (default 1.05)",
    )
    ex.add_argument("--method", choices=METHODS, default="gut")
    ex.add_argument(
        "--seed",
        type=cli_type(int, check_integer, minimum=0),
        default=0,
        help="seed of every random draw",
    )
    ex.add_argument("--out", type=Path, required=True, help="folder to write (new or empty)")
    ex.add_argument(
        "--max-steps",
        type=cli_type(int, check_integer, minimum=1, maximum=MAX_STEPS),
        default=5000,
        help=f"iteration bound (0.033 s each; 1-{MAX_STEPS}, 10 min; default 5000 = 165 s)",
    )
    ex.add_argument("--evader", default="switching", help="evader policy (default switching)")
    ex.add_argument(
        "--initial",
        choices=("paper", "random"),
        default=None,
        help="initial poses (default: the paper's for 1, 3, 5 pursuers, else random)",
    )
    run = sub.add_parser("run", help="run an exported folder on the local rps, headless")
    run.add_argument("folder", type=Path, help="folder written by export")
    run.add_argument("--rps", type=Path, default=None, help="rps checkout (holds rps/) to use")
    run.add_argument("--timeout", type=float, default=1800.0, help="seconds (default 1800)")
    return parser


def _export(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    initial = args.initial or ("paper" if args.pursuers in (1, 3, 5) else "random")
    if initial == "paper" and args.pursuers not in (1, 3, 5):
        parser.error(
            f"--initial paper exists for 1, 3 or 5 pursuers, got --pursuers {args.pursuers}"
        )
    settings = {
        "n_pursuers": args.pursuers,
        "speed_ratio": args.ratio,
        "method": args.method,
        "seed": args.seed,
        "max_steps": args.max_steps,
        "evader": args.evader,
        "initial_poses": initial,
    }
    try:
        files = export(settings, args.out)
    except (BundleError, ValueError) as exc:
        parser.error(str(exc))
    print(f"wrote {len(files)} files to {args.out}:")
    for f in files:
        print(f"  {f.name}")
    print(
        "upload all of them to the Robotarium with main.py as the main file; "
        f"try it first with: gutopt-robotarium run {args.out}"
    )
    return 0


def _run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    folder = args.folder.resolve()
    main_file = folder / "main.py"
    if not main_file.is_file():
        parser.error(f"folder {args.folder} has no main.py (write one with export)")
    env = dict(os.environ)
    env["MPLBACKEND"] = "Agg"
    env[HEADLESS_VARIABLE] = "1"
    if args.rps is not None:
        root = args.rps.resolve()
        if not (root / "rps" / "robotarium.py").is_file():
            parser.error(f"--rps {args.rps} does not hold an rps package (rps/robotarium.py)")
        env["PYTHONPATH"] = os.pathsep.join([str(root), env.get("PYTHONPATH", "")]).rstrip(
            os.pathsep
        )
    elif importlib.util.find_spec("rps") is None:
        parser.error("rps is not installed here; install it or pass --rps PATH to a checkout")
    blocked = HARDWARE_ABSENT + _OWN
    boot = _BOOT.format(blocked=blocked, folder=str(folder), main=str(main_file))
    try:
        proc = subprocess.run(
            [sys.executable, "-c", boot],
            cwd=folder,
            env=env,
            capture_output=True,
            text=True,
            timeout=args.timeout,
        )
    except subprocess.TimeoutExpired:
        print(f"main.py did not finish within {args.timeout} s", file=sys.stderr)
        return 1
    lines = proc.stdout.strip().splitlines()
    try:
        result = json.loads(lines[-1]) if lines else None
    except json.JSONDecodeError:
        result = None
    if proc.returncode != 0 or not isinstance(result, dict):
        sys.stderr.write(proc.stdout[-4000:] + proc.stderr[-4000:])
        print(f"main.py failed (exit status {proc.returncode})", file=sys.stderr)
        return 1
    sys.stderr.write("\n".join(lines[:-1]) + "\n")
    print(json.dumps(result, indent=2))
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit status (2 for bad arguments).

    Parameters
    ----------
    argv : sequence of str or None
        Arguments (default ``sys.argv[1:]``).

    Returns
    -------
    int
    """
    parser = _parser()
    args = parser.parse_args(argv)
    if args.command == "export":
        return _export(args, parser)
    return _run(args, parser)


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
