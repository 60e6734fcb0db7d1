"""The engine's separable path (``SolverSettings(separable=True)``): exact, checked, reported.

Every answer is compared with daqp on the QP's rows built independently
(:func:`tests.safety._reference.wheel_qp_optimum`), on random, crowded and near-wall
states, with wheel rows and octagon corners binding.
"""

from __future__ import annotations

import numpy as np
import pytest
import qpsolvers

from safety import SolverSettings, UnicycleBarrier, WheelLimits
from safety.polygon import polygon_projection
from safety.wheels import wheel_speeds
from tests.safety._reference import wheel_qp_optimum

LIMITS = np.array([0.126, 0.126, 0.126, 0.126, 0.126, 0.12])  # 5 pursuers, the evader [m/s]
D = 0.03


def _barrier(separable=True, limits=LIMITS):
    settings = SolverSettings(separable=separable)
    return UnicycleBarrier(max_speed=limits, wheel_limits=WheelLimits(), solver_settings=settings)


def _states(rng, count, kind):
    """(dxu, poses) of 6 robots: spread out, crowded (some pairs bind) or against the walls."""
    n = LIMITS.size
    out = []
    while len(out) < count:
        if kind == "wall":  # every robot within 6 cm of a wall, heading anywhere
            xy = rng.uniform([-1.5, -0.9], [1.5, 0.9], (n, 2)).T
            side = rng.integers(0, 4, n)
            xy[0, side == 0], xy[0, side == 1] = -1.46, 1.46
            xy[1, side == 2], xy[1, side == 3] = -0.86, 0.86
            xy += rng.uniform(-0.02, 0.02, xy.shape)
        else:
            box = [1.5, 0.9] if kind == "random" else [0.5, 0.4]
            xy = rng.uniform(np.negative(box), box, (n, 2)).T
        gaps = np.hypot(*(xy[:, :, None] - xy[:, None, :]))[np.triu_indices(n, 1)]
        if gaps.min() < 0.2:  # projection points at least safety_radius + 2 d apart
            continue
        poses = np.vstack((xy, rng.uniform(-np.pi, np.pi, n)))
        dxu = np.vstack((rng.uniform(-0.25, 0.25, n), rng.uniform(-5.0, 5.0, n)))
        out.append((dxu, poses))
    return out


def _point(dxu, poses):
    c, s = np.cos(poses[2]), np.sin(poses[2])
    return np.vstack((c * dxu[0] - D * s * dxu[1], s * dxu[0] + D * c * dxu[1]))


@pytest.mark.parametrize("kind", ["random", "crowded", "wall"])
def test_every_answer_is_the_qps_optimum(kind):
    rng = np.random.default_rng({"random": 0, "crowded": 1, "wall": 2}[kind])
    on, off = _barrier(True), _barrier(False)
    paths = {}
    for dxu, poses in _states(rng, 40, kind):
        out = on(dxu, poses)
        report = on.last_report
        paths[report.shortcut] = paths.get(report.shortcut, 0) + 1
        assert not report.fallback_used and report.max_violation <= 1e-6
        _, u = wheel_qp_optimum(dxu, poses, LIMITS)
        assert np.abs(_point(out, poses) - u).max() < 1e-6
        # the setting off answers the same QP (OSQP to its tolerance), never "separable"
        reference = off(dxu, poses)
        assert off.last_report.shortcut != "separable"
        assert np.abs(_point(reference, poses) - u).max() < 1e-5
        assert np.abs(wheel_speeds(out, WheelLimits())).max() <= 12.5
    assert paths.get("separable", 0) >= 10, paths  # the path is really taken
    if kind == "crowded":
        assert paths.get("", 0) >= 1, paths  # and OSQP answers where a pair row binds


def test_wheel_rows_and_octagon_corners_bind():
    # isolated robots (no pair row near binding): a fast turn on the spot saturates a wheel;
    # full speed along 22.5 degrees lands on an octagon vertex
    poses = np.array(
        [
            [-1.0, 0.0, 1.0, -1.0, 0.0, 1.0],
            [-0.5, -0.5, -0.5, 0.5, 0.5, 0.5],
            [0.0, np.pi / 8, 0.3, -2.0, 3 * np.pi / 8, 1.0],
        ]
    )
    dxu = np.array([[0.05, 0.3, 0.0, 0.2, 0.3, -0.1], [6.0, 0.0, -8.0, 3.0, 0.0, 2.0]])
    barrier = _barrier()
    out = barrier(dxu, poses)
    report = barrier.last_report
    assert report.shortcut == "separable" and report.iterations == 0
    assert report.status.value == "solved" and not report.fallback_used
    _, u = wheel_qp_optimum(dxu, poses, LIMITS)
    assert np.abs(_point(out, poses) - u).max() < 1e-9
    phi = np.abs(wheel_speeds(out, WheelLimits())).max(axis=0)
    bound = 12.5 * (1 - 1e-9) - 1e-6
    assert np.isclose(phi[[0, 2]], bound, rtol=0, atol=1e-9).all()  # a wheel row binds
    # robots 1 and 4 at an octagon vertex: two faces tight
    face = LIMITS * np.cos(np.pi / 8)
    for i in (1, 4):
        p = _point(out, poses)[:, i]
        loads = np.array([p[0], p[1], (p[0] + p[1]) / np.sqrt(2), (p[1] - p[0]) / np.sqrt(2)])
        assert np.sum(np.isclose(np.abs(loads), face[i], rtol=0, atol=1e-12)) == 2
    assert report.num_active >= 6  # two wheel rows, two corners of two faces each


