"""Wheel-speed rows of UnicycleBarrier: exact optimum, executable commands, fallbacks, API."""

from __future__ import annotations

import numpy as np
import pytest

from safety import (
    Fallback,
    QPStatus,
    SolverSettings,
    UnicycleBarrier,
    WheelLimits,
    wheel_speeds,
)
from safety import robotarium as rb
from tests.safety._reference import (
    ARENA,
    max_violation,
    prescale,
    random_nominal,
    random_points,
    reference_solve,
    robotarium_rows,
    wheel_rows,
    wheel_speeds_reference,
)

D, GAMMA, DS_POINTS, PHI_MAX = 0.03, 150.0, 0.12 + 2 * 0.03, 12.5


def _to_point(dxu, poses, d=D):
    c, s = np.cos(poses[2]), np.sin(poses[2])
    v, w = dxu
    return np.vstack([c * v - d * s * w, s * v + d * c * w])


def _to_unicycle(u, poses, d=D):
    c, s = np.cos(poses[2]), np.sin(poses[2])
    return np.vstack([c * u[0] + s * u[1], (-s * u[0] + c * u[1]) / d])


def _case(rng, n, kind):
    """Poses whose projection points are spread or packed, and a nominal that is often both
    unsafe (biased inward) and outside the wheel polytope (random extra turning)."""
    p = random_points(rng, n, DS_POINTS, kind)
    th = rng.uniform(-np.pi, np.pi, n)
    poses = np.vstack([p - D * np.vstack([np.cos(th), np.sin(th)]), th])
    dxu = _to_unicycle(random_nominal(rng, p, speed=0.3), poses)
    dxu[1] += rng.uniform(-4.0, 4.0, n)
    return poses, p, dxu


def _reference(poses, p, dxu, wheels=True):
    n = poses.shape[1]
    A, b = robotarium_rows(p, DS_POINTS, GAMMA, ARENA, np.full(n, 0.2))
    if wheels:
        Aw, bw = wheel_rows(poses, D)
        A, b = np.vstack([A, Aw]), np.concatenate([b, bw])
    return A, b, reference_solve(_to_point(dxu, poses), A, b)


@pytest.mark.parametrize("solver", ["osqp", "daqp"])
def test_optimum_with_wheel_rows_matches_an_independent_solver(solver):
    import qpsolvers

    assert solver == "osqp" or solver in qpsolvers.available_solvers, f"{solver}: '.[dev]'"
    rng = np.random.default_rng(20250601)
    barrier = UnicycleBarrier(wheel_limits=WheelLimits(), solver=solver)
    worst, wheel_bound_rows, changed = 0.0, 0, 0
    counts = (2, 5, 20, 50) if solver == "osqp" else (2, 5, 20)
    for n in counts:
        for k in range(15):
            poses, p, dxu = _case(rng, n, "cluster" if k % 2 else "spread")
            out = barrier(dxu, poses)
            report = barrier.last_report
            assert report.fallback is Fallback.NONE
            assert report.num_wheel_rows == 2 * n
            A, b, ref = _reference(poses, p, dxu)
            u = _to_point(out, poses)
            assert max_violation(A, b, u) <= 1e-6
            # strict: the tightened rows keep rounding inside the limit (Robotarium counts >)
            assert np.abs(wheel_speeds_reference(out)).max() <= PHI_MAX
            dev = np.abs(u - ref).max()
            assert dev <= 1e-4
            # (v, omega) = point velocity mapped back: omega amplifies errors by 1/d
            assert np.abs(out - _to_unicycle(ref, poses)).max() <= 1e-4 / D
            worst = max(worst, dev)
            at_limit = np.abs(wheel_speeds_reference(_to_unicycle(ref, poses))) > PHI_MAX - 1e-5
            wheel_bound_rows += int(at_limit.sum())
            _, _, without = _reference(poses, p, dxu, wheels=False)
            changed += np.abs(without - ref).max() > 1e-3
    # The wheel rows must really bind, otherwise the test proves nothing.
    assert wheel_bound_rows > 100
    assert changed > len(counts) * 15 // 2
    print(
        f"\n{solver}: max deviation from clarabel with wheel rows {worst:.1e}; "
        f"{wheel_bound_rows} wheel speeds at the limit, {changed} answers moved by them"
    )


def test_wheel_rows_alone_with_prescale_and_no_boundary():
    # Layout variant: pair rows then wheel rows only (no axis or octagon rows).
    rng = np.random.default_rng(3)
    barrier = UnicycleBarrier(wheel_limits=WheelLimits(), speed_limit="prescale", boundary=None)
    for k in range(12):
        n = (2, 6, 12)[k % 3]
        poses, p, dxu = _case(rng, n, "cluster")
        out = barrier(dxu, poses)
        r = barrier.last_report
        assert r.fallback is Fallback.NONE
        assert r.num_rows == r.num_pairs_kept + 2 * n
        u_nom = prescale(_to_point(dxu, poses), np.full(n, 0.2))
        A, b = robotarium_rows(p, DS_POINTS, GAMMA, None)
        Aw, bw = wheel_rows(poses, D)
        A, b = np.vstack([A, Aw]), np.concatenate([b, bw])
        u = _to_point(out, poses)
        assert max_violation(A, b, u) <= 1e-6
        assert np.abs(u - reference_solve(u_nom, A, b)).max() <= 1e-4


