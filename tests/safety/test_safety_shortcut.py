"""The dense shortcut (safety/shortcut.py): every path certified, the engine behind it.

References are independent of ``safety``: the rows written out from the Robotarium's
definitions (``_reference.robotarium_rows``) or captured from the real rps V2.0.0, solved by
daqp (``tests._rps.tight_qp``).  Each path is driven on purpose and recognised through
``last_report.shortcut``: the nominal, the previous call's active set, an updated guess (rows
added, rows dropped), no certified guess (the engine and OSQP), an exception inside the
shortcut, robot counts above ``MAX_ROBOTS`` and changing counts.
"""

from __future__ import annotations

import collections

import numpy as np
import pytest

import safety.shortcut as shortcut_module
from safety import (
    SingleIntegratorBarrier,
    SolverSettings,
    UnicycleBarrier,
    WheelLimits,
    uni_to_si,
)
from safety import robotarium as ours
from safety.report import Fallback
from tests._rps import load_rps, tight_qp, v2_copy
from tests.safety._reference import random_nominal, random_points, robotarium_rows
from tests.safety.test_safety_rps_dropins import (
    KINDS,
    V2_NAMES,
    Capture,
    _seed,
    _v2_problem,
    nominal_si,
    points,
    symmetric_octagon,
    unicycle_case,
)

TOL = 1e-6
pytestmark = pytest.mark.filterwarnings(
    "ignore::PendingDeprecationWarning", "ignore:Clarabel.rs terminated:UserWarning"
)


@pytest.fixture(scope="module")
def v2(tmp_path_factory):
    root = v2_copy(tmp_path_factory.mktemp("rps"))
    return load_rps(root, "utilities.barrier_certificates")["utilities.barrier_certificates"]


def _octagon(**kwargs):
    """V2's single-integrator certificate without a boundary (the drop-in)."""
    return ours.create_si_barrier_certificate(**kwargs)


def _reference(pts, nominal, ds=0.15, gamma=100.0, box=None, limit=0.2):
    """Exact optimum of the Robotarium rows written out independently (daqp), 2xN."""
    n = pts.shape[1]
    A, b = robotarium_rows(pts, ds, gamma, box, limits=None if limit is None else [limit] * n)
    x = tight_qp(np.eye(2 * n), -nominal.T.ravel(), A, b)
    assert x is not None
    return x.reshape(-1, 2).T, A, b


def _path(barrier):
    return barrier.last_report.shortcut


# -- the closed loop, against the real rps ----------------------------------------------


def _crossing_step(x, target, unicycle, d):
    pos = x[:2] + (d * np.vstack([np.cos(x[2]), np.sin(x[2])]) if unicycle else 0.0)
    dxi = 0.8 * (target - pos)
    dxi *= np.minimum(1.0, 0.15 / np.maximum(np.linalg.norm(dxi, axis=0), 1e-12))
    if not unicycle:
        return dxi
    c, s = np.cos(x[2]), np.sin(x[2])
    return np.vstack([c * dxi[0] + s * dxi[1], (-s * dxi[0] + c * dxi[1]) / d])


def _rps_optimum(v2, ref_f, name, nominal, x):
    """daqp's exact optimum (2, N) of the QP rps's ``ref_f`` builds on (nominal, x), as point
    velocities; V2's asymmetric first octagon face made symmetric (the documented difference)."""
    with Capture(v2, "_solve_qp", _v2_problem) as cap:
        ref_f(nominal.copy(), x.copy())
    P, q, G, h = cap.problems[0]
    if name in ("create_si_barrier_certificate", "create_uni_barrier_certificate"):
        h = symmetric_octagon(G, h, 0.2)
    return tight_qp(P, q, G, h).reshape(-1, 2).T


