"""Multi-evader closed-loop speed: steps per second and the cost of each stage per team size.

    python benchmarks/bench_multi.py            # 3 seeds x 600 steps per variant
    python benchmarks/bench_multi.py --quick    # 2 seeds x 200 steps

Part 1, 16 pursuers + 4 evaders (the Robotarium's 20 robots), ratio 1.05: median steps per
second of the multi-evader GUT with MPC tracking (target >= 400 steps/s on the 2-core
machine) against the Robotarium-style baseline in the same run (greedy pure pursuit through
the plain si-to-uni law, the same barrier and arena). Part 2, the GUT with MPC as the team
grows (P + E = 2, 4, 6, 10, 15, 20): milliseconds per control step in each stage (decision =
grouping game + per-group formation/tactic games + formation slots; tracking = MPC;
safety = barrier certificate over every robot; arena; other = evader policies, capture
test, metrics). Capture is switched off (capture distance 1 um) so every episode runs the
full number of steps.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics

from gutopt.multi import MultiConfig
from gutopt.multi.episode import run_multi_episode

VARIANTS = {
    "baseline: greedy PP + proportional": dict(method="greedy-pp", tracking="proportional"),
    "greedy PP + MPC": dict(method="greedy-pp", tracking="mpc"),
    "GUT + proportional": dict(method="gut", tracking="proportional"),
    "GUT + MPC (default)": dict(method="gut", tracking="mpc"),
}
TEAMS = ((1, 1), (3, 1), (4, 2), (8, 2), (12, 3), (16, 4))
STAGES = ("decision", "tracking", "safety", "arena", "other")


def measure(p: int, e: int, steps: int, repeats: int, **kwargs: object):
    rates, per_stage = [], []
    for seed in range(repeats):
        cfg = MultiConfig(
            n_pursuers=p,
            n_evaders=e,
            speed_ratio=1.05,
            max_steps=steps,
            capture_distance=1e-6,
            seed=seed,
            **kwargs,  # type: ignore[arg-type]
        )
        r = run_multi_episode(cfg)
        rates.append(r.steps_per_second)
        per_stage.append({k: 1e3 * getattr(r.timings, k) / r.steps for k in STAGES})
    median = {k: statistics.median(s[k] for s in per_stage) for k in STAGES}
    return statistics.median(rates), median


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="2 seeds x 200 steps")
    args = parser.parse_args()
    steps, repeats = (200, 2) if args.quick else (600, 3)
    print(f"python {platform.python_version()}, {os.cpu_count()} cores, load {os.getloadavg()}")
    print(f"16 pursuers + 4 evaders, {steps} steps x {repeats} seeds (median)\n")
    print(f"{'variant':36s} {'steps/s':>8s} {'x base':>7s}")
    base = None
    for name, kwargs in VARIANTS.items():
        rate, _ = measure(16, 4, steps, repeats, **kwargs)
        base = base or rate
        print(f"{name:36s} {rate:8.0f} {rate / base:7.2f}")
    print(f"\nGUT + MPC, ms per control step by stage ({steps} steps x {repeats} seeds)")
    print(f"{'P+E':>4s} {'team':>6s} {'steps/s':>8s} " + " ".join(f"{s:>9s}" for s in STAGES))
    for p, e in TEAMS:
        rate, ms = measure(p, e, steps, repeats, method="gut", tracking="mpc")
        cells = " ".join(f"{ms[s]:9.3f}" for s in STAGES)
        print(f"{p + e:4d} {f'{p}v{e}':>6s} {rate:8.0f} {cells}")
    print(f"\nload at the end {os.getloadavg()}")


if __name__ == "__main__":
    main()
