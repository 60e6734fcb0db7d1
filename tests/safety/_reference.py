"""Independent reference for the safety tests: the Robotarium's rows and a tight solve.

Written from the Robotarium's rows (docs/safety.md) without using anything from ``safety``:
dense one-sided rows ``A v <= b`` and the exact QP optimum from clarabel (interior point,
tight tolerances) through qpsolvers, which the filter never uses.
"""

from __future__ import annotations

import numpy as np
import qpsolvers
import scipy.sparse as sp

ARENA = (-1.6, 1.6, -1.0, 1.0)


def robotarium_rows(points, ds, gamma, box, limits=None, boundary_gain=None):
    """Dense rows A v <= b: pairs, 4 boundary rows per robot (if box), octagon (if limits)."""
    n = points.shape[1]
    rows, rhs = [], []
    for i in range(n - 1):
        for j in range(i + 1, n):
            e = points[:, i] - points[:, j]
            a = np.zeros(2 * n)
            a[2 * i : 2 * i + 2] = -2 * e
            a[2 * j : 2 * j + 2] = 2 * e
            rows.append(a)
            rhs.append(gamma * (e @ e - ds**2) ** 3)
    if box is not None:
        c = 0.4 * gamma if boundary_gain is None else boundary_gain
        for k in range(n):
            x, y = points[:, k]
            for axis, sign, value in (
                (1, 1, c * (box[3] - ds / 2 - y) ** 3),
                (1, -1, c * (y - box[2] - ds / 2) ** 3),
                (0, 1, c * (box[1] - ds / 2 - x) ** 3),
                (0, -1, c * (x - box[0] - ds / 2) ** 3),
            ):
                a = np.zeros(2 * n)
                a[2 * k + axis] = sign
                rows.append(a)
                rhs.append(value)
    if limits is not None:
        for k in range(n):
            for face in range(8):
                a = np.zeros(2 * n)
                a[2 * k] = np.cos(face * np.pi / 4)
                a[2 * k + 1] = np.sin(face * np.pi / 4)
                rows.append(a)
                rhs.append(limits[k] * np.cos(np.pi / 8))
    if not rows:
        return np.zeros((0, 2 * n)), np.zeros(0)
    return np.array(rows), np.array(rhs)


def prescale(dx, limits):
    norms = np.linalg.norm(dx, axis=0)
    return dx * np.minimum(1.0, limits / np.maximum(norms, 1e-300))


def reference_solve(v_nominal, A, b):
    """argmin ||v - v_nominal||^2 s.t. A v <= b, by clarabel at tight tolerances (2xN)."""
    n2 = v_nominal.size
    q = -v_nominal.T.ravel()
    if A.shape[0] == 0:
        return v_nominal.copy()
    v = qpsolvers.solve_qp(
        sp.identity(n2, format="csc"),
        q,
        sp.csc_matrix(A),
        b,
        solver="clarabel",
        tol_gap_abs=1e-9,
        tol_gap_rel=1e-9,
        tol_feas=1e-9,
        max_iter=400,
    )
    assert v is not None, "reference solver failed"
    return v.reshape(-1, 2).T


def max_violation(A, b, v):
    """Largest violation of A v <= b by the 2xN velocities v (0 when all rows hold)."""
    if A.shape[0] == 0:
        return 0.0
    return float(max(0.0, np.max(A @ v.T.ravel() - b)))


def random_points(rng, n, ds, kind="spread", box=ARENA, margin=0.02):
    """Rejection-sampled positions at least ds + margin apart, inside the box margins."""
    lo = np.array([box[0], box[2]]) + ds / 2 + 0.02
    hi = np.array([box[1], box[3]]) - ds / 2 - 0.02
    if kind == "cluster":
        half = np.minimum(0.8 * (ds + margin) * np.sqrt(n) + 0.05, (hi - lo) / 2)
        centre = rng.uniform(lo + half, hi - half)
        lo, hi = centre - half, centre + half
    pts = np.empty((2, n))
    placed, tries = 0, 0
    while placed < n:
        tries += 1
        if tries > 200000:
            raise RuntimeError("could not place robots")
        p = rng.uniform(lo, hi)
        if placed and np.min(np.linalg.norm(pts[:, :placed] - p[:, None], axis=0)) < ds + margin:
            continue
        pts[:, placed] = p
        placed += 1
    return pts