def test_safe_command_inside_the_polytope_passes_unchanged():
    poses = np.array([[-1.0, 0.0, 1.0], [0.0, 0.5, -0.5], [0.3, -2.0, 3.0]])
    dxu = np.array([[0.1, -0.05, 0.12], [1.0, -0.5, 0.0]])
    assert np.abs(wheel_speeds_reference(dxu)).max() < PHI_MAX
    barrier = UnicycleBarrier(wheel_limits=WheelLimits())
    out = barrier(dxu, poses)
    r = barrier.last_report
    assert np.array_equal(out, dxu)
    assert r.iterations == 0 and r.status is QPStatus.SOLVED and r.max_correction == 0.0
    assert r.num_pairs_kept == 0
    assert r.num_wheel_rows == 6
    assert r.num_rows == 4 * 3 + 6  # axis and diagonal rows, then the two wheel rows each


def test_safe_but_unexecutable_command_is_projected_onto_the_polytope():
    # Far from everything and slow enough for the octagon, but the turn needs
    # phi_R = (0.2 + 0.33) / 0.032 = 16.6 rad/s: only the wheel rows bind.
    poses = np.array([[0.0], [0.0], [0.4]])
    dxu = np.array([[0.1], [3.0]])
    plain = UnicycleBarrier()
    assert np.array_equal(plain(dxu, poses), dxu)
    barrier = UnicycleBarrier(wheel_limits=WheelLimits())
    out = barrier(dxu, poses)
    phi = wheel_speeds_reference(out)
    assert np.isclose(np.abs(phi).max(), PHI_MAX, atol=1e-9)
    assert barrier.last_report.num_active == 1
    A, b = wheel_rows(poses, D)
    ref = reference_solve(_to_point(dxu, poses), A, b)
    assert np.abs(_to_point(out, poses) - ref).max() <= 1e-6


def test_history_and_pruning_do_not_change_the_answer_with_wheel_rows():
    rng = np.random.default_rng(12)
    poses, _, _ = _case(rng, 15, "cluster")
    goals = random_points(rng, 15, DS_POINTS, "spread")
    persistent = UnicycleBarrier(wheel_limits=WheelLimits())
    unpruned = UnicycleBarrier(
        wheel_limits=WheelLimits(), solver_settings=SolverSettings(prune_pairs=False)
    )
    rebuilt = 0
    for t in range(150):
        c, s = np.cos(poses[2]), np.sin(poses[2])
        u = goals - (poses[:2] + D * np.vstack([c, s]))
        dxu = _to_unicycle(u, poses)
        out = persistent(dxu, poses)
        rebuilt += persistent.last_report.workspace_rebuilt
        if t % 10 == 9:
            fresh = UnicycleBarrier(wheel_limits=WheelLimits())(dxu, poses)
            assert np.abs(out - fresh).max() <= 1e-6
            assert np.abs(out - unpruned(dxu, poses)).max() <= 1e-6
        poses = poses + 0.033 * np.vstack([out[0] * c, out[0] * s, out[1]])
    assert rebuilt > 1  # the kept pair set changed: dual warm starts were mapped


def test_relaxed_fallback_keeps_the_wheel_rows_hard():
    # Robot outside the box: infeasible, relaxed; the answer must still be executable.
    poses = np.array([[1.9, 0.0], [0.0, 0.0], [np.pi / 2, 0.0]])
    dxu = np.array([[0.2, 0.2], [4.0, -4.0]])
    for refine in ("daqp", None):
        barrier = UnicycleBarrier(
            wheel_limits=WheelLimits(), solver_settings=SolverSettings(refine_solver=refine)
        )
        out = barrier(dxu, poses)
        r = barrier.last_report
        assert r.status is QPStatus.INFEASIBLE and r.fallback is Fallback.RELAXED
        assert np.abs(wheel_speeds_reference(out)).max() <= PHI_MAX + 1e-4
        if refine is not None:
            assert np.abs(wheel_speeds_reference(out)).max() <= PHI_MAX + 1e-6
        # it turns back towards the arena (heading +y, the wall is at +x: turn left)
        assert out[1, 0] > 1.0


def test_wheel_speeds_and_limits():
    w = WheelLimits()
    assert np.isclose(w.max_linear_speed, 0.2) and np.isclose(w.max_angular_speed, 0.4 / 0.11)
    dxu = np.array([[0.1, -0.2, 0.0], [1.0, 0.5, 3.0]])
    assert np.allclose(wheel_speeds(dxu, w), wheel_speeds_reference(dxu))
    custom = WheelLimits(wheel_radius=0.02, base_length=0.105, max_wheel_speed=10.0)
    assert np.allclose(wheel_speeds(dxu, custom), wheel_speeds_reference(dxu, 0.02, 0.105))


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"wheel_radius": 0.0}, "wheel_radius"),
        ({"base_length": -0.1}, "base_length"),
        ({"max_wheel_speed": np.inf}, "max_wheel_speed"),
        ({"max_wheel_speed": "fast"}, "max_wheel_speed"),
    ],
)
def test_invalid_wheel_limits_raise(kwargs, message):
    with pytest.raises(ValueError, match=message):
        WheelLimits(**kwargs)


def test_invalid_wheel_arguments_raise():
    with pytest.raises(ValueError, match="wheel_limits must be a WheelLimits"):
        UnicycleBarrier(wheel_limits=12.5)
    with pytest.raises(ValueError, match="wheels must be a WheelLimits"):
        wheel_speeds(np.zeros((2, 1)), 12.5)
    with pytest.raises(ValueError, match="dxu must be a 2xN"):
        wheel_speeds(np.zeros(3), WheelLimits())


def test_robotarium_drop_ins_have_no_wheel_rows():
    for f in (
        rb.create_uni_barrier_certificate_with_boundary(),
        rb.create_unicycle_barrier_certificate_with_boundary(),
    ):
        assert f.wheel_limits is None
        f(np.array([[0.1, 0.1], [0.0, 0.0]]), np.array([[0.0, 0.5], [0.0, 0.0], [0.0, 0.0]]))
        assert f.last_report.num_wheel_rows == 0
