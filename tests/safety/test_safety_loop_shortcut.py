"""The closed loop's barrier with the dense shortcut: wheel rows, per-robot limits, walls.

The barrier is the episodes' (``gutopt.episode.factory.make_barrier``): 5 pursuers and an
evader with their own speed limits, the arena, the octagon and the wheel rows, with
``SolverSettings(active_set=True)``.  Every answer is compared with daqp on the QP's rows
written independently (:func:`tests.safety._reference.wheel_qp_optimum`) and with the same
barrier without the shortcut (OSQP); each path is driven on purpose and recognised through
``last_report.shortcut``: the nominal, the previous active set, an updated guess, daqp's
active set, and OSQP taking over (its active set then seeds the next guess).
"""

from __future__ import annotations

import collections

import numpy as np
import pytest

import safety.shortcut as shortcut_module
from safety import SolverSettings, UnicycleBarrier, WheelLimits
from safety.report import Fallback
from safety.wheels import wheel_speeds
from tests.safety._reference import ARENA, robotarium_rows, wheel_qp_optimum

D, DS, GAMMA, TOL = 0.03, 0.12, 150.0, 1e-6
LIMITS = np.array([0.126, 0.126, 0.126, 0.126, 0.126, 0.12])  # 5 pursuers, the evader [m/s]


def _barrier(active_set=True, limits=LIMITS):
    settings = SolverSettings(active_set=active_set)
    return UnicycleBarrier(max_speed=limits, wheel_limits=WheelLimits(), solver_settings=settings)


def _point(dxu, poses):
    c, s = np.cos(poses[2]), np.sin(poses[2])
    return np.vstack((c * dxu[0] - D * s * dxu[1], s * dxu[0] + D * c * dxu[1]))


def _check(barrier, dxu, poses, limits=LIMITS):
    """Filter, compare with daqp's optimum (point velocities), return (out, u_ref)."""
    out = barrier(dxu, poses)
    report = barrier.last_report
    assert report.fallback is Fallback.NONE and report.max_violation <= TOL
    assert report.num_wheel_rows == 2 * poses.shape[1]
    _, u = wheel_qp_optimum(dxu, poses, limits)
    assert np.abs(_point(out, poses) - u).max() <= TOL
    assert np.abs(wheel_speeds(out, WheelLimits())).max() <= 12.5
    return out, u


def _chase(poses, limits, rng):
    """Nominal commands of a crowded chase: pursuers turn hard towards the evader (past the
    wheel limits), the evader runs for a wall; both ask for more than their limits."""
    n = poses.shape[1]
    target = np.repeat(poses[:2, -1:], n, axis=1)
    target[:, -1] = [1.75, 0.3 * np.sin(poses[2, -1])]  # beyond the right wall
    delta = target - poses[:2]
    bearing = np.arctan2(delta[1], delta[0]) - poses[2]
    bearing = np.arctan2(np.sin(bearing), np.cos(bearing))
    v = 1.6 * limits * np.cos(bearing)
    w = 6.0 * bearing + rng.normal(scale=0.05, size=n)
    return np.vstack((v, w))


def _wall_active(u, poses, limits):
    """Whether a boundary row is active at the optimum (the rows written independently)."""
    n = poses.shape[1]
    c, s = np.cos(poses[2]), np.sin(poses[2])
    points = poses[:2] + D * np.vstack((c, s))
    A, b = robotarium_rows(points, DS + 2 * D, GAMMA, ARENA, limits)
    p = n * (n - 1) // 2
    walls = slice(p, p + 4 * n)
    return bool((A[walls] @ u.T.ravel() > b[walls] - 1e-9).any())