@pytest.mark.parametrize("n", [5, 20])
@pytest.mark.parametrize("name", V2_NAMES)
def test_closed_loop_matches_rps_qp_on_every_path(v2, name, n):
    """Robots crossing to antipodal points (bench_rps): every answer within 1e-6 of daqp
    on the QP rps built at that step; most calls reuse the previous active set."""
    unicycle = "uni" in name
    d = 0.05 if name == "create_uni_barrier_certificate" else 0.03
    f, ref_f = getattr(ours, name)(), getattr(v2, name)()
    theta = 2 * np.pi * np.arange(1, 2 * n, 2) / (2 * n)
    start = max(0.4, 0.05 * n) * np.vstack([np.cos(theta), 0.8 * np.sin(theta)])
    x = np.vstack([start, np.arctan2(start[1], start[0]) + np.pi + 0.3]) if unicycle else start
    paths = collections.Counter()
    for _ in range(110):
        nominal = _crossing_step(x, -start, unicycle, d)
        before = (nominal.copy(), x.copy())
        ref = _rps_optimum(v2, ref_f, name, nominal, x)
        out = f(nominal, x)
        assert np.array_equal(nominal, before[0]) and np.array_equal(x, before[1])
        got = uni_to_si(out, x, d) if unicycle else out
        assert np.abs(got - ref).max() <= TOL
        report = f.last_report
        assert report.fallback is Fallback.NONE and report.max_violation <= TOL
        paths[report.shortcut] += 1
        if unicycle:
            x = x + 0.033 * np.vstack([out[0] * np.cos(x[2]), out[0] * np.sin(x[2]), out[1]])
        else:
            x = x + 0.033 * out
    assert paths["active set"] > 70, paths
    assert paths[""] <= 5, paths  # the solver ran in at most a few calls


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("name", V2_NAMES)
def test_perturbed_sequences_match_rps_qp(v2, name, kind):
    """Random, crowded and near-wall configurations, then small moves of the same robots:
    the warm paths (previous and updated active sets) agree with daqp on rps's QP."""
    rng = np.random.default_rng(_seed("shortcut", name, kind))
    unicycle = "uni" in name
    d = 0.05 if name == "create_uni_barrier_certificate" else 0.03
    f, ref_f = getattr(ours, name)(), getattr(v2, name)()
    paths = collections.Counter()
    for n in (3, 8, 14):
        if unicycle:
            x, nominal = unicycle_case(rng, n, kind, 0.2, d)
        else:
            x = points(rng, n, kind, spacing=0.16)
            nominal = nominal_si(rng, x, kind)
        for _ in range(6):
            ref = _rps_optimum(v2, ref_f, name, nominal, x)
            out = f(nominal, x)
            got = uni_to_si(out, x, d) if unicycle else out
            assert np.abs(got - ref).max() <= TOL
            paths[_path(f)] += 1
            x = x.copy()
            x[:2] += rng.normal(scale=0.003, size=(2, n))
            nominal = nominal + rng.normal(scale=0.005, size=nominal.shape)
    assert paths["active set"] + paths["updated active set"] >= 6, paths


# -- each path on purpose -------------------------------------------------------------------


def test_nominal_that_satisfies_every_row_is_returned_bit_for_bit():
    f = _octagon()
    pts = np.array([[-1.0, 0.0, 1.0], [0.0, 0.5, 0.0]])
    nominal = np.array([[0.05, -0.03, 0.1], [0.02, 0.1, -0.07]])
    out = f(nominal, pts)
    assert _path(f) == "nominal" and np.array_equal(out, nominal) and out is not nominal
    report = f.last_report
    assert report.iterations == 0 and report.num_active == 0 and report.max_correction == 0.0
    assert report.num_pairs_kept == report.num_pairs == 3
    uni = ours.create_uni_barrier_certificate_with_boundary()
    poses = np.vstack([pts, [0.3, -2.0, 1.0]])
    dxu = np.array([[0.05, 0.08, -0.06], [0.4, -0.2, 0.1]])
    out = uni(dxu, poses)
    assert _path(uni) == "nominal" and np.array_equal(out, dxu) and out is not dxu


