import math

import numpy as np
import pytest

from gutopt import constants
from gutopt.control import CBPursuit, GUTPursuit, PPPursuit, ProportionalTracker, VelocityEstimator
from gutopt.control.tracking.proportional import clip_speeds
from gutopt.metrics import EnergyMeter, pairwise_min_distance
from gutopt.pursuit import PursuitState
from gutopt.scenarios import default_scenario, random_scenario


def make_state(t=0.0, evader_velocity=(0.1, 0.0)):
    sc = default_scenario(3)
    return PursuitState(sc.pursuers, sc.evader, np.array(evader_velocity), 0.126, 0.12, time=t)


def test_velocity_estimator_step_response_is_first_order():
    tau, dt = 0.25, constants.DT
    est = VelocityEstimator(tau, dt)
    v = np.array([0.1, -0.05])
    p = np.zeros(2)
    est.update(p)
    for k in range(1, 40):
        p = p + v * dt
        got = est.update(p)
        expected = v * (1.0 - math.exp(-k * dt / tau))
        np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-15)
    raw = VelocityEstimator(0.0, dt)
    raw.update([0.0, 0.0])
    np.testing.assert_allclose(raw.update([0.0033, 0.0]), [0.1, 0.0])
    with pytest.raises(ValueError, match="time_constant"):
        VelocityEstimator(-1.0)
    with pytest.raises(ValueError, match="finite"):
        est.update([np.nan, 0.0])


def test_baselines_target_the_evader_for_every_pursuer():
    state = make_state()
    pp = PPPursuit().command(state)
    np.testing.assert_allclose(pp.references, np.repeat(state.evader_position[:, None], 3, 1))
    assert pp.formation is None and pp.tactic.tactic == "pp"
    cb = CBPursuit().command(state)
    # CB leads the target: each reference lies ahead of the evader along its velocity (+x)
    # unless that pursuer fell back to pure pursuit.
    for i in range(3):
        if not cb.tactic.fallback[i]:
            assert cb.references[0, i] > state.evader_position[0]
            assert cb.references[1, i] == pytest.approx(state.evader_position[1])


def test_gut_controller_redecides_once_per_period():
    ctrl = GUTPursuit(decision_period=1.0)
    times = np.arange(0, 91) * constants.DT  # 0 .. 2.97 s
    for t in times:
        cmd = ctrl.command(make_state(t=float(t)))
        assert cmd.formation in ("circle", "semicircle")
        assert cmd.references.shape == (2, 3)
    # the first step at least one period after the previous decision: 31 steps = 1.023 s
    assert [round(r.time, 3) for r in ctrl.decisions] == [0.0, 1.023, 2.046]
    record = ctrl.decisions[0]
    assert (record.formation, record.tactic) == record.decision.team_path
    assert 0.0 < record.probability <= 1.0
    ctrl.reset()
    assert ctrl.decisions == [] and ctrl.current is None
    with pytest.raises(ValueError, match="decision_period"):
        GUTPursuit(decision_period=0.0)


def test_proportional_tracker_respects_each_speed_limit():
    rng = np.random.default_rng(0)
    poses = np.vstack((rng.uniform(-1, 1, (2, 50)), rng.uniform(-np.pi, np.pi, 50)))
    refs = rng.uniform(-1.5, 1.5, (2, 50))
    limits = rng.uniform(0.05, 0.2, 50)
    dxu = ProportionalTracker().track(poses, refs, limits)
    assert np.all(np.abs(dxu[0]) <= limits + 1e-12)
    # the point 0.05 m ahead moves at most at the limit: v^2 + (d w)^2 <= m^2
    assert np.all(np.hypot(dxu[0], 0.05 * dxu[1]) <= limits + 1e-12)
    v = clip_speeds([[3.0, 0.01], [4.0, 0.0]], [1.0, 1.0])
    np.testing.assert_allclose(v, [[0.6, 0.01], [0.8, 0.0]])


def test_energy_meter_on_a_straight_line_and_a_spin():
    poses = np.zeros((3, 2))
    meter = EnergyMeter(poses, dt=0.1)
    for _ in range(10):
        poses = poses.copy()
        poses[0, 0] += 0.01  # robot 0 drives 0.1 m/s
        meter.update(poses, np.array([[0.1, 0.0], [0.0, 2.0]]))  # robot 1 spins at 2 rad/s
    r0, r1 = meter.results()
    assert r0.path_length == pytest.approx(0.1)
    assert r0.actuation_energy == pytest.approx(1.0 * 0.1**2)
    assert r1.path_length == 0.0
    assert r1.actuation_energy == pytest.approx(1.0 * (constants.BASE_LENGTH / 2 * 2.0) ** 2)


def test_pairwise_min_distance_and_scenarios():
    assert pairwise_min_distance(np.array([[0.0, 3.0, 0.0], [0.0, 4.0, 0.5]])) == 0.5
    assert pairwise_min_distance(np.zeros((2, 1))) == math.inf
    for n in (1, 3, 5):
        assert default_scenario(n).poses().shape == (3, n + 1)
    with pytest.raises(ValueError, match="1, 3 or 5"):
        default_scenario(4)
    a = random_scenario(4, np.random.default_rng(2))
    b = random_scenario(4, np.random.default_rng(2))
    np.testing.assert_array_equal(a.poses(), b.poses())
    assert pairwise_min_distance(a.poses()[:2]) >= 0.4


def test_voronoi_controller_steers_neighbours_at_their_edge_midpoints():
    from gutopt.control import VoronoiPursuit
    from gutopt.pursuit import voronoi_references

    state = make_state()
    ctrl = VoronoiPursuit()
    cmd = ctrl.command(state)
    refs, cell = voronoi_references(state.pursuer_positions, state.evader_position, state.box)
    np.testing.assert_array_equal(cmd.references, refs)
    assert cmd.formation is None and cmd.tactic.tactic == "pp"
    assert ctrl.last_cell is not None and ctrl.last_cell.area == pytest.approx(cell.area)
    assert ctrl.fallbacks == 0
    ctrl.reset()
    assert ctrl.last_cell is None


@pytest.mark.parametrize(
    ("method", "rule"),
    [("gut", "path"), ("gut-greedy", "uniform"), ("gut-maximin-pure", "maximin")],
)
def test_the_gut_ablations_share_the_tree_and_change_only_the_rule(method, rule):
    from gutopt.episode import EpisodeConfig
    from gutopt.episode.factory import make_controller

    ctrl = make_controller(EpisodeConfig(method=method))
    assert isinstance(ctrl, GUTPursuit) and ctrl.name == method and ctrl.tree.rule == rule
    reference = make_controller(EpisodeConfig(method="gut")).tree
    assert [n.name for n in ctrl.tree.nodes] == [n.name for n in reference.nodes]
    state = make_state()
    ours, theirs = ctrl.tree.decide(state), reference.decide(state)
    for a, b in zip(ours.equilibria, theirs.equilibria, strict=True):  # same payoffs
        np.testing.assert_array_equal(a.payoff, b.payoff)
