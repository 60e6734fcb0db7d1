"""Closed loop through UnicycleBarrier with the Robotarium v2 step semantics.

The simulator step is written here as rps V2.0.0 steps (docs/safety.md, docs/mpc.md; the
arena lives in gutopt, which the safety tests must not import): wheel thresholding at
12.5 rad/s with r = 0.016 m and L = 0.11 m, forward Euler with the old heading, heading
wrap.
"""

from __future__ import annotations

import numpy as np
import pytest

from safety import Fallback, UnicycleBarrier, WheelLimits, projection_points, si_to_uni
from tests.safety._reference import wheel_speeds_reference

DT, WHEEL_R, BASE_L, WHEEL_MAX = 0.033, 0.016, 0.11, 12.5
DIAMETER = 0.11
ARENA = (-1.6, 1.6, -1.0, 1.0)
STEPS = 3000


def v2_step(poses, dxu):
    """One Robotarium v2 step: wheel thresholding, Euler with the old heading, wrap."""
    v, w = dxu
    left = np.clip((2 * v - BASE_L * w) / (2 * WHEEL_R), -WHEEL_MAX, WHEEL_MAX)
    right = np.clip((2 * v + BASE_L * w) / (2 * WHEEL_R), -WHEEL_MAX, WHEEL_MAX)
    v = WHEEL_R * (left + right) / 2
    w = WHEEL_R * (right - left) / BASE_L
    th = poses[2]
    new_th = th + DT * w
    return np.vstack(
        [
            poses[0] + DT * v * np.cos(th),
            poses[1] + DT * v * np.sin(th),
            np.arctan2(np.sin(new_th), np.cos(new_th)),
        ]
    )


def run(poses, goal_at, barrier, steps=STEPS):
    d = barrier.projection_distance
    n = poses.shape[1]
    iu = np.triu_indices(n, 1)
    min_dist, worst_out, fallbacks, max_wheel = np.inf, -np.inf, 0, 0.0
    for t in range(steps):
        dxi = goal_at(t) - projection_points(poses, d)
        speed = np.linalg.norm(dxi, axis=0)
        dxi *= np.minimum(1.0, 0.2 / np.maximum(speed, 1e-12))
        safe = barrier(si_to_uni(dxi, poses, d), poses)
        fallbacks += barrier.last_report.fallback is not Fallback.NONE
        max_wheel = max(max_wheel, np.abs(wheel_speeds_reference(safe, WHEEL_R, BASE_L)).max())
        poses = v2_step(poses, safe)
        gaps = np.linalg.norm(poses[:2, :, None] - poses[:2, None, :], axis=0)[iu]
        min_dist = min(min_dist, gaps.min())
        outside = np.maximum(np.abs(poses[0]) - ARENA[1], np.abs(poses[1]) - ARENA[3]).max()
        worst_out = max(worst_out, outside)
    return poses, min_dist, worst_out, fallbacks, max_wheel


def _antipodal(n=20):
    ang = np.linspace(0, 2 * np.pi, n, endpoint=False)
    start = 0.85 * np.vstack([np.cos(ang), np.sin(ang)])
    return np.vstack([start, ang + np.pi]), start


def test_twenty_robots_swap_to_antipodal_points():
    poses, start = _antipodal()
    goals = -start
    final, min_dist, worst_out, fallbacks, max_wheel = run(
        poses, lambda t: goals, UnicycleBarrier()
    )
    print(
        f"\nantipodal swap: minimum centre distance {min_dist:.4f} m, fallbacks {fallbacks}, "
        f"largest commanded wheel speed {max_wheel:.2f} rad/s (thresholded by the step)"
    )
    assert min_dist >= DIAMETER
    assert worst_out <= 0.0
    # the swap makes progress (the filter does not just freeze everybody)
    travelled = np.linalg.norm(final[:2] - start, axis=0)
    assert np.median(travelled) > 0.5


def test_twenty_robots_random_goals_redrawn_every_200_steps():
    n = 20
    rng = np.random.default_rng(42)
    poses = np.zeros((3, n))
    placed = 0
    while placed < n:
        p = rng.uniform([-1.4, -0.8], [1.4, 0.8])
        if placed == 0 or np.linalg.norm(poses[:2, :placed] - p[:, None], axis=0).min() > 0.3:
            poses[:, placed] = [p[0], p[1], rng.uniform(-np.pi, np.pi)]
            placed += 1
    goals = {}

    def goal_at(t):
        if t % 200 == 0:
            goals["now"] = rng.uniform([-1.5, -0.9], [1.5, 0.9], size=(n, 2)).T
        return goals["now"]

    _, min_dist, worst_out, fallbacks, _ = run(poses, goal_at, UnicycleBarrier())
    print(f"\nrandom goals: minimum centre distance {min_dist:.4f} m, fallbacks {fallbacks}")
    assert min_dist >= DIAMETER
    assert worst_out <= 0.0


def test_wheel_limits_make_every_command_executable_in_the_swap():
    """With the wheel rows the simulator's thresholding never acts: zero actuator-limit
    violations, and the safety guarantee holds for the motion the robots really make."""
    poses, start = _antipodal()
    goals = -start
    barrier = UnicycleBarrier(wheel_limits=WheelLimits(WHEEL_R, BASE_L, WHEEL_MAX))
    final, min_dist, worst_out, fallbacks, max_wheel = run(poses, lambda t: goals, barrier)
    print(
        f"\nantipodal swap with wheel rows: minimum centre distance {min_dist:.4f} m, "
        f"fallbacks {fallbacks}, largest commanded wheel speed {max_wheel:.6f} rad/s"
    )
    assert max_wheel <= WHEEL_MAX  # strict, as the Robotarium's actuator check
    assert min_dist >= DIAMETER
    assert worst_out <= 0.0
    assert fallbacks == 0
    assert np.median(np.linalg.norm(final[:2] - start, axis=0)) > 0.5


@pytest.mark.parametrize("limits", [[0.2, 0.2, 0.3], [0.1, 0.2, 0.3]])
def test_heterogeneous_speed_limits_hold_in_closed_loop(limits):
    poses = np.array([[-1.0, 1.0, 0.0], [0.0, 0.0, 0.6], [0.0, np.pi, -np.pi / 2]])
    goals = np.array([[1.0, -1.0, 0.0], [0.0, 0.0, -0.6]])
    barrier = UnicycleBarrier(max_speed=limits)
    d = barrier.projection_distance
    for _ in range(300):
        dxi = 2.0 * (goals - projection_points(poses, d))  # deliberately too fast
        safe = barrier(si_to_uni(dxi, poses, d), poses)
        point_speed = np.linalg.norm(
            np.vstack(
                [
                    safe[0] * np.cos(poses[2]) - d * np.sin(poses[2]) * safe[1],
                    safe[0] * np.sin(poses[2]) + d * np.cos(poses[2]) * safe[1],
                ]
            ),
            axis=0,
        )
        assert np.all(point_speed <= np.array(limits) + 1e-9)
        assert np.all(np.abs(safe[0]) <= np.array(limits) + 1e-9)
        poses = v2_step(poses, safe)
