"""OSQP backend: fast path equals the public API, exact refinement, persistence, quiet stdout."""

from __future__ import annotations

import ctypes
import io
import sys

import numpy as np
import pytest
import qpsolvers
import scipy.sparse as sp

from safety import SingleIntegratorBarrier, SolverSettings, available_solvers
from safety.backends import OSQPBackend, QPSolversBackend, QPStatus, make_backend
from safety.backends._quiet import POLISH_NOTICE, quiet_polish_notice
from safety.constraints import ConstraintLayout
from safety.pairs import pair_indices, pair_terms
from tests.safety._reference import (
    ARENA,
    max_violation,
    random_points,
    reference_solve,
    robotarium_rows,
)


def _problem(rng, n=12):
    pts = random_points(rng, n, 0.17, "cluster")
    i, j = pair_indices(n)
    e, _, rhs = pair_terms(pts, i, j, 0.17, 100.0)
    layout = ConstraintLayout(n, np.arange(i.size), robot_rows=True, octagon=True)
    layout.set_pairs(e, rhs)
    face = np.full(n, 0.2 * np.cos(np.pi / 8))
    layout.set_robot_rows(-np.repeat(face, 2), np.repeat(face, 2), face)
    v = 0.2 * (pts.mean(axis=1, keepdims=True) - pts)
    return pts, layout, v


def test_fast_path_equals_public_api():
    rng = np.random.default_rng(0)
    pts, layout, v = _problem(rng)
    fast, slow = OSQPBackend(SolverSettings()), OSQPBackend(SolverSettings(), fast_path=False)
    P = sp.identity(v.size, format="csc")
    A_slow = layout.A.copy()
    fast.setup(P, -v.T.ravel(), layout.A, layout.lower, layout.upper)
    slow.setup(P, -v.T.ravel(), A_slow, layout.lower.copy(), layout.upper.copy())
    assert fast.uses_fast_path and not slow.uses_fast_path
    for _ in range(5):  # move, update in place, solve warm
        pts = pts + rng.normal(scale=0.003, size=pts.shape)
        i, j = pair_indices(pts.shape[1])
        e, _, rhs = pair_terms(pts, i, j, 0.17, 100.0)
        layout.set_pairs(e, rhs)
        q = -(v + rng.normal(scale=0.01, size=v.shape)).T.ravel()
        fast.update(q, layout.A.data, layout.lower, layout.upper)
        slow.update(q, layout.A.data.copy(), layout.lower.copy(), layout.upper.copy())
        a, b = fast.solve(), slow.solve()
        assert a.status is b.status is QPStatus.SOLVED
        assert np.array_equal(a.x, b.x)
        assert a.iterations == b.iterations


@pytest.mark.parametrize(
    "refine, options",
    [("daqp", {"polishing": False}), (None, {"polishing": False}), (None, {})],
)
def test_refinement_reaches_the_exact_optimum_in_a_jam(refine, options, monkeypatch):
    assert refine is None or refine in qpsolvers.available_solvers  # a core dependency
    # With OSQP's own polishing switched off the answer is never certified, so every call
    # goes through the refinement (daqp, or OSQP resumed with tighter tolerances).
    calls = []
    original = OSQPBackend._refine

    def spy(self, tighten, budget=None):
        calls.append(tighten)
        return original(self, tighten, budget)

    monkeypatch.setattr(OSQPBackend, "_refine", spy)
    rng = np.random.default_rng(11)
    n, ds = 50, 0.17
    pts = random_points(rng, n, ds, "cluster", margin=0.002)
    dx = 0.2 * (pts.mean(axis=1, keepdims=True) - pts)
    settings = SolverSettings(
        eps_abs=1e-3, eps_rel=1e-3, refine_solver=refine, solver_options=options
    )
    barrier = SingleIntegratorBarrier(
        safety_radius=ds, speed_limit="octagon", solver_settings=settings
    )
    out = barrier(dx, pts)
    A, b = robotarium_rows(pts, ds, 100.0, ARENA, np.full(n, 0.2))
    if options:
        assert calls
    if refine is None and options:
        # No refiner and no polishing: an uncertified ADMM answer may only be returned as
        # the exact one if it really satisfies every row; otherwise a fallback is reported.
        if not barrier.last_report.fallback_used:
            assert max_violation(A, b, out) <= 1e-6
        else:
            assert np.all(np.linalg.norm(out, axis=0) <= 0.2 + 1e-6)
        return
    assert not barrier.last_report.fallback_used
    assert np.abs(out - reference_solve(dx, A, b)).max() <= 1e-4


def test_qpsolvers_backend_rejects_unknown_solver():
    with pytest.raises(ValueError, match="solver must be an installed qpsolvers backend"):
        QPSolversBackend("no-such-solver")
    assert "osqp" in available_solvers()
    assert isinstance(make_backend("osqp", SolverSettings()), OSQPBackend)