def test_a_binding_pair_row_goes_to_the_solver():
    # two robots 0.25 m apart driving at each other: the projections violate their pair row
    poses = np.array(
        [
            [-0.125, 0.125, 1.0, -1.0, 0.5, -0.5],
            [0, 0, 0.6, 0.6, -0.6, -0.6],
            [0, np.pi, 0, 0, 0, 0],
        ]
    )
    dxu = np.array([[0.3, 0.3, 0.3, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]])
    barrier = _barrier()
    out = barrier(dxu, poses)
    report = barrier.last_report
    assert report.shortcut == "" and report.iterations > 0 and not report.fallback_used
    _, u = wheel_qp_optimum(dxu, poses, LIMITS)
    assert np.abs(_point(out, poses) - u).max() < 1e-6
    # the polygon projection alone would have broken the pair row
    alone = _barrier()
    far = poses.copy()
    far[0, :2] = [-1.2, 1.2]
    alone(dxu, far)
    assert alone.last_report.shortcut == "separable"


def test_a_feasible_nominal_is_returned_bit_for_bit():
    poses = np.array([[-1.0, 0.0, 1.0, -1.0, 0.0, 1.0], [-0.5] * 3 + [0.5] * 3, [0.1] * 6])
    dxu = np.array([[0.05] * 6, [0.5] * 6])
    barrier = _barrier()
    out = barrier(dxu, poses)
    assert barrier.last_report.shortcut == "nominal" and np.array_equal(out, dxu)


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_inputs_are_still_rejected(bad):
    barrier = _barrier()
    poses = np.array([[-1.0, 1.0], [0.0, 0.0], [0.0, 0.0]])
    dxu = np.array([[0.1, 0.1], [0.0, bad]])
    with pytest.raises(ValueError, match="dxu"):
        barrier(dxu, poses)
    poses[0, 1] = bad
    with pytest.raises(ValueError, match="x"):
        barrier(np.zeros((2, 2)), poses)


@pytest.mark.parametrize("value", [1, "yes", None, np.bool_(True)])
def test_the_setting_is_validated(value):
    with pytest.raises(ValueError, match="separable"):
        SolverSettings(separable=value)


@pytest.mark.parametrize("method", ["scalar", "vectorised"])
def test_polygon_projection_and_multipliers_are_exact(method):
    rng = np.random.default_rng(3)
    r = 300
    normals = rng.normal(size=(r, 6, 2))
    hi = rng.uniform(0.05, 1.0, (r, 6))
    lo = -rng.uniform(0.05, 1.0, (r, 6))
    z = rng.uniform(-1.5, 1.5, (r, 2))
    z[:30] *= 0.01  # inside
    v, found, y = polygon_projection(z, normals, lo, hi, multipliers=True, method=method)
    plain, _ = polygon_projection(z, normals, lo, hi, method=method)
    assert found.all() and np.array_equal(v, plain)
    assert np.array_equal(v[:30], z[:30])  # a point inside stays itself, to the bit
    # stationarity v - z + N^T y = 0, signs, complementarity
    assert np.abs(v - z + np.einsum("rkj,rk->rj", normals, y)).max() < 1e-12
    rows = np.einsum("rkj,rj->rk", normals, v)
    assert (y[y > 0] >= 0).all() and np.abs(rows - hi)[y > 1e-12].max() < 1e-12
    assert np.abs(rows - lo)[y < -1e-12].max() < 1e-12
    tiers = np.count_nonzero(y, axis=1)
    assert set(tiers.tolist()) == {0, 1, 2}  # inside, on an edge, at a vertex
    for k in range(
        0, r, 5
    ):  # the projection and multipliers are daqp's (unique: at most 2 active rows)
        G = np.vstack((normals[k], -normals[k]))
        h = np.concatenate((hi[k], -lo[k]))
        sol = qpsolvers.solve_problem(qpsolvers.Problem(np.eye(2), -z[k], G, h), solver="daqp")
        assert np.abs(sol.z[:6] - sol.z[6:] - y[k]).max() < 1e-9
        assert np.abs(sol.x - v[k]).max() < 1e-9
    # an empty polygon (lower > upper on one row) is reported, the point returned unchanged
    lo[0, 0], hi[0, 0] = 0.5, 0.4
    v, found = polygon_projection(z[:1], normals[:1], lo[:1], hi[:1], method=method)
    assert not found[0] and np.array_equal(v[0], z[0])


def test_the_two_methods_agree():
    rng = np.random.default_rng(4)
    normals = rng.normal(size=(80, 6, 2))
    hi = rng.uniform(0.05, 1.0, (80, 6))
    lo = -rng.uniform(0.05, 1.0, (80, 6))
    z = rng.uniform(-1.5, 1.5, (80, 2))
    scalar = polygon_projection(z, normals, lo, hi, method="scalar")[0]
    vectorised = polygon_projection(z, normals, lo, hi, method="vectorised")[0]
    assert np.abs(scalar - vectorised).max() < 1e-12
    with pytest.raises(ValueError, match="method"):
        polygon_projection(z, normals, lo, hi, method="dense")
