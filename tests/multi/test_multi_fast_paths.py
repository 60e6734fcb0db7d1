"""The multi-evader loop's fast paths give the validating functions' numbers to the last bit."""

from dataclasses import fields

import numpy as np
import pytest

from gutopt.control import GUTPursuit, VelocityEstimator
from gutopt.episode import EpisodeConfig
from gutopt.geometry import ARENA
from gutopt.multi import CaptureBook, MultiConfig, MultiEpisode, MultiState
from gutopt.pursuit import (
    EvaderSettings,
    PursuitState,
    RandomWaypointEvader,
    ReactiveEvader,
    SwitchingEvader,
    plan_formation,
)
from gutopt.pursuit.tactics import (
    STATIC_SPEED,
    constant_bearing_command,
    constant_bearing_points,
    pure_pursuit_command,
    tactic_points,
)

VP, VE = 0.126, 0.12


def same_state(fast, slow, cls):
    for f in fields(cls):
        a, b = getattr(fast, f.name), getattr(slow, f.name)
        if isinstance(b, np.ndarray):
            assert a.dtype == b.dtype and a.shape == b.shape and not a.flags.writeable
            assert a.tobytes() == b.tobytes()
        else:
            assert a == b and type(a) is type(b)


def walk(rng, n, steps):
    """A random walk of n robots inside the arena: poses (3, n) per step."""
    poses = np.vstack((rng.uniform(-1.3, 1.3, n), rng.uniform(-0.8, 0.8, n), rng.normal(0, 1, n)))
    for _ in range(steps):
        poses = poses + rng.normal(0.0, 0.01, poses.shape)
        poses[0] = np.clip(poses[0], -1.55, 1.55)
        poses[1] = np.clip(poses[1], -0.95, 0.95)
        yield poses.copy()


def test_multi_state_of_poses_equals_the_validating_constructor():
    rng = np.random.default_rng(3)
    poses = next(walk(rng, 7, 1))
    velocities = rng.normal(0.0, 0.05, (2, 3))
    captured = np.array([False, True, False])
    kwargs = dict(pursuer_speed=VP, evader_speed=VE, box=ARENA, time=2.5)
    fast = MultiState.of_poses(poses, velocities, captured, **kwargs)
    slow = MultiState(poses[:, :4], poses[:, 4:], velocities, captured, **kwargs)
    same_state(fast, slow, MultiState)
    poses[0, 0] = 9.0  # the snapshot keeps copies
    captured[0] = True
    assert fast.pursuers[0, 0] != 9.0 and not fast.captured[0]
    with pytest.raises(ValueError, match="pursuers must be inside the box"):
        MultiState.of_poses(poses, velocities, captured, **kwargs)
    group = fast.group_state(np.array([3, 1]), 2, 1.25)
    slow_group = PursuitState(
        fast.pursuers[:, [3, 1]],
        fast.evaders[:, 2],
        fast.evader_velocities[:, 2],
        pursuer_speed=VP,
        evader_speed=VE,
        time=1.25,
    )
    same_state(group, slow_group, PursuitState)


@pytest.mark.parametrize(
    "make",
    [
        lambda: SwitchingEvader(EvaderSettings(speed=VE, switch_rate=2.0)),
        lambda: ReactiveEvader("infiltrate", "change_speed", EvaderSettings(speed=VE)),
        lambda: ReactiveEvader("escape", "change_direction", EvaderSettings(speed=VE)),
        RandomWaypointEvader,
    ],
)
def test_evader_trusted_velocity_equals_velocity_along_a_walk(make):
    fast_policy, slow_policy = make(), make()
    fast_rng, slow_rng = np.random.default_rng(7), np.random.default_rng(7)
    for k, poses in enumerate(walk(np.random.default_rng(1), 6, 200)):
        t = 0.033 * k
        e, p = poses[:, 5], poses[:, :5]
        a = fast_policy.trusted_velocity(e, p, t, ARENA, fast_rng)
        b = slow_policy.velocity(e, p, t, ARENA, slow_rng)
        assert a.tobytes() == b.tobytes()
    with pytest.raises(ValueError, match="time"):
        fast_policy.trusted_velocity(e, p, 0.0, ARENA, fast_rng)


