"""Closed-loop speed: control steps per second of headless pursuit episodes.

    python benchmarks/bench_episode.py            # 5 repeats per variant
    python benchmarks/bench_episode.py --quick    # 2 repeats, shorter episodes
    python benchmarks/bench_episode.py --against DIR   # this checkout vs the package in DIR

Every 5v1 variant runs the same scenario (the paper's 5v1 poses, ratio 1.05) for a fixed
number of steps (the sum rule with a 1 um threshold keeps capture from ending them); the
19v1 variant starts from seeded random poses. Printed: median steps per second; the share of
wall time per stage (decision = controller: GUT, formation, tactic; tracking = MPC or
proportional law; safety = barrier certificate; arena = simulator step; other = evader,
estimation, metrics) and the same per step in microseconds; the ratio against the baseline
measured in the same run: the GUT episode with the converged MPC interpreted by CasADi (what
the closed loop ran before it compiled its solver and took one real-time iteration per step;
compiled, the converged solve gives the same answers to the last bit: the "converged" row),
and the Robotarium-style PP with the proportional law. Every other MPC row takes the default
real-time iteration (``EpisodeConfig.mpc_real_time``). "batched" steps 10 episodes
together (:class:`gutopt.episode.EpisodeBatch`, as the sweeps do) and counts every
episode's steps. "2 threads" splits each step's MPC batch over two threads, each with its
own loaded copy of the compiled solver (``MPCSettings(threads=2)``, :mod:`mpc.threads`; same
numbers), which pays only where the second core is idle. The variants take turns seed by seed
(every variant's seed 0, then every variant's seed 1, ...), so a drift of the machine's speed
during the run weighs on all of them alike.

``--against DIR`` compares this checkout with another one (e.g. ``git archive main gutopt
mpc safety experiments | tar -x -C DIR``) on the default 5v1 and the 19v1 episode: rounds
of one subprocess per checkout, alternating, each running the same seeds. Per round it
prints both steps/s (wall clock) and CPU steps/s (``time.process_time``: on a machine other
jobs load, the time the process was actually running, so far steadier than the wall clock),
and the safety stage's wall time per step (``timings.safety``, the barrier certificate),
then the medians of the per-round ratios (for safety: baseline time over this checkout's).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import time
from dataclasses import replace

from gutopt.control import MPCTracker
from gutopt.episode import EpisodeBatch, EpisodeConfig, run_episode

ORIGINAL_SCRIPTS_STEPS_PER_SECOND = 44.0  # docs/robotarium.md, "The authors' scripts"
STAGES = ("decision", "tracking", "safety", "arena", "other")

VARIANTS = {
    "PP + proportional (Robotarium style)": dict(method="pp", tracking="proportional"),
    "GUT + MPC h=10 interpreted (baseline)": dict(method="gut", interpreted=True),
    "GUT + MPC h=10 converged": dict(method="gut", mpc_real_time=False),
    "PP + MPC h=10": dict(method="pp"),
    "CB + MPC h=10": dict(method="cb"),
    "GUT + proportional": dict(method="gut", tracking="proportional"),
    "GUT + MPC h=10 (default)": dict(method="gut"),
    "GUT + MPC h=10, 10 batched": dict(method="gut", batch=10),
    "GUT + MPC h=20": dict(method="gut", mpc_horizon=20),
    "19v1 GUT + MPC h=10": dict(method="gut", n_pursuers=19, initial_poses="random"),
    "GUT + MPC h=10, 2 threads": dict(method="gut", threads=2),
    "19v1 GUT + MPC h=10, 2 threads": dict(
        method="gut", n_pursuers=19, initial_poses="random", threads=2
    ),
}


def make_tracker(kwargs: dict[str, object]) -> MPCTracker | None:
    """The variant's own tracker (None: the episode builds its default one)."""
    if kwargs.get("interpreted"):  # the converged solve, as before the MPC was compiled
        return MPCTracker(horizon=10, compiled=False, real_time=False)
    threads = int(kwargs.get("threads", 1))  # type: ignore[call-overload]
    if threads > 1:  # one compiled library instance per thread (mpc.threads)
        return MPCTracker(horizon=10, threads=threads)
    return None


def measure_once(
    steps: int, seed: int, tracker: MPCTracker | None, **kwargs: object
) -> tuple[float, dict[str, float]]:
    """Steps/s and time per stage [s] of one seed of a variant."""
    kwargs = {k: v for k, v in kwargs.items() if k not in ("interpreted", "threads")}
    batch = int(kwargs.pop("batch", 0))  # type: ignore[call-overload]
    base = dict(
        n_pursuers=5, speed_ratio=1.05, max_steps=steps, capture_rule="sum", capture_distance=1e-6
    )
    base.update(kwargs)
    cfg = EpisodeConfig(seed=seed, **base)  # type: ignore[arg-type]
    if batch:
        configs = [replace(cfg, seed=100 * seed + k) for k in range(batch)]
        start = time.perf_counter()
        results = EpisodeBatch(configs).run()
        rate = sum(r.steps for r in results) / (time.perf_counter() - start)
        return rate, {k: sum(getattr(r.timings, k) for r in results) for k in STAGES}
    result = run_episode(cfg, tracker=tracker) if tracker else run_episode(cfg)
    return result.steps_per_second, {k: getattr(result.timings, k) for k in STAGES}


