"""Per-robot solve time of the tracking MPC against an Opti + IPOPT formulation of it.

Run ``python benchmarks/bench_mpc.py`` (``--quick`` for a short run, ``--codegen`` to add
the compiled solver, which compiles C once and caches it; ``--closed-loop-only`` for part 2
alone; ``--baseline DIR`` to time an older ``mpc`` package in DIR in the same run, e.g.
``git archive db32bfe mpc | tar -x -C /tmp/mpc_head`` then ``--baseline /tmp/mpc_head``;
``--breakdown`` for where the time goes inside the solver).

Part 1 (against Opti + IPOPT):

Scenario: M unicycles at random poses in the arena each track their own point moving at
a random constant velocity (Reference.moving), speed limits drawn from the pursuit ratios
(0.096, 0.126, 0.18, 0.2 m/s).  The plant is the model itself (exact discretisation).

* ``warm``: a closed loop, each call warm-started from the robot's shifted previous plan;
* ``cold``: the same states and references, warm starts dropped before every call;
* ``single``: a Python loop of ``solve`` over the robots; ``batch``: one ``solve_many``;
* ``opti+ipopt``: the same OCP (same residuals, constraints and terminal cost, multiple
  shooting, exact Hessian) written with ``casadi.Opti`` and solved by IPOPT, one robot at a
  time, cold (default initial guess) and warm (``set_initial`` with the shifted previous
  solution of states, inputs and multipliers).

Reported: the median over calls of the wall time of one call divided by M (ms per robot,
Python included), the median time of a whole control step for M robots, and ratios to
Opti + IPOPT at the same horizon.

Part 2 (closed-loop-like, what ``gutopt.control.MPCTracker`` does): 5 pursuers in a
formation around an evader that moves every step; each step one ``solve_many`` with a
fresh ``Reference.point`` per pursuer and the per-robot speed limits, warm-started per id.
Every variant (and the baseline) runs in its own subprocess, in alternating rounds so that
background load hits all alike; reported are the median microseconds per call over all
rounds, the part of it spent inside the CasADi call (``solve_time * M``) and the speed-up
over the first row.
"""

from __future__ import annotations

import argparse
import inspect
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import casadi as ca
import numpy as np

from mpc import MPCSettings, Reference, UnicycleMPC

SPEEDS = np.array([0.096, 0.126, 0.18, 0.2])
# An older package (``--baseline``) named the per-call speed limit ``v_max``.
SPEED = "max_speed" if "max_speed" in inspect.signature(UnicycleMPC.solve).parameters else "v_max"


def scenario(m: int, seed: int):
    rng = np.random.default_rng(seed)
    states = np.vstack(
        [rng.uniform(-1.4, 1.4, m), rng.uniform(-0.8, 0.8, m), rng.uniform(-np.pi, np.pi, m)]
    )
    targets = np.vstack([rng.uniform(-1.4, 1.4, m), rng.uniform(-0.8, 0.8, m)])
    velocities = rng.uniform(-0.05, 0.05, (2, m))
    return states, targets, velocities, rng.choice(SPEEDS, m)


def references(targets, velocities, step, dt):
    return [
        Reference.moving(targets[:, j] + velocities[:, j] * step * dt, velocities[:, j])
        for j in range(targets.shape[1])
    ]


def time_mpc(mpc: UnicycleMPC, m: int, steps: int, batched: bool, cold: bool, seed: int = 0):
    """Per-call wall times (s) of a closed loop with the MPC."""
    states, targets, velocities, speeds = scenario(m, seed)
    mpc.reset()
    times = []
    for step in range(steps):
        refs = references(targets, velocities, step, mpc.settings.dt)
        if cold:
            mpc.reset()
        start = time.perf_counter()
        if batched:
            plans = mpc.solve_many(states, refs, max_speed=speeds)
        else:
            plans = [
                mpc.solve(states[:, j], refs[j], max_speed=speeds[j], robot_id=j) for j in range(m)
            ]
        times.append(time.perf_counter() - start)
        u = np.stack([p.u0 for p in plans], axis=1)
        states = mpc.model.rollout(states, u[:, None, :])[:, 1, :]
    return np.array(times)


