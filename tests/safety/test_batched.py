"""The batched certificate: each group's answer is its own QP's optimum (daqp, own filter)."""

from __future__ import annotations

import numpy as np
import pytest
import qpsolvers

from safety import UnicycleBarrier, WheelLimits
from safety.batched import BatchedUnicycleBarrier
from safety.polygon import polygon_projection
from tests.safety._reference import wheel_qp_optimum

D = 0.03  # the Robotarium V2 projection distance (UnicycleBarrier's default)
LIMITS = np.array([0.126, 0.126, 0.126, 0.126, 0.12])  # pursuers, then the evader [m/s]


def _barrier(limits=LIMITS):
    return UnicycleBarrier(max_speed=limits, wheel_limits=WheelLimits())


def _exact(dxu, poses, limits=LIMITS):
    """One group's QP from the documented rows, solved by daqp: (v, omega) and point velocity."""
    return wheel_qp_optimum(dxu, poses, limits)


def _point_velocity(dxu, poses):
    c, s = np.cos(poses[2]), np.sin(poses[2])
    return np.vstack((c * dxu[0] - D * s * dxu[1], s * dxu[0] + D * c * dxu[1]))


def _states(rng, groups, n=5, spread=0.45):
    """Random poses 0.3-0.6 m apart (some pairs bind), near walls too, and wild commands."""
    poses = np.empty((groups, 3, n))
    for g in range(groups):
        while True:
            xy = rng.uniform([-1.5, -0.9], [1.5, 0.9], (n, 2)).T
            gaps = np.hypot(*(xy[:, :, None] - xy[:, None, :]))[np.triu_indices(n, 1)]
            if gaps.min() > 0.3 and gaps.min() < 0.3 + spread:
                break
        poses[g, :2] = xy
        poses[g, 2] = rng.uniform(-np.pi, np.pi, n)
    dxu = np.stack((rng.uniform(-0.3, 0.3, (groups, n)), rng.uniform(-6, 6, (groups, n))), 1)
    return dxu, poses


def test_polygon_projection_is_the_exact_projection():
    rng = np.random.default_rng(0)
    r = 400
    normals = rng.normal(size=(r, 6, 2))
    hi = rng.uniform(0.05, 1.0, (r, 6))
    lo = -rng.uniform(0.05, 1.0, (r, 6))
    z = rng.uniform(-1.5, 1.5, (r, 2))
    z[:50] *= 0.01  # inside
    v, found = polygon_projection(z, normals, lo, hi)
    assert found.all()
    for k in range(r):
        G = np.vstack((normals[k], -normals[k]))
        h = np.concatenate((hi[k], -lo[k]))
        x = qpsolvers.solve_qp(np.eye(2), -z[k], G, h, solver="daqp")
        assert np.abs(v[k] - x).max() < 1e-9
    assert np.array_equal(v[:50], z[:50])  # a point inside stays itself, to the bit
    # an empty polygon (lower > upper on one row) is reported, the point returned unchanged
    lo[0, 0], hi[0, 0] = 0.5, 0.4
    v, found = polygon_projection(z[:1], normals[:1], lo[:1], hi[:1])
    assert not found[0] and np.array_equal(v[0], z[0])


def test_each_group_gets_its_own_qps_optimum():
    rng = np.random.default_rng(1)
    groups = 12
    batched = BatchedUnicycleBarrier([_barrier() for _ in range(groups)])
    seen_separate = seen_batch = 0
    for _ in range(6):
        dxu, poses = _states(rng, groups)
        out = batched(dxu, poses)
        report = batched.last_report
        assert report is not None and out.shape == dxu.shape
        assert not report.fallback_used.any()
        assert np.array_equal(report.batch, ~report.separate)
        seen_separate += int(report.separate.sum())
        seen_batch += int(report.batch.sum())
        for g in range(groups):
            exact, u = _exact(dxu[g], poses[g])
            own = _barrier()(dxu[g], poses[g])
            assert np.abs(_point_velocity(out[g], poses[g]) - u).max() < 1e-6
            assert np.abs(out[g] - exact).max() < 1e-6
            assert np.abs(out[g] - own).max() < 1e-6
            assert report.max_violation[g] <= 1e-6
    assert seen_separate > 0 and seen_batch > seen_separate  # both paths were exercised


