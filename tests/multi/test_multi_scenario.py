"""Multi-evader scenario: configuration, initial poses, capture bookkeeping, the loop."""

import ast
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from gutopt.episode import EpisodeConfig
from gutopt.multi import CaptureBook, MultiCommand, MultiConfig, MultiEpisode, initial_poses
from gutopt.multi.episode import run_multi_episode
from gutopt.scenarios import default_scenario

FAST = {"tracking": "proportional"}


def test_config_refuses_more_than_twenty_robots_and_bad_capture_group():
    with pytest.raises(ValueError, match=r"n_pursuers \+ n_evaders must be at most"):
        MultiConfig(n_pursuers=17, n_evaders=4)
    with pytest.raises(ValueError, match="capture_pursuers"):
        MultiConfig(n_pursuers=2, n_evaders=1, capture_pursuers=3)
    with pytest.raises(ValueError, match="method"):
        MultiConfig(method="cb")
    assert MultiConfig(n_pursuers=16, n_evaders=4).n_robots == 20


@pytest.mark.parametrize(("p", "e"), [(4, 2), (16, 4), (19, 1)])
def test_initial_poses_are_seeded_inside_and_apart(p, e):
    a = initial_poses(p, e, np.random.default_rng(3))
    b = initial_poses(p, e, np.random.default_rng(3))
    assert a.shape == (3, p + e)
    np.testing.assert_array_equal(a, b)
    d = np.hypot(*(a[:2, :, None] - a[:2, None, :]))[np.triu_indices(p + e, 1)]
    assert d.min() >= 0.4
    assert np.all(np.abs(a[0]) <= 1.4) and np.all(np.abs(a[1]) <= 0.8)


def test_initial_poses_use_the_papers_where_they_exist():
    np.testing.assert_array_equal(
        initial_poses(5, 1, np.random.default_rng(0)), default_scenario(5).poses()
    )


def test_capture_book_per_evader_rule_times_and_positions():
    cfg = EpisodeConfig(capture_distance=0.3, capture_rule="all")
    book = CaptureBook(2, cfg)
    evaders = np.array([[0.0, 1.0], [0.0, 0.0], [0.5, -0.5]])
    assert book.update(np.array([[0.31], [0.0]]), evaders, 1.0) == []
    assert book.update(np.array([[0.29], [0.0]]), evaders, 2.0) == [0]
    # Captured stays captured, with its time and pose; the pursuer leaving changes nothing.
    assert book.update(np.array([[5.0], [5.0]]), evaders, 3.0) == []
    assert book.times == [2.0, None] and book.n_captured == 1 and not book.all_captured
    np.testing.assert_array_equal(book.positions[:, 0], evaders[:, 0])
    assert book.update(np.array([[1.0], [0.1]]), evaders, 4.0) == [1]
    assert book.all_captured and book.time_all_captured == 4.0


def test_capture_book_with_two_capturing_pursuers_needs_both_within():
    cfg = EpisodeConfig(capture_distance=0.3, capture_rule="all")
    book = CaptureBook(1, cfg, capture_pursuers=2)
    e = np.zeros((3, 1))
    assert book.update(np.array([[0.1, 0.5, 2.0], [0.0, 0.0, 0.0]]), e, 0.0) == []
    assert book.update(np.array([[0.1, 2.0, -0.2], [0.0, 0.0, 0.0]]), e, 0.1) == [0]


class _AtCapturedEvader:
    """Steers every pursuer at evader 0's position (a wall-less test of the obstacle)."""

    name = "test"
    decisions = ()
    failures = ()

    def reset(self):
        pass

    def command(self, state):
        n = state.n_pursuers
        return MultiCommand(
            references=np.repeat(state.evader_positions[:, :1], n, axis=1),
            assignment=np.zeros(n, dtype=np.intp),
        )


