"""The two-level pursuit GUT: payoffs, path probabilities and decisions on constructed states."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gutopt.pursuit import (
    FORMATIONS,
    TACTICS,
    PursuitState,
    PursuitUtilityCoefficients,
    PursuitUtilityModel,
    TacticStatus,
    build_pursuit_gut,
    constant_bearing,
    decide_pursuit,
    plan_formation,
    pure_pursuit,
)
from gutopt.tree import UtilityTree

PP, CB = TACTICS.index("pp"), TACTICS.index("cb")
LATE = 30.0  # s: every formation radius is at its floor


def _ring(center, radius, degrees):
    a = np.deg2rad(degrees)
    return np.vstack(
        (center[0] + radius * np.cos(a), center[1] + radius * np.sin(a), np.zeros(a.size))
    )


def surrounded():
    """Evader at the centre, three pursuers already on its circle slots (0, 120, 240 deg)."""
    return PursuitState(_ring((0.0, 0.0), 0.5, [0, 120, 240]), [0, 0, 0], [0.08, 0.0], 0.126, 0.12)


def against_the_wall():
    """Evader near the bottom wall, three pursuers already on its semicircle's arc."""
    return PursuitState(
        _ring((0.0, -0.75), 0.5, [0, 90, 180]), [0, -0.75, 0], [0.1, 0.0], 0.126, 0.12
    )


def test_tree_shape_and_path_probabilities_sum_to_one():
    tree = build_pursuit_gut()
    assert isinstance(tree, UtilityTree) and tree.depth == 2
    rng = np.random.default_rng(0)
    for _ in range(10):
        n = int(rng.choice([1, 3, 5]))
        pursuers = np.vstack(
            (rng.uniform(-1.5, 1.5, n), rng.uniform(-0.9, 0.9, n), rng.uniform(-3, 3, n))
        )
        state = PursuitState(
            pursuers,
            [rng.uniform(-1.4, 1.4), rng.uniform(-0.8, 0.8), 0.0],
            rng.uniform(-0.08, 0.08, 2),
            0.12 * float(rng.choice([0.8, 1.05, 1.5])),
            0.12,
            time=float(rng.uniform(0, 20)),
        )
        d = tree.decide(state)
        assert len(d.paths) == 16
        assert math.isclose(sum(p.probability for p in d.paths), 1.0, abs_tol=1e-9)
        assert d.team_path[0] in FORMATIONS and d.team_path[1] in TACTICS
        assert 0.0 < d.probability <= 1.0 + 1e-12
        for level in d.equilibria:  # zero-sum: the evader's payoff is minus the team's
            assert level.game.is_zero_sum
            assert np.all(level.payoff <= 0.0)


def test_level1_depends_on_the_evader_strategy():
    """d_s(a) varies with a, so level 1 is not a rank-one game with a trivial saddle."""
    m = PursuitUtilityModel()
    fc = m.formation_costs(against_the_wall())
    assert not np.allclose(fc.distances[:, 0], fc.distances[:, 1])
    # And the payoff is exactly -alpha_a * d_s(a).
    np.testing.assert_allclose(m.level1_payoff(against_the_wall()), 0.0 - fc.costs)
    # A real mixed equilibrium exists for some states (the original scripts' tables never
    # produced one): the authors' 3v1 start (docs/robotarium.md) with the evader moving.
    start = PursuitState(
        [[-1.4, 0.0, 1.4], [-0.8, 0.8, -0.8], [0, 0, 0]], [-0.5, 0.121, 0], [0.1, 0.05], 0.126, 0.12
    )
    d = decide_pursuit(start)
    root = d.equilibria[0].equilibrium
    assert 0.0 < root.row_strategy.min() and 0.0 < root.col_strategy.min()


def test_picks_circle_when_the_pursuers_already_surround_the_evader():
    # The pursuers sit on the circle's slots: a circle costs only the evader's 2 s
    # look-ahead drift, while a semicircle (its back to the nearest wall, opening upwards)
    # would make one pursuer cross to the other side. Circle is cheaper against both
    # infiltrate and escape, a pure saddle.
    d = decide_pursuit(surrounded())
    assert d.team_path[0] == "circle"
    assert d.equilibria[0].team_distribution["circle"] == pytest.approx(1.0)


