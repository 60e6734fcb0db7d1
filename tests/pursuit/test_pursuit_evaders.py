"""Evader policies: speed limits, reproducibility, and what each approach does."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from gutopt.constants import DT
from gutopt.geometry import ARENA
from gutopt.pursuit import (
    EvaderMode,
    EvaderPolicy,
    EvaderSettings,
    InfiltrateSettings,
    PerturbationSettings,
    RandomWaypointEvader,
    RandomWaypointSettings,
    ReactiveEvader,
    SwitchingEvader,
)
from gutopt.pursuit.evaders import (
    AUTHORS_WAYPOINT_SETTINGS,
    escape_direction,
    infiltrate_direction,
    slide_off_walls,
    widest_gap_direction,
)


def _run(policy, seed, steps=300, start=(0.3, -0.2), chase=True):
    """Move the evader kinematically; the pursuers close in on it at 0.1 m/s."""
    rng = np.random.default_rng(seed)
    e = np.array([*start, 0.0])
    pursuers = np.array([[-1.4, 0.0, 1.4], [-0.8, 0.8, -0.8], [0.0, 0.0, 0.0]])
    traj, speeds, modes = [], [], []
    for k in range(steps):
        v = policy.velocity(e, pursuers, k * DT, ARENA, rng)
        speeds.append(math.hypot(*v))
        modes.append(policy.mode)
        e[:2] = ARENA.clip(e[:2] + DT * v)
        if chase:
            d = e[:2, None] - pursuers[:2]
            pursuers[:2] += DT * 0.1 * d / np.maximum(np.hypot(*d), 1e-9)
        traj.append(e[:2].copy())
    return np.array(traj), np.array(speeds), modes


def _policies(speed=0.12):
    s = EvaderSettings(speed=speed)
    return [
        ReactiveEvader("infiltrate", "change_direction", s),
        ReactiveEvader("infiltrate", "change_speed", s),
        ReactiveEvader("escape", "change_direction", s),
        ReactiveEvader("escape", "change_speed", s),
        SwitchingEvader(EvaderSettings(speed=speed, switch_rate=1.0)),
        RandomWaypointEvader(RandomWaypointSettings(speed=speed)),
    ]


@pytest.mark.parametrize("index", range(6))
def test_speed_limit_and_same_seed_same_trajectory(index):
    a = _policies()[index]
    assert isinstance(a, EvaderPolicy)
    traj1, speeds, _ = _run(a, seed=4)
    assert speeds.max() <= 0.12 + 1e-12
    assert speeds.max() > 0.05  # it does move
    a.reset()
    traj2, _, _ = _run(a, seed=4)
    np.testing.assert_array_equal(traj1, traj2)
    b = _policies()[index]
    traj3, _, _ = _run(b, seed=5)
    assert not np.array_equal(traj1, traj3)


def test_slower_top_speed_is_respected():
    for policy in _policies(speed=0.05):
        _, speeds, _ = _run(policy, seed=1, steps=150)
        assert speeds.max() <= 0.05 + 1e-12


def test_switching_evader_changes_mode_at_random_times_and_exposes_it():
    policy = SwitchingEvader(EvaderSettings(switch_rate=0.5))
    _, _, modes = _run(policy, seed=8, steps=1500)  # about 50 s: ~25 switches expected
    changes = sum(m1 != m2 for m1, m2 in itertools.pairwise(modes))
    assert 8 <= changes <= 60
    assert {(m.approach, m.perturbation) for m in modes} == {
        ("infiltrate", "change_direction"),
        ("infiltrate", "change_speed"),
        ("escape", "change_direction"),
        ("escape", "change_speed"),
    }
    fixed = SwitchingEvader(
        EvaderSettings(switch_rate=0.0), initial_mode=EvaderMode("escape", "change_speed")
    )
    _, _, modes = _run(fixed, seed=8, steps=100)
    assert set(modes) == {EvaderMode("escape", "change_speed")}


def test_change_speed_draws_factors_in_range_and_change_direction_keeps_speed():
    pert = PerturbationSettings(speed_rate=2.0, min_speed_factor=0.4, direction_rate=2.0)
    s = EvaderSettings(perturbation=pert)
    _, speeds, _ = _run(ReactiveEvader("escape", "change_speed", s), seed=3, steps=600)
    inside = speeds[speeds > 1e-9]
    assert inside.min() >= 0.4 * 0.12 - 1e-12 and np.ptp(inside) > 0.03
    # change_direction only rotates; away from walls the speed stays at the top speed.
    e = ReactiveEvader("escape", "change_direction", s)
    rng = np.random.default_rng(0)
    far = np.array([[1.5], [0.9], [0.0]])
    v = [e.velocity((0.0, 0.0, 0.0), far, k * DT, ARENA, rng) for k in range(100)]
    np.testing.assert_allclose(np.hypot(*np.array(v).T), 0.12)


def test_escape_runs_away_and_does_not_pin_itself_in_a_corner():
    u = escape_direction((0.0, 0.0), np.array([[-0.5], [0.0]]), ARENA, 0.12)
    assert u[0] > 0.99  # straight away from a single pursuer in the open
    # In the top-right corner with the pursuer coming from the centre, it slides out along a
    # wall instead of pushing into the corner.
    corner = np.array([1.48, 0.88])
    u = escape_direction(corner, np.array([[0.9], [0.4]]), ARENA, 0.12)
    assert not (u[0] > 0.3 and u[1] > 0.3)
    policy = ReactiveEvader("escape", "change_speed", EvaderSettings())
    traj, _, _ = _run(policy, seed=0, steps=200, start=(1.5, 0.9), chase=False)
    assert np.min(np.abs(traj[-1] - [1.6, 1.0])) > 0.15  # it left the corner region


def test_infiltrate_heads_for_the_goal_through_the_gap():
    e = np.array([0.0, 0.0])
    goal = np.array([1.0, 0.0])
    # A wall of pursuers ahead with a gap at +-45 deg around the goal bearing.
    p = np.array([[0.3, 0.3, -0.5], [0.3, -0.3, 0.0]])
    u = infiltrate_direction(e, p, goal, InfiltrateSettings(gap_clearance=0.1))
    assert u[0] > 0.99  # the goal bearing lies in the wide gap: head straight for it
    # A pursuer right on the goal bearing: the evader veers by the clearance angle.
    p2 = np.array([[0.4, -0.5], [0.0, 0.0]])
    u2 = infiltrate_direction(e, p2, goal, InfiltrateSettings(gap_clearance=0.3))
    assert math.isclose(abs(math.atan2(u2[1], u2[0])), 0.3, abs_tol=1e-12)
    # Goal gap too narrow: through the middle of the widest gap instead.
    p3 = np.array([[0.5, 0.5, -0.5], [0.05, -0.05, 0.0]])
    u3 = infiltrate_direction(e, p3, goal, InfiltrateSettings())
    np.testing.assert_allclose(u3, widest_gap_direction(e, p3))
    assert abs(u3[1]) > 0.99  # two equal side gaps of ~174 deg: it slips out sideways
    # Nobody within range: straight to the goal.
    u4 = infiltrate_direction(e, np.array([[5.0], [5.0]]), goal, InfiltrateSettings())
    np.testing.assert_allclose(u4, [1.0, 0.0])
    # The fixed-goal policy reaches its goal when nobody is in the way.
    policy = ReactiveEvader(
        "infiltrate", "change_speed", EvaderSettings(infiltrate=InfiltrateSettings(goal=(1.0, 0.5)))
    )
    rng = np.random.default_rng(0)
    x = np.array([-1.0, -0.5, 0.0])
    far = np.array([[-1.5], [0.9], [0.0]])
    for k in range(1500):
        x[:2] += DT * policy.velocity(x, far, k * DT, ARENA, rng)
    assert np.hypot(*(x[:2] - [1.0, 0.5])) < 0.05


def test_wall_slide_removes_the_outward_component():
    inner_edge = np.array([1.5, 0.0])  # on the 0.1 m margin of the right wall
    u = slide_off_walls(inner_edge, np.array([math.sqrt(0.5), math.sqrt(0.5)]), ARENA, 0.1, 0.3)
    np.testing.assert_allclose(u, [0.0, 1.0], atol=1e-12)
    u = slide_off_walls(inner_edge, np.array([1.0, 0.0]), ARENA, 0.1, 0.3)
    assert u[0] < 0.0  # straight into the wall: pushed back inside
    u = slide_off_walls(np.zeros(2), np.array([1.0, 0.0]), ARENA, 0.1, 0.3)
    np.testing.assert_allclose(u, [1.0, 0.0])


def test_random_waypoint_evader_matches_the_original_cadence_inside_the_arena():
    policy = RandomWaypointEvader()
    rng = np.random.default_rng(6)
    e = np.array([0.0, 0.0, 0.0])
    waypoints = []
    for k in range(200):
        policy.velocity(e, np.zeros((3, 0)), k * DT, ARENA, rng)
        waypoints.append(policy.waypoint)
    changes = [k for k in range(1, 200) if not np.array_equal(waypoints[k], waypoints[k - 1])]
    assert changes == list(range(20, 200, 20))
    w = np.array(waypoints)
    assert np.all(np.abs(w[:, 0]) <= 1.4) and np.all(np.abs(w[:, 1]) <= 0.9)
    assert policy.mode == EvaderMode("random_waypoint", "none")


def test_the_authors_waypoints_fill_their_square_beyond_the_walls():
    policy = RandomWaypointEvader(AUTHORS_WAYPOINT_SETTINGS)
    rng = np.random.default_rng(8)
    e = np.array([0.0, 0.9, 0.0])
    waypoints, speeds = [], []
    for k in range(20 * 400):
        v = policy.velocity(e, np.zeros((3, 0)), k * DT, ARENA, rng)
        speeds.append(np.hypot(*v))
        if k % 20 == 0:
            waypoints.append(policy.waypoint)
    w = np.array(waypoints)
    assert np.all(np.abs(w) <= 1.4)
    # uniform in [-1.4, 1.4]^2: about 2/7 of the waypoints lie beyond y = +-1
    beyond = np.mean(np.abs(w[:, 1]) > 1.0)
    assert abs(beyond - 0.4 / 1.4) < 0.07
    assert max(speeds) == pytest.approx(0.1)  # the scripts' 0.1 m/s, gain 1/s below it
    with pytest.raises(ValueError, match="clip_to_box"):
        RandomWaypointSettings(clip_to_box="no")


def test_bad_calls_raise():
    policy = ReactiveEvader()
    rng = np.random.default_rng(0)
    p = np.zeros((3, 1))
    with pytest.raises(ValueError, match="evader_pose"):
        policy.velocity((0.0, 0.0), p, 0.0, ARENA, rng)
    with pytest.raises(ValueError, match="pursuer_poses"):
        policy.velocity((0.0, 0.0, 0.0), np.zeros((2, 1)), 0.0, ARENA, rng)
    with pytest.raises(ValueError, match="rng"):
        policy.velocity((0.0, 0.0, 0.0), p, 0.0, ARENA, 42)
    policy.velocity((0.0, 0.0, 0.0), p, 1.0, ARENA, rng)
    with pytest.raises(ValueError, match="time must be >= the last call"):
        policy.velocity((0.0, 0.0, 0.0), p, 0.5, ARENA, rng)
    with pytest.raises(ValueError, match="approach"):
        ReactiveEvader("hide", "change_speed")
    with pytest.raises(ValueError, match="speed"):
        EvaderSettings(speed=0.3)
    with pytest.raises(ValueError, match="min_speed_factor"):
        PerturbationSettings(min_speed_factor=1.5)