@pytest.mark.parametrize("n", [6, 20])
def test_closed_loop_chase_matches_daqp_and_osqp(n):
    """A closed-loop chase into the right wall: every answer within 1e-6 of daqp on the
    independently written QP and within OSQP's tolerance of the shortcut-free barrier;
    wheel rows and wall rows bind; the shortcut answers every call."""
    rng = np.random.default_rng(n)
    limits = np.concatenate([np.full(n - 1, 0.126), [0.12]])
    ring = 2 * np.pi * np.arange(n - 1) / (n - 1)
    radius, centre = (0.35, 1.0) if n == 6 else (0.55, 0.85)
    poses = np.vstack(
        [
            np.concatenate([centre + radius * np.cos(ring), [1.3]]),
            np.concatenate([0.8 * radius * np.sin(ring), [0.0]]),
            np.concatenate([rng.uniform(-np.pi, np.pi, n - 1), [0.0]]),
        ]
    )
    on, off = _barrier(True, limits), _barrier(False, limits)
    paths = collections.Counter()
    at_wheel_limit = wall_steps = 0
    for _ in range(160 if n == 6 else 70):
        dxu = _chase(poses, limits, rng)
        out, u = _check(on, dxu, poses, limits)
        paths[on.last_report.shortcut] += 1
        reference = off(dxu, poses)
        assert off.last_report.shortcut == "" or off.last_report.shortcut == "nominal"
        assert np.abs(_point(reference, poses) - u).max() <= 1e-5
        at_wheel_limit += int((np.abs(wheel_speeds(out, WheelLimits())) > 12.5 - 1e-4).sum())
        wall_steps += _wall_active(u, poses, limits)
        c, s = np.cos(poses[2]), np.sin(poses[2])
        poses = poses + 0.033 * np.vstack((out[0] * c, out[0] * s, out[1]))
    assert paths[""] == 0, paths  # no call needed OSQP
    assert set(paths) <= {"active set", "updated active set", "dual active set"}, paths
    assert paths["active set"] > sum(paths.values()) // 4, paths
    assert paths["updated active set"] >= 1, paths
    assert at_wheel_limit > 50 and wall_steps > 10, (at_wheel_limit, wall_steps)


def _apart(rng, theta=None):
    """Six robots far from each other and from the walls."""
    xy = np.array([[-1.0, -0.3, 0.4, 1.1, -0.6, 0.8], [-0.5, 0.5, -0.5, 0.5, 0.0, 0.0]])
    th = rng.uniform(-np.pi, np.pi, 6) if theta is None else theta
    return np.vstack((xy, th))


def test_nominal_inside_every_row_is_returned_bit_for_bit():
    rng = np.random.default_rng(3)
    barrier = _barrier()
    poses = _apart(rng)
    dxu = np.vstack((rng.uniform(-0.05, 0.05, 6), rng.uniform(-1.0, 1.0, 6)))
    out = barrier(dxu, poses)
    report = barrier.last_report
    assert report.shortcut == "nominal" and np.array_equal(out, dxu) and out is not dxu
    assert report.max_correction == 0.0 and report.num_active == 0 and report.iterations == 0


def test_wheel_rows_guess_then_reuse_then_update():
    """Slow and turning hard: one wheel past phi_max, the point speed inside the octagon.
    No previous set: the violated wheel rows are the guess ("updated active set");
    slightly different headings reuse it ("active set"); a robot that stops turning lets
    its wheel row go (the guess shrinks)."""
    rng = np.random.default_rng(4)
    barrier = _barrier()
    poses = _apart(rng)
    dxu = np.array([[0.06, 0.06, -0.06, 0.05, 0.02, 0.0], [3.2, -3.2, 3.2, 0.5, 0.2, -0.3]])
    _check(barrier, dxu, poses)
    assert barrier.last_report.shortcut == "updated active set"
    assert barrier.last_report.num_active == 3
    for k in range(1, 4):
        moved = poses + np.array([[0.0], [0.0], [0.01 * k]])
        _check(barrier, dxu, moved)
        assert barrier.last_report.shortcut == "active set"
    calmer = dxu.copy()
    calmer[1, 2] = 0.4  # robot 2 no longer needs its wheel row
    _check(barrier, calmer, moved)
    assert barrier.last_report.shortcut == "updated active set"
    assert barrier.last_report.num_active == 2


def _crowd(rng):
    """Six robots packed near the bottom-left corner, driving into each other and the walls."""
    while True:
        xy = rng.uniform([-1.5, -0.9], [-0.9, -0.45], (6, 2)).T
        gaps = np.hypot(*(xy[:, :, None] - xy[:, None, :]))[np.triu_indices(6, 1)]
        if gaps.min() > 0.19:
            break
    poses = np.vstack((xy, rng.uniform(-np.pi, np.pi, 6)))
    dxu = np.vstack((rng.uniform(-0.25, 0.25, 6), rng.uniform(-6.0, 6.0, 6)))
    return dxu, poses


def test_daqps_active_set_answers_where_the_guesses_fail(monkeypatch):
    """With the two guesses refused, daqp's active set of the dense QP is certified
    ("dual active set", daqp's iterations reported); daqp's own answer is never used."""
    real = shortcut_module.DenseShortcut._certify

    def only_daqp(self, r, v, active, path, t_start):
        return real(self, r, v, active, path, t_start) if path == "dual active set" else None

    monkeypatch.setattr(shortcut_module.DenseShortcut, "_certify", only_daqp)
    rng = np.random.default_rng(5)
    taken = 0
    for _ in range(12):
        dxu, poses = _crowd(rng)
        barrier = _barrier()
        _check(barrier, dxu, poses)
        report = barrier.last_report
        assert report.shortcut in ("dual active set", "nominal")
        if report.shortcut == "dual active set":
            taken += 1
            assert report.iterations > 0 and report.num_active > 0
    assert taken >= 8


