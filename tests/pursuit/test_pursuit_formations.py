"""Formation geometry, radius schedule and slot assignment."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from gutopt.geometry import ARENA
from gutopt.pursuit import FormationSettings, circle, plan_formation, semicircle
from gutopt.pursuit.formations import (
    assign_slots,
    formation_radius,
    nearest_wall,
    plan_formations,
    radius_floor,
)

S = FormationSettings()


def _angles(geom):
    off = geom.slots - geom.center[:, None]
    return np.arctan2(off[1], off[0]), np.hypot(off[0], off[1])


@pytest.mark.parametrize("n", [1, 2, 3, 5, 8])
def test_circle_slots_are_evenly_spaced_at_the_radius(n):
    g = circle((0.1, -0.05), n, elapsed=0.0)
    ang, rad = _angles(g)
    np.testing.assert_allclose(rad, S.initial_radius)
    gaps = np.diff(np.sort(np.mod(ang, 2 * np.pi)))
    if n > 1:
        np.testing.assert_allclose(gaps, 2 * np.pi / n)
        # Neighbouring slots are a chord apart.
        chord = 2 * S.initial_radius * math.sin(math.pi / n)
        d = np.hypot(*(g.slots - np.roll(g.slots, -1, axis=1)))
        np.testing.assert_allclose(d, chord)
    assert g.wall is None and not g.clipped.any()


@pytest.mark.parametrize("n", [1, 2, 3, 5])
@pytest.mark.parametrize(
    ("evader", "wall", "normal"),
    [
        ((0.0, -0.8), 2, (0.0, 1.0)),  # bottom wall behind it: opens upwards
        ((0.0, 0.75), 3, (0.0, -1.0)),
        ((-1.45, 0.1), 0, (1.0, 0.0)),
        ((1.3, -0.2), 1, (-1.0, 0.0)),
    ],
)
def test_semicircle_opens_away_from_the_nearest_wall(n, evader, wall, normal):
    settings = FormationSettings(margin=0.0)  # geometry only, no clipping
    g = semicircle(evader, n, elapsed=0.0, settings=settings)
    assert not g.clipped.any()
    assert g.wall == wall == nearest_wall(evader)
    off = g.slots - g.center[:, None]
    along = np.asarray(normal) @ off
    assert np.all(along >= -1e-12)  # every slot on the open side, none behind the evader
    np.testing.assert_allclose(np.hypot(*off), settings.initial_radius)
    if n == 1:
        np.testing.assert_allclose(
            off[:, 0], settings.initial_radius * np.asarray(normal), atol=1e-12
        )
    else:
        ang = np.arctan2(off[1], off[0])
        step = np.mod(np.diff(ang), 2 * np.pi)  # counter-clockwise from one end to the other
        np.testing.assert_allclose(step, np.pi / (n - 1))
        ends = off[:, [0, -1]]
        np.testing.assert_allclose(np.asarray(normal) @ ends, 0.0, atol=1e-12)  # on the wall line


def test_slots_are_clipped_inside_the_arena_margin():
    inner = ARENA.shrink(S.margin)
    for evader in [(-1.55, -0.95), (1.5, 0.9), (0.0, 0.98), (-1.2, 0.0)]:
        for n in (1, 3, 5):
            for kind, fn in (("circle", circle), ("semicircle", semicircle)):
                g = fn(evader, n, elapsed=0.0)
                assert g.kind == kind
                assert inner.contains(g.slots).all()
    g = circle((1.5, 0.9), 4, elapsed=0.0)
    assert g.clipped.any()


def test_radius_schedule_and_floor():
    for kind in ("circle", "semicircle"):
        for n in range(1, 9):
            floor = radius_floor(n, kind, S)
            assert formation_radius(n, kind, 0.0, S) == max(floor, S.initial_radius)
            mid = 0.5 * (S.initial_radius - floor) / S.shrink_rate
            if floor < S.initial_radius:
                assert math.isclose(
                    formation_radius(n, kind, mid, S), S.initial_radius - S.shrink_rate * mid
                )
            assert formation_radius(n, kind, 1e4, S) == floor
            assert floor >= S.min_radius and floor >= S.safety_distance
            # At the floor neighbouring slots are at least the safety distance apart.
            fn = circle if kind == "circle" else semicircle
            g = fn((0.0, 0.0), n, elapsed=1e4, settings=FormationSettings(margin=0.0))
            if n > 1:
                d = np.hypot(*(g.slots[:, :, None] - g.slots[:, None, :]))
                assert d[~np.eye(n, dtype=bool)].min() >= S.safety_distance - 1e-12
    # With few pursuers the floor is the asked-for minimum; with many it grows.
    assert radius_floor(3, "circle", S) == S.min_radius
    assert radius_floor(8, "semicircle", S) > S.min_radius
    g = circle((0.0, 0.0), 3, elapsed=5.0)
    assert g.radius_rate == -S.shrink_rate
    assert circle((0.0, 0.0), 3, elapsed=1e3).radius_rate == 0.0


def _brute_force(p, s):
    n = p.shape[1]
    cost = np.hypot(*(p[:, :, None] - s[:, None, :]))
    return min(sum(cost[i, perm[i]] for i in range(n)) for perm in itertools.permutations(range(n)))


def test_assignment_is_optimal_on_brute_forced_cases():
    rng = np.random.default_rng(11)
    for n in (2, 3, 4, 5):
        for _ in range(5):
            p = rng.uniform(-1.5, 1.5, (2, n))
            s = rng.uniform(-1.5, 1.5, (2, n))
            a = assign_slots(p, s)
            assert sorted(a.assignment.tolist()) == list(range(n))
            assert math.isclose(a.total_travel, _brute_force(p, s), rel_tol=1e-12)
            np.testing.assert_allclose(a.travel, np.hypot(*(p - s[:, a.assignment])))


def test_assignment_hysteresis_keeps_or_switches():
    slots = np.array([[0.0, 1.0], [0.0, 0.0]])
    p = np.array([[0.52, 0.48], [0.0, 0.0]])  # crossing over by a hair
    best = assign_slots(p, slots)
    assert best.assignment.tolist() == [1, 0]
    kept = assign_slots(p, slots, previous=[0, 1])
    assert kept.assignment.tolist() == [0, 1] and kept.kept_previous
    assert kept.total_travel >= kept.optimal_travel
    # A large gain overrides the previous assignment.
    far = np.array([[1.0, 0.0], [0.0, 0.0]])
    switched = assign_slots(far, slots, previous=[0, 1])
    assert switched.assignment.tolist() == [1, 0] and not switched.kept_previous
    with pytest.raises(ValueError, match="permutation"):
        assign_slots(p, slots, previous=[0, 0])


def test_plan_formation_is_stable_while_the_evader_jitters():
    # Two pursuers almost symmetric about a two-slot circle: the optimal assignment flips
    # with every centimetre of evader jitter; the hysteresis must hold it.
    p = np.array([[0.0, 0.0], [0.6, -0.6]])
    rng = np.random.default_rng(2)
    jitter = rng.uniform(-0.01, 0.01, (60, 2))
    prev, kept_switches, fresh_switches, last_fresh = None, 0, 0, None
    for e in jitter:
        cur = plan_formation("circle", p, e, 0.0, previous=prev)
        fresh = plan_formation("circle", p, e, 0.0).assignment.assignment
        if prev is not None:
            kept_switches += not np.array_equal(
                cur.assignment.assignment, prev.assignment.assignment
            )
            fresh_switches += not np.array_equal(fresh, last_fresh)
        prev, last_fresh = cur, fresh
    assert fresh_switches >= 10  # the optimum really does flip back and forth
    assert kept_switches == 0


def test_semicircle_keeps_its_wall_near_a_tie():
    p = np.array([[-1.0, 0.0, 1.0], [-0.5, 0.0, -0.5]])
    s1 = plan_formation("semicircle", p, (1.05, 0.55), 0.0)  # ymax nearer (0.45 vs 0.55)
    s2 = plan_formation("semicircle", p, (1.1, 0.5), 0.0, previous=s1)  # now a tie
    s3 = plan_formation("semicircle", p, (1.12, 0.48), 0.0, previous=s2)  # xmax nearer by 0.04
    s4 = plan_formation("semicircle", p, (1.3, 0.4), 0.0, previous=s3)  # xmax nearer by 0.3
    assert [s.geometry.wall for s in (s1, s2, s3, s4)] == [3, 3, 3, 1]
    assert plan_formation("semicircle", p, (1.12, 0.48), 0.0).geometry.wall == 1


def test_slot_velocities_match_finite_differences():
    p = np.array([[-1.0, 0.0, 1.0], [-0.5, 0.8, -0.5]])
    v = np.array([0.05, -0.03])
    t, dt = 3.0, 1e-4
    a = plan_formation("circle", p, (0.1, 0.0), t)
    b = plan_formation("circle", p, (0.1, 0.0) + v * dt, t + dt, previous=a)
    np.testing.assert_allclose((b.positions - a.positions) / dt, a.target_velocities(v), atol=1e-7)


def test_batched_planning_equals_single_calls():
    p = np.array([[-1.0, 0.0, 1.0, 0.3], [-0.5, 0.8, -0.5, 0.1]])
    centers = np.array([[0.0, 1.4, -0.5], [0.0, -0.9, 0.6]])
    for kind in ("circle", "semicircle"):
        many = plan_formations(kind, p, centers, 2.0)
        for j, fs in enumerate(many):
            one = plan_formation(kind, p, centers[:, j], 2.0)
            np.testing.assert_allclose(fs.positions, one.positions)
            assert fs.geometry.wall == one.geometry.wall


def test_bad_input():
    with pytest.raises(ValueError, match="kind"):
        plan_formation("square", np.zeros((2, 2)), (0.0, 0.0))
    with pytest.raises(ValueError, match="n_pursuers"):
        circle((0.0, 0.0), 0)
    with pytest.raises(ValueError, match="evader_position"):
        circle((np.inf, 0.0), 3)
    with pytest.raises(ValueError, match="elapsed"):
        circle((0.0, 0.0), 3, elapsed=-1.0)
    with pytest.raises(ValueError, match="initial_radius"):
        FormationSettings(initial_radius=0.1, min_radius=0.2)
    with pytest.raises(ValueError, match="shrink_rate"):
        FormationSettings(shrink_rate=math.nan)
