"""Arena against rps V2.0.0's Robotarium: same poses and error counts on the same commands."""

from __future__ import annotations

import numpy as np
import pytest

from gutopt import constants
from gutopt.arena import RPS_ERROR_KEYS, Arena, random_initial_poses
from gutopt.arena_barrier import least_distance, start_phase_barrier
from safety.robotarium import create_uni_barrier_certificate
from tests._rps import load_rps, v2_copy


@pytest.fixture(scope="module")
def robotarium(tmp_path_factory):
    root = v2_copy(tmp_path_factory.mktemp("rps"))
    return load_rps(root, "robotarium")["robotarium"].Robotarium


def commands(rng, poses, kind):
    """Beyond the wheel limits, into each other, or out of the arena."""
    n = poses.shape[1]
    if kind == "wild":
        return np.vstack([rng.uniform(-0.4, 0.4, n), rng.uniform(-8.0, 8.0, n)])
    if kind == "collide":
        target = poses[:2].mean(axis=1, keepdims=True)
    else:  # "escape": towards the nearest wall
        target = 2.0 * np.sign(poses[:2])
    bearing = np.arctan2(target[1] - poses[1], target[0] - poses[0])
    turn = np.arctan2(np.sin(bearing - poses[2]), np.cos(bearing - poses[2]))
    return np.vstack([np.full(n, 0.19), 4.0 * turn])


@pytest.mark.parametrize("kind", ["wild", "collide", "escape"])
@pytest.mark.parametrize("n", [1, 5, 20])
def test_same_poses_and_errors_as_rps(robotarium, n, kind):
    rng = np.random.default_rng(n * 10 + len(kind))
    x0 = random_initial_poses(n, rng, spacing=0.25)
    ours = Arena(n, initial_conditions=x0, skip_initialization=True)
    theirs = robotarium(
        number_of_robots=n,
        show_figure=False,
        initial_conditions=x0.copy(),
        sim_in_real_time=False,
        skip_initialization=True,
    )
    worst = 0.0
    for _ in range(250):
        a, b = ours.get_poses(), theirs.get_poses()
        worst = max(worst, float(np.abs(a - b).max()))
        u = commands(rng, a, kind)
        ours.set_velocities(np.arange(n), u)
        theirs.set_velocities(np.arange(n), u.copy())
        ours.step()
        theirs.step()
        assert ours.errors == theirs._errors
    assert worst <= 1e-12  # Arena wraps headings at start and rounds the wheel map its own way
    assert ours.iterations == theirs._iteration
    report = ours.report()
    assert [getattr(report, k) for k in RPS_ERROR_KEYS] == [
        theirs._errors.get(k, 0) for k in RPS_ERROR_KEYS
    ]
    if kind != "wild":
        assert sum(ours.errors.values()) > 0  # the scenario really produced errors


def test_boundary_cases_count_alike(robotarium):
    # Offset centres exactly 0.135 m apart (rps counts <=), a centre exactly on the wall
    # (not outside), and a wheel exactly at 12.5 rad/s.
    # Arena refuses to start in such a state, so both are put there after a valid start.
    start = np.array([[0.0, 0.5, 1.0], [0.0, 0.0, 0.5], [0.0, 0.0, 0.0]])
    edge = np.array([[0.0, constants.COLLISION_DISTANCE, 1.6], [0.0, 0.0, 0.5], [0.0, 0.0, 0.0]])
    ours = Arena(3, initial_conditions=start, skip_initialization=True)
    theirs = robotarium(
        number_of_robots=3,
        initial_conditions=start.copy(),
        sim_in_real_time=False,
        skip_initialization=True,
    )
    u = np.array([[0.0, 0.0, 0.2], [0.0, 0.0, 0.0]])
    for arena in (ours, theirs):
        arena._poses = edge.copy()
        arena.get_poses()
        arena.set_velocities(np.arange(3), u.copy())
        arena.step()
    assert ours.errors == theirs._errors
    assert ours.errors.get("robots_too_close") == 1
    assert ours.last_violations.collisions == 1  # Arena's own count uses <= as well


def test_debug_prints_rps_summary_and_keeps_the_older_name(capsys):
    arena = Arena(1, initial_conditions=[[0.0], [0.0], [0.0]], skip_initialization=True)
    arena.get_poses()
    arena.step()
    report = arena.debug()
    assert "No errors or warnings" in capsys.readouterr().out
    assert report == arena.call_at_scripts_end()


def test_drive_to_initial_conditions_arrives_without_collisions(monkeypatch):
    recorded = []
    real_step = Arena.step

    def recording_step(self):
        recorded.append(self._poses.copy())
        return real_step(self)

    monkeypatch.setattr(Arena, "step", recording_step)
    rng = np.random.default_rng(4)
    x0 = random_initial_poses(6, np.random.default_rng(5), spacing=0.4)
    arena = Arena(6, initial_conditions=x0, rng=rng)
    assert arena.initialization_steps > 50 and arena.iterations == arena.initialization_steps
    assert arena.errors == {} and arena.report().collisions == 0  # nothing counted
    x = arena.get_poses()
    assert np.linalg.norm(x[:2] - x0[:2], axis=0).max() <= 0.05
    heading = np.arctan2(np.sin(x[2] - x0[2]), np.cos(x[2] - x0[2]))
    assert np.abs(heading).max() <= 0.2
    start = recorded[0]
    assert np.allclose(np.abs(start[2]), np.pi / 2)  # from the chargers, facing in
    for poses in recorded:
        c = poses[:2] + constants.COLLISION_OFFSET * np.vstack([np.cos(poses[2]), np.sin(poses[2])])
        i, j = np.triu_indices(6, 1)
        assert np.hypot(*(c[:, i] - c[:, j])).min() > constants.COLLISION_DISTANCE


def test_drive_phase_needs_a_generator():
    with pytest.raises(ValueError, match="rng"):
        Arena(2, initial_conditions=[[0.0, 0.5], [0.0, 0.0], [0.0, 0.0]])


def test_start_phase_barrier_is_the_exact_v2_unicycle_qp():
    # Independent check of the NNLS least-distance solve: the OSQP drop-in of the same
    # V2 factory (symmetric octagon in both).
    rng = np.random.default_rng(0)
    reference = create_uni_barrier_certificate()
    for n in (2, 4, 8):
        for _ in range(10):
            p = random_initial_poses(n, rng, spacing=0.27)
            u = np.vstack([rng.uniform(-0.2, 0.2, n), rng.uniform(-3, 3, n)])
            ours, ref = start_phase_barrier(u, p), reference(u, p)
            assert np.abs(ours[0] - ref[0]).max() <= 1e-6
            assert np.abs(ours[1] - ref[1]).max() <= 1e-6 / 0.05


def test_least_distance_certifies_infeasibility():
    A = np.array([[1.0], [-1.0]])
    assert least_distance(A, np.array([-1.0, -1.0]), np.zeros(1)) is None
    assert least_distance(A, np.array([0.5, 0.5]), np.array([2.0])) == pytest.approx([0.5])
