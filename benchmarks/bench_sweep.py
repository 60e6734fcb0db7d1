"""Benchmark the experiments pipeline: episode cost, sweep scaling, projected ``paper`` time.

    python benchmarks/bench_sweep.py                        # proportional tracking, all cores
    python benchmarks/bench_sweep.py --tracking mpc         # once the MPC tracker is in
    python benchmarks/bench_sweep.py --quick                # smaller grid (CI smoke)

1. Episode cost: one episode per team size and method at Vp:Ve = 1.05 (trial 0 of the
   paper's seeds): steps, steps per second, share of each loop stage (median of repeats).
2. Sweep scaling: the same grid on ``--jobs 1`` (the baseline), on ``--jobs J`` local
   processes and on a Dask LocalCluster of J workers; wall times and speed-ups against the
   baseline, and a check that every backend wrote the same rows.
3. Projection: the default ``paper`` command's wall time on J cores, from the measured
   one-trial grid (x trials), so ``PAPER_SWEEP`` in experiments/sweep.py can be tuned.
"""

from __future__ import annotations

import argparse
import importlib.util
import platform
import statistics
import tempfile
import time
from pathlib import Path

from experiments import (
    PAPER_SWEEP,
    TIMING_COLUMNS,
    DaskBackend,
    LocalBackend,
    SweepConfig,
    load_results,
    run_sweep,
)
from experiments.backends import default_jobs
from gutopt.episode import run_episode


def episode_costs(tracking: str, repeats: int, max_steps: int) -> None:
    sweep = PAPER_SWEEP.with_changes(tracking=tracking, max_steps=max_steps, speed_ratios=(1.05,))
    print(f"\n1. Episode cost ({tracking} tracking, Vp:Ve = 1.05, trial 0, median of {repeats})")
    print(
        f"{'case':>10} {'steps':>6} {'captured':>8} {'wall s':>8} {'steps/s':>8}  "
        "decision tracking safety arena other"
    )
    for spec in sweep.specs():
        if spec.trial:
            continue
        walls, result = [], None
        for _ in range(repeats):
            result = run_episode(spec.config)
            walls.append(result.wall_time)
        assert result is not None
        t = result.timings
        shares = [s / t.total for s in (t.decision, t.tracking, t.safety, t.arena, t.other)]
        wall = statistics.median(walls)
        name = f"{spec.config.n_pursuers}v1 {spec.config.method}"
        print(
            f"{name:>10} {result.steps:>6} {result.captured!s:>8} {wall:>8.3f} "
            f"{result.steps / wall:>8.0f}  " + " ".join(f"{s:>7.0%}" for s in shares)
        )


def _rows(directory: Path) -> list[dict[str, str]]:
    return [
        {k: v for k, v in r.items() if k not in TIMING_COLUMNS} for r in load_results(directory)
    ]


def sweep_scaling(grid: SweepConfig, jobs: int, with_dask: bool) -> float:
    print(
        f"\n2. Sweep scaling: {grid.n_episodes} episodes (max {grid.max_steps} steps, "
        f"{grid.tracking} tracking)"
    )
    runs: list[tuple[str, float, list[dict[str, str]], int]] = []
    with tempfile.TemporaryDirectory() as tmp:
        cases: list[tuple[str, object]] = [("local jobs=1", lambda: LocalBackend(1))]
        if jobs > 1:
            cases.append((f"local jobs={jobs}", lambda: LocalBackend(jobs)))
        if with_dask and importlib.util.find_spec("distributed") is not None:
            cases.append((f"dask {jobs} workers", lambda: DaskBackend(n_workers=jobs)))
        for i, (name, factory) in enumerate(cases):
            out = Path(tmp) / str(i)
            start = time.perf_counter()
            with factory() as backend:  # type: ignore[operator]
                summary = run_sweep(grid, out, backend=backend, progress=False)
            wall = time.perf_counter() - start
            runs.append((name, wall, _rows(out), summary.steps))
    base = runs[0][1]
    print(f"{'backend':>18} {'wall s':>8} {'speed-up':>9} {'steps/s':>9} {'same rows':>10}")
    for name, wall, rows, steps in runs:
        same = rows == runs[0][2]
        print(f"{name:>18} {wall:>8.2f} {base / wall:>9.2f} {steps / wall:>9.0f} {same!s:>10}")
    return runs[1][1] if jobs > 1 else runs[0][1]  # local processes on every core


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a smaller grid (CI smoke)")
    parser.add_argument("--tracking", default="proportional", choices=("proportional", "mpc"))
    parser.add_argument("--jobs", type=int, default=default_jobs())
    parser.add_argument("--no-dask", action="store_true")
    args = parser.parse_args()
    print(
        f"Python {platform.python_version()} on {platform.machine()}, {default_jobs()} usable "
        f"cores, jobs={args.jobs}"
    )
    repeats, max_steps = (1, 1500) if args.quick else (3, PAPER_SWEEP.max_steps)
    episode_costs(args.tracking, repeats, max_steps)
    if args.quick:
        grid = SweepConfig(
            team_sizes=(1, 3),
            speed_ratios=(1.05,),
            trials=2,
            max_steps=1500,
            tracking=args.tracking,
        )
    else:
        grid = PAPER_SWEEP.with_changes(trials=1, tracking=args.tracking)
    wall = sweep_scaling(grid, args.jobs, not args.no_dask)
    if not args.quick:
        print(
            f"\n3. Projection: `paper` ({PAPER_SWEEP.trials} trials, {args.tracking} tracking) "
            f"on {args.jobs} local processes: about {wall * PAPER_SWEEP.trials:.0f} s of "
            f"episodes ({wall:.1f} s per trial of the 27-cell grid), plus figures"
        )


if __name__ == "__main__":
    main()
