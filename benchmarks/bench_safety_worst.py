"""Worst-case cost of one barrier call: robots jammed together, where solvers struggle.

    python benchmarks/bench_safety_worst.py            # N = 100 (bounded) and N = 40 (both)
    python benchmarks/bench_safety_worst.py --quick    # fewer repeats
    python benchmarks/bench_safety_worst.py --unbounded-100   # also the unbounded filter at
                                                              # N = 100 (minutes per call)

Each configuration is filtered by a fresh barrier (a jam is met cold) with random nominals;
printed are the median wall time per call and the answer used.  ``bounded`` is the default
``SolverSettings()`` (``work_limit``, see ``safety/budget.py``); the baseline in the same
run is the same filter with ``work_limit=None``, i.e. every solve run to completion, which
is what the filter did before the budget existed (with a fallback QP over every slack).
Target: one call at N = 100 under 50 ms in every configuration.

Configurations: all robots on one point; 10 x 10 grids with 1 cm, 5 cm, 10 cm and 20 cm
spacing (the last one is a legal dense packing, robots 0.2 m apart); random positions.
Modes: single integrator with prescaling (v1) or octagon rows (v2), unicycle (v2 rows),
unicycle with wheel rows.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time

import numpy as np

from safety import SingleIntegratorBarrier, SolverSettings, UnicycleBarrier, WheelLimits

MODES = ("si prescale", "si octagon", "unicycle", "unicycle+wheels")


def configurations(n: int, rng: np.random.Generator) -> dict[str, np.ndarray]:
    k = int(np.ceil(np.sqrt(n)))
    grid = np.stack(np.meshgrid(np.arange(k), np.arange(k)), 0).reshape(2, -1)[:, :n]
    grid = grid.astype(float)
    out = {"one point": np.full((2, n), 0.1)}
    for spacing in (0.01, 0.05, 0.10, 0.20):
        pts = spacing * grid
        out[f"grid {spacing * 100:.0f} cm"] = pts - pts.mean(axis=1, keepdims=True)
    out["random"] = rng.uniform([[-1.45], [-0.85]], [[1.45], [0.85]], size=(2, n))
    return out


def make(mode: str, settings: SolverSettings):
    if mode == "si prescale":
        return SingleIntegratorBarrier(solver_settings=settings)
    if mode == "si octagon":
        return SingleIntegratorBarrier(speed_limit="octagon", solver_settings=settings)
    wheels = WheelLimits() if mode == "unicycle+wheels" else None
    return UnicycleBarrier(wheel_limits=wheels, solver_settings=settings)


def one_call(mode: str, pts: np.ndarray, settings: SolverSettings, seed: int):
    rng = np.random.default_rng(seed)
    n = pts.shape[1]
    barrier = make(mode, settings)
    if mode.startswith("si"):
        x, dx = pts, rng.uniform(-0.2, 0.2, (2, n))
    else:
        x = np.vstack([pts, rng.uniform(-np.pi, np.pi, n)])
        dx = np.vstack([rng.uniform(-0.2, 0.2, n), rng.uniform(-2.0, 2.0, n)])
    start = time.perf_counter()
    barrier(dx, x)
    return time.perf_counter() - start, barrier.last_report.fallback.value


def measure(mode, pts, settings, repeats):
    runs = [one_call(mode, pts, settings, seed) for seed in range(repeats)]
    fallbacks = sorted({f for _, f in runs})
    return statistics.median(t for t, _ in runs), "/".join(fallbacks)


def table(n: int, repeats: int, unbounded: bool) -> None:
    rng = np.random.default_rng(0)
    bounded = SolverSettings()
    free = SolverSettings(work_limit=None)
    print(f"\nN = {n} (median of {repeats} cold calls)")
    head = f"{'configuration':12s} {'mode':16s} {'bounded':>10s} {'answer':>16s}"
    if unbounded:
        head += f" {'unbounded':>11s} {'answer':>16s} {'ratio':>7s}"
    print(head)
    worst = 0.0
    for name, pts in configurations(n, rng).items():
        for mode in MODES:
            t, used = measure(mode, pts, bounded, repeats)
            worst = max(worst, t)
            line = f"{name:12s} {mode:16s} {t * 1e3:8.1f} ms {used:>16s}"
            if unbounded:
                t_free, used_free = measure(mode, pts, free, max(1, repeats // 3))
                line += f" {t_free * 1e3:9.1f} ms {used_free:>16s} {t_free / t:6.1f}x"
            print(line, flush=True)
    print(f"worst bounded call at N = {n}: {worst * 1e3:.1f} ms (target < 50 ms)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="3 repeats instead of 7")
    parser.add_argument(
        "--unbounded-100", action="store_true", help="also time work_limit=None at N = 100"
    )
    args = parser.parse_args()
    repeats = 3 if args.quick else 7
    print(
        f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, load "
        f"{os.getloadavg()[0]:.2f}"
    )
    table(40, repeats, unbounded=True)
    table(100, repeats, unbounded=args.unbounded_100)


if __name__ == "__main__":
    main()
