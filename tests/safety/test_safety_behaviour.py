"""Qualitative guarantees: pass-through, separation of overlapping robots, lone robots,
per-robot speed limits, robot-count changes."""

from __future__ import annotations

import numpy as np
import pytest

from safety import Fallback, QPStatus, SingleIntegratorBarrier, UnicycleBarrier, projection_points
from tests.safety._reference import ARENA, reference_solve, robotarium_rows


def test_safe_nominal_passes_through_unchanged():
    pts = np.array([[-1.0, 0.0, 1.0], [0.0, 0.5, -0.5]])
    dx = np.array([[0.1, 0.05, -0.1], [0.0, -0.1, 0.1]])
    for mode in ("prescale", "octagon"):
        barrier = SingleIntegratorBarrier(speed_limit=mode)
        out = barrier(dx, pts)
        assert np.array_equal(out, dx)
        assert barrier.last_report.max_correction == 0.0
        assert barrier.last_report.iterations == 0
        assert barrier.last_report.status is QPStatus.SOLVED


def test_inputs_are_not_modified():
    pts = np.array([[0.0, 0.2], [0.0, 0.0]])
    dx = np.array([[1.0, -1.0], [0.0, 0.0]])
    keep_dx, keep_pts = dx.copy(), pts.copy()
    SingleIntegratorBarrier()(dx, pts)
    assert np.array_equal(dx, keep_dx) and np.array_equal(pts, keep_pts)


def test_prescale_scales_each_robot_to_its_own_limit():
    pts = np.array([[-1.0, 1.0], [0.0, 0.0]])
    dx = np.array([[0.0, 0.0], [0.5, -0.5]])
    barrier = SingleIntegratorBarrier(max_speed=[0.1, 0.3], speed_limit="prescale")
    out = barrier(dx, pts)
    assert np.allclose(out, [[0.0, 0.0], [0.1, -0.3]])


@pytest.mark.parametrize("mode", ["octagon", "both"])
def test_octagon_never_exceeds_a_robots_own_limit(mode):
    rng = np.random.default_rng(4)
    n = 12
    limits = rng.uniform(0.05, 0.35, size=n)
    barrier = SingleIntegratorBarrier(max_speed=limits, speed_limit=mode, boundary=None)
    for _ in range(20):
        pts = rng.uniform([-1.4, -0.8], [1.4, 0.8], size=(n, 2)).T
        dx = rng.normal(scale=0.5, size=(2, n))
        out = barrier(dx, pts)
        assert np.all(np.linalg.norm(out, axis=0) <= limits + 1e-9)
    # the fast robot really is allowed to go faster than the slow ones
    fast = int(np.argmax(limits))
    pts = np.array([[3.0 * k for k in range(n)], [0.0] * n])
    out = barrier(np.tile([[1.0], [0.0]], n), pts)
    assert np.linalg.norm(out[:, fast]) > limits.min() + 0.1


def test_overlapping_pair_is_pushed_apart_not_frozen():
    ds, gamma = 0.17, 100.0
    pts = np.array([[0.0, 0.1], [0.0, 0.0]])  # 0.1 m apart, inside Ds
    barrier = SingleIntegratorBarrier(safety_radius=ds, barrier_gain=gamma)
    dist = [0.1]
    toward = np.array([[0.1, -0.1], [0.0, 0.0]])  # the nominal even pushes them together
    for _ in range(300):
        out = barrier(toward, pts)
        assert barrier.last_report.fallback is Fallback.NONE
        pts = pts + 0.033 * out
        dist.append(float(np.linalg.norm(pts[:, 0] - pts[:, 1])))
    assert np.all(np.diff(dist) > 0)
    # h' >= -gamma h^3 integrates to h(t) >= h0 / sqrt(1 + 2 gamma h0^2 t) (Euler: about it)
    h0, t = 0.1**2 - ds**2, 300 * 0.033
    bound = np.sqrt(ds**2 + h0 / np.sqrt(1 + 2 * gamma * h0**2 * t))
    assert dist[-1] >= bound - 1e-3
    assert dist[-1] > 0.11


def test_lone_robot_keeps_boundary_protection():
    for mode in ("prescale", "octagon"):
        barrier = SingleIntegratorBarrier(speed_limit=mode)
        pts = np.array([[1.3], [0.0]])
        for _ in range(400):
            out = barrier(np.array([[0.2], [0.0]]), pts)  # driving into the right wall
            pts = pts + 0.033 * out
        assert barrier.last_report.num_rows >= 2
        assert pts[0, 0] <= ARENA[1] - 0.17 / 2 + 1e-6
        assert pts[0, 0] > 1.45  # it did approach the wall


def test_lone_unicycle_keeps_boundary_protection():
    barrier = UnicycleBarrier()
    pose = np.array([[1.2], [0.0], [0.0]])
    for _ in range(400):
        u = barrier(np.array([[0.2], [0.0]]), pose)
        th = pose[2, 0]
        pose = pose + 0.033 * np.array([[u[0, 0] * np.cos(th)], [u[0, 0] * np.sin(th)], [u[1, 0]]])
    assert projection_points(pose, 0.03)[0, 0] <= 1.6 - 0.09 + 1e-6


def test_robot_count_change_rebuilds_transparently():
    barrier = SingleIntegratorBarrier()
    rng = np.random.default_rng(0)
    for n in (3, 7, 3, 1, 0, 4):
        pts = np.vstack([np.linspace(-1.2, 1.2, max(n, 1))[:n], rng.uniform(-0.5, 0.5, n)])
        dx = rng.normal(scale=0.2, size=(2, n))
        out = barrier(dx, pts)
        assert out.shape == (2, n)
        assert barrier.last_report.num_robots == n
        if n:
            A, b = robotarium_rows(pts, 0.17, 100.0, ARENA)
            limits = np.full(n, 0.2)
            scaled = dx * np.minimum(1, limits / np.linalg.norm(dx, axis=0))
            assert np.abs(out - reference_solve(scaled, A, b)).max() <= 1e-4


def test_pinned_robot_count_raises_on_change():
    barrier = SingleIntegratorBarrier(num_robots=3)
    barrier(np.zeros((2, 3)), np.array([[0.0, 0.5, 1.0], [0.0, 0.0, 0.0]]))
    with pytest.raises(ValueError, match="pinned"):
        barrier(np.zeros((2, 2)), np.array([[0.0, 0.5], [0.0, 0.0]]))


def test_report_counts_rows_and_active_constraints():
    pts = np.array([[0.0, 0.25], [0.0, 0.0]])
    barrier = SingleIntegratorBarrier(speed_limit="octagon")
    out = barrier(np.array([[0.2, -0.2], [0.0, 0.0]]), pts)
    r = barrier.last_report
    assert r.num_rows == 1 + 4 * 2  # one pair, two axis and two diagonal rows per robot
    assert r.num_active == 1
    assert r.fallback is Fallback.NONE and not r.fallback_used
    assert np.isclose(r.max_correction, np.linalg.norm(out[:, 0] - [0.2, 0.0]))
    assert 0 < r.solve_time <= r.total_time
