"""The grouping level (GUT depth 3): analytic cases of the split game and its hysteresis."""

import math

import numpy as np
import pytest

from gutopt.episode.components import make_controller
from gutopt.multi import (
    SPLITS,
    GreedyPursuit,
    GroupingModel,
    GroupingSettings,
    HungarianPursuit,
    MultiConfig,
    MultiGUTPursuit,
    MultiState,
    MultiVoronoiPursuit,
    capture_time,
    make_multi_controller,
    split_assignment,
)
from gutopt.multi.grouping import widest_gap

VP, VE = 0.126, 0.12


def state(pursuers, evaders, captured=None, velocities=None, time=0.0):
    p = np.vstack((np.array(pursuers, dtype=float).T, np.zeros(len(pursuers))))
    e = np.vstack((np.array(evaders, dtype=float).T, np.zeros(len(evaders))))
    c = np.zeros(len(evaders), dtype=bool) if captured is None else np.array(captured)
    v = np.zeros((2, len(evaders))) if velocities is None else np.array(velocities, dtype=float)
    return MultiState(p, e, v, c, pursuer_speed=VP, evader_speed=VE, time=time)


def gut(**settings):
    tree = make_controller(MultiConfig().base).tree
    return MultiGUTPursuit(tree, GroupingModel(GroupingSettings(**settings)))


def test_widest_gap():
    assert widest_gap(np.array([0.3])) == 2 * math.pi
    assert widest_gap(np.array([0.0, math.pi])) == pytest.approx(math.pi)
    assert widest_gap(np.array([0.0, 0.5, 1.0])) == pytest.approx(2 * math.pi - 1.0)


def test_capture_time_is_the_encirclement_rate():
    s = state([(0.5, 0.0)], [(0.0, 0.0)])
    cfg = GroupingSettings(capture_distance=0.3, wall_range=0.0, horizon=1e6)
    e = np.zeros(2)
    # One pursuer: the evader flees straight away, the range closes at v_p - v_e.
    one = capture_time(np.array([[0.5], [0.0]]), e, s, cfg)
    assert one == pytest.approx((0.5 - 0.3) / (VP - VE))
    # Two on opposite sides: it flees sideways, W = pi, rate v_p.
    two = capture_time(np.array([[0.5, -0.5], [0.0, 0.0]]), e, s, cfg)
    assert two == pytest.approx(0.2 / VP)
    # Four evenly spread: rate v_p + v_e cos(pi / 4).
    ang = np.arange(4) * math.pi / 2
    four = capture_time(0.5 * np.vstack((np.cos(ang), np.sin(ang))), e, s, cfg)
    assert four == pytest.approx(0.2 / (VP + VE * math.cos(math.pi / 4)))
    # A wall behind the evader blocks like a pursuer: one pursuer against a wall is W = pi.
    wall = GroupingSettings(capture_distance=0.3, wall_range=0.4)
    s_wall = state([(0.9, 0.0)], [(1.4, 0.0)])
    t = capture_time(np.array([[0.9], [0.0]]), np.array([1.4, 0.0]), s_wall, wall)
    assert t == pytest.approx(0.2 / VP)


def test_two_evaders_far_apart_split_into_the_two_nearby_pairs():
    s = state([(-1.3, 0.5), (-1.3, -0.5), (1.3, 0.5), (1.3, -0.5)], [(-1.0, 0.0), (1.0, 0.0)])
    model = GroupingModel(GroupingSettings())
    for split in ("balanced", "proximity", "threat"):
        np.testing.assert_array_equal(model.assignment(s, split), [0, 0, 1, 1])
    np.testing.assert_array_equal(model.assignment(s, "focus"), [0, 0, 0, 0])
    costs = model.costs(s)
    rows = {k: costs[i] for i, k in enumerate(SPLITS)}
    assert np.all(rows["focus"] > rows["balanced"])  # one at a time is slower here
    c = gut()
    cmd = c.command(s)
    np.testing.assert_array_equal(cmd.assignment, [0, 0, 1, 1])
    rec = c.decisions[-1]
    assert rec.split in ("balanced", "proximity", "threat") and rec.reason == "first"
    # The chosen row is a best reply to the evaders' equilibrium mix.
    level = rec.decision.chosen[0]
    y = level.equilibrium.col_strategy
    assert rec.predicted_cost == pytest.approx(float((costs @ y).min()))


def test_one_pursuer_per_evader_chases_its_own():
    s = state([(-1.2, 0.6), (0.0, -0.6), (1.2, 0.6)], [(-1.0, 0.3), (0.0, -0.3), (1.0, 0.3)])
    model = GroupingModel(GroupingSettings())
    for split in ("balanced", "proximity", "threat"):
        np.testing.assert_array_equal(model.assignment(s, split), [0, 1, 2])
    np.testing.assert_array_equal(gut().command(s).assignment, [0, 1, 2])
    np.testing.assert_array_equal(HungarianPursuit().command(s).assignment, [0, 1, 2])
    np.testing.assert_array_equal(GreedyPursuit("cb").command(s).assignment, [0, 1, 2])