class OptiIpopt:
    """The same OCP in casadi.Opti (multiple shooting) with IPOPT; one robot per solve."""

    def __init__(self, mpc: UnicycleMPC) -> None:
        s, model = mpc.settings, mpc.model
        n = s.horizon
        opti = ca.Opti()
        x = opti.variable(3, n + 1)
        u = opti.variable(2, n)
        self.x0, self.ref = opti.parameter(3), opti.parameter(2, n + 1)
        self.u_prev, self.max_speed = opti.parameter(2), opti.parameter()
        factor = np.linalg.cholesky(mpc.terminal_cost).T
        residuals = []
        prev = self.u_prev
        opti.subject_to(x[:, 0] == self.x0)
        rows = model.constraint_matrix()
        cap = 2 * s.wheel_limits.wheel_radius * s.wheel_limits.max_wheel_speed
        for k in range(n):
            if k > 0:
                residuals.append(model.state_residual(x[:, k], self.ref[:, k]))
            residuals.append(model.input_residual(u[:, k], prev))
            prev = u[:, k]
            opti.subject_to(x[:, k + 1] == model.step(x[:, k], u[:, k]))
            opti.subject_to(opti.bounded(-self.max_speed, u[0, k], self.max_speed))
            opti.subject_to(opti.bounded(-s.max_angular_speed, u[1, k], s.max_angular_speed))
            opti.subject_to(opti.bounded(-cap, ca.mtimes(ca.DM(rows), u[:, k]), cap))
        residuals.append(model.terminal_residual(x[:, n], self.ref[:, n], factor))
        opti.minimize(ca.sumsqr(ca.vertcat(*residuals)))
        opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "sb": "yes"})
        self.opti, self.x, self.u, self.n = opti, x, u, n
        self.warm: dict[int, tuple] = {}

    def solve(self, robot: int, state, positions, max_speed, warm: bool) -> np.ndarray:
        opti = self.opti
        opti.set_value(self.x0, state)
        opti.set_value(self.ref, positions)
        opti.set_value(self.max_speed, max_speed)
        previous = self.warm.get(robot) if warm else None
        if previous is None:
            opti.set_value(self.u_prev, np.zeros(2))
            opti.set_initial(self.x, np.tile(np.asarray(state)[:, None], (1, self.n + 1)))
            opti.set_initial(self.u, 0.0)
            opti.set_initial(opti.lam_g, 0.0)
        else:
            xs, us, lam = previous
            opti.set_value(self.u_prev, us[:, 0])
            opti.set_initial(self.x, np.column_stack([xs[:, 1:], xs[:, -1:]]))
            opti.set_initial(self.u, np.column_stack([us[:, 1:], us[:, -1:]]))
            opti.set_initial(opti.lam_g, lam)
        try:
            sol = opti.solve()
            xs, us, lam = sol.value(self.x), sol.value(self.u), sol.value(opti.lam_g)
        except RuntimeError:  # keep going with the debug values (not expected here)
            xs, us, lam = opti.debug.value(self.x), opti.debug.value(self.u), 0.0
        self.warm[robot] = (xs, np.atleast_2d(us), lam)
        return np.atleast_2d(us)[:, 0]


def time_opti(mpc: UnicycleMPC, m: int, steps: int, warm: bool, seed: int = 0):
    states, targets, velocities, speeds = scenario(m, seed)
    baseline = OptiIpopt(mpc)
    n, dt = mpc.settings.horizon, mpc.settings.dt
    times = []
    for step in range(steps):
        refs = references(targets, velocities, step, dt)
        start = time.perf_counter()
        u = np.stack(
            [
                baseline.solve(j, states[:, j], refs[j].positions(n, dt), speeds[j], warm)
                for j in range(m)
            ],
            axis=1,
        )
        times.append(time.perf_counter() - start)
        states = mpc.model.rollout(states, u[:, None, :])[:, 1, :]
    return np.array(times)


# ---------------------------------------------------------------- part 2: closed-loop-like
RTI = {"max_iter": 1, "line_search": 8}  # MPCSettings.real_time()
CLOSED_LOOP_VARIANTS = {  # name -> MPCSettings keywords beyond the horizon
    "default": {},
    "dense hessian": {"dense_hessian": True},
    "rti": RTI,
    "compiled": {"codegen": True},
    "compiled + rti": {"codegen": True, **RTI},
    "compiled + qp warm start": {"codegen": True, "qp_warm_start": True},
    # an older package has no line_search field: the same sqpmethod options spelled out
    "baseline default": {},
    "baseline rti": {"max_iter": 1, "solver_options": {"max_iter_ls": 8, "beta": 0.5}},
}
BASELINE_VARIANTS = ("baseline default", "baseline rti")


