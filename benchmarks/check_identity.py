"""Same seed, same numbers: record a fixed episode set and compare two recordings bit for bit.

    python benchmarks/check_identity.py record OUT.json            # this checkout
    PYTHONPATH=/path/to/baseline python benchmarks/check_identity.py record BASE.json
    python benchmarks/check_identity.py compare BASE.json OUT.json

The set is trials 0 and 1 of the ``paper`` grid (1v1, 3v1, 5v1 x CB, PP, GUT, Voronoi x
Vp:Ve 0.8, 1.05, 1.5: 72 episodes, the paper's seeds), run as a sweep worker runs them (one
cached tracker per configuration). Per episode it keeps the result row without its timing
columns (``experiments.TIMING_COLUMNS``), a SHA-256 of the whole pose trajectory (every robot,
every step, as float64 bytes) and the ``repr`` of every GUT decision's probability and path.
``compare`` prints the episodes that differ and exits 1 if any does.

``record --converged`` runs the MPC to its tolerance (``mpc_real_time=False``, the closed
loop's solver before the real-time iteration became the default) and leaves the field out of
the rows, so a recording of this checkout compares with one of a commit that predates it.

A baseline is the package at another commit, e.g.
``git archive main gutopt mpc safety experiments | tar -x -C /tmp/base``, put first on
``PYTHONPATH``.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
import time
from dataclasses import fields, replace
from pathlib import Path

from experiments import PAPER_SWEEP, TIMING_COLUMNS
from experiments.sweep import LEGACY_COLUMNS
from experiments.worker import cached_tracker, result_row
from gutopt.episode import EpisodeConfig, run_episode


def converged_override() -> tuple[tuple[str, object], ...]:
    """``EpisodeConfig`` overrides of the converged MPC (none where the field predates it)."""
    known = {f.name for f in fields(EpisodeConfig)}
    return (("mpc_real_time", False),) if "mpc_real_time" in known else ()


def record(out: Path, trials: int, converged: bool = False) -> None:
    entries = {}
    start = time.perf_counter()
    steps = 0
    overrides = converged_override() if converged else ()
    for spec in PAPER_SWEEP.with_changes(trials=trials, overrides=overrides).specs():
        config = replace(spec.config, record_trajectory=True)
        result = run_episode(config, tracker=cached_tracker(spec.config))
        row = {k: v for k, v in result_row(spec, result).items() if k not in TIMING_COLUMNS}
        row.pop("record_trajectory", None)
        if converged:
            row.pop("mpc_real_time", None)
        assert result.trajectory is not None
        entries[spec.key] = {
            "row": row,
            "trajectory_sha256": hashlib.sha256(result.trajectory.tobytes()).hexdigest(),
            "decisions": [
                [repr(d.time), d.formation, d.tactic, repr(d.probability)] for d in result.decisions
            ],
        }
        steps += result.steps
    wall = time.perf_counter() - start
    out.write_text(json.dumps(entries, indent=1, sort_keys=True))
    print(f"{len(entries)} episodes, {steps} steps, {wall:.1f} s -> {out}")


PARTS = ("row", "trajectory_sha256", "decisions")


def _same_row(ra: dict, rb: dict) -> bool:
    """Equal rows, a column one build lacks counting as its legacy value (``LEGACY_COLUMNS``)."""
    missing = object()
    for k in ra.keys() | rb.keys():
        va, vb = (
            ra.get(k, LEGACY_COLUMNS.get(k, missing)),
            rb.get(k, LEGACY_COLUMNS.get(k, missing)),
        )
        if va is missing or vb is missing or va != vb:
            return False
    return True


def compare(first: Path, second: Path, parts: tuple[str, ...] = PARTS) -> int:
    """Print every episode whose recorded ``parts`` differ; return 1 if any did, else 0."""
    a, b = json.loads(first.read_text()), json.loads(second.read_text())
    if a.keys() != b.keys():
        print(f"different episode sets: {sorted(a.keys() ^ b.keys())}")
        return 1
    differ = 0
    for key in sorted(a):
        for part in parts:
            if part == "row" and _same_row(a[key]["row"], b[key]["row"]):
                continue
            if a[key][part] != b[key][part]:
                differ += 1
                detail = ""
                if part == "row":
                    ra, rb = a[key]["row"], b[key]["row"]
                    detail = str({k: (ra[k], rb.get(k)) for k in ra if ra[k] != rb.get(k)})
                print(f"{key}: {part} differs {detail}")
                break
    print(f"{len(a)} episodes compared: {differ} differ")
    return 1 if differ else 0


def command_line(
    description: str, record, size: str, default: int, parts: tuple[str, ...] = PARTS
) -> None:
    """``record OUT [--<size> N]`` or ``compare FIRST SECOND`` (exit 1 if any episode differs)."""
    parser = argparse.ArgumentParser(description=description)
    sub = parser.add_subparsers(dest="command", required=True)
    rec = sub.add_parser("record")
    rec.add_argument("out", type=Path)
    rec.add_argument(f"--{size}", type=int, default=default)
    rec.add_argument(
        "--converged", action="store_true", help="the MPC to its tolerance (mpc_real_time=False)"
    )
    cmp_ = sub.add_parser("compare")
    cmp_.add_argument("first", type=Path)
    cmp_.add_argument("second", type=Path)
    args = parser.parse_args()
    if args.command == "record":
        record(args.out, getattr(args, size), converged=args.converged)
    else:
        sys.exit(compare(args.first, args.second, parts))


def main() -> None:
    command_line(__doc__.splitlines()[0], record, "trials", 2)


if __name__ == "__main__":
    main()