def test_captured_evader_stops_and_is_an_obstacle_no_robot_comes_within_the_barrier():
    # Evader 0 starts 0.25 m from pursuer 0: captured at t = 0. Three pursuers are then
    # sent straight at it from 0.6-1.0 m away for 400 steps; evader 1 stays free far off.
    poses = np.array(
        [
            [0.25, -0.6, 0.0, 0.7, 0.0, 1.3],
            [0.0, 0.0, 0.8, -0.6, 0.0, -0.8],
            [math.pi, 0.0, -math.pi / 2, 2.4, 0.0, 0.0],
        ]
    )
    cfg = MultiConfig(n_pursuers=4, n_evaders=2, method="greedy-pp", max_steps=400, **FAST)
    ep = MultiEpisode(cfg, controller=_AtCapturedEvader(), poses=poses)
    assert ep.captures.times[0] == 0.0
    start = ep.arena._poses[:, 4].copy()
    result = ep.run()
    np.testing.assert_array_equal(ep.arena._poses[:, 4], start)  # never moved
    assert result.capture_times[0] == 0.0
    # Barrier: projection points 0.18 m apart, so centres >= 0.12 m (the barrier distance).
    assert 0.12 - 1e-6 <= result.min_obstacle_distance < 0.25  # and they did come close
    assert result.collisions == 0 and result.boundary_violations == 0


def test_episode_is_seeded_and_ends_when_all_are_captured():
    cfg = MultiConfig(n_pursuers=4, n_evaders=2, method="gut", max_steps=1500, seed=5, **FAST)
    a, b = run_multi_episode(cfg), run_multi_episode(cfg)
    timing = (
        "wall_time",
        "time_decision",
        "time_tracking",
        "time_safety",
        "time_arena",
        "time_other",
    )
    ra = {k: v for k, v in a.summary().items() if k not in timing}
    rb = {k: v for k, v in b.summary().items() if k not in timing}
    assert ra == rb
    c = run_multi_episode(replace(cfg, seed=6))
    assert c.summary()["capture_times"] != ra["capture_times"]
    if a.captured:
        assert a.steps == round(a.capture_time / 0.033)
    assert a.collisions == 0 and a.boundary_violations == 0


def test_evaders_run_independent_seeded_policies():
    cfg = MultiConfig(
        n_pursuers=2, n_evaders=3, method="greedy-pp", max_steps=60, record_trajectory=True, **FAST
    )
    traj = run_multi_episode(cfg).trajectory
    assert traj is not None and traj.shape == (61, 3, 5)
    moved = np.hypot(*(traj[-1, :2, 2:] - traj[0, :2, 2:]))
    assert np.all(moved > 0.05)  # every evader runs its own policy


DECISION_MODULES = (
    "capture",
    "config",
    "controllers",
    "decision",
    "factory",
    "grouping",
    "scenario",
    "state",
)


@pytest.mark.parametrize("module", DECISION_MODULES)
def test_decision_layer_imports_neither_mpc_nor_safety(module):
    path = Path(__file__).parents[2] / "gutopt" / "multi" / f"{module}.py"
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module.split(".")[0])
    assert names <= {
        "__future__",
        "collections",
        "dataclasses",
        "math",
        "typing",
        "numpy",
        "scipy",
        "gutopt",
    }, names


@pytest.mark.parametrize("method", ["gut", "voronoi"])
def test_twenty_robots_stay_safe_and_regroup_after_captures(method):
    cfg = MultiConfig(n_pursuers=16, n_evaders=4, method=method, max_steps=250, seed=2, **FAST)
    r = run_multi_episode(cfg)
    assert r.collisions == 0 and r.boundary_violations == 0 and r.actuator_violations == 0
    assert r.min_pair_distance >= 0.12 - 1e-6
    assert r.n_captured >= 1
    if method == "gut":
        reasons = [d.reason for d in r.decisions]
        regroups = reasons.count("capture")  # a capture of a chased evader forces one
        assert reasons[0] == "first" and regroups <= r.n_captured
        assert r.n_captured < 2 or regroups >= 1