def test_gut_reference_points_equal_the_commands_references():
    fast, slow = GUTPursuit(), GUTPursuit(tree=None)
    rng = np.random.default_rng(5)
    kinds = set()
    for k, poses in enumerate(walk(rng, 5, 120)):
        state = PursuitState.of_poses(
            poses, rng.normal(0.0, 0.06, 2), pursuer_speed=VP, evader_speed=VE, time=0.033 * k
        )
        a = fast.reference_points(state)
        cmd = slow.command(state)
        assert a.tobytes() == cmd.references.tobytes()
        kinds.add((cmd.formation, cmd.tactic.tactic))
    assert [(d.formation, d.tactic) for d in fast.decisions] == [
        (d.formation, d.tactic) for d in slow.decisions
    ]
    assert len(fast.decisions) == 4 and kinds


def test_reference_points_equal_the_tactic_commands():
    rng = np.random.default_rng(0)
    for n in (1, 4, 9):
        for _ in range(40):
            p = rng.uniform(-1.4, 1.4, (2, n))
            q = rng.uniform(-1.4, 1.4, (2, n))
            v = rng.normal(0.0, 0.08, (2, n))
            v[:, : n // 3] *= 1e-3  # static targets: the PP fallback
            q[:, -1:] = p[:, -1:]  # at the target
            cb = constant_bearing_command(p, q, v, VP, ARENA, STATIC_SPEED).reference_points
            assert constant_bearing_points(p, q, v, VP, ARENA).tobytes() == cb.tobytes()
            assert tactic_points("cb", p, q, v, VP, ARENA).tobytes() == cb.tobytes()
            pp = pure_pursuit_command(p, q, v, VP).reference_points
            assert tactic_points("pp", p, q, v, VP, ARENA).tobytes() == pp.tobytes()


def test_trusted_target_velocities_equal_target_velocities():
    rng = np.random.default_rng(2)
    for kind in ("circle", "semicircle"):
        for _ in range(20):
            p = rng.uniform(-1.5, 1.5, (2, 4))
            e = rng.uniform([-1.55, -0.95], [1.55, 0.95])
            slots = plan_formation(kind, p, e, elapsed=rng.uniform(0, 10))
            v = rng.normal(0.0, 0.1, 2)
            assert slots.trusted_target_velocities(v).tobytes() == (
                slots.target_velocities(v).tobytes()
            )


def test_capture_book_trusted_update_equals_update():
    config = EpisodeConfig(capture_distance=0.6)
    fast, slow = CaptureBook(3, config, 2), CaptureBook(3, config, 2)
    for k, poses in enumerate(walk(np.random.default_rng(4), 9, 300)):
        a = fast.trusted_update(poses[:2, :6], poses[:, 6:], 0.033 * k)
        b = slow.update(poses[:2, :6], poses[:, 6:], 0.033 * k)
        assert a == b
    assert fast.times == slow.times and fast.n_captured == 2
    assert fast.positions.tobytes() == slow.positions.tobytes()


def test_episode_velocity_estimates_equal_one_estimator_per_evader():
    config = MultiConfig(n_pursuers=4, n_evaders=2, max_steps=60, record_trajectory=True)
    episode = MultiEpisode(config)
    result = episode.run()
    estimators = [VelocityEstimator(config.velocity_time_constant) for _ in range(2)]
    for poses in result.trajectory:
        for j, est in enumerate(estimators):
            est.update(poses[:2, 4 + j])
    expected = np.column_stack([est.velocity for est in estimators])
    assert episode._velocities.tobytes() == expected.tobytes()


def test_tactic_points_of_several_groups_at_once_equal_group_by_group():
    """What the multi-evader GUT relies on when it applies a tactic to all its groups at once."""
    rng = np.random.default_rng(9)
    for tactic in ("cb", "pp"):
        for _ in range(30):
            sizes = rng.integers(1, 7, 4)
            parts = [
                (
                    rng.uniform(-1.4, 1.4, (2, n)),
                    rng.uniform(-1.4, 1.4, (2, n)),
                    rng.normal(0.0, 0.08, (2, n)),
                )
                for n in sizes
            ]
            alone = np.hstack([tactic_points(tactic, *x, VP, ARENA) for x in parts])
            joined = [np.concatenate(a, axis=-1) for a in zip(*parts, strict=True)]
            assert tactic_points(tactic, *joined, VP, ARENA).tobytes() == alone.tobytes()