def test_picks_semicircle_when_the_evader_is_backed_against_a_wall():
    # The evader is 0.25 m from the bottom wall and the pursuers hold the arc above it:
    # semicircle slots are where they are, while a circle needs a slot between the evader
    # and the wall (clipped onto the margin) that someone must travel round to.
    d = decide_pursuit(against_the_wall())
    assert d.team_path[0] == "semicircle"
    assert d.equilibria[0].team_distribution["semicircle"] == pytest.approx(1.0)


def _costs(state, formation="circle", **coefficients):
    m = PursuitUtilityModel(PursuitUtilityCoefficients(**coefficients))
    return m.tactic_costs(state, formation)


def test_level2_picks_cb_when_the_intercept_is_much_shorter():
    # One pursuer far from a slot that crosses its line of sight at nearly its own speed
    # (ratio 1.05): PP chases the slot round a long curve, CB flies straight to the
    # intercept point (inside the arena), about 30 % shorter even after a perturbation.
    state = PursuitState(
        [[-0.6], [0.6], [0.0]], [-1.2, -0.7, 0.0], [0.12, 0.0], 0.126, 0.12, time=LATE
    )
    d = decide_pursuit(state)
    assert d.team_path[1] == "cb"
    tc = _costs(state, d.team_path[0])
    assert tc.cb_status[0] is TacticStatus.INTERCEPT
    assert np.all(tc.distances[CB] < 0.85 * tc.distances[PP])


def test_level2_picks_pp_when_direction_changes_dominate():
    # The pursuer is 0.08 m beside its slot, which crosses at 0.12 m/s (ratio 1.5). Against
    # a steady target CB would still be shorter, but when the evader turns by 45 deg, CB keeps
    # flying its stale lead for the 0.5 s estimation delay: a large detour at this range,
    # while PP, which uses no velocity estimate, only pays a small curve. A speed change
    # hurts CB less, but direction changes weigh more (beta 1.2 vs 1.0), so the evader's
    # best reply is to change direction, where PP is better: a pure saddle at (pp, direction).
    state = PursuitState(
        [[0.28], [0.0], [0.0]], [0.0, 0.0, 0.0], [0.0, 0.12], 0.18, 0.12, time=LATE
    )
    d = decide_pursuit(state)
    assert d.team_path == ("circle", "pp")
    assert d.adversary_path[1] == "change_direction"
    tc = _costs(state)
    assert tc.distances[PP, 0] < tc.distances[CB, 0]  # change_direction column
    assert tc.distances[CB, 1] < tc.distances[PP, 1]  # change_speed column: CB better
    # Without the lag (a perfect velocity estimate) CB wins this state too.
    assert np.all(_costs(state, estimation_delay=0.0).distances[CB] < tc.distances[PP])


def test_level2_picks_pp_when_cb_must_fall_back():
    # A slower pursuer (ratio 0.8) behind an evader running straight away: no intercept
    # exists, so CB falls back to PP, the same motion; the two rows tie exactly and the
    # decision reads pp (the tie goes to PP, which needs no velocity estimate).
    state = PursuitState(
        [[-1.2], [0.0], [0.0]], [0.0, 0.0, 0.0], [0.12, 0.0], 0.096, 0.12, time=LATE
    )
    d = decide_pursuit(state)
    assert d.team_path[1] == "pp"
    for kind in FORMATIONS:
        tc = _costs(state, kind)
        assert tc.cb_status[0] is TacticStatus.NO_INTERCEPT
        np.testing.assert_array_equal(tc.distances[CB], tc.distances[PP])