def _head_on(gap, speed=0.15):
    """Two robots ``gap`` apart on the x axis, driving at each other."""
    pts = np.array([[-gap / 2, gap / 2], [0.0, 0.0]])
    return pts, np.array([[speed, -speed], [0.0, 0.0]])


def test_previous_active_set_is_reused_and_certified():
    f = _octagon()
    pts, nominal = _head_on(0.2)
    f(nominal, pts)
    assert _path(f) == "updated active set"  # no previous set: the violated rows
    for step in range(1, 6):
        moved = pts + np.array([[0.001 * step, -0.001 * step], [0.0005 * step, 0.0]])
        out = f(nominal, moved)
        assert _path(f) == "active set"
        ref = _reference(moved, nominal)[0]
        assert np.abs(out - ref).max() <= 1e-9
        assert f.last_report.num_active == 1 and f.last_report.iterations == 0
        assert f.last_report.max_violation <= TOL


def test_active_set_grows_when_a_new_pair_binds():
    """Previous set {pair 0-1}; a third robot arrives: pair 0-2 is violated by the old
    set's answer, the guess grows by it and is certified."""
    f = _octagon()
    pts = np.array([[-0.1, 0.1, -0.1], [0.0, 0.0, 1.0]])
    nominal = np.array([[0.15, -0.15, 0.0], [0.0, 0.0, 0.0]])
    f(nominal, pts)
    assert f.last_report.num_active == 1
    pts2 = np.array([[-0.1, 0.1, -0.1], [0.0, 0.0, 0.19]])
    nominal2 = np.array([[0.15, -0.15, 0.0], [0.0, 0.0, -0.15]])
    out = f(nominal2, pts2)
    assert _path(f) == "updated active set"
    ref, A, b = _reference(pts2, nominal2)
    assert np.abs(out - ref).max() <= 1e-9
    tight = int(np.sum(np.abs(A @ ref.T.ravel() - b) < 1e-9))
    assert f.last_report.num_active == tight >= 2
    # ... and the grown set is reused on the next call.
    f(nominal2, pts2 + 0.0005)
    assert _path(f) == "active set"


def test_active_set_shrinks_when_a_pair_lets_go():
    """Previous set {0-1, 0-2}; robot 2 turns away: its multiplier goes negative, the row is
    dropped and {0-1} is certified."""
    f = _octagon()
    pts = np.array([[0.0, 0.2, -0.2], [0.0, 0.0, 0.0]])
    nominal = np.array([[0.0, -0.15, 0.15], [0.0, 0.0, 0.0]])
    f(nominal, pts)
    assert f.last_report.num_active == 2
    away = np.array([[0.0, -0.15, -0.15], [0.0, 0.0, 0.0]])
    out = f(away, pts)
    assert _path(f) == "updated active set"
    ref, A, b = _reference(pts, away)
    assert np.abs(out - ref).max() <= 1e-9
    assert f.last_report.num_active == 1 == int(np.sum(np.abs(A @ ref.T.ravel() - b) < 1e-9))
    apart = np.array([[0.0, 0.1, -0.1], [0.0, 0.0, 0.0]])
    assert np.array_equal(f(apart, pts), apart) and _path(f) == "nominal"  # all let go


@pytest.mark.parametrize("with_daqp", [False, True])
def test_without_a_certified_guess_osqp_answers_and_seeds_the_next_guess(monkeypatch, with_daqp):
    """Cold crowded clusters: where neither guess is certified, daqp's active set is
    (``"dual active set"``, with its iterations), or without it the engine solves (OSQP
    iterations, no shortcut); every answer is daqp's optimum; the next call reuses its set."""
    if not with_daqp:
        monkeypatch.setattr(shortcut_module, "_daqp", None)
    taken = "dual active set" if with_daqp else ""
    rng = np.random.default_rng(1)
    solved = 0
    for _ in range(30):
        n = int(rng.integers(6, 16))
        pts = random_points(rng, n, 0.15, kind="cluster", margin=0.01)
        nominal = random_nominal(rng, pts, 0.2)
        f = _octagon()
        out = f(nominal, pts)
        ref = _reference(pts, nominal)[0]
        assert np.abs(out - ref).max() <= TOL
        assert _path(f) != ("" if with_daqp else "dual active set")
        if _path(f) == taken:
            solved += 1
            assert f.last_report.iterations > 0 and f.last_report.fallback is Fallback.NONE
            moved = pts + rng.normal(scale=1e-4, size=pts.shape)
            out = f(nominal, moved)
            assert _path(f) == "active set"
            assert np.abs(out - _reference(moved, nominal)[0]).max() <= TOL
    assert solved >= 3


