import math
import warnings

import numpy as np
import pytest

from gutopt import constants
from gutopt.arena import Arena, random_initial_poses, threshold_unicycle
from gutopt.geometry import Box

DT = constants.DT


def one_robot(pose=(0.0, 0.0, 0.0)):
    return Arena(
        1, initial_conditions=np.array(pose, dtype=float).reshape(3, 1), skip_initialization=True
    )


def test_straight_line_is_forward_euler():
    arena = one_robot()
    for _ in range(10):
        arena.get_poses()
        arena.set_velocities([0], [[0.1], [0.0]])
        arena.step()
    pose = arena.get_poses()[:, 0]
    assert pose[0] == pytest.approx(10 * DT * 0.1, abs=1e-15)
    assert pose[1] == 0.0 and pose[2] == 0.0
    assert arena.time == pytest.approx(10 * DT)


def test_euler_uses_the_old_heading_and_wraps():
    arena = one_robot((0.0, 0.0, math.pi - 0.01))
    arena.get_poses()
    arena.set_velocities([0], [[0.1], [1.0]])  # within the wheel limits
    arena.step()
    x, y, th = arena.get_poses()[:, 0]
    th0 = math.pi - 0.01
    assert x == pytest.approx(DT * 0.1 * math.cos(th0), abs=1e-15)
    assert y == pytest.approx(DT * 0.1 * math.sin(th0), abs=1e-15)
    # pi - 0.01 + 0.033 wraps to -pi + 0.023
    assert th == pytest.approx(th0 + DT * 1.0 - 2 * math.pi, abs=1e-12)


def test_wheel_thresholding_matches_the_wheel_model():
    r, L, phimax = constants.WHEEL_RADIUS, constants.BASE_LENGTH, constants.MAX_WHEEL_SPEED
    dxu = np.array([[0.3, 0.2, 0.05, -0.1], [0.0, 2.0, 0.5, -10.0]])
    applied, exceeded = threshold_unicycle(dxu)
    for k in range(dxu.shape[1]):
        v, w = dxu[:, k]
        pl = np.clip((2 * v - L * w) / (2 * r), -phimax, phimax)
        pr = np.clip((2 * v + L * w) / (2 * r), -phimax, phimax)
        assert applied[0, k] == pytest.approx(r * (pl + pr) / 2)
        assert applied[1, k] == pytest.approx(r * (pr - pl) / L)
    assert exceeded.tolist() == [True, True, False, True]
    assert applied[0, 0] == pytest.approx(constants.MAX_LINEAR_SPEED)


def test_actuator_violation_is_counted_and_clipped():
    arena = one_robot()
    arena.get_poses()
    arena.set_velocities([0], [[0.5], [0.0]])
    assert arena.step().actuator == 1
    assert arena.get_poses()[0, 0] == pytest.approx(DT * constants.MAX_LINEAR_SPEED)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        report = arena.call_at_scripts_end()
    assert report.actuator_violations == 1 and report.accepted
    assert any("actuator" in str(w.message) for w in caught)


def test_collisions_use_the_offset_centre_rule():
    # Facing each other 0.30 m apart, closing at 2 x 0.1 m/s: offset centres are
    # 0.05 m closer than the centres, so the rule fires once centres are < 0.185 m apart.
    arena = Arena(
        2, initial_conditions=[[-0.15, 0.15], [0.0, 0.0], [0.0, math.pi]], skip_initialization=True
    )
    first_collision_gap = None
    for _ in range(40):
        poses = arena.get_poses()
        arena.set_velocities([0, 1], [[0.1, 0.1], [0.0, 0.0]])
        if arena.step().collisions and first_collision_gap is None:
            first_collision_gap = poses[0, 1] - poses[0, 0]
    assert first_collision_gap is not None
    assert (
        constants.COLLISION_DISTANCE + 2 * constants.COLLISION_OFFSET - 0.2 * DT - 1e-9
        < (first_collision_gap)
        < constants.COLLISION_DISTANCE + 2 * constants.COLLISION_OFFSET
    )
    assert arena.report().collisions > 0
    with pytest.raises(RuntimeError, match="reject"):
        arena.call_at_scripts_end(strict=True)


def test_boundary_violation_is_counted():
    arena = one_robot((1.55, 0.0, 0.0))
    outside_steps = 0
    for _ in range(30):
        arena.get_poses()
        arena.set_velocities([0], [[0.1], [0.0]])
        outside_steps += arena.step().boundary
    # x passes 1.6 after ceil(0.05 / 0.0033) = 16 steps; every later pre-step check counts it.
    assert outside_steps == 30 - 16
    assert arena.report().boundary_violations == outside_steps