def test_a_feasible_nominal_is_returned_bit_for_bit_and_a_binding_pair_goes_to_its_own_filter():
    poses = np.array(
        [
            [[-1.0, -0.5, 0.0, 0.5, 1.0], [0.0, 0.0, 0.0, 0.0, 0.0], [0.0, 0.3, 0.6, 0.9, 1.2]],
            # robots 0 and 1 0.25 m apart, driving at each other: the pair row binds
            [[-0.125, 0.125, 0.8, 0.8, -0.8], [0.0, 0.0, 0.5, -0.5, 0.5], [0.0, np.pi, 0, 0, 0]],
        ]
    )
    dxu = np.array(
        [
            [[0.05, 0.02, 0.0, -0.03, 0.01], [0.1, -0.2, 0.0, 0.3, 0.0]],
            [[0.1, 0.1, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0, 0.0]],
        ]
    )
    batched = BatchedUnicycleBarrier([_barrier(), _barrier()])
    out = batched(dxu, poses)
    report = batched.last_report
    assert np.array_equal(out[0], dxu[0]) and report.batch[0] and report.max_correction[0] == 0
    assert report.separate[1] and not report.batch[1]
    exact, _ = _exact(dxu[1], poses[1])
    assert np.abs(out[1] - exact).max() < 1e-6
    assert out[1, 0, 0] < 0.1 and out[1, 0, 1] < 0.1  # slowed down before the collision


def test_without_boundary_or_wheel_rows_each_group_is_its_own_filter():
    rng = np.random.default_rng(4)
    for kwargs in ({"boundary": None, "wheel_limits": WheelLimits()}, {"max_speed": 0.15}):
        batched = BatchedUnicycleBarrier([UnicycleBarrier(**kwargs) for _ in range(6)])
        for _ in range(4):
            dxu, poses = _states(rng, 6)
            out = batched(dxu, poses)
            for g in range(6):
                own = UnicycleBarrier(**kwargs)(dxu[g], poses[g])
                assert np.abs(out[g] - own).max() < 1e-6


def test_an_infeasible_group_gets_its_own_filters_fallback():
    # robot 0 of group 1 is 0.1 m beyond the wall: its boundary row asks for more than its
    # speed octagon allows (an empty polygon); its own filter's relaxed QP answers
    dxu, poses = _states(np.random.default_rng(3), 2)
    poses[1, :, 0] = (1.7, 0.0, 0.0)
    poses[1, 0, 1:] = np.minimum(poses[1, 0, 1:], 1.2)
    batched = BatchedUnicycleBarrier([_barrier(), _barrier()])
    out = batched(dxu, poses)
    report = batched.last_report
    assert report.separate[1] and report.fallback_used[1] and not report.fallback_used[0]
    own = _barrier()
    assert np.abs(out[1] - own(dxu[1], poses[1])).max() < 1e-6
    assert own.last_report.fallback_used
    assert np.isfinite(out).all()


def test_bad_barriers_and_inputs_are_refused_by_name():
    with pytest.raises(ValueError, match="barriers"):
        BatchedUnicycleBarrier([])
    with pytest.raises(ValueError, match="barriers"):
        BatchedUnicycleBarrier([_barrier(), UnicycleBarrier()])
    for mode in ("prescale", "both"):  # a prescaled nominal is not supported
        with pytest.raises(ValueError, match="octagon"):
            BatchedUnicycleBarrier([UnicycleBarrier(speed_limit=mode)])
    batched = BatchedUnicycleBarrier([_barrier(), _barrier()])
    dxu, poses = _states(np.random.default_rng(2), 2)
    with pytest.raises(ValueError, match="dxu"):
        batched(dxu[:1], poses)
    with pytest.raises(ValueError, match="x must"):
        batched(dxu, poses[:, :2])
    bad = dxu.copy()
    bad[0, 0, 0] = np.nan
    with pytest.raises(ValueError, match="finite"):
        batched(bad, poses)
    with pytest.raises(ValueError, match="max_speed"):  # 4 robots against 5 limits
        batched(dxu[:, :, :4], poses[:, :, :4])
