"""The patches of the generated C (mpc._csource): same bits, or the same QP optimum."""

from __future__ import annotations

import dataclasses
import logging

import casadi as ca
import numpy as np
import pytest

from mpc import MPCSettings, Reference, UnicycleMPC
from mpc._csource import PATCHES, apply_patches
from mpc.codegen import cache_key, generate_source, load_compiled, wanted_patches


def _gram_function() -> ca.Function:
    """(J values, Z) -> mac(J^T, J, Z) for a J shaped like single shooting's (lower blocks)."""
    pattern = np.tril(np.ones((9, 6)), k=2)
    pattern[7] = 0.0
    pattern[:, 4] = 0.0  # a column without nonzeros
    sparsity = ca.sparsify(ca.DM(pattern)).sparsity()
    values = ca.MX.sym("j", sparsity.nnz())
    jac = ca.MX(sparsity, values)
    z = ca.MX.sym("z", 6, 6)
    return ca.Function("gram_test", [values, z], [ca.mac(jac.T, jac, z)])


def test_gram_kernel_gives_the_bits_of_casadi_mtimes(tmp_path):
    function = _gram_function()
    settings = MPCSettings(codegen=True, codegen_dir=str(tmp_path))
    compiled, report = load_compiled(function, settings, "GramTest")
    assert report.patches == ("gram",)
    rng = np.random.default_rng(3)
    nnz = function.size1_in(0)
    for case in range(40):
        values = rng.normal(size=nnz) * 10.0 ** rng.integers(-8, 8, nnz)
        values[rng.random(nnz) < 0.2] = 0.0  # numerical zeros in the pattern
        if case % 4 == 0:
            start = np.zeros((6, 6))  # what the Hessian starts from (its kernel path)
        elif case % 4 == 1:
            start = rng.normal(size=(6, 6))
            start = start + start.T  # symmetric: the kernel path
        else:
            start = rng.normal(size=(6, 6))  # not symmetric: casadi_mtimes itself
        expected = np.array(function(values, start))
        got = np.array(compiled(values, start))
        assert got.tobytes() == expected.tobytes()
    if case % 4 == 0:  # the zero start gives an exactly symmetric product
        assert np.array_equal(got, got.T)


def test_patches_apply_to_this_casadi_version_and_leave_other_text_alone():
    mpc = UnicycleMPC(MPCSettings(horizon=3))
    generator = ca.CodeGenerator("probe.c", {"with_header": False})
    generator.add(mpc._problem.fused)
    source = generator.dump()
    patched, applied = apply_patches(source, PATCHES)
    # CasADi 3.8 writes the text both patches look for (a new version that does not is
    # built unpatched, with a warning; this test then says the patches need updating).
    assert applied == PATCHES
    assert patched.count("mpc_gram(") == 2  # the kernel and its one call (J^T J)
    assert "EXIT_OVERDETERMINED_INITIAL" in patched
    unchanged, none = apply_patches("int f(void) { return 0; }\n", PATCHES)
    assert unchanged == "int f(void) { return 0; }\n" and none == ()


def test_a_patch_that_does_not_apply_is_logged_and_the_build_goes_on(tmp_path, caplog):
    x = ca.MX.sym("x", 2)
    function = ca.Function("no_product", [x], [2.0 * x])  # no J^T J to patch
    settings = MPCSettings(codegen=True, codegen_dir=str(tmp_path), qp_warm_start=True)
    with caplog.at_level(logging.WARNING, logger="mpc.codegen"):
        compiled, report = load_compiled(function, settings, "NoProduct")
    assert report.patches == () and not report.cached
    assert "'gram'" in caplog.text and "'warm_qp'" in caplog.text
    np.testing.assert_array_equal(np.array(compiled([1.0, -3.0])).ravel(), [2.0, -6.0])
    again = load_compiled(function, settings, "NoProduct")[1]
    assert again.cached and again.patches == ()


def test_qp_warm_start_is_validated_and_part_of_the_cache_key():
    for bad in (1, "yes", None):
        with pytest.raises(ValueError, match="qp_warm_start"):
            MPCSettings(qp_warm_start=bad)
    warm = MPCSettings(horizon=3, qp_warm_start=True)
    cold = MPCSettings(horizon=3)
    fused = UnicycleMPC(cold)._problem.fused
    warm_source, warm_patches = generate_source(fused, warm)
    cold_source, cold_patches = generate_source(fused, cold)
    assert (warm_patches, cold_patches) == (("gram", "warm_qp"), ("gram",))
    assert cache_key(warm_source, warm) != cache_key(cold_source, cold)
    assert cache_key(cold_source, cold) == cache_key(generate_source(fused, cold)[0], cold)
    assert wanted_patches(MPCSettings()) == ("gram",)
    assert wanted_patches(warm) == ("gram", "warm_qp")
    assert wanted_patches(MPCSettings(qp_warm_start=True, qp_solver="osqp")) == ("gram",)


def _warm_loop(compiled: UnicycleMPC, interpreted: UnicycleMPC, steps: int):
    """A closed loop of both from each one's own warm starts: yields both batches per step."""
    # one robot per column (x, y, heading)
    states = np.array([[0.0, 0.5, -0.3], [0.0, -0.2, 0.4], [0.0, 2.0, -1.0], [0.4, 0.0, 3.0]]).T
    refs = [
        Reference.point([1, 0]),
        Reference.moving([0, 0], [0.05, 0]),
        Reference.point([-1, 0.5]),
        Reference.moving([-2, 1], [0.0, -0.1]),  # far: at the turn-rate limit, rows active
    ]
    speeds = [0.2, 0.12, 0.2, 0.2]
    for _ in range(steps):
        a = compiled.solve_many(states, refs, max_speed=speeds)
        b = interpreted.solve_many(states, refs, max_speed=speeds)
        yield a, b
        u = np.column_stack([plan.u0 for plan in b])
        states = interpreted.model.rollout(states, u[:, None, :])[:, 1, :]


