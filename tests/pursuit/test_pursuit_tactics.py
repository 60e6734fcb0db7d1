"""Pure pursuit and constant bearing against analytic straight-line targets."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gutopt.geometry import ARENA, Box
from gutopt.pursuit import TacticStatus, constant_bearing, pure_pursuit, tactic_command
from gutopt.pursuit.tactics import constant_bearing_solution, pure_pursuit_capture_time

BIG = Box(-50.0, 50.0, -50.0, 50.0)  # so that no intercept is rejected for lying outside


def _meet(p, heading, vp, q, v, t):
    """Positions of a pursuer flying `heading` at `vp` and of the target, at time t."""
    pursuer = p + vp * t * np.array([math.cos(heading), math.sin(heading)])
    return pursuer, q + v * t


@pytest.mark.parametrize(
    ("p", "q", "v", "vp"),
    [
        ((0.0, 0.0), (1.0, 0.0), (0.0, 0.1), 0.15),  # crossing
        ((-1.2, -0.6), (0.4, 0.3), (-0.05, 0.08), 0.126),  # ratio 1.05-ish, oblique
        ((0.5, 0.5), (-0.5, -0.2), (0.12, 0.0), 0.18),  # target coming towards the pursuer
        ((0.0, 0.0), (1.0, 0.2), (-0.12, 0.0), 0.096),  # faster target approaching: ratio 0.8
    ],
)
def test_cb_meets_a_straight_line_target_at_the_predicted_point_and_time(p, q, v, vp):
    p, q, v = map(np.asarray, (p, q, v))
    cmd = constant_bearing(p[:, None], q, v, vp, box=BIG)
    assert cmd.status[0] is TacticStatus.INTERCEPT
    assert not cmd.fallback[0]
    t = cmd.capture_times[0]
    pursuer, target = _meet(p, cmd.headings[0], vp, q, v, t)
    np.testing.assert_allclose(pursuer, target, atol=1e-12)
    np.testing.assert_allclose(cmd.reference_points[:, 0], target, atol=1e-12)
    # The time is the first meeting: a brute-force scan of the straight flight never gets
    # closer earlier.
    ts = np.linspace(0.0, t, 2001)
    gaps = [np.linalg.norm(np.subtract(*_meet(p, cmd.headings[0], vp, q, v, s))) for s in ts]
    assert np.argmin(gaps) == len(ts) - 1
    # The bearing stays constant along the way (parallel navigation).
    for s in (0.25 * t, 0.5 * t, 0.75 * t):
        a, b = _meet(p, cmd.headings[0], vp, q, v, s)
        los = math.atan2(*(b - a)[::-1])
        assert math.isclose(los, math.atan2(*(q - p)[::-1]), abs_tol=1e-9)


def test_cb_heading_formula_and_quadrants():
    """All four LOS quadrants and all four target-heading quadrants (atan2, not atan)."""
    vp = 0.15
    target = np.array([0.2, -0.1])
    for lam in np.deg2rad([30.0, 120.0, -150.0, -60.0, 180.0, 90.0, -90.0, 0.0]):
        p = target - 0.8 * np.array([math.cos(lam), math.sin(lam)])
        for th_t in np.deg2rad([10.0, 100.0, -170.0, -80.0]):
            v = 0.1 * np.array([math.cos(th_t), math.sin(th_t)])
            cmd = constant_bearing(p[:, None], target, v, vp, box=BIG)
            lead = math.asin(0.1 / vp * math.sin(th_t - lam))
            expected = math.atan2(math.sin(lam + lead), math.cos(lam + lead))
            if cmd.status[0] is TacticStatus.INTERCEPT:
                assert math.isclose(cmd.headings[0], expected, abs_tol=1e-12)
                pursuer, tgt = _meet(p, cmd.headings[0], vp, target, v, cmd.capture_times[0])
                np.testing.assert_allclose(pursuer, tgt, atol=1e-12)
            else:  # only possible when the target outruns the pursuer along the LOS
                assert vp * math.cos(lead) - 0.1 * math.cos(th_t - lam) <= 0.0


def test_cb_is_vectorised_and_independent_per_pursuer():
    rng = np.random.default_rng(3)
    p = rng.uniform(-1.0, 1.0, (2, 6))
    q = rng.uniform(-1.0, 1.0, (2, 6))
    v = rng.uniform(-0.1, 0.1, (2, 6))
    together = constant_bearing(p, q, v, 0.15, box=BIG)
    for i in range(6):
        alone = constant_bearing(p[:, i : i + 1], q[:, i], v[:, i], 0.15, box=BIG)
        assert alone.status[0] is together.status[i]
        np.testing.assert_allclose(alone.headings[0], together.headings[i])
        np.testing.assert_allclose(alone.reference_points[:, 0], together.reference_points[:, i])
    # Higher-dimensional kernel use (as in the GUT model) agrees with the public function.
    sol = constant_bearing_solution(p[:, None, :], q[:, None, :], v[:, None, :], 0.15, BIG)
    np.testing.assert_allclose(sol.headings[0], together.headings)


def test_cb_fallbacks_report_their_reason():
    p = np.zeros((2, 1))
    # |v_t sin(th_t - lambda)| >= v_p: the crossing target is too fast laterally.
    cmd = constant_bearing(p, (1.0, 0.0), (0.0, 0.12), 0.1)
    assert cmd.status[0] is TacticStatus.NO_INTERCEPT and cmd.fallback[0]
    # Exactly at the limit counts as no intercept (the intercept would be at infinity).
    cmd = constant_bearing(p, (1.0, 0.0), (0.0, 0.1), 0.1)
    assert cmd.status[0] is TacticStatus.NO_INTERCEPT
    # The target outruns the pursuer along the LOS.
    cmd = constant_bearing(p, (0.5, 0.0), (0.12, 0.0), 0.1)
    assert cmd.status[0] is TacticStatus.NO_INTERCEPT
    assert math.isinf(cmd.capture_times[0])  # and PP does not close either
    # Static target: plain PP, capture time = range / speed.
    cmd = constant_bearing(p, (0.3, 0.4), (0.0, 0.0), 0.1)
    assert cmd.status[0] is TacticStatus.STATIC_TARGET
    assert math.isclose(cmd.capture_times[0], 5.0)
    # Intercept beyond the wall: the arena's top is y = 1.
    cmd = constant_bearing(np.array([[0.0], [-0.9]]), (1.0, 0.5), (0.0, 0.12), 0.13, ARENA)
    assert cmd.status[0] is TacticStatus.OUTSIDE_BOX
    # Every fallback steers like PP: reference = target, heading = the LOS angle.
    for q, v, box in (
        ((1.0, 0.0), (0.0, 0.12), BIG),
        ((0.3, 0.4), (0.0, 0.0), BIG),
        ((1.0, 0.5), (0.0, 0.12), ARENA),
    ):
        start = np.array([[0.0], [-0.9]]) if box is ARENA else p
        cb = constant_bearing(start, q, v, 0.13 if box is ARENA else 0.1, box)
        pp = pure_pursuit(start, q, v, 0.13 if box is ARENA else 0.1)
        assert cb.fallback[0]
        np.testing.assert_allclose(cb.reference_points, pp.reference_points)
        np.testing.assert_allclose(cb.headings, pp.headings)
        np.testing.assert_allclose(cb.capture_times, pp.capture_times)
    # On the target.
    cmd = constant_bearing(np.array([[0.3], [0.4]]), (0.3, 0.4), (0.1, 0.0), 0.1)
    assert cmd.status[0] is TacticStatus.AT_TARGET and cmd.capture_times[0] == 0.0
    assert not cmd.fallback[0]
    assert [s.value for s in cmd.status] == ["at_target"]


def _simulate_pp(p, q, v, vp, dt=1e-3, t_max=60.0):
    p, q = np.array(p, float), np.array(q, float)
    t = 0.0
    while t < t_max:
        d = q - p
        r = np.linalg.norm(d)
        if r <= vp * dt:
            return t + r / vp  # last partial step (target motion over it is negligible)
        p += vp * dt * d / r
        q += v * dt
        t += dt
    return math.inf


@pytest.mark.parametrize(
    ("p", "q", "v", "vp"),
    [
        ((0.0, 0.0), (1.0, 0.0), (0.0, 0.1), 0.15),
        ((0.0, 0.0), (1.0, 0.0), (0.08, 0.0), 0.15),
        ((0.2, -0.3), (-0.4, 0.5), (0.05, -0.07), 0.18),
    ],
)
def test_pp_capture_time_matches_the_pursuit_curve(p, q, v, vp):
    v = np.asarray(v)
    cmd = pure_pursuit(np.asarray(p)[:, None], q, v, vp)
    assert cmd.status[0] is TacticStatus.PURE_PURSUIT
    np.testing.assert_allclose(cmd.reference_points[:, 0], q)
    assert math.isclose(cmd.headings[0], math.atan2(q[1] - p[1], q[0] - p[0]))
    assert math.isclose(cmd.capture_times[0], _simulate_pp(p, q, v, vp), rel_tol=2e-3)


def test_pp_capture_time_edge_cases():
    assert math.isinf(pure_pursuit_capture_time(1.0, 0.0, 0.2, 0.1))  # slower pursuer
    assert pure_pursuit_capture_time(0.0, 0.0, 0.2, 0.1) == 0.0  # already there
    # Head-on: closing at the sum of the speeds.
    assert math.isclose(pure_pursuit_capture_time(1.0, -0.05, 0.05, 0.1), 1.0 / 0.15)


def test_cb_is_never_longer_than_pp_against_a_straight_line_target():
    rng = np.random.default_rng(7)
    p = rng.uniform(-1.5, 1.5, (2, 200))
    q = rng.uniform(-1.5, 1.5, (2, 200))
    v = rng.uniform(-0.1, 0.1, (2, 200))
    cb = constant_bearing(p, q, v, 0.15, box=BIG)
    pp = pure_pursuit(p, q, v, 0.15)
    ok = np.array([s is TacticStatus.INTERCEPT for s in cb.status])
    assert ok.sum() > 150
    assert np.all(cb.capture_times[ok] <= pp.capture_times[ok] + 1e-12)


def test_dispatch_and_bad_input():
    p = np.zeros((2, 2))
    assert tactic_command("pp", p, (1.0, 0.0), (0.0, 0.0), 0.1).tactic == "pp"
    assert tactic_command("cb", p, (1.0, 0.0), (0.0, 0.0), 0.1).tactic == "cb"
    with pytest.raises(ValueError, match="tactic"):
        tactic_command("lead", p, (1.0, 0.0), (0.0, 0.0), 0.1)
    with pytest.raises(ValueError, match="finite"):
        constant_bearing(p, (np.nan, 0.0), (0.0, 0.0), 0.1)
    with pytest.raises(ValueError, match="target_positions"):
        constant_bearing(p, np.zeros((2, 3)), (0.0, 0.0), 0.1)
    with pytest.raises(ValueError, match="pursuer_speed"):
        pure_pursuit(p, (1.0, 0.0), (0.0, 0.0), 0.5)
    with pytest.raises(ValueError, match="pursuer_positions"):
        pure_pursuit(np.zeros(2), (1.0, 0.0), (0.0, 0.0), 0.1)
