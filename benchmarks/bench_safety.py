"""Per-call cost of the safety filter against the Robotarium's cvxopt solve and cold OSQP.

Run ``python benchmarks/bench_safety.py`` (``--quick`` for a short run).  For each robot
count a closed-loop single-integrator trajectory (random goals, redrawn every 100 steps,
dt = 0.033 s) is recorded once with the filter; every method then filters the same
sequence of (nominal, positions):

* ``safety``: :class:`safety.SingleIntegratorBarrier`, persistent OSQP workspace;
* ``cvxopt``: the same QP (all pair rows, one-sided, H = 2I) assembled with numpy and solved
  by cvxopt with the Robotarium's options (reltol = feastol = 1e-2, maxiters = 50), written
  here from the Robotarium's rows (docs/safety.md, "Design notes");
* ``osqp cold``: the same filter, but its OSQP workspace is set up from scratch at every
  call (same assembly, settings and polishing; no persistence, no warm start);
* ``daqp full``: the full QP solved by daqp (dual active set), the reference optimum;
* ``shortcut``: the same filter with ``SolverSettings(active_set=True)``, as the rps
  drop-ins (``safety.robotarium``) and the closed loop's barrier run it (the previous
  call's active set, KKT-certified, before the solver).

A further table compares :class:`safety.UnicycleBarrier` (Robotarium v2 rows) without and
with the exact wheel-speed rows (``wheel_limits=WheelLimits()``) on one recorded unicycle run.

The last (``--loop`` runs only it, and then the same for 19v1) is the closed loop's own
filter: the (commands, poses) of default 5v1 GUT + MPC episodes (``gutopt.episode``, speed
ratio 1.05, seeds ``--seed`` on) are recorded with ``SolverSettings()`` (OSQP whenever the
nominal is infeasible), then the loop's barrier (per-robot limits, wheel rows) is timed on
them with ``SolverSettings()`` (``osqp``, the loop's filter before issue 13),
``separable=True`` and ``active_set=True`` (``shortcut``, the loop's filter now), the calls
interleaved in rotating order: medians, the ratio to ``osqp``, the share of calls each path
answered, and the largest difference of the answers from ``osqp``'s.

Times are medians of the per-call wall time, assembly included; ``x`` columns are ratios
to ``safety``; deviations are max-abs differences from the reference optimum [m/s].
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np
import qpsolvers
from cvxopt import matrix, solvers

import safety.engine
from safety import (
    SingleIntegratorBarrier,
    SolverSettings,
    UnicycleBarrier,
    WheelLimits,
    si_to_uni,
    wheel_speeds,
)
from safety.backends import OSQPBackend, make_backend

ARENA = (-1.6, 1.6, -1.0, 1.0)
DT = 0.033
GAMMA = 100.0
LIMIT = 0.2


def robotarium_rows(x, ds, octagon):
    """Dense one-sided rows A v <= b exactly as rps V2.0.0 builds them (docs/safety.md)."""
    n = x.shape[1]
    i, j = np.triu_indices(n, 1)
    k = i.size
    A = np.zeros((k + 4 * n + (8 * n if octagon else 0), 2 * n))
    b = np.zeros(A.shape[0])
    e = x[:, i] - x[:, j]
    r = np.arange(k)
    A[r, 2 * i], A[r, 2 * i + 1] = -2 * e[0], -2 * e[1]
    A[r, 2 * j], A[r, 2 * j + 1] = 2 * e[0], 2 * e[1]
    b[:k] = GAMMA * ((e**2).sum(0) - ds**2) ** 3
    c, box = 0.4 * GAMMA, ARENA
    robots = np.arange(n)
    o = k + 4 * robots
    A[o, 2 * robots + 1], b[o] = 1, c * (box[3] - ds / 2 - x[1]) ** 3
    A[o + 1, 2 * robots + 1], b[o + 1] = -1, c * (x[1] - box[2] - ds / 2) ** 3
    A[o + 2, 2 * robots], b[o + 2] = 1, c * (box[1] - ds / 2 - x[0]) ** 3
    A[o + 3, 2 * robots], b[o + 3] = -1, c * (x[0] - box[0] - ds / 2) ** 3
    if octagon:
        for face in range(8):
            o = k + 4 * n + 8 * robots + face
            A[o, 2 * robots] = np.cos(face * np.pi / 4)
            A[o, 2 * robots + 1] = np.sin(face * np.pi / 4)
            b[o] = LIMIT * np.cos(np.pi / 8)
    return A, b


def prescaled(dx):
    return dx * np.minimum(1.0, LIMIT / np.maximum(np.linalg.norm(dx, axis=0), 1e-12))


class ColdOSQP(OSQPBackend):
    """Baseline (b): every update rebuilds the OSQP workspace from scratch."""

    def update(self, q, A_data, lower, upper):
        if A_data is not None and A_data is not self._A.data:
            self._A.data[:] = A_data
        self.setup(self._P, q, self._A, lower, upper)

    def warm_start(self, x, y):
        pass


def cold_backend(solver, settings):
    return ColdOSQP(settings) if solver == "osqp" else make_backend(solver, settings)


def record(n, steps, rng, barrier):
    """Closed-loop single-integrator run; returns the (nominal, positions) sequence."""
    x = np.empty((2, n))
    placed = 0
    while placed < n:
        p = rng.uniform([-1.45, -0.85], [1.45, 0.85])
        if placed == 0 or np.min(np.linalg.norm(x[:, :placed] - p[:, None], axis=0)) > 0.25:
            x[:, placed] = p
            placed += 1
    seq = []
    for t in range(steps):
        if t % 100 == 0:
            goals = rng.uniform([-1.4, -0.8], [1.4, 0.8], size=(n, 2)).T
        dx = prescaled(goals - x)
        seq.append((dx.copy(), x.copy()))
        x = x + DT * barrier(dx, x)
    return seq


def time_calls(fn, seq):
    out, ts = [], []
    for dx, x in seq:
        t0 = time.perf_counter()
        v = fn(dx, x)
        ts.append(time.perf_counter() - t0)
        out.append(np.asarray(v, dtype=float).reshape(-1) if v.ndim == 1 else v.T.ravel())
    return np.array(ts), out


def bench_one(n, mode, ds, steps, seed):
    octagon = mode != "prescale"

    def make(settings=None):
        return SingleIntegratorBarrier(
            safety_radius=ds, speed_limit=mode, solver_settings=settings or SolverSettings()
        )

    def exact(dx, x):
        A, b = robotarium_rows(x, ds, octagon)
        v = dx if octagon else prescaled(dx)
        return qpsolvers.solve_qp(np.eye(2 * n), -v.T.ravel(), A, b, solver="daqp")

    def robotarium_cvxopt(dx, x):
        A, b = robotarium_rows(x, ds, octagon)
        v = dx if octagon else prescaled(dx)
        H, f = matrix(2 * np.eye(2 * n)), matrix(-2 * v.T.ravel())
        return np.array(solvers.qp(H, f, matrix(A), matrix(b))["x"]).ravel()

    ours, reports = make(), []
    original = safety.engine.make_backend
    safety.engine.make_backend = cold_backend  # the engine creates its backends up front
    try:
        cold = make()
    finally:
        safety.engine.make_backend = original
    assert isinstance(cold._engine._backend, ColdOSQP)

    def osqp_cold(dx, x):
        return cold(dx, x)

    def ours_call(dx, x):
        out = ours(dx, x)
        reports.append(ours.last_report)
        return out

    shortcut = make(SolverSettings(active_set=True))
    seq = record(n, steps, np.random.default_rng(seed + n), make())
    t_exact, v_exact = time_calls(exact, seq)
    t_ours, v_ours = time_calls(ours_call, seq)
    t_cvx, v_cvx = time_calls(robotarium_cvxopt, seq)
    t_cold, v_cold = time_calls(osqp_cold, seq)
    t_short, v_short = time_calls(shortcut, seq)

    def dev(vs):
        return max(np.abs(a - b).max() for a, b in zip(vs, v_exact, strict=True))

    return {
        "n": n,
        "ours": t_ours,
        "cvxopt": t_cvx,
        "cold": t_cold,
        "exact": t_exact,
        "short": t_short,
        "dev_short": dev(v_short),
        "dev_ours": dev(v_ours),
        "dev_cvx": dev(v_cvx),
        "dev_cold": dev(v_cold),
        "kept": float(np.median([r.num_pairs_kept for r in reports])),
        "fallbacks": sum(r.fallback_used for r in reports),
    }


def print_row(r):
    med = {k: np.median(r[k]) * 1e6 for k in ("ours", "cvxopt", "cold", "exact", "short")}
    n = r["n"]
    print(
        f"{n:>3} {med['ours']:>7.0f}us {med['cvxopt']:>7.0f}us "
        f"{med['cvxopt'] / med['ours']:>5.1f}x {med['cold']:>8.0f}us "
        f"{med['cold'] / med['ours']:>4.1f}x {med['exact']:>8.0f}us "
        f"{r['dev_ours']:>11.1e} {r['dev_cvx']:>11.1e} {r['dev_cold']:>9.1e} "
        f"{r['kept']:>4.0f}/{n * (n - 1) // 2:<4} {r['fallbacks']:>6} "
        f"{med['short']:>7.0f}us {med['cvxopt'] / med['short']:>5.1f}x {r['dev_short']:>9.1e}"
    )
    t = r["ours"] * 1e6
    p90 = np.percentile(t, 90)
    print(f"    safety mean {t.mean():.0f}us, p90 {p90:.0f}us, max {t.max():.0f}us")


def bench_wheels(n, steps, seed):
    """Per-call time of UnicycleBarrier without and with wheel rows on the same sequence."""
    rng = np.random.default_rng(seed + 1000 + n)
    x = np.empty((3, n))
    placed = 0
    while placed < n:
        p = rng.uniform([-1.4, -0.8], [1.4, 0.8])
        if placed == 0 or np.min(np.linalg.norm(x[:2, :placed] - p[:, None], axis=0)) > 0.3:
            x[:, placed] = [p[0], p[1], rng.uniform(-np.pi, np.pi)]
            placed += 1
    recorder, d, seq = UnicycleBarrier(wheel_limits=WheelLimits()), 0.03, []
    for t in range(steps):
        if t % 100 == 0:
            goals = rng.uniform([-1.4, -0.8], [1.4, 0.8], size=(n, 2)).T
        point = x[:2] + d * np.vstack([np.cos(x[2]), np.sin(x[2])])
        dxu = si_to_uni(prescaled(goals - point), x, d)
        seq.append((dxu, x.copy()))
        u = recorder(dxu, x)  # executable by the wheels: plain Euler is the v2 step here
        x = x + DT * np.vstack([u[0] * np.cos(x[2]), u[0] * np.sin(x[2]), u[1]])
        x[2] = np.arctan2(np.sin(x[2]), np.cos(x[2]))
    rows = []
    for label, barrier in (
        ("without wheel rows", UnicycleBarrier()),
        ("with wheel rows", UnicycleBarrier(wheel_limits=WheelLimits())),
    ):
        fallbacks = []

        def call(dxu, x, barrier=barrier, fallbacks=fallbacks):
            out = barrier(dxu, x)
            fallbacks.append(barrier.last_report.fallback_used)
            return out

        ts, outs = time_calls(call, seq)
        phi = max(np.abs(wheel_speeds(o.reshape(-1, 2).T, WheelLimits())).max() for o in outs)
        rows.append((label, ts, phi, sum(fallbacks)))
    base = np.median(rows[0][1])
    for label, ts, phi, fallbacks in rows:
        med = np.median(ts)
        print(
            f"{n:>3} {label:<19} {med * 1e6:>7.0f}us {med / base:>5.2f}x "
            f"{ts.mean() * 1e6:>7.0f}us {phi:>10.2f} {fallbacks:>6}"
        )


class RecordingBarrier(UnicycleBarrier):
    """The loop's barrier, keeping a copy of every call's (commands, poses)."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.calls = []

    def __call__(self, dxu, x, obstacles=None):
        self.calls.append((np.array(dxu, dtype=float), np.array(x, dtype=float)))
        return super().__call__(dxu, x, obstacles)