def test_engine_takes_over_from_a_shortcut_answer(monkeypatch):
    """A shortcut answer, then a call with no guess allowed and a new active set: the
    engine (warm-started from the shortcut's answer) solves it with OSQP, exactly, and its
    active set is the guess the shortcut certifies on the next call."""
    f = _octagon()
    pts = np.array([[-0.1, 0.1, -0.1], [0.0, 0.0, 0.5]])
    f(np.array([[0.15, -0.15, 0.0], [0.0, 0.0, 0.0]]), pts)  # pair 0-1 binds
    assert _path(f) == "updated active set"
    monkeypatch.setattr(shortcut_module, "_ATTEMPTS", 0)
    pts = np.array([[-0.1, 0.1, -0.1], [0.0, 0.0, 0.2]])
    nominal = np.array([[0.0, 0.1, 0.0], [0.0, 0.0, -0.15]])  # 0-1 part, 2 comes down on 0
    out = f(nominal, pts)
    assert _path(f) == "" and f.last_report.iterations > 0
    assert np.abs(out - _reference(pts, nominal)[0]).max() <= TOL
    monkeypatch.undo()
    moved = pts + np.array([[0.0, 0.001, 0.0], [0.0, 0.0, -0.001]])
    out = f(nominal, moved)
    assert _path(f) == "active set"
    assert np.abs(out - _reference(moved, nominal)[0]).max() <= 1e-9


def test_an_exception_in_the_shortcut_leaves_the_answer_to_the_engine(monkeypatch):
    f = _octagon()
    pts, nominal = _head_on(0.2)
    f(nominal, pts)

    def broken(*args, **kwargs):
        raise RuntimeError("LAPACK is having a bad day")

    monkeypatch.setattr(shortcut_module, "dposv", broken)
    out = f(nominal, pts + 0.001)
    assert _path(f) != "updated active set"
    assert np.abs(out - _reference(pts + 0.001, nominal)[0]).max() <= TOL
    assert np.isfinite(out).all() and f.last_report.fallback is Fallback.NONE
    monkeypatch.undo()
    f(nominal, pts + 0.002)  # rebuilt, then certified again
    f(nominal, pts + 0.003)
    assert _path(f) == "active set"


def test_robot_counts_above_the_dense_limit_and_changing_counts():
    rng = np.random.default_rng(4)
    f = _octagon()
    for n in (5, shortcut_module.MAX_ROBOTS + 1, 5, 8, 5):
        pts = random_points(rng, n, 0.15, kind="cluster", margin=0.03)
        nominal = random_nominal(rng, pts, 0.2)
        for k in range(3):
            moved = pts + 1e-4 * k
            out = f(nominal, moved)
            assert np.abs(out - _reference(moved, nominal)[0]).max() <= TOL
            assert f.num_robots == n and f.last_report.num_robots == n
            if n > shortcut_module.MAX_ROBOTS:
                assert f.last_report.shortcut != "updated active set"
                assert f.last_report.num_pairs_kept < f.last_report.num_pairs  # screened


def test_pinned_count_is_enforced_before_the_shortcut():
    f = SingleIntegratorBarrier(
        speed_limit="octagon", num_robots=2, solver_settings=SolverSettings(active_set=True)
    )
    pts = np.array([[-1.0, 0.0, 1.0], [0.0, 0.5, 0.0]])
    with pytest.raises(ValueError, match="pinned 2"):
        f(np.zeros((2, 3)), pts)


