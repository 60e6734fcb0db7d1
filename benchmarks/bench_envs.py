"""Environment throughput: PettingZoo pursuit-evasion steps per second, filter on.

    python benchmarks/bench_envs.py            # 3 repeats of 600 steps per variant
    python benchmarks/bench_envs.py --quick    # 2 repeats of 200 steps
    python benchmarks/bench_envs.py --vector 8 32   # also PursuitVectorEnv of 8 and 32 envs
    python benchmarks/bench_envs.py --pursuers 5 --vector 16   # one team size

Every variant steps ``pursuit_v0.parallel_env`` (random initial poses, the switching
evader, the barrier certificate on, ``action_repeat`` 1) with seeded uniform random
actions for a fixed number of environment steps (one control step each; the capture rule
"sum" within 1 um keeps capture from ending the episode; at the step limit the env is
reset). Measured: the median of the repeats' environment steps per second, the wall time
of ``reset`` and the spaces' sampling left out. Baseline in the same run: the closed loop
``run_episode`` (the GUT with MPC tracking, the default) of the same team size, in control
steps per second. With ``--vector E ...`` each variant is also run as
:class:`gutopt.envs.PursuitVectorEnv` of E environments (everything batched: arenas,
evaders, one joint barrier QP, the MPC of all their robots; the same settings, actions
drawn alike) for the same number of environment steps in all (``steps // E`` vector steps,
at least 20), its ratio against the single env of the same variant and run (and, for the
real-time MPC, against the converged single waypoint env); each repeat runs the single env
and then every vector size with the same seed, interleaved, so that a change of the
machine's load falls on all of them. Variants: ``velocity``, ``waypoint`` (the converged
MPC, the default) and ``wp-rti`` (``mpc_real_time=True``). Every variant runs in this one
process, one after the other: one core.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time

import numpy as np

from gutopt.envs import pursuit_v0
from gutopt.episode import EpisodeConfig, run_episode

TEAMS = (1, 5, 19)
#: Action variants: velocities, waypoints (the converged MPC), waypoints (real-time MPC).
MODES = ("velocity", "waypoint", "wp-rti")


def _fields(n: int, mode: str, steps: int) -> dict[str, object]:
    return dict(
        n_pursuers=n,
        action_mode="velocity" if mode == "velocity" else "waypoint",
        mpc_real_time=mode == "wp-rti",
        capture_rule="sum",
        capture_distance=1e-6,
        max_steps=steps + 1,
    )


def env_rate(n: int, mode: str, steps: int, seed: int) -> float:
    """Env steps/s of one ``pursuit_v0.parallel_env`` run of ``steps`` steps."""
    env = pursuit_v0.parallel_env(**_fields(n, mode, steps))
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    actions = rng.uniform(-1.0, 1.0, (steps, len(env.agents), 2)).astype(np.float32)
    start = time.perf_counter()
    for k in range(steps):
        env.step({a: actions[k, j] for j, a in enumerate(env.agents)})
    return steps / (time.perf_counter() - start)


def vector_rate(n: int, mode: str, envs: int, steps: int, seed: int) -> float:
    """Env steps/s of one ``PursuitVectorEnv(envs)`` run: ``steps`` env steps (>= 20 each)."""
    from gutopt.envs import PursuitVectorEnv

    count = max(steps // envs, 20)
    vec = PursuitVectorEnv(envs, **_fields(n, mode, count))
    vec.reset(seed=seed)
    rng = np.random.default_rng(seed)
    actions = rng.uniform(-1.0, 1.0, (count, envs, vec.n_agents, 2)).astype(np.float32)
    start = time.perf_counter()
    for k in range(count):
        vec.step(actions[k])
    return envs * count / (time.perf_counter() - start)


def rates(
    n: int, mode: str, vectors: list[int], steps: int, repeats: int
) -> tuple[float, dict[int, float]]:
    """Median env steps/s of the single env and of each vector size, runs interleaved.

    Every repeat runs the single env, then each vector env, with the same seed, so that a
    change of the machine's load falls on all of them alike.
    """
    single: list[float] = []
    vector: dict[int, list[float]] = {e: [] for e in vectors}
    for seed in range(repeats):
        single.append(env_rate(n, mode, steps, seed))
        for envs in vectors:
            vector[envs].append(vector_rate(n, mode, envs, steps, seed))
    return statistics.median(single), {e: statistics.median(r) for e, r in vector.items()}


def episode_rate(n: int, steps: int, repeats: int) -> float:
    rates = []
    for seed in range(repeats):
        config = EpisodeConfig(
            n_pursuers=n,
            initial_poses="random",
            max_steps=steps,
            capture_rule="sum",
            capture_distance=1e-6,
            seed=seed,
        )
        rates.append(run_episode(config).steps_per_second)
    return statistics.median(rates)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="2 repeats of 200 steps")
    parser.add_argument(
        "--vector",
        type=int,
        nargs="*",
        default=[],
        metavar="E",
        help="also the vector env of E envs (several values: one column each)",
    )
    parser.add_argument(
        "--pursuers", type=int, nargs="+", default=list(TEAMS), metavar="N", help="team sizes"
    )
    args = parser.parse_args()
    steps, repeats = (200, 2) if args.quick else (600, 3)
    print(f"python {platform.python_version()}, {os.cpu_count()} cores, load {os.getloadavg()}")
    print(f"{steps} env steps x {repeats} seeds per variant (median), filter on, one process\n")
    header = f"{'pursuers':>8s} {'action':>8s} {'episode GUT+MPC':>16s} {'env':>7s} {'x ep':>5s}"
    for envs in args.vector:
        header += f" {'vector x' + str(envs):>11s} {'x env':>6s}"
    print(header)
    print("-" * len(header))
    single: dict[tuple[int, str], float] = {}
    vector: dict[tuple[int, str, int], float] = {}
    for n in args.pursuers:
        base = episode_rate(n, steps, repeats)
        for mode in MODES:
            rate, batch = rates(n, mode, args.vector, steps, repeats)
            single[n, mode] = rate
            line = f"{n:8d} {mode:>8s} {base:16.0f} {rate:7.0f} {rate / base:5.2f}"
            for envs in args.vector:
                v = vector[n, mode, envs] = batch[envs]
                line += f" {v:11.0f} {v / rate:6.2f}"
            print(line, flush=True)
    for envs in args.vector:
        print(
            f"\nvector x{envs} with the real-time MPC against the single waypoint env (converged "
            "MPC): "
            + ", ".join(
                f"{n} pursuers {vector[n, 'wp-rti', envs] / single[n, 'waypoint']:.2f}x"
                for n in args.pursuers
            )
        )
    print(f"\nload at the end {os.getloadavg()}")


if __name__ == "__main__":
    main()
