"""Closed-loop speed: control steps per second of headless pursuit episodes.

    python benchmarks/bench_episode.py            # 5 repeats per variant
    python benchmarks/bench_episode.py --quick    # 2 repeats, shorter episodes

Every variant runs the same 5-pursuer scenario (the paper's 5v1 poses, ratio 1.05) for a
fixed number of steps (the sum rule with a 1 um threshold keeps capture from ending them).
Printed: median steps per second; the share of wall time per stage (decision = controller:
GUT, formation, tactic; tracking = MPC or proportional law; safety = barrier certificate;
arena = simulator step; other = evader, estimation, metrics); the ratio against the
Robotarium-style baseline in the same run (PP steering with the plain si-to-uni law through
the same barrier and arena); and the ratio to the original scripts' measured ~44 steps/s.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics

from gutopt.episode import EpisodeConfig, run_episode

ORIGINAL_SCRIPTS_STEPS_PER_SECOND = 44.0  # docs/robotarium.md, "The authors' scripts"

VARIANTS = {
    "baseline: PP + proportional": dict(method="pp", tracking="proportional"),
    "PP + MPC h=10": dict(method="pp", tracking="mpc", mpc_horizon=10),
    "CB + MPC h=10": dict(method="cb", tracking="mpc", mpc_horizon=10),
    "GUT + proportional": dict(method="gut", tracking="proportional"),
    "GUT + MPC h=10 (default)": dict(method="gut", tracking="mpc", mpc_horizon=10),
    "GUT + MPC h=20": dict(method="gut", tracking="mpc", mpc_horizon=20),
}


def measure(steps: int, repeats: int, **kwargs: object) -> tuple[float, dict[str, float]]:
    rates, shares = [], []
    for seed in range(repeats):
        cfg = EpisodeConfig(
            n_pursuers=5,
            speed_ratio=1.05,
            max_steps=steps,
            capture_rule="sum",
            capture_distance=1e-6,
            seed=seed,
            **kwargs,  # type: ignore[arg-type]
        )
        result = run_episode(cfg)
        rates.append(result.steps_per_second)
        t = result.timings
        shares.append({k: v / t.total for k, v in vars(t).items()})
    median_share = {k: statistics.median(s[k] for s in shares) for k in shares[0]}
    return statistics.median(rates), median_share


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="2 repeats of 300 steps")
    args = parser.parse_args()
    steps, repeats = (300, 2) if args.quick else (900, 5)
    print(f"python {platform.python_version()}, {os.cpu_count()} cores, load {os.getloadavg()}")
    print(f"5 pursuers + 1 evader, {steps} steps x {repeats} seeds per variant (median)\n")
    header = (
        f"{'variant':28s} {'steps/s':>8s} {'x base':>7s} {'x 44/s':>7s}  "
        "decision tracking safety arena other"
    )
    print(header)
    print("-" * len(header))
    base = None
    for name, kwargs in VARIANTS.items():
        rate, share = measure(steps, repeats, **kwargs)
        base = base or rate
        stages = "  ".join(f"{100 * share[k]:5.1f}%" for k in share)
        print(
            f"{name:28s} {rate:8.0f} {rate / base:7.2f} "
            f"{rate / ORIGINAL_SCRIPTS_STEPS_PER_SECOND:7.1f}  {stages}"
        )


if __name__ == "__main__":
    main()