def test_level2_distances_reduce_to_the_analytic_tactics_without_perturbation():
    # No turn, no speed change, no lag: d = v_p * capture time of each law, exactly.
    state = PursuitState(
        [[-0.9], [0.5], [0.0]], [0.2, -0.4, 0.0], [0.05, 0.06], 0.15, 0.12, time=LATE
    )
    m = PursuitUtilityModel(
        PursuitUtilityCoefficients(expected_turn=0.0, speed_change=0.0, estimation_delay=0.0)
    )
    tc = m.tactic_costs(state, "circle")
    target = plan_formation("circle", state.pursuer_positions, state.evader_position, LATE)
    p, q, v = state.pursuer_positions, target.positions, state.evader_velocity
    t_cb = constant_bearing(p, q, v, 0.15, state.box).capture_times[0]
    t_pp = pure_pursuit(p, q, v, 0.15).capture_times[0]
    np.testing.assert_allclose(tc.distances[CB], 0.15 * t_cb, rtol=1e-12)
    np.testing.assert_allclose(tc.distances[PP], 0.15 * t_pp, rtol=1e-12)


def test_monte_carlo_coefficients_are_seeded():
    c = PursuitUtilityCoefficients(beta_samples=4)
    with pytest.raises(ValueError, match="Generator"):
        PursuitUtilityModel(c)
    a = PursuitUtilityModel(c, rng=np.random.default_rng(9)).tactic_costs(
        surrounded(), "semicircle"
    )
    b = PursuitUtilityModel(c, rng=np.random.default_rng(9)).tactic_costs(
        surrounded(), "semicircle"
    )
    np.testing.assert_array_equal(a.beta, b.beta)
    assert not np.array_equal(a.beta, PursuitUtilityCoefficients().beta_mean)
    many = PursuitUtilityCoefficients(beta_samples=20000)
    big = PursuitUtilityModel(many, rng=np.random.default_rng(1)).tactic_costs(
        surrounded(), "circle"
    )
    np.testing.assert_allclose(big.beta, many.beta_mean, atol=5e-3)
    d1 = decide_pursuit(surrounded(), c, rng=np.random.default_rng(3))
    d2 = decide_pursuit(surrounded(), c, rng=np.random.default_rng(3))
    assert d1.team_path == d2.team_path
    np.testing.assert_array_equal(d1.equilibria[1].payoff, d2.equilibria[1].payoff)


def test_aggregation_choices_and_coefficient_validation():
    state = against_the_wall()
    mean = PursuitUtilityModel().formation_costs(state).distances
    total = PursuitUtilityModel(PursuitUtilityCoefficients(aggregate="sum"))
    np.testing.assert_allclose(total.formation_costs(state).distances, 3.0 * mean)
    worst = PursuitUtilityModel(PursuitUtilityCoefficients(aggregate="max"))
    assert np.all(worst.formation_costs(state).distances >= mean - 1e-12)
    with pytest.raises(ValueError, match="aggregate"):
        PursuitUtilityCoefficients(aggregate="median")
    with pytest.raises(ValueError, match="alpha_escape"):
        PursuitUtilityCoefficients(alpha_escape=-1.0)
    with pytest.raises(ValueError, match="beta_samples"):
        PursuitUtilityCoefficients(beta_samples=1.5)
    with pytest.raises(ValueError, match="state"):
        decide_pursuit({"pursuers": []})


def test_explanation_names_both_levels():
    text = decide_pursuit(surrounded()).explain()
    assert "formation" in text and "tactic|circle" in text and "tactic|semicircle" in text


def test_coefficients_follow_the_evader_settings_and_a_ready_model_can_be_shared():
    from gutopt.pursuit import EvaderSettings, PerturbationSettings

    ev = EvaderSettings(perturbation=PerturbationSettings(max_turn=1.0, min_speed_factor=0.5))
    c = PursuitUtilityCoefficients.from_evader_settings(ev, estimation_delay=1.0)
    assert c.expected_turn == 0.5 and c.speed_change == 0.25 and c.estimation_delay == 1.0
    model = PursuitUtilityModel(c, evader_model=ev)
    tree = build_pursuit_gut(model=model)
    state = against_the_wall()
    d = tree.decide(state)
    np.testing.assert_allclose(d.equilibria[0].payoff, model.level1_payoff(state))
    with pytest.raises(ValueError, match=r"model must be None when its parts \(coefficients"):
        build_pursuit_gut(c, model=model)
    greedy = build_pursuit_gut(rule="greedy").decide(state)
    assert greedy.team_path[0] == "semicircle"