@pytest.mark.parametrize("tight", [True, False])
def test_warm_started_qps_give_the_interpreted_answers(tmp_path, tight):
    # The QPs and their optima are those of the cold start; the active-set path differs, so
    # iterates differ by rounding, which the SQP's stopping test at its tolerance can turn
    # into up to about the tolerance in the weakly determined last inputs of a plan
    # (measured 1.2e-3 at the default 1e-3, 2e-11 solved tightly).  Solved tightly, every
    # input agrees to 1e-9; at the default tolerance the first inputs (the commands) do.
    extra = {"tolerance": 1e-10, "max_iter": 60} if tight else {}
    settings = MPCSettings(
        horizon=5, codegen=True, codegen_dir=str(tmp_path), qp_warm_start=True, **extra
    )
    compiled = UnicycleMPC(settings)
    assert compiled.codegen_report is not None
    assert compiled.codegen_report.patches == ("gram", "warm_qp")
    interpreted = UnicycleMPC(MPCSettings(horizon=5, **extra))
    at_limit = 0
    for a, b in _warm_loop(compiled, interpreted, 25):
        for x, y in zip(a, b, strict=True):
            assert x.status is y.status
            np.testing.assert_allclose(x.u0, y.u0, rtol=0, atol=1e-9)
            np.testing.assert_allclose(x.inputs, y.inputs, rtol=0, atol=1e-9 if tight else 1e-2)
            at_limit += int(np.sum(np.isclose(np.abs(y.inputs[1]), 3.636363, atol=1e-5)))
    assert at_limit > 10  # warm working sets were not empty


def test_a_linearly_dependent_warm_set_falls_back_to_the_cold_start(tmp_path):
    # Every multiplier nonzero: 2 N bounds + 2 N wheel rows marked active for 2 N inputs is
    # overdetermined (DAQP refuses it), so the QP is set up again from the empty set.
    settings = MPCSettings(horizon=5, codegen=True, codegen_dir=str(tmp_path), qp_warm_start=True)
    compiled = UnicycleMPC(settings)._fused
    plain = UnicycleMPC(MPCSettings(horizon=5))._problem.fused
    rng = np.random.default_rng(7)
    n_u, n_p = plain.size1_in(0), plain.size1_in(1)
    n_g = plain.size1_in(4)
    limit = 2 * 0.016 * 12.5  # 2 r phi_max [m/s]
    for _ in range(20):
        p = np.concatenate([rng.uniform(-1, 1, 3), rng.uniform(-1, 1, n_p - 5), [0.1, 0.0]])
        u0 = np.tile([0.05, 0.5], n_u // 2)
        lbx, ubx = np.tile([-0.2, -3.6], n_u // 2), np.tile([0.2, 3.6], n_u // 2)
        lam = rng.choice([-1.0, 1.0], n_u + n_g) * rng.uniform(0.1, 2.0, n_u + n_g)
        args = [u0, p, lbx, ubx, -limit * np.ones(n_g), limit * np.ones(n_g), lam[:n_u], lam[n_u:]]
        expected, got = plain(*args), compiled(*args)
        assert all(np.isfinite(np.array(out)).all() for out in got)
        np.testing.assert_allclose(np.array(got[0]), np.array(expected[0]), rtol=0, atol=1e-9)
        # stationarity |grad L|_inf with the returned multipliers: the same solve's
        assert float(got[6]) == pytest.approx(float(expected[6]), rel=1e-6, abs=1e-12)


class _OffByOneUlp(UnicycleMPC):
    """The same settings, a terminal weight one ulp away (as another BLAS kernel gives)."""

    def _terminal_cost(self) -> np.ndarray:
        cost = super()._terminal_cost()
        return np.nextafter(cost, np.inf) * (cost != 0) + cost * (cost == 0)


def test_a_cached_library_is_only_reused_for_the_same_problem_to_the_last_bit(tmp_path):
    # The DARE terminal cost is computed when the controller is built, and its last bits
    # depend on the BLAS kernels (the processor) and the scipy version. A library compiled
    # for other bits must not be loaded for these settings: the compiled solver would then
    # solve another problem than the interpreted one. So the key hashes the source.
    settings = MPCSettings(horizon=4, codegen=True, codegen_dir=str(tmp_path))
    first = UnicycleMPC(settings)
    shifted = _OffByOneUlp(settings)
    assert np.any(shifted.terminal_cost != first.terminal_cost)
    assert shifted.codegen_report.library != first.codegen_report.library
    assert not shifted.codegen_report.cached
    assert UnicycleMPC(settings).codegen_report.cached  # the same problem: the same library
    interpreted = _OffByOneUlp(dataclasses.replace(settings, codegen=False))
    x = np.array([[0.0, 0.3], [0.0, -0.2], [0.1, 2.0]])
    refs = [Reference.point([0.5, 0.2]), Reference.moving([0.0, 0.4], [0.05, 0.0])]
    got = [p.inputs for p in shifted.solve_many(x, refs)]
    want = [p.inputs for p in interpreted.solve_many(x, refs)]
    np.testing.assert_array_equal(np.stack(got), np.stack(want))  # bit for bit