def closed_loop_like(mpc, steps: int, seed: int = 0):
    """Per-call wall times and CasADi times (s) of an MPCTracker-like loop, 5 pursuers."""
    m, dt = 5, mpc.settings.dt
    rng = np.random.default_rng(seed)
    states = np.vstack(
        [rng.uniform(-1.4, 1.4, m), rng.uniform(-0.8, 0.8, m), rng.uniform(-np.pi, np.pi, m)]
    )
    speeds = np.array([0.096, 0.126, 0.18, 0.18, 0.2])
    mpc.reset()
    total, inside = [], []
    for k in range(steps):
        t = k * dt
        evader = np.array([1.2 * np.sin(0.05 * t + 0.3), 0.7 * np.sin(0.04 * t + 0.1)])
        angles = 2 * np.pi * np.arange(m) / m + 0.01 * k
        slots = evader[:, None] + 0.25 * np.vstack([np.cos(angles), np.sin(angles)])
        refs = [Reference.point(slots[:, i]) for i in range(m)]
        start = time.perf_counter()
        plans = mpc.solve_many(states, refs, **{SPEED: speeds})
        total.append(time.perf_counter() - start)
        inside.append(sum(p.solve_time for p in plans))
        u = np.stack([p.u0 for p in plans], axis=1)
        states = mpc.model.rollout(states, u[:, None, :])[:, 1, :]
    return np.array(total), np.array(inside)


def closed_loop_worker(horizon: int, variant: str, steps: int) -> None:
    """Subprocess entry: print JSON {total, inside} lists in microseconds."""
    settings = MPCSettings(horizon=horizon, **CLOSED_LOOP_VARIANTS[variant])
    mpc = UnicycleMPC(settings)
    closed_loop_like(mpc, 30)  # warm up (maps, workspaces, caches)
    total, inside = closed_loop_like(mpc, steps)
    print(json.dumps({"total": (total * 1e6).tolist(), "inside": (inside * 1e6).tolist()}))