LOOP_SETTINGS = {
    "osqp": SolverSettings(),
    "separable": SolverSettings(separable=True),
    "shortcut": SolverSettings(active_set=True),  # the loop's own (make_barrier)
}


def loop_barrier(config, settings, cls=UnicycleBarrier):
    """The barrier of ``gutopt.episode.factory.make_barrier`` with the settings chosen."""
    limits = np.full(config.n_pursuers + 1, config.pursuer_speed)
    limits[-1] = config.evader_speed
    return cls(max_speed=limits, wheel_limits=WheelLimits(), solver_settings=settings)


def record_loop(seeds, max_steps, n_pursuers=5):
    """(commands, poses) of every filter call of GUT + MPC episodes (OSQP filtering)."""
    from gutopt.episode import EpisodeConfig, PursuitEpisode

    calls, config = [], None
    for seed in seeds:
        extra = {} if n_pursuers == 5 else {"initial_poses": "random"}
        config = EpisodeConfig(
            n_pursuers=n_pursuers, speed_ratio=1.05, seed=seed, max_steps=max_steps, **extra
        )
        recorder = loop_barrier(config, LOOP_SETTINGS["osqp"], RecordingBarrier)
        result = PursuitEpisode(config, barrier=recorder).run()
        calls += recorder.calls
        print(f"  seed {seed}: {result.steps} steps, captured {result.captured}")
    return calls, config