def random_nominal(rng, points, speed=0.3):
    """Random velocities, biased towards the group's centre (so that pair rows bind)."""
    n = points.shape[1]
    radial = points.mean(axis=1, keepdims=True) - points
    radial /= np.maximum(np.linalg.norm(radial, axis=0), 1e-9)
    random = rng.normal(size=(2, n))
    random /= np.linalg.norm(random, axis=0)
    return speed * rng.uniform(0.2, 1.0, size=n) * (0.6 * radial + 0.4 * random)


def wheel_rows(poses, d, r=0.016, base=0.11, phi_max=12.5):
    """Dense rows A u <= b of |2v +- L w| <= 2 r phi_max in point velocity u (4 per robot).

    The Robotarium's maps (docs/safety.md):
    v = cos th ux + sin th uy, w = (-sin th ux + cos th uy)/d.
    """
    n = poses.shape[1]
    rows = []
    for k in range(n):
        c, s = np.cos(poses[2, k]), np.sin(poses[2, k])
        v_row, w_row = np.array([c, s]), np.array([-s, c]) / d
        for combo in (2 * v_row + base * w_row, 2 * v_row - base * w_row):
            for sign in (1.0, -1.0):
                a = np.zeros(2 * n)
                a[2 * k : 2 * k + 2] = sign * combo
                rows.append(a)
    return np.array(rows), np.full(len(rows), 2 * r * phi_max)


def wheel_speeds_reference(dxu, r=0.016, base=0.11):
    """(phiL, phiR) [rad/s] of 2xN commands, as the rps V2.0.0 simulator computes them."""
    v, w = dxu
    return np.vstack([(2 * v - base * w) / (2 * r), (2 * v + base * w) / (2 * r)])


def wheel_qp_optimum(dxu, poses, limits, d=0.03, ds=0.12, gamma=150.0, tol=1e-6):
    """A unicycle barrier's QP with wheel rows, from the documented rows, solved by daqp.

    The rows of ``UnicycleBarrier(max_speed=limits, wheel_limits=WheelLimits())`` (point
    radius ``ds + 2 d``, the arena, the octagon, the wheel rows tightened as in
    :func:`safety.wheels.wheel_row_bound`), built here without the package.
    Returns ``(v, omega)`` and the point velocities, both (2, N).
    """
    n = poses.shape[1]
    c, s = np.cos(poses[2]), np.sin(poses[2])
    points = poses[:2] + d * np.vstack((c, s))
    u_nom = np.vstack((c * dxu[0] - d * s * dxu[1], s * dxu[0] + d * c * dxu[1]))
    A, b = robotarium_rows(points, ds + 2 * d, gamma, ARENA, limits)
    radius, base, phi_max = 0.016, 0.11, 12.5  # the GRITSBot (safety.constants)
    k = base / (2 * d)
    bound = phi_max * (1 - 1e-9) - tol
    rows = []
    for i in range(n):  # phi_L, phi_R as rows in the point velocity (safety.wheels' formulas)
        for a in ((c[i] + k * s[i], s[i] - k * c[i]), (c[i] - k * s[i], s[i] + k * c[i])):
            row = np.zeros(2 * n)
            row[2 * i : 2 * i + 2] = np.array(a) / radius
            rows += [row, -row]
    A = np.vstack((A, rows))
    b = np.concatenate((b, np.full(len(rows), bound)))
    u = qpsolvers.solve_qp(np.eye(2 * n), -u_nom.T.ravel(), A, b, solver="daqp")
    u = u.reshape(n, 2).T
    return np.vstack((c * u[0] + s * u[1], (c * u[1] - s * u[0]) / d)), u