def test_returned_arrays_are_the_callers_and_reports_stay_put():
    f = _octagon()
    pts, nominal = _head_on(0.2)
    f(nominal, pts)
    out = f(nominal, pts + 0.001)
    report = f.last_report
    correction = report.max_correction
    assert correction == pytest.approx(np.linalg.norm(out - nominal, axis=0).max(), abs=1e-15)
    out[:] = 99.0  # the caller owns the answer: neither the report nor the next call see it
    assert f.last_report is report and f.last_report.max_correction == correction
    again = f(nominal, pts + 0.002)
    assert np.abs(again - _reference(pts + 0.002, nominal)[0]).max() <= 1e-9


def test_reports_agree_with_the_engine_alone():
    rng = np.random.default_rng(9)
    for _ in range(10):
        pts = random_points(rng, 7, 0.15, kind="cluster", margin=0.03)
        nominal = random_nominal(rng, pts, 0.2)
        fast = _octagon()
        plain = SingleIntegratorBarrier(
            safety_radius=0.15, boundary=None, speed_limit="octagon", max_speed=0.2
        )
        for k in range(3):
            moved = pts + 2e-4 * k
            a, b = fast(nominal, moved), plain(nominal, moved)
            assert np.abs(a - b).max() <= TOL
            ra, rb = fast.last_report, plain.last_report
            assert ra.num_active == rb.num_active and ra.num_robots == rb.num_robots
            assert ra.num_pairs == rb.num_pairs and ra.status is rb.status
            assert ra.max_correction == pytest.approx(rb.max_correction, abs=1e-8)
            assert ra.max_violation <= TOL and ra.total_time > 0.0


def test_prescale_and_unsafe_gain_through_the_shortcut():
    """v1's prescale mode (the nominal scaled first) and ``*_certificate2``'s second gain
    inside the radius: the shortcut's answers are the exact optima of those QPs."""
    rng = np.random.default_rng(5)
    f = ours.create_single_integrator_barrier_certificate2()
    seen = collections.Counter()
    for _ in range(4):
        pts = random_points(rng, 6, 0.17, kind="cluster", margin=0.02)
        pts[:, 1] = pts[:, 0] + [0.12, 0.05]  # inside the radius: h < 0
        nominal = random_nominal(rng, pts, 0.5)  # above 0.2 m/s: prescaled
        for k in range(4):
            moved = pts + 1e-4 * k
            out = f(nominal, moved)
            scaled = nominal * np.minimum(1.0, 0.2 / np.linalg.norm(nominal, axis=0))
            A, b = robotarium_rows(moved, 0.17, 100.0, None)
            b = np.where(b < 0.0, b * 1e4, b)  # 1e6 / 100 where h < 0
            ref = tight_qp(np.eye(12), -scaled.T.ravel(), A, b).reshape(-1, 2).T
            assert np.abs(out - ref).max() <= TOL
            correction = np.linalg.norm(out - nominal, axis=0).max()
            assert f.last_report.max_correction == pytest.approx(correction, abs=1e-12)
            seen[_path(f)] += 1
    assert seen["active set"] >= 6, seen


@pytest.mark.parametrize("wheels", [None, WheelLimits()])
def test_unicycle_lean_path_is_the_general_path_bit_for_bit(wheels):
    """Without obstacles the drop-ins (and, with wheel rows, the closed loop's barrier) map
    (v, omega) in fewer operations: the same floats."""
    rng = np.random.default_rng(3)
    for kind in KINDS:
        settings = SolverSettings(active_set=True)
        lean = UnicycleBarrier(wheel_limits=wheels, solver_settings=settings)
        general = UnicycleBarrier(wheel_limits=wheels, solver_settings=settings)
        for _ in range(8):
            poses, dxu = unicycle_case(rng, 6, kind, 0.2, 0.03)
            a = lean(dxu, poses)
            b = general(dxu, poses, np.zeros((2, 0)))  # empty obstacles: the general path
            assert np.array_equal(a, b) and _path(lean) == _path(general)
