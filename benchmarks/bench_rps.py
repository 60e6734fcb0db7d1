"""The drop-ins of ``safety.robotarium`` against the rps V2.0.0 functions of the same name.

Run ``python benchmarks/bench_rps.py`` (``--quick`` for a short run; ``--rps PATH`` for
another rps V2 checkout, default ``../shared/robotarium-rps-v2`` copied to a temporary
folder first).  For each V2 factory and N = 2, 5, 10, 20, a closed loop: N robots start on
an ellipse and cross to the antipodal points, then back (the rps ``uni_barriers`` example),
dt = 0.033 s, nominal = rps's go-to-point gains (0.8 1/s, at most 0.15 m/s).  At every step
the rps function and the drop-in are called on the same (nominal, poses), in alternating
order; the drop-in's answer moves the robots.  Reported: median per-call wall time of each
(everything the call does: assembly, solve, mapping), their ratio, and the largest
deviation of the drop-in's answer from an exact solve (daqp, dual active set) of the QP
rps built at that step (captured every ``--check-every`` steps, untimed), in point velocity
[m/s].  The documented differences are applied to the reference (V2's asymmetric first
octagon face, docs/safety.md).
"""

from __future__ import annotations

import argparse
import importlib
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import qpsolvers

from safety import robotarium as dropins
from safety import uni_to_si

NAMES = (
    "create_si_barrier_certificate",
    "create_si_barrier_certificate_with_boundary",
    "create_uni_barrier_certificate",
    "create_uni_barrier_certificate_with_boundary",
)
DT = 0.033
SHARED = Path(__file__).resolve().parents[1].parent / "shared" / "robotarium-rps-v2"


def load_rps_v2(source: Path, workdir: str):
    """Import rps V2's barrier_certificates from a temporary copy of ``source``."""
    shutil.copytree(source / "rps", Path(workdir) / "rps")
    sys.path.insert(0, workdir)
    module = importlib.import_module("rps.utilities.barrier_certificates")
    assert Path(module.__file__).is_relative_to(workdir)
    return module


def goals(n):
    """2N points on the rps example's ellipse; robot i crosses from point i to i + N."""
    theta = 2 * np.pi * np.arange(1, 2 * n, 2) / (2 * n)
    ring = np.vstack([np.cos(theta), 0.8 * np.sin(theta)])
    return ring, -ring


def tight(problem):
    """Exact optimum of the captured QP (daqp, a dual active-set solver), or None."""
    n2 = problem[1].size
    x = qpsolvers.solve_qp(np.eye(n2), problem[1], problem[2], problem[3], solver="daqp")
    return None if x is None else x.reshape(-1, 2).T


def run(rps_bc, name, n, steps, check_every):
    unicycle = "uni" in name
    d = 0.05 if name == "create_uni_barrier_certificate" else 0.03
    ours, theirs = getattr(dropins, name)(), getattr(rps_bc, name)()
    start, end = goals(n)
    heading = np.arctan2(end[1] - start[1], end[0] - start[0]) + 0.3
    x = np.vstack([start, heading]) if unicycle else start.copy()
    target = end
    captured = []
    real_solve = rps_bc._solve_qp

    def spy(N, vhat, A, b):
        captured.append((N, vhat.copy(), A.copy(), b.copy()))
        return real_solve(N, vhat, A, b)

    t_ours, t_rps, worst, checked = [], [], 0.0, 0
    clock = time.perf_counter
    for k in range(steps):
        pos = x[:2] + (d * np.vstack([np.cos(x[2]), np.sin(x[2])]) if unicycle else 0.0)
        if np.abs(pos - target).max() < 0.05:
            target = start if target is end else end
        dxi = 0.8 * (target - pos)
        norms = np.linalg.norm(dxi, axis=0)
        dxi *= np.minimum(1.0, 0.15 / np.maximum(norms, 1e-12))
        if unicycle:
            c, s = np.cos(x[2]), np.sin(x[2])
            nominal = np.vstack([c * dxi[0] + s * dxi[1], (-s * dxi[0] + c * dxi[1]) / d])
        else:
            nominal = dxi
        for first in (0, 1) if k % 2 else (1, 0):
            if first == 0:
                t0 = clock()
                out = ours(nominal, x)
                t_ours.append(clock() - t0)
            else:
                t0 = clock()
                theirs(nominal.copy(), x.copy())
                t_rps.append(clock() - t0)
        if k % check_every == 0:
            captured.clear()
            rps_bc._solve_qp = spy
            try:
                theirs(nominal.copy(), x.copy())
            finally:
                rps_bc._solve_qp = real_solve
            _, vhat, A, b = captured[0]
            if name in ("create_si_barrier_certificate", "create_uni_barrier_certificate"):
                face = (np.count_nonzero(A, axis=1) == 1) & np.isclose(b, 0.2)
                b[face] = 0.2 * np.cos(np.pi / 8)
            ref = tight((None, -vhat.reshape(-1, order="F"), A, b))
            if ref is not None:
                got = uni_to_si(out, x, d) if unicycle else out
                worst = max(worst, float(np.abs(got - ref).max()))
                checked += 1
        if unicycle:
            v, w = out
            x = x + DT * np.vstack([v * np.cos(x[2]), v * np.sin(x[2]), w])
            x[2] = np.arctan2(np.sin(x[2]), np.cos(x[2]))
        else:
            x = x + DT * out
    return np.median(t_ours), np.median(t_rps), worst, checked


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="100 steps instead of 600")
    parser.add_argument("--rps", type=Path, default=SHARED, help="rps V2.0.0 checkout")
    parser.add_argument("--check-every", type=int, default=10)
    args = parser.parse_args(argv)
    steps = 100 if args.quick else 600
    print(f"load: {os.getloadavg()[0]:.2f} (1-min average); {steps} steps per run")
    with tempfile.TemporaryDirectory() as workdir:
        rps_bc = load_rps_v2(args.rps, workdir)
        print("| function | N | drop-in | rps V2.0.0 | speed-up | max deviation (m/s) |")
        print("|---|---:|---:|---:|---:|---:|")
        for name in NAMES:
            for n in (2, 5, 10, 20):
                ours, theirs, worst, checked = run(rps_bc, name, n, steps, args.check_every)
                print(
                    f"| `{name}` | {n} | {ours * 1e6:.0f} us | {theirs * 1e6:.0f} us | "
                    f"{theirs / ours:.1f}x | {worst:.1e} ({checked} QPs) |",
                    flush=True,
                )


if __name__ == "__main__":
    main()
