"""Same seed, same numbers for the multi-evader loop: record a fixed episode set, compare two.

    python benchmarks/check_identity_multi.py record OUT.json            # this checkout
    PYTHONPATH=/path/to/baseline python benchmarks/check_identity_multi.py record BASE.json
    python benchmarks/check_identity_multi.py compare BASE.json OUT.json

The set: teams 3v1, 4v2, 8v2, 12v3, 16v4 and 14v6 (14v6: a group bigger than ``max_group``
is impossible there, 16v4 has chasers) x every multi-evader method with MPC tracking, the
GUT also with the proportional law, speed ratios 1.05 and 1.5, seeds 0 and 1, at most
``--steps`` control steps (captures on: groups re-form after captures). Per episode it keeps
the result row without its timing columns, a SHA-256 of the whole pose trajectory (every
robot, every step, float64 bytes), the ``repr`` of every grouping decision and every group
decision. ``compare`` prints the episodes that differ and exits 1 if any does.
``record --converged``: the MPC to its tolerance, as in ``check_identity.py``.

A baseline is the package at another commit, e.g.
``git archive main gutopt mpc safety experiments | tar -x -C /tmp/base``, put first on
``PYTHONPATH``.
"""

from __future__ import annotations

import hashlib
import json
import time
from pathlib import Path

# this folder's script, first on sys.path
from check_identity import command_line, converged_override

from gutopt.multi import MULTI_METHODS, MultiConfig
from gutopt.multi.episode import MultiEpisode

TEAMS = ((3, 1), (4, 2), (8, 2), (12, 3), (16, 4), (14, 6))
TIMING = ("time_decision", "time_tracking", "time_safety", "time_arena", "time_other", "wall_time")


def configs(steps: int, converged: bool = False) -> dict[str, MultiConfig]:
    out = {}
    extra = dict(converged_override()) if converged else {}
    for p, e in TEAMS:
        for method in MULTI_METHODS:
            trackings = ("mpc", "proportional") if method == "gut" else ("mpc",)
            for tracking in trackings:
                for ratio in (1.05, 1.5):
                    for seed in (0, 1):
                        key = f"{p}v{e}-{method}-{tracking}-{ratio}-{seed}"
                        out[key] = MultiConfig(
                            n_pursuers=p,
                            n_evaders=e,
                            method=method,
                            tracking=tracking,
                            speed_ratio=ratio,
                            max_steps=steps,
                            seed=seed,
                            record_trajectory=True,
                            **extra,
                        )
    return out


def record(out: Path, steps: int, converged: bool = False) -> None:
    entries = {}
    start = time.perf_counter()
    total = 0
    for key, config in configs(steps, converged).items():
        episode = MultiEpisode(config)
        result = episode.run()
        row = {k: v for k, v in result.summary().items() if k not in TIMING}
        if converged:
            row.pop("mpc_real_time", None)
        assert result.trajectory is not None
        group_records = getattr(episode.controller, "group_records", lambda: [])()
        entries[key] = {
            "row": row,
            "trajectory_sha256": hashlib.sha256(result.trajectory.tobytes()).hexdigest(),
            "decisions": [
                [
                    repr(d.time),
                    d.split,
                    repr(d.probability),
                    d.assignment,
                    d.reason,
                    repr(d.predicted_cost),
                    repr(d.current_cost),
                ]
                for d in result.decisions
            ],
            "group_decisions": [
                [j, repr(r.time), r.formation, r.tactic, repr(r.probability)]
                for j, r in group_records
            ],
        }
        total += result.steps
    wall = time.perf_counter() - start
    out.write_text(json.dumps(entries, indent=1, sort_keys=True))
    print(f"{len(entries)} episodes, {total} steps, {wall:.1f} s -> {out}")


def main() -> None:
    command_line(
        __doc__.splitlines()[0],
        record,
        "steps",
        300,
        ("row", "trajectory_sha256", "decisions", "group_decisions"),
    )


if __name__ == "__main__":
    main()