def test_a_captured_evader_gets_no_group_and_every_split_agrees():
    s = state([(-1.2, 0.6), (0.0, -0.6), (1.2, 0.6)], [(-1.0, 0.3), (1.0, 0.3)], [True, False])
    model = GroupingModel(GroupingSettings())
    for split in SPLITS:
        np.testing.assert_array_equal(model.assignment(s, split), [1, 1, 1])
    costs = model.costs(s)
    assert np.all(costs == costs[0])  # identical rows: the tie goes to the first label
    c = gut()
    c.command(s)
    assert c.decisions[-1].split == SPLITS[0] and c.decisions[-1].probability == 1.0
    for ctrl in (GreedyPursuit("pp"), HungarianPursuit(), MultiVoronoiPursuit()):
        assert np.all(ctrl.command(s).assignment == 1)


def test_regrouping_keeps_groups_under_hysteresis_and_regroups_after_a_capture():
    pursuers = [(-1.3, 0.5), (-1.3, -0.5), (1.3, 0.5), (1.3, -0.5)]
    evaders = [(-1.0, 0.0), (1.0, 0.0)]
    c = gut()
    first = c.command(state(pursuers, evaders)).assignment
    # One second later, nearly the same situation: the groups stay.
    moved = [(x + 0.01, y) for x, y in pursuers]
    again = c.command(state(moved, evaders, time=1.0))
    assert c.decisions[-1].reason == "kept" and not c.decisions[-1].regrouped
    np.testing.assert_array_equal(again.assignment, first)
    # Evader 0 is caught: everyone regroups on evader 1 at once (not waiting a period).
    after = c.command(state(moved, evaders, [True, False], time=1.1))
    assert c.decisions[-1].reason == "capture" and c.decisions[-1].regrouped
    assert np.all(after.assignment == 1)


def test_huge_threshold_never_regroups_without_a_capture():
    c = gut()
    c.regroup_threshold = 1e9
    pursuers = [(-1.3, 0.5), (-1.3, -0.5), (1.3, 0.5), (1.3, -0.5)]
    c.command(state(pursuers, [(-1.0, 0.0), (1.0, 0.0)]))
    swapped = [(1.3, 0.5), (1.3, -0.5), (-1.3, 0.5), (-1.3, -0.5)]  # now far from their own
    c.command(state(swapped, [(-1.0, 0.0), (1.0, 0.0)], time=1.0))
    assert c.decisions[-1].reason == "kept"
    c.regroup_threshold = 0.0
    c.command(state(swapped, [(-1.0, 0.0), (1.0, 0.0)], time=2.0))
    assert c.decisions[-1].reason == "better"
    np.testing.assert_array_equal(c.assignment, [1, 1, 0, 0])


def test_explain_shows_all_three_levels():
    c = gut()
    c.command(state([(-1.3, 0.5), (-1.3, -0.5), (1.3, 0.5), (1.3, -0.5)], [(-1.0, 0), (1.0, 0)]))
    text = c.current().explain()
    assert "Level 0 (grouping)" in text and "node 'grouping'" in text
    assert text.count("Levels 1-2 (formation, tactic)") == 2
    assert "node 'formation'" in text and "node 'tactic|circle'" in text


def test_groups_above_the_cap_send_the_rest_chasing():
    # Eight pursuers, one free evader, cap 3: three in the formation, five pure-pursuing.
    ang = np.arange(8) * 2 * math.pi / 8
    pursuers = list(zip(0.8 * np.cos(ang), 0.8 * np.sin(ang), strict=True))
    s = state(pursuers, [(0.0, 0.0), (1.4, 0.8)], [False, True])
    c = gut(max_group=3)
    refs = c.command(s).references
    at_evader = np.hypot(*refs) < 1e-9
    assert at_evader.sum() == 5


def test_split_assignment_respects_the_cap_and_covers_every_evader():
    rng = np.random.default_rng(0)
    pts = rng.uniform((-1.4, -0.8), (1.4, 0.8), size=(16, 2))
    ev = rng.uniform((-1.4, -0.8), (1.4, 0.8), size=(4, 2))
    s = state(pts, ev)
    settings = GroupingSettings(max_group=5)
    for split in SPLITS:
        a = split_assignment(split, s, settings)
        sizes = np.bincount(a, minlength=4)
        assert sizes.sum() == 16 and sizes.max() <= 5
        if split != "focus":
            assert sizes.min() >= 1
    assert sorted(np.bincount(split_assignment("balanced", s, settings))) == [4, 4, 4, 4]