def test_workspace_persists_between_calls():
    rng = np.random.default_rng(1)
    pts = random_points(rng, 10, 0.17, "cluster")
    barrier = SingleIntegratorBarrier()
    dx = 0.2 * (pts.mean(axis=1, keepdims=True) - pts)
    barrier(dx, pts)
    backend = barrier._engine._backend
    rebuilt = []
    for _ in range(10):
        pts = pts + 0.001 * dx
        barrier(dx, pts)
        rebuilt.append(barrier.last_report.workspace_rebuilt)
        assert barrier._engine._backend is backend
    assert not any(rebuilt)


def _no_active_row_problem():
    """Box-constrained QP whose optimum (the origin) has no active row."""
    eye = sp.identity(2, format="csc")
    return eye, np.array([0.1, -0.2]), eye.copy(), -np.ones(2), np.ones(2)


def test_osqp_polish_notice_is_kept_out_of_stdout(capfd):
    import osqp

    P, q, A, lower, upper = _no_active_row_problem()
    control = osqp.OSQP()
    control.setup(P, q, A, lower, upper, verbose=False, polishing=True)
    control.solve(raise_error=False)
    printed = capfd.readouterr().out
    # The installed OSQP (1.x, the dev pin) prints it; if a release stops, this fails on
    # purpose: safety.backends._quiet is then dead code to remove, not a test to skip.
    assert POLISH_NOTICE in printed, f"OSQP {osqp.__version__} no longer prints the notice"
    for fast in (True, False):
        backend = OSQPBackend(SolverSettings(), fast_path=fast)
        backend.setup(P, q, A, lower, upper)
        assert backend.uses_fast_path is fast
        res = backend.solve()
        assert res.status is QPStatus.SOLVED
        assert np.allclose(res.x, -q, atol=1e-6)
    assert POLISH_NOTICE not in capfd.readouterr().out


def test_polish_notice_does_not_reach_stdout_from_the_filter(capfd, monkeypatch):
    # Re-filtering a filtered answer plus 1e-9 noise violates rows by less than eps_abs:
    # ADMM then ends with a zero dual iterate, and OSQP's polish prints its notice.
    notices = []
    original = OSQPBackend._run

    def spy(self):
        info, x, y = original(self)
        notices.append(int(info.status_polish) == 2)  # no active set found
        return info, x, y

    monkeypatch.setattr(OSQPBackend, "_run", spy)
    rng = np.random.default_rng(5)
    barrier = SingleIntegratorBarrier(speed_limit="octagon")
    for _ in range(150):
        pts = random_points(rng, int(rng.integers(2, 12)), 0.17, "cluster")
        out = barrier(0.2 * (pts.mean(axis=1, keepdims=True) - pts), pts)
        SingleIntegratorBarrier(speed_limit="octagon")(out + 1e-9 * rng.normal(size=out.shape), pts)
    assert sum(notices) > 0  # the notice's condition really occurred
    assert POLISH_NOTICE not in capfd.readouterr().out


def test_quiet_guard_drops_the_notice_written_the_way_osqp_writes_it(capfd):
    # OSQP writes through CPython's PySys_WriteStdout (to whatever sys.stdout is): call it
    # directly, independently of any OSQP version or problem.
    write = ctypes.pythonapi.PySys_WriteStdout
    write.argtypes = [ctypes.c_char_p]
    notice = (POLISH_NOTICE + " - no active set detected at optimal point\n").encode()
    with quiet_polish_notice:
        write(notice)
        write(b"other C-level output\n")
    write(notice)
    sys.stdout.flush()
    assert capfd.readouterr().out == "other C-level output\n" + notice.decode()


def test_quiet_guard_forwards_other_output_and_restores_stdout(capsys):
    before = sys.stdout
    with quiet_polish_notice:
        assert sys.stdout is not before
        print("from the loop")
        sys.stdout.write(POLISH_NOTICE + " - no active set detected at optimal point\n")
        with quiet_polish_notice:  # nested (or concurrent) solves share one stand-in
            print("nested")
        assert sys.stdout.encoding == before.encoding  # attributes are forwarded
    assert sys.stdout is before
    assert capsys.readouterr().out == "from the loop\nnested\n"
    with pytest.raises(RuntimeError), quiet_polish_notice:
        raise RuntimeError("solver trouble")
    assert sys.stdout is before
    other = io.StringIO()
    with quiet_polish_notice:
        sys.stdout = other  # replaced by someone else meanwhile: left alone
    assert sys.stdout is other
    sys.stdout = before
    # verbose OSQP keeps all of its output
    verbose = OSQPBackend(SolverSettings(solver_options={"verbose": True}))
    assert verbose._stdout_guard is not quiet_polish_notice
