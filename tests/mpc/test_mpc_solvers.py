"""The default solver against IPOPT and other QP back-ends; optional code generation."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from mpc import MPCSettings, Reference, SingleIntegratorMPC, SolveStatus, UnicycleMPC
from mpc.codegen import cache_key, generate_source
from mpc.transcription import transcribe


def _cases(seed: int, count: int):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        x = np.array([*rng.uniform(-1, 1, 2), rng.uniform(-np.pi, np.pi)])
        yield x, Reference.moving(rng.uniform(-1, 1, 2), rng.uniform(-0.1, 0.1, 2))


def test_sqp_gauss_newton_matches_ipopt_exact_hessian():
    sqp = UnicycleMPC(MPCSettings(tolerance=1e-9))
    ipopt = UnicycleMPC(MPCSettings(solver="ipopt", tolerance=1e-10, max_iter=500))
    for x, ref in _cases(seed=4, count=12):
        sqp.reset()
        ipopt.reset()
        a, b = sqp.solve(x, ref, max_speed=0.15), ipopt.solve(x, ref, max_speed=0.15)
        assert a.status is SolveStatus.OPTIMAL and b.status is SolveStatus.OPTIMAL
        assert a.cost == pytest.approx(b.cost, rel=1e-8)
        np.testing.assert_allclose(a.inputs, b.inputs, atol=2e-4)


def test_single_integrator_qp_matches_ipopt():
    sqp = SingleIntegratorMPC(MPCSettings(tolerance=1e-10))
    ipopt = SingleIntegratorMPC(MPCSettings(solver="ipopt", tolerance=1e-12, max_iter=500))
    for x, ref in _cases(seed=5, count=8):
        a, b = sqp.solve(x[:2], ref), ipopt.solve(x[:2], ref)
        assert a.cost == pytest.approx(b.cost, rel=1e-9)
        np.testing.assert_allclose(a.inputs, b.inputs, atol=1e-6)


@pytest.mark.parametrize("qp_solver", ["qpoases", "osqp"])
def test_other_qp_backends_give_the_same_plan(qp_solver):
    options = (
        {"qpsol_options": {"error_on_fail": False, "printLevel": "none"}}
        if qp_solver == "qpoases"
        else {}
    )
    default = UnicycleMPC(MPCSettings(tolerance=1e-8))
    other = UnicycleMPC(MPCSettings(qp_solver=qp_solver, tolerance=1e-8, solver_options=options))
    for x, ref in _cases(seed=6, count=4):
        default.reset()
        other.reset()
        a, b = default.solve(x, ref), other.solve(x, ref)
        assert a.cost == pytest.approx(b.cost, rel=1e-6)


def _key(model_class: type, settings: MPCSettings) -> str:
    """The cache key a compiled build of ``settings`` would have (nothing is compiled)."""
    settings = replace(settings, codegen=True)
    controller = model_class(replace(settings, codegen=False))
    problem = transcribe(controller.model, settings, controller.terminal_cost)
    return cache_key(generate_source(problem.fused, settings)[0], settings)


def test_codegen_cache_key_tracks_what_changes_the_code():
    base = MPCSettings(horizon=4)
    assert _key(UnicycleMPC, base) == _key(UnicycleMPC, MPCSettings(horizon=4))
    assert _key(UnicycleMPC, base) != _key(SingleIntegratorMPC, base)
    assert _key(UnicycleMPC, base) != _key(UnicycleMPC, MPCSettings(horizon=5))
    # where the library goes, how batches are threaded and the interpreted-only dense
    # Hessian do not change the code; the iteration limit and the weights do
    assert _key(UnicycleMPC, base) == _key(
        UnicycleMPC, MPCSettings(horizon=4, threads=2, codegen_dir="/x", dense_hessian=True)
    )
    assert _key(UnicycleMPC, base) != _key(UnicycleMPC, MPCSettings(horizon=4, max_iter=1))
    assert _key(UnicycleMPC, base) != _key(UnicycleMPC, MPCSettings(horizon=4, tolerance=1e-4))


def test_codegen_rejects_solvers_it_cannot_generate_before_compiling():
    with pytest.raises(ValueError, match="codegen"):
        UnicycleMPC(MPCSettings(codegen=True, solver="ipopt"))


def test_compiled_solver_gives_the_interpreted_answers(tmp_path):
    # Runs everywhere (CI has gcc): horizon 5 keeps the one C build to about a second.
    settings = MPCSettings(horizon=5, codegen=True, codegen_dir=str(tmp_path))
    compiled = UnicycleMPC(settings)
    interpreted = UnicycleMPC(MPCSettings(horizon=5))
    assert interpreted.codegen_report is None
    report = compiled.codegen_report
    assert report is not None and not report.cached and report.build_time > 0
    assert report.patches == ("gram",)  # J^T J on the upper triangle: the same bits
    again = UnicycleMPC(settings).codegen_report
    assert again is not None and again.cached and again.build_time == 0.0
    assert again.library == report.library and again.patches == ("gram",)
    states = np.array([[0.0, 0.5, -0.3], [0.0, -0.2, 0.4], [0.0, 2.0, -1.0]])
    refs = [
        Reference.point([1, 0]),
        Reference.moving([0, 0], [0.05, 0]),
        Reference.point([-1, 0.5]),
    ]
    for a, b in zip(
        compiled.solve_many(states, refs), interpreted.solve_many(states, refs), strict=True
    ):
        np.testing.assert_array_equal(a.inputs, b.inputs)  # to the last bit
        assert a.status is b.status
    for _ in range(10):  # a short closed loop: warm starts from each one's own plans
        a = compiled.solve_many(states, refs)
        b = interpreted.solve_many(states, refs)
        for x, y in zip(a, b, strict=True):
            np.testing.assert_array_equal(x.inputs, y.inputs)
            np.testing.assert_array_equal(x.predicted_states, y.predicted_states)
        u = np.column_stack([plan.u0 for plan in b])
        states = interpreted.model.rollout(states, u[:, None, :])[:, 1, :]
    assert len(list(tmp_path.glob("*.so"))) == 1