def measure(
    steps: int, repeats: int, variants: dict[str, dict[str, object]]
) -> dict[str, tuple[float, dict[str, float], float]]:
    """Per variant: median steps/s, median stage shares and median microseconds per step.

    The variants take turns seed by seed (seed 0 of every variant, then seed 1, ...), so a
    drift of the machine's speed during the run weighs on every variant alike.
    """
    trackers = {name: make_tracker(kwargs) for name, kwargs in variants.items()}
    rates: dict[str, list[float]] = {name: [] for name in variants}
    shares: dict[str, list[dict[str, float]]] = {name: [] for name in variants}
    for seed in range(repeats):
        for name, kwargs in variants.items():
            rate, totals = measure_once(steps, seed, trackers[name], **kwargs)
            whole = sum(totals.values())
            rates[name].append(rate)
            shares[name].append({k: v / whole for k, v in totals.items()})
    out = {}
    for name in variants:
        median_share = {k: statistics.median(s[k] for s in shares[name]) for k in STAGES}
        rate = statistics.median(rates[name])
        out[name] = (rate, median_share, 1e6 / rate)
    return out


# Run in a subprocess with the checkout under test first on sys.path: per team size, the
# median wall and CPU steps/s over the seeds (the default episode's configuration above).
_PAIRED = """
import json, statistics, sys, time
from gutopt.episode import EpisodeConfig, run_episode
steps, seeds = int(sys.argv[1]), int(sys.argv[2])
import os, gutopt
root = os.path.realpath(sys.argv[3]) + os.sep
assert os.path.realpath(gutopt.__file__).startswith(root), (gutopt.__file__, root)  # the right one
out = {}
for n in (5, 19):
    base = dict(n_pursuers=n, speed_ratio=1.05, max_steps=steps, capture_rule="sum",
                capture_distance=1e-6)
    if n != 5:
        base["initial_poses"] = "random"
    run_episode(EpisodeConfig(seed=99, **dict(base, max_steps=30)))  # build and load once
    wall, cpu, safe = [], [], []
    for seed in range(seeds):
        start = time.process_time()
        result = run_episode(EpisodeConfig(seed=seed, **base))
        cpu.append(result.steps / (time.process_time() - start))
        wall.append(result.steps_per_second)
        safe.append(1e6 * result.timings.safety / result.steps)
    out[n] = (statistics.median(wall), statistics.median(cpu), statistics.median(safe))
print(json.dumps(out))
"""


def paired(against: str, rounds: int, steps: int, seeds: int) -> None:
    """Alternate subprocesses of the package in ``against`` and of this checkout."""
    here = os.path.dirname(os.path.dirname(os.path.realpath(__file__)))
    against = os.path.realpath(against)
    print(f"python {platform.python_version()}, load {os.getloadavg()}")
    print(f"baseline {against} vs this checkout {here}: {rounds} rounds, {seeds} x {steps} steps")
    ratios: dict[str, list[float]] = {}
    for r in range(rounds):
        rates = {}
        for label, path in (("baseline", against), ("this", here)):
            env = dict(os.environ, PYTHONPATH=path)
            command = [sys.executable, "-c", _PAIRED, str(steps), str(seeds), path]
            # cwd=path: ``python -c`` puts its working directory first on sys.path, ahead of
            # PYTHONPATH, so run from the repository root both would import this checkout
            text = subprocess.run(
                command, env=env, cwd=path, capture_output=True, text=True, check=True
            )
            rates[label] = json.loads(text.stdout.strip().splitlines()[-1])
        for n in ("5", "19"):
            (bw, bc, bs), (tw, tc, ts) = rates["baseline"][n], rates["this"][n]
            ratios.setdefault(f"{n} wall", []).append(tw / bw)
            ratios.setdefault(f"{n} cpu", []).append(tc / bc)
            ratios.setdefault(f"{n} safety", []).append(bs / ts)
            print(
                f"round {r}: {n:>2}v1  wall {bw:6.0f} -> {tw:6.0f} steps/s ({tw / bw:.3f}x)   "
                f"cpu {bc:6.0f} -> {tc:6.0f} steps/s ({tc / bc:.3f}x)   "
                f"safety {bs:5.0f} -> {ts:5.0f} us/step ({bs / ts:.2f}x)   "
                f"load {os.getloadavg()[0]:.2f}"
            )
    for key, values in ratios.items():
        print(f"median ratio {key:8s} {statistics.median(values):.3f}x  ({len(values)} rounds)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="2 repeats of 300 steps")
    parser.add_argument("--against", metavar="DIR", help="compare with the package in DIR")
    parser.add_argument("--rounds", type=int, default=5, help="rounds of --against (5)")
    args = parser.parse_args()
    steps, repeats = (300, 2) if args.quick else (900, 5)
    if args.against:
        paired(args.against, args.rounds, steps, 3 if args.quick else repeats)
        return
    print(f"python {platform.python_version()}, {os.cpu_count()} cores, load {os.getloadavg()}")
    print(f"{steps} steps x {repeats} seeds per variant (median; variants take turns per seed)\n")
    header = f"{'variant':38s} {'steps/s':>8s} {'x interp':>8s} {'x 44/s':>7s}  " + " ".join(
        f"{k:>15s}" for k in STAGES
    )
    print(header)
    print("-" * len(header))
    base = None
    for name, (rate, share, us) in measure(steps, repeats, VARIANTS).items():
        if "baseline" in name:
            base = rate
        ratio = f"{rate / base:8.2f}" if base else f"{'':8s}"
        stages = " ".join(f"{100 * share[k]:5.1f}% {us * share[k]:5.0f} us" for k in STAGES)
        print(
            f"{name:38s} {rate:8.0f} {ratio} "
            f"{rate / ORIGINAL_SCRIPTS_STEPS_PER_SECOND:7.1f}  {stages}"
        )
    print(f"\nload after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