def test_set_velocities_on_a_subset_keeps_the_others():
    arena = Arena(
        3, initial_conditions=[[-1, 0, 1], [0, 0, 0], [0, 0, 0]], skip_initialization=True
    )
    arena.get_poses()
    arena.set_velocities([0, 1, 2], [[0.1, 0.1, 0.1], [0, 0, 0]])
    arena.step()
    arena.get_poses()
    arena.set_velocities([1], [[0.0], [0.0]])
    arena.step()
    x = arena.get_poses()[0]
    assert x[0] == pytest.approx(-1 + 2 * DT * 0.1)
    assert x[1] == pytest.approx(DT * 0.1)


@pytest.mark.parametrize(
    ("ids", "vel", "match"),
    [
        ([0], [[np.nan], [0.0]], "NaN"),
        ([0], [[np.inf], [0.0]], "NaN or inf"),
        ([0], [0.1, 0.0], "shape"),
        ([3], [[0.1], [0.0]], "ids"),
        ([0, 0], [[0.1, 0.1], [0.0, 0.0]], "repeat"),
        ([0.5], [[0.1], [0.0]], "integers"),
    ],
)
def test_bad_velocities_raise(ids, vel, match):
    arena = one_robot()
    arena.get_poses()
    with pytest.raises(ValueError, match=match):
        arena.set_velocities(ids, vel)


@pytest.mark.parametrize(
    ("poses", "match"),
    [
        ([[2.0], [0.0], [0.0]], "outside"),
        ([[0.0, 0.05], [0.0, 0.0], [0.0, 0.0]], "overlap"),
        ([[np.nan], [0.0], [0.0]], "NaN"),
        ([[0.0], [0.0]], "shape"),
    ],
)
def test_bad_initial_conditions_raise(poses, match):
    n = np.asarray(poses).shape[1]
    with pytest.raises(ValueError, match=match):
        Arena(n, initial_conditions=poses, skip_initialization=True)


def test_call_discipline_matches_the_robotarium():
    arena = one_robot()
    with pytest.raises(RuntimeError, match="get_poses"):
        arena.step()
    arena.get_poses()
    with pytest.raises(RuntimeError, match="once"):
        arena.get_poses()


def test_random_initial_poses_are_valid_and_seeded():
    a = random_initial_poses(20, np.random.default_rng(3))
    b = random_initial_poses(20, np.random.default_rng(3))
    np.testing.assert_array_equal(a, b)
    d = np.hypot(*(a[:2, :, None] - a[:2, None, :]))
    assert d[np.triu_indices(20, 1)].min() >= 0.3
    Arena(20, rng=np.random.default_rng(3), skip_initialization=True)  # inside, no overlap
    with pytest.raises(ValueError, match="rng"):
        Arena(2)


def test_live_view_draws_the_poses():
    import matplotlib

    matplotlib.use("Agg")
    arena = Arena(
        2,
        initial_conditions=[[-0.5, 0.5], [0.0, 0.2], [0.0, 1.0]],
        show_figure=True,
        skip_initialization=True,
    )
    arena.get_poses()
    arena.set_velocities([0, 1], [[0.1, 0.0], [0.0, 0.5]])
    arena.step()
    poses = arena.get_poses()
    view = arena._view
    centres = np.array([disc.center for disc in view._discs]).T
    np.testing.assert_allclose(centres, poses[:2])
    xs, ys = view._ticks.get_data()
    # heading ticks: from each centre to the rim along theta
    np.testing.assert_allclose(xs[1], poses[0, 0] + 0.055 * np.cos(poses[2, 0]))
    np.testing.assert_allclose(ys[4], poses[1, 1] + 0.055 * np.sin(poses[2, 1]))