def test_factory_builds_every_method():
    from gutopt.multi import MULTI_METHODS

    for m in MULTI_METHODS:
        assert make_multi_controller(MultiConfig(method=m)).name == m


def test_split_ablation_chases_the_groups_evaders_directly():
    s = state([(-1.3, 0.5), (-1.3, -0.5), (1.3, 0.5), (1.3, -0.5)], [(-1.0, 0.0), (1.0, 0.0)])
    cmd = make_multi_controller(MultiConfig(method="gut-split-pp")).command(s)
    np.testing.assert_array_equal(cmd.assignment, [0, 0, 1, 1])
    np.testing.assert_allclose(cmd.references, s.evader_positions[:, [0, 0, 1, 1]])


def test_multi_voronoi_with_one_evader_is_the_single_evader_law():
    from gutopt.control import VoronoiPursuit
    from gutopt.pursuit import PursuitState

    s = state([(-1.0, 0.5), (0.8, -0.6), (0.2, 0.9), (-0.3, -0.7)], [(0.1, 0.05)])
    ours = MultiVoronoiPursuit().command(s).references
    single = PursuitState(s.pursuers, s.evaders[:, 0], np.zeros(2), VP, VE)
    np.testing.assert_allclose(ours, VoronoiPursuit().command(single).references, atol=1e-12)


def test_multi_voronoi_references_lie_on_the_bisector_with_the_nearest_evader():
    s = state([(-1.2, 0.5), (-0.4, -0.6), (0.5, 0.6), (1.3, -0.4)], [(-0.8, 0.0), (0.9, 0.1)])
    cmd = MultiVoronoiPursuit().command(s)
    np.testing.assert_array_equal(cmd.assignment, [0, 0, 1, 1])
    p, e = s.pursuer_positions, s.evader_positions[:, cmd.assignment]
    r = cmd.references
    moved = np.hypot(*(r - e)) > 1e-9  # neighbours: an edge midpoint, not the evader
    assert moved.all()
    np.testing.assert_allclose(np.hypot(*(r - p)), np.hypot(*(r - e)), atol=1e-9)


def test_group_state_equals_the_validated_pursuit_state():
    from dataclasses import fields

    from gutopt.pursuit import PursuitState

    s = state(
        [(-1.0, 0.5), (0.8, -0.6), (0.2, 0.9)],
        [(0.1, 0.05), (1.0, -0.5)],
        velocities=[[0.05, 0.0], [0.01, -0.1]],
    )
    idx = np.array([2, 0])
    fast = s.group_state(idx, 1, 3.5)
    slow = PursuitState(
        s.pursuers[:, idx],
        s.evaders[:, 1],
        s.evader_velocities[:, 1],
        pursuer_speed=VP,
        evader_speed=VE,
        time=3.5,
    )
    for f in fields(PursuitState):
        a, b = getattr(fast, f.name), getattr(slow, f.name)
        if isinstance(b, np.ndarray):
            assert a.dtype == b.dtype and not a.flags.writeable
            np.testing.assert_array_equal(a, b)
        else:
            assert a == b and type(a) is type(b)


def test_state_refuses_robots_outside_the_arena():
    with pytest.raises(ValueError, match="evaders must be inside the box"):
        state([(0.0, 0.0)], [(1.7, 0.0)])
    with pytest.raises(ValueError, match="captured"):
        MultiState(np.zeros((3, 1)), np.zeros((3, 2)), np.zeros((2, 2)), np.zeros(2), VP, VE)


def test_a_grouping_game_that_fails_keeps_the_groups_or_falls_back_to_proximity():
    from gutopt.games import SolverError

    class Failing:
        def decide(self, state):
            raise SolverError("HiGHS status: test")

    s = state([(-1.3, 0.5), (-1.3, -0.5), (1.3, 0.5), (1.3, -0.5)], [(-1.0, 0.0), (1.0, 0.0)])
    c = gut()
    c.tree = Failing()
    cmd = c.command(s)  # no groups yet: the proximity split
    np.testing.assert_array_equal(cmd.assignment, c.model.assignment(s, "proximity"))
    assert len(c.failures) == 1 and "HiGHS" in c.failures[0].error and not c.decisions
    assert np.all(np.isfinite(cmd.references))
    later = c.command(
        state(
            [(-1.2, 0.5), (-1.3, -0.4), (1.3, 0.5), (1.3, -0.5)],
            [(-1.0, 0.0), (1.0, 0.0)],
            time=1.0,
        )
    )
    np.testing.assert_array_equal(later.assignment, cmd.assignment)  # kept in force
    assert len(c.failures) == 2