def test_osqp_takes_over_and_seeds_the_next_guess(monkeypatch):
    """No guess allowed and no daqp: the engine answers (OSQP iterations, no shortcut), warm
    from the shortcut's last answer; its active set, wheel and wall rows included, is the
    guess the shortcut certifies on the next call."""
    rng = np.random.default_rng(6)
    reused = 0
    for _ in range(10):
        dxu, poses = _crowd(rng)
        barrier = _barrier()
        _check(barrier, dxu, poses)  # the shortcut answers (or the engine, if it must)
        monkeypatch.setattr(shortcut_module, "_ATTEMPTS", 0)
        monkeypatch.setattr(shortcut_module, "_daqp", None)
        moved = poses + np.array([[0.001], [0.0], [0.002]])
        _check(barrier, dxu, moved)
        report = barrier.last_report
        if report.num_active == 0:
            monkeypatch.undo()
            continue
        assert report.shortcut == "" and report.iterations > 0
        monkeypatch.undo()
        again = moved + np.array([[0.0], [0.0005], [0.001]])
        _check(barrier, dxu, again)
        reused += barrier.last_report.shortcut == "active set"
    assert reused >= 7


def test_wheel_coefficients_are_checked_before_the_shortcut():
    barrier = _barrier()
    engine = barrier._engine
    points = np.zeros((2, 6))
    with pytest.raises(ValueError, match="wheel_coef must be an array of shape"):
        engine.filter(np.zeros((2, 6)), points, 0.0, None)
    with pytest.raises(ValueError, match="wheel_coef must be an array of shape"):
        engine.filter(np.zeros((2, 6)), points, 0.0, np.zeros((6, 2)))


def test_report_from_fields_is_the_constructors_report():
    import dataclasses

    from safety import FilterReport

    barrier = _barrier()
    dxu, poses = _crowd(np.random.default_rng(7))
    barrier(dxu, poses)
    report = barrier.last_report  # the shortcut's, built by from_fields
    assert type(report) is FilterReport
    values = dataclasses.asdict(report)
    assert FilterReport(**values) == report and repr(FilterReport(**values)) == repr(report)
    with pytest.raises(dataclasses.FrozenInstanceError):
        report.num_active = 0  # type: ignore[misc]
    del values["shortcut"]
    with pytest.raises(TypeError, match="missing \\['shortcut'\\]"):
        FilterReport.from_fields(values)
    with pytest.raises(TypeError, match="unknown \\['speed'\\]"):
        FilterReport.from_fields(values, shortcut="", speed=1.0)


@pytest.mark.parametrize("boundary", [None, ARENA])
@pytest.mark.parametrize("speed_limit", ["prescale", "octagon", "both"])
def test_every_row_set_is_answered_by_the_shortcut(speed_limit, boundary):
    """Wheel rows with every speed mode, with and without the boundary, N = 1 to 8 (random
    poses, fast turns): the shortcut answers every call the QP is feasible for, with the
    answer of the barrier without it (OSQP, polished) to 1e-9 in point velocity."""
    rng = np.random.default_rng(8)
    kwargs = dict(boundary=boundary, speed_limit=speed_limit, wheel_limits=WheelLimits())
    on = UnicycleBarrier(**kwargs, solver_settings=SolverSettings(active_set=True))
    off = UnicycleBarrier(**kwargs)
    answered = 0
    for _ in range(50):
        n = int(rng.integers(1, 9))
        poses = np.vstack(
            [rng.uniform(-1.3, 1.3, n), rng.uniform(-0.8, 0.8, n), rng.uniform(-np.pi, np.pi, n)]
        )
        dxu = np.vstack([rng.uniform(-0.3, 0.3, n), rng.uniform(-6.0, 6.0, n)])
        out, reference = on(dxu, poses), off(dxu, poses)
        assert on.last_report.fallback_used == off.last_report.fallback_used
        if off.last_report.fallback_used:  # robots drawn inside each other: no exact QP
            continue
        assert on.last_report.shortcut != ""
        assert np.abs(_point(out, poses) - _point(reference, poses)).max() <= 1e-9
        answered += 1
    assert answered >= 30