def test_fused_wheel_map_equals_threshold_unicycle_and_the_rps_test_bit_for_bit():
    from gutopt.arena import _validate, _wheel_map

    rng = np.random.default_rng(11)
    flagged = clean = 0
    for n in (1, 6, 20, 24, 25, 30):  # the scalar form up to 24 robots, the array form beyond
        for k in range(200):
            dxu = np.vstack((rng.uniform(-0.25, 0.25, n), rng.uniform(-5.0, 5.0, n)))
            if rng.random() < 0.5:
                dxu *= 0.3  # mostly within the limits
            if k % 10 == 0:  # signed zeros and commands exactly at the wheel limit
                dxu[:, 0] = (-0.0, 0.0)
                dxu[:, -1] = (constants.MAX_LINEAR_SPEED, 0.0)
            applied, exceeded, excess = _wheel_map(dxu)
            slow_applied, slow_exceeded = threshold_unicycle(dxu)
            assert applied.tobytes() == slow_applied.tobytes()
            assert exceeded.tobytes() == slow_exceeded.tobytes()
            poses = np.zeros((3, n))
            poses[0] = np.linspace(-1.2, 1.2, n)
            _, rps = _validate(poses, dxu, slow_exceeded, Box())
            _, rps_fused = _validate(poses, dxu, slow_exceeded, Box(), None, excess)
            assert rps == rps_fused
            flagged += excess
            clean += not excess
    assert flagged and clean
    # the boundary itself: exactly at the wheel limit is not an excess, in both tallies
    v = constants.MAX_LINEAR_SPEED
    _, exceeded, excess = _wheel_map(np.array([[v], [0.0]]))
    assert not exceeded[0] and not excess


def test_validate_counts_equal_the_elementwise_rules_near_the_collision_distance():
    from gutopt.arena import _validate

    rng = np.random.default_rng(12)
    box = Box()
    counted = 0
    # (n up to 13: both sides of the Python pre-check's team size; gaps within a few ulps
    # and a few 1e-9 m of the collision distance, where the pre-check hands over)
    gaps = constants.COLLISION_DISTANCE + np.array(
        [-2e-9, -1e-9, -1e-16, 0.0, 1e-16, 1e-9, 2e-9, 3e-9]
    )
    for _ in range(800):
        n = int(rng.integers(2, 14))
        poses = np.vstack(
            (rng.uniform(-1.7, 1.7, n), rng.uniform(-1.1, 1.1, n), rng.uniform(-4, 4, n))
        )
        if rng.random() < 0.5:  # a pair exactly around the collision distance
            gap = (
                constants.COLLISION_DISTANCE * rng.uniform(0.99, 1.01)
                if rng.random() < 0.5
                else rng.choice(gaps)
            )
            poses[:, 1] = poses[:, 0] + [gap, 0, 0]
            poses[2, 1] = poses[2, 0]
        own, rps = _validate(poses, np.zeros((2, n)), np.zeros(n, dtype=bool), box)
        x, y = poses[0], poses[1]
        outside = ~((x >= box.xmin) & (x <= box.xmax) & (y >= box.ymin) & (y <= box.ymax))
        cx = x + constants.COLLISION_OFFSET * np.cos(poses[2])
        cy = y + constants.COLLISION_OFFSET * np.sin(poses[2])
        i, j = np.triu_indices(n, 1)
        dx, dy = cx[i] - cx[j], cy[i] - cy[j]
        own_pairs = int(np.count_nonzero(np.hypot(dx, dy) <= constants.COLLISION_DISTANCE))
        rps_pairs = int(
            np.count_nonzero(np.sqrt(dx * dx + dy * dy) <= constants.COLLISION_DISTANCE)
        )
        assert (own.boundary, own.collisions) == (int(outside.sum()), own_pairs)
        assert rps[:2] == (rps_pairs, int(outside.any()))
        counted += own_pairs > 0
    assert counted


def test_a_step_from_the_callers_headings_equals_a_step():
    """``step(heading=...)`` (the loop's headings, computed once) is ``step()`` bit for bit."""
    rng = np.random.default_rng(13)
    poses = random_initial_poses(6, rng)
    slow = Arena(6, initial_conditions=poses, skip_initialization=True)
    fast = Arena(6, initial_conditions=poses, skip_initialization=True)
    for k in range(300):
        a, b = slow.get_poses(), fast.get_poses()
        assert a.tobytes() == b.tobytes()
        heading = np.vstack((np.cos(b[2]), np.sin(b[2])))
        dxu = np.vstack((rng.uniform(-0.25, 0.25, 6), rng.uniform(-6.0, 6.0, 6)))
        if k % 40 == 0:  # robots driven into each other and out of the arena: counts too
            dxu[0] = 0.2
        slow.set_all_velocities(dxu)
        fast.set_all_velocities(dxu)
        assert slow.step() == fast.step(heading=heading)
        assert slow.applied_velocities.tobytes() == fast.applied_velocities.tobytes()
    assert slow.report() == fast.report() and slow.errors == fast.errors
    assert slow.report().actuator_violations  # the wheel limits were exceeded, and counted
