"""Per-robot solve time of the tracking MPC against an Opti + IPOPT formulation of it.

Run ``python benchmarks/bench_mpc.py`` (``--quick`` for a short run, ``--codegen`` to add
the compiled solver, which compiles C once and caches it).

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
"""

from __future__ import annotations

import argparse
import time

import casadi as ca
import numpy as np

from mpc import MPCSettings, Reference, UnicycleMPC

SPEEDS = np.array([0.096, 0.126, 0.18, 0.2])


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
            plans = mpc.solve_many(states, refs, v_max=speeds)
        else:
            plans = [
                mpc.solve(states[:, j], refs[j], v_max=speeds[j], robot_id=j) for j in range(m)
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
        self.u_prev, self.v_max = opti.parameter(2), opti.parameter()
        factor = np.linalg.cholesky(mpc.terminal_cost).T
        residuals = []
        prev = self.u_prev
        opti.subject_to(x[:, 0] == self.x0)
        rows = model.constraint_matrix()
        cap = 2 * s.wheel_radius * s.wheel_speed_max
        for k in range(n):
            if k > 0:
                residuals.append(model.state_residual(x[:, k], self.ref[:, k]))
            residuals.append(model.input_residual(u[:, k], prev))
            prev = u[:, k]
            opti.subject_to(x[:, k + 1] == model.step(x[:, k], u[:, k]))
            opti.subject_to(opti.bounded(-self.v_max, u[0, k], self.v_max))
            opti.subject_to(opti.bounded(-s.omega_max, u[1, k], s.omega_max))
            opti.subject_to(opti.bounded(-cap, ca.mtimes(ca.DM(rows), u[:, k]), cap))
        residuals.append(model.terminal_residual(x[:, n], self.ref[:, n], factor))
        opti.minimize(ca.sumsqr(ca.vertcat(*residuals)))
        opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "sb": "yes"})
        self.opti, self.x, self.u, self.n = opti, x, u, n
        self.warm: dict[int, tuple] = {}

    def solve(self, robot: int, state, positions, v_max, warm: bool) -> np.ndarray:
        opti = self.opti
        opti.set_value(self.x0, state)
        opti.set_value(self.ref, positions)
        opti.set_value(self.v_max, v_max)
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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer steps and horizons")
    parser.add_argument("--codegen", action="store_true", help="also time the compiled solver")
    args = parser.parse_args()
    horizons = [20] if args.quick else [10, 20, 40]
    steps = 30 if args.quick else 150
    opti_steps = 10 if args.quick else 40
    variants = [("interpreted", {}), ("2 threads", {"threads": 2})]
    if args.codegen:
        variants.append(("compiled", {"codegen": True}))

    print(f"per-robot median ms (Python included); {steps} steps per cell\n")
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
