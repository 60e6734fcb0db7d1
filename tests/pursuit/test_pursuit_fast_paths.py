"""The closed loop's fast paths give the validating functions' numbers to the last bit."""

import numpy as np
import pytest

from gutopt.geometry import ARENA, Box
from gutopt.pursuit import PursuitState, plan_formation
from gutopt.pursuit.formations import DEFAULT_FORMATION_SETTINGS, FormationPlanner
from gutopt.pursuit.tactics import (
    STATIC_SPEED,
    constant_bearing,
    constant_bearing_command,
    pure_pursuit,
    pure_pursuit_command,
)


def same_slots(a, b):
    # the same kind of objects with the same fields (the fast path builds them without
    # their __init__), then the same values
    for x, y in ((a, b), (a.geometry, b.geometry), (a.assignment, b.assignment)):
        assert type(x) is type(y) and vars(x).keys() == vars(y).keys()
        assert vars(type(x)(**vars(x))).keys() == vars(x).keys()  # every field, none more
    ga, gb = a.geometry, b.geometry
    assert (ga.kind, ga.radius, ga.open_direction, ga.wall, ga.radius_rate) == (
        gb.kind,
        gb.radius,
        gb.open_direction,
        gb.wall,
        gb.radius_rate,
    )
    assert ga.center.tobytes() == gb.center.tobytes()
    assert ga.slots.tobytes() == gb.slots.tobytes()
    assert np.array_equal(ga.clipped, gb.clipped)
    sa, sb = a.assignment, b.assignment
    assert np.array_equal(sa.assignment, sb.assignment)
    assert sa.travel.tobytes() == sb.travel.tobytes()
    assert (sa.total_travel, sa.optimal_travel, sa.kept_previous) == (
        sb.total_travel,
        sb.optimal_travel,
        sb.kept_previous,
    )


@pytest.mark.parametrize("n", [1, 3, 5, 8])
def test_formation_planner_equals_plan_formation_along_a_random_walk(n):
    rng = np.random.default_rng(n)
    box = Box(-1.6, 1.6, -1.0, 1.0)
    planner = FormationPlanner(n, DEFAULT_FORMATION_SETTINGS, box)
    pursuers = rng.uniform([[-1.5], [-0.9]], [[1.5], [0.9]], (2, n))
    evader = np.array([0.3, -0.2])
    fast = slow = None
    for step in range(150):
        kind = "circle" if (step // 25) % 2 == 0 else "semicircle"
        pursuers = np.clip(pursuers + rng.normal(0.0, 0.02, (2, n)), -0.95, 0.95)
        evader = np.clip(evader + rng.normal(0.0, 0.04, 2), [-1.55, -0.95], [1.55, 0.95])
        elapsed = 0.033 * step
        fast = planner.plan(kind, pursuers, evader, elapsed, fast)
        slow = plan_formation(
            kind, pursuers, evader, elapsed, DEFAULT_FORMATION_SETTINGS, box, slow
        )
        same_slots(fast, slow)


def test_formation_planner_validates_its_construction():
    with pytest.raises(ValueError, match="n_pursuers"):
        FormationPlanner(0)
    with pytest.raises(ValueError, match="settings"):
        FormationPlanner(3, settings="tight")


def test_state_of_poses_equals_the_validating_constructor():
    poses = np.array([[0.1, -0.5, 0.7, 1.2], [0.2, 0.4, -0.6, 0.0], [0.0, 1.0, -2.0, 3.0]])
    velocity = np.array([0.05, -0.02])
    kwargs = dict(pursuer_speed=0.126, evader_speed=0.12, box=ARENA, time=1.5)
    fast = PursuitState.of_poses(poses, velocity, **kwargs)
    slow = PursuitState(poses[:, :-1], poses[:, -1], velocity, **kwargs)
    for name in ("pursuers", "evader", "evader_velocity"):
        assert getattr(fast, name).tobytes() == getattr(slow, name).tobytes()
        assert not getattr(fast, name).flags.writeable
    assert (fast.pursuer_speed, fast.evader_speed, fast.box, fast.time) == (
        slow.pursuer_speed,
        slow.evader_speed,
        slow.box,
        slow.time,
    )


def test_state_of_poses_raises_the_constructors_error_off_the_arena():
    poses = np.array([[0.1, 9.0], [0.2, 0.0], [0.0, 0.0]])
    with pytest.raises(ValueError, match="inside the box"):
        PursuitState.of_poses(poses, np.zeros(2), pursuer_speed=0.1, evader_speed=0.1)


def test_tactic_fast_paths_equal_the_validating_tactics():
    rng = np.random.default_rng(0)
    for _ in range(50):
        p = rng.uniform(-1.4, 1.4, (2, 5))
        q = rng.uniform(-1.4, 1.4, (2, 5))
        v = rng.normal(0.0, 0.08, (2, 5))
        a = constant_bearing(p, q, v, 0.126, box=ARENA)
        b = constant_bearing_command(p, q, v, 0.126, ARENA, STATIC_SPEED)
        c, d = pure_pursuit(p, q, v, 0.126), pure_pursuit_command(p, q, v, 0.126)
        for x, y in ((a, b), (c, d)):
            assert x.status == y.status
            for name in ("reference_points", "headings", "capture_times"):
                assert getattr(x, name).tobytes() == getattr(y, name).tobytes()


def test_fast_tactic_defers_the_command_without_changing_a_bit():
    import pickle

    from gutopt.control.controllers.base import DeferredTacticCommand, fast_tactic
    from gutopt.pursuit import TacticCommand

    rng = np.random.default_rng(3)
    for k in range(40):
        p = rng.uniform(-1.4, 1.4, (2, 5))
        q = rng.uniform(-1.4, 1.4, (2, 5))
        v = rng.normal(0.0, 0.08, (2, 5)) * (k % 3 > 0)  # static targets too (CB falls back)
        for tactic in ("cb", "pp"):
            eager = (
                constant_bearing_command(p, q, v, 0.126, ARENA, STATIC_SPEED)
                if tactic == "cb"
                else pure_pursuit_command(p, q, v, 0.126)
            )
            fast = fast_tactic(tactic, p, q, v, 0.126, ARENA)
            assert isinstance(fast, DeferredTacticCommand) and fast.tactic == tactic
            assert fast.reference_points.tobytes() == eager.reference_points.tobytes()
            assert "headings" not in vars(fast)  # not computed until read
            p += 1.0  # the caller's arrays change after the call: the command does not
            q *= 2.0
            v[:] = 0.0
            assert fast.status == eager.status
            for name in ("headings", "capture_times"):
                assert getattr(fast, name).tobytes() == getattr(eager, name).tobytes()
            plain = pickle.loads(pickle.dumps(fast))
            assert type(plain) is TacticCommand and plain.status == eager.status
            assert plain.headings.tobytes() == eager.headings.tobytes()
            assert repr(fast) == repr(fast.eager())
            p -= 1.0
            q /= 2.0
            v = rng.normal(0.0, 0.08, (2, 5)) * (k % 3 > 0)