def _run_worker(horizon: int, variant: str, steps: int, baseline: str | None):
    env = dict(os.environ)
    if baseline is not None:  # the older package first on the path
        env["PYTHONPATH"] = os.pathsep.join([baseline, env.get("PYTHONPATH", "")])
    command = [sys.executable, str(Path(__file__).resolve()), "--worker", str(horizon)]
    command += [variant, str(steps)]
    out = subprocess.run(command, env=env, capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def closed_loop_table(
    horizons: list[int], steps: int, rounds: int, codegen: bool, baseline: str | None
) -> None:
    """Print part 2: median us per call, alternating variants over rounds."""
    cells = []
    if baseline is not None:
        cells += [(name, name, baseline) for name in BASELINE_VARIANTS]
    for name in CLOSED_LOOP_VARIANTS:
        if name not in BASELINE_VARIANTS and (codegen or "compiled" not in name):
            cells.append((name, name, None))
    load = os.getloadavg()
    print(
        f"\nclosed-loop-like, M = 5: median us per solve_many call over {rounds} rounds of"
        f" {steps} calls; load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}\n"
    )
    print(
        f"{'N':>3} {'variant':<26} {'us/call':>9} {'in casadi':>10} {'python':>8} {'speed-up':>9}"
    )
    for horizon in horizons:
        samples: dict[str, dict[str, list[float]]] = {
            label: {"total": [], "inside": []} for label, _, _ in cells
        }
        for _ in range(rounds):
            for label, name, path in cells:
                result = _run_worker(horizon, name, steps, path)
                for key in ("total", "inside"):
                    samples[label][key] += result[key]
        reference = None
        for label, _, _ in cells:
            total = float(np.median(samples[label]["total"]))
            inside = float(np.median(samples[label]["inside"]))
            reference = reference or total
            print(
                f"{horizon:>3} {label:<26} {total:9.0f} {inside:10.0f} {total - inside:8.0f}"
                f" {reference / total:9.2f}"
            )
    print(
        "\nin casadi: the solver call alone (MPCSolution.solve_time * M; for an older"
        " package it includes its DM conversions); python = us/call - in casadi."
    )


def breakdown(horizon: int, steps: int) -> None:
    """Print where one solve's time goes inside sqpmethod (recorded per-function times)."""
    import casadi as ca

    from mpc.workspace import Workspace

    mpc = UnicycleMPC(MPCSettings(horizon=horizon))
    captured = []
    call = Workspace.__call__

    def recording(self):
        captured.append([a.copy() for a in self.inputs])
        return call(self)

    Workspace.__call__ = recording
    try:
        closed_loop_like(mpc, steps)
    finally:
        Workspace.__call__ = call
    solver = mpc._problem.solver
    sums: dict[str, float] = {}
    solves = 0
    wall = 0.0
    for args in captured[10:]:
        for j in range(args[0].shape[0]):
            call_args = [ca.DM(a[j]) for a in args]
            start = time.perf_counter()
            solver.call(call_args)
            wall += time.perf_counter() - start
            stats = solver.stats()
            solves += 1
            for key, value in stats.items():
                if key.startswith(("t_wall_", "n_call_")) or key == "iter_count":
                    sums[key] = sums.get(key, 0.0) + float(value)
    print(
        f"\nN = {horizon}: per solve (mean over {solves}), SQP iterations"
        f" {sums['iter_count'] / solves:.2f}"
    )
    parts = 0.0
    for key in sorted(k for k in sums if k.startswith("t_wall_") and sums[k] > 0):
        calls = sums.get("n_call_" + key[7:], 0.0) / solves
        parts += sums[key]
        print(f"  {key[7:]:<12} {sums[key] / solves * 1e6:7.1f} us  ({calls:.2f} calls)")
    print(f"  {'rest':<12} {(wall - parts) / solves * 1e6:7.1f} us  (sqpmethod itself, DM calls)")
    print(f"  {'total':<12} {wall / solves * 1e6:7.1f} us")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer steps and horizons")
    parser.add_argument("--codegen", action="store_true", help="also time the compiled solver")
    parser.add_argument("--closed-loop-only", action="store_true", help="part 2 only")
    parser.add_argument("--baseline", help="directory holding an older mpc package to time")
    parser.add_argument("--breakdown", action="store_true", help="time inside the solver")
    parser.add_argument("--worker", nargs=3, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        closed_loop_worker(int(args.worker[0]), args.worker[1], int(args.worker[2]))
        return
    if args.breakdown:
        for horizon in (10, 20):
            breakdown(horizon, 60 if args.quick else 200)
    closed_loop_table(
        [10, 20],
        steps=100 if args.quick else 300,
        rounds=1 if args.quick else 3,
        codegen=args.codegen,
        baseline=args.baseline,
    )
    if args.closed_loop_only:
        return
    horizons = [20] if args.quick else [10, 20, 40]
    steps = 30 if args.quick else 150
    opti_steps = 10 if args.quick else 40
    variants = [("interpreted", {}), ("rti", RTI), ("2 threads", {"threads": 2})]
    if args.codegen:
        variants.append(("compiled", {"codegen": True}))

    print(f"\npart 1: per-robot median ms (Python included); {steps} steps per cell\n")
    print(
        f"{'N':>3} {'variant':<12} {'M':>3} {'mode':<7} {'cold':>8} {'warm':>8}"
        f" {'step ms':>8} {'x opti warm':>11}"
    )
    for horizon in horizons:
        base = UnicycleMPC(MPCSettings(horizon=horizon))
        opti = {
            mode: np.median(time_opti(base, 5, opti_steps, warm=(mode == "warm"))) / 5
            for mode in ("cold", "warm")
        }
        print(
            f"{horizon:>3} {'opti+ipopt':<12} {5:>3} {'single':<7} {opti['cold'] * 1e3:8.3f}"
            f" {opti['warm'] * 1e3:8.3f} {opti['warm'] * 5e3:8.2f} {1.0:11.1f}"
        )
        for label, extra in variants:
            mpc = UnicycleMPC(MPCSettings(horizon=horizon, **extra))
            cells = [(1, False), (5, False), (5, True), (20, True)]
            if label != "interpreted":
                cells = [(5, True), (20, True)]
            for m, batched in cells:
                cold = np.median(time_mpc(mpc, m, max(steps // 3, 10), batched, cold=True)) / m
                warm_times = time_mpc(mpc, m, steps, batched, cold=False)
                warm = np.median(warm_times) / m
                mode = "batch" if batched else "single"
                print(
                    f"{horizon:>3} {label:<12} {m:>3} {mode:<7} {cold * 1e3:8.3f}"
                    f" {warm * 1e3:8.3f} {np.median(warm_times) * 1e3:8.2f}"
                    f" {opti['warm'] / warm:11.1f}"
                )
    print(
        "\ncold/warm: median wall time of one call / M; step ms: median wall time of one warm"
        " control step for all M robots; x opti warm: Opti + IPOPT warm per robot / this."
    )


if __name__ == "__main__":
    main()