def bench_loop(seeds, max_steps, repeats, n_pursuers=5):
    """Time the loop's filter under each of LOOP_SETTINGS, interleaved, on recorded calls."""
    print(f"\nLoop filter ({n_pursuers}v1 GUT + MPC, wheel rows), load {os.getloadavg()[0]:.2f}")
    calls, config = record_loop(seeds, max_steps, n_pursuers)
    names = list(LOOP_SETTINGS)
    times = {k: [] for k in names}
    paths = {k: {} for k in names}
    deviation = {k: 0.0 for k in names}
    fallbacks = {k: 0 for k in names}
    for rep in range(repeats):
        barriers = {k: loop_barrier(config, LOOP_SETTINGS[k]) for k in names}
        for t, (dxu, x) in enumerate(calls):
            out = {}
            shift = (t + rep) % len(names)
            for k in names[shift:] + names[:shift]:  # rotate the order
                barrier = barriers[k]
                t0 = time.perf_counter()
                out[k] = barrier(dxu, x)
                times[k].append(time.perf_counter() - t0)
                fallbacks[k] += int(barrier.last_report.fallback_used)
                if rep == 0:
                    name = barrier.last_report.shortcut or "solver"
                    paths[k][name] = paths[k].get(name, 0) + 1
            if rep == 0:
                for k in names:
                    deviation[k] = max(deviation[k], float(np.abs(out[k] - out["osqp"]).max()))
    print(f"  {len(calls)} calls x {repeats} repeats, interleaved (order rotated per call)")
    base = np.median(times["osqp"])
    for k in names:
        med = np.median(times[k])
        shares = ", ".join(f"{p} {v / len(calls):.1%}" for p, v in sorted(paths[k].items()))
        print(
            f"  {k:<10} median {med * 1e6:6.1f}us  mean {np.mean(times[k]) * 1e6:6.1f}us  "
            f"osqp/this {base / med:5.2f}x  fallbacks {fallbacks[k]}  "
            f"max |u - u_osqp| {deviation[k]:.1e}  paths: {shares}"
        )
    print(f"  load after {os.getloadavg()[0]:.2f}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="short trajectories, N = 5 and 20")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--loop", action="store_true", help="only the loop filter's tables")
    args = ap.parse_args()
    loop_seeds = range(args.seed, args.seed + (1 if args.quick else 3))
    loop_steps, loop_repeats = (600, 2) if args.quick else (5000, 3)
    if args.loop:
        bench_loop(loop_seeds, loop_steps, loop_repeats)
        bench_loop(loop_seeds, loop_steps // 2, loop_repeats, n_pursuers=19)
        return
    counts = (5, 20) if args.quick else (5, 10, 20, 50)
    steps = 60 if args.quick else 300
    solvers.options.update(show_progress=False, reltol=1e-2, feastol=1e-2, maxiters=50)
    for mode, ds in (("octagon", 0.15), ("prescale", 0.17)):
        print(f"\nspeed_limit={mode!r}, Ds={ds} m, gamma={GAMMA}, box=arena, {steps} steps per N")
        header = (
            f"{'N':>3} {'safety':>9} {'cvxopt':>9} {'x':>6} {'osqp cold':>10} {'x':>5} "
            f"{'daqp full':>10} {'dev safety':>11} {'dev cvxopt':>11} {'dev cold':>9} "
            f"{'kept':>9} {'fallbk':>6} {'shortcut':>9} {'x cvx':>6} {'dev short':>9}"
        )
        print(header)
        print("-" * len(header))
        for n in counts:
            print_row(bench_one(n, mode, ds, steps, args.seed))
    print(f"\nUnicycleBarrier (v2 rows), random goals redrawn every 100 steps, {steps} steps")
    header = (
        f"{'N':>3} {'rows':<19} {'median':>9} {'x':>6} {'mean':>9} {'max |phi|':>10} {'fallbk':>6}"
    )
    print(header)
    print("-" * len(header))
    for n in (6,) if args.quick else (6, 20):
        bench_wheels(n, steps, args.seed)
    bench_loop(loop_seeds, loop_steps, loop_repeats)


if __name__ == "__main__":
    main()
