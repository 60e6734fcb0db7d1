"""Transcription of the tracking OCP into one CasADi NLP, built once per settings.

Single shooting: the decision variables are the inputs U = (u_0, ..., u_{N-1}) (nu N);
the states are functions of U, so every iterate of the solver is a dynamically
feasible plan.  The parameter vector is ``P = (x_0, r_0, ..., r_N, u_{-1})`` with
x_0 the measured state, r_k the reference positions and u_{-1} the previous input (for
the rate cost).  The cost is a sum of squares f(U) = |res(U, P)|^2; ``sqpmethod``
gets its Gauss-Newton Hessian 2 J^T J (J = d res / d U, always positive semidefinite,
so the QPs are convex), formed by a matrix product on J at run time rather than as an
expanded symbolic expression, and by default takes full steps (``line_search`` for the
real-time iteration).  The input
constraints are linear: lbx <= U <= ubx (box) and lbg <= (G u_k)_k <= ubg (wheel or
speed-polygon rows), with all bounds solver inputs, so per-robot speed limits need no
rebuild.

:func:`transcribe` reads as its pipeline: :func:`_single_shooting` (the symbolic rollout,
its residuals and rows), the cost ``|res|^2``, :func:`_hessian`, ``nlpsol``, :func:`_post`
(predicted states, costs and the stationarity check) and :func:`_fused` (both in one
function, for batches).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from mpc.models import RobotModel
from mpc.settings import MPCSettings

__all__ = ["Transcription", "transcribe"]

# Options that silence a conic plugin (only keys the plugin knows).
_QUIET_QP: dict[str, dict[str, Any]] = {
    "qrqp": {"print_iter": False, "print_header": False, "print_info": False},
    "osqp": {"osqp": {"verbose": False}},
    "qpoases": {"printLevel": "none"},
    "proxqp": {},
    "daqp": {},
    "hpipm": {},
}


@dataclass(frozen=True, kw_only=True)
class Transcription:
    """The compiled problem of one model and settings.

    Attributes
    ----------
    solver : casadi.Function
        ``nlpsol`` with inputs (x0, p, lbx, ubx, lbg, ubg, lam_x0, lam_g0) and outputs
        (x, f, g, lam_x, lam_g, lam_p); lam_p is not computed (``calc_lam_p=False``).
    post : casadi.Function
        (U, U_guess, P, lam_x, lam_g) -> (states (nx, N+1), f(U), f(U_guess),
        stationarity = |grad f + G^T lam_g + lam_x|_inf).
    fused : casadi.Function
        ``solver`` then ``post`` in one function, for batches: inputs as ``solver``,
        outputs (x, lam_x, lam_g, states, f, f(x0), stationarity).
    n_inputs : int
        Number of decision variables nu N.
    n_rows : int
        Number of constraint rows ng N.
    n_params : int
        Length of P.
    """

    solver: ca.Function
    post: ca.Function
    fused: ca.Function
    n_inputs: int
    n_rows: int
    n_params: int


def _factor(p: NDArray[np.float64]) -> NDArray[np.float64]:
    """F with F^T F = P for a symmetric positive semidefinite P."""
    values, vectors = np.linalg.eigh(0.5 * (p + p.T))
    return np.asarray(np.sqrt(np.clip(values, 0.0, None))[:, None] * vectors.T, dtype=float)


def _nlpsol_options(settings: MPCSettings, hessian: ca.Function | None) -> dict[str, Any]:
    tol = settings.tolerance
    if settings.solver == "sqpmethod":
        qp_options: dict[str, Any] = {"error_on_fail": False}
        qp_options.update(_QUIET_QP.get(settings.qp_solver, {}))
        options: dict[str, Any] = {
            "qpsol": settings.qp_solver,
            "qpsol_options": qp_options,
            "hess_lag": hessian,
            "max_iter": settings.max_iter,
            # Default: full Gauss-Newton steps, each lands in the (linear) feasible set.  The
            # line search only ever failed on steps at machine precision, where it leaves
            # the multipliers half-updated (a false non-convergence); with one iteration
            # per call (real-time iteration) it shortens a step that would raise the cost.
            "max_iter_ls": settings.line_search,
            "beta": 0.5,  # halve the step per backtracking step
            "tol_pr": tol,
            "tol_du": tol,
            "print_header": False,
            "print_iteration": False,
            "print_status": False,
        }
    elif settings.solver == "ipopt":
        options = {
            "ipopt.print_level": 0,
            "ipopt.sb": "yes",
            "ipopt.max_iter": settings.max_iter,
            "ipopt.tol": tol,
            "ipopt.bound_relax_factor": 0.0,  # never return inputs outside their bounds
        }
    else:
        options = {}
    # calc_lam_p: the parameters' multipliers (an extra gradient evaluation per solve) are
    # never used
    options.update({"print_time": False, "error_on_fail": False, "calc_lam_p": False})
    options.update(settings.solver_options)
    return options


@dataclass(frozen=True, eq=False, kw_only=True)
class _SingleShooting:
    """The symbolic problem: decision variables, parameters, states, residuals, rows.

    ``residuals`` stacked is ``res`` (the cost is ``|res|^2``); ``state_terms`` and
    ``input_terms`` are the same residuals grouped by what they depend on (for the dense
    Hessian); ``rows`` stacked is ``g``.
    """

    u: ca.SX
    p: ca.SX
    states: list[ca.SX]
    residuals: list[ca.SX]
    state_terms: list[ca.SX]
    input_terms: list[ca.SX]
    rows: list[ca.SX]

    @property
    def res(self) -> ca.SX:
        """All cost residuals, stacked."""
        return ca.vertcat(*self.residuals)

    @property
    def g(self) -> ca.SX:
        """All constraint rows, stacked (an empty column without rows)."""
        return ca.vertcat(*self.rows) if self.rows else ca.SX(0, 1)


def transcribe(
    model: RobotModel, settings: MPCSettings, terminal_cost: NDArray[np.float64]
) -> Transcription:
    """Build the NLP and its post-processing function (see the module docstring).

    Parameters
    ----------
    model : RobotModel
        Dynamics, residuals and constraint rows.
    settings : MPCSettings
        Horizon, solver and options.
    terminal_cost : ndarray
        (2, 2) terminal weight P [1/m^2].

    Returns
    -------
    Transcription
        The solver, its post-processing and both fused, with the problem's sizes.
    """
    ocp = _single_shooting(model, settings, _factor(terminal_cost))
    res, g = ocp.res, ocp.g
    cost = ca.sumsqr(res)
    nlp = {"x": ocp.u, "p": ocp.p, "f": cost, "g": g}
    hessian = _hessian(ocp, res, g, settings) if settings.solver == "sqpmethod" else None
    solver = ca.nlpsol("mpc_solver", settings.solver, nlp, _nlpsol_options(settings, hessian))
    post = _post(ocp, cost, g)
    n_u, n_p, n_g = int(ocp.u.shape[0]), int(ocp.p.shape[0]), int(g.shape[0])
    return Transcription(
        solver=solver,
        post=post,
        fused=_fused(solver, post, n_u, n_p, n_g),
        n_inputs=n_u,
        n_rows=n_g,
        n_params=n_p,
    )


def _single_shooting(
    model: RobotModel, settings: MPCSettings, factor: NDArray[np.float64]
) -> _SingleShooting:
    """Roll the model out symbolically over the horizon and collect residuals and rows."""
    n, nx, nu = settings.horizon, model.nx, model.nu
    g_rows = model.constraint_matrix()
    u = ca.SX.sym("u", nu * n)
    p = ca.SX.sym("p", nx + 2 * (n + 1) + nu)
    x = p[:nx]
    ref = ca.reshape(p[nx : nx + 2 * (n + 1)], 2, n + 1)
    u_prev = p[nx + 2 * (n + 1) :]
    states, residuals, state_terms, input_terms, rows = [x], [], [], [], []
    for k in range(n):
        uk = u[k * nu : (k + 1) * nu]
        if k > 0:
            residuals.append(model.state_residual(x, ref[:, k]))
            state_terms.append(residuals[-1])
        residuals.append(model.input_residual(uk, u_prev))
        input_terms.append(residuals[-1])
        if g_rows.shape[0]:
            rows.append(ca.mtimes(ca.DM(g_rows), uk))
        u_prev = uk
        x = model.step(x, uk)
        states.append(x)
    residuals.append(model.terminal_residual(x, ref[:, n], factor))
    state_terms.append(residuals[-1])
    return _SingleShooting(
        u=u,
        p=p,
        states=states,
        residuals=residuals,
        state_terms=state_terms,
        input_terms=input_terms,
        rows=rows,
    )


def _hessian(ocp: _SingleShooting, res: ca.SX, g: ca.SX, settings: MPCSettings) -> ca.Function:
    """Return the Gauss-Newton ``hess_lag`` of ``sqpmethod`` (sparse, or a dense BLAS block)."""
    # Compiled code keeps the sparse product (no BLAS to link into the library).
    blas = _dense_blas() if settings.dense_hessian and not settings.codegen else None
    if blas is None:  # the product J^T J of the residuals in their own order
        return _gauss_newton_hessian(ocp.u, ocp.p, [res], g.shape[0], None)
    terms = [ca.vertcat(*ocp.state_terms), ca.vertcat(*ocp.input_terms)]
    return _gauss_newton_hessian(ocp.u, ocp.p, terms, g.shape[0], blas)


def _post(ocp: _SingleShooting, cost: ca.SX, g: ca.SX) -> ca.Function:
    """(U, U_guess, P, lam_x, lam_g) -> (states, f(U), f(U_guess), stationarity)."""
    u, p = ocp.u, ocp.p
    n_u = u.shape[0]
    u_guess = ca.SX.sym("u_guess", n_u)
    lam_x = ca.SX.sym("lam_x", n_u)
    lam_g = ca.SX.sym("lam_g", g.shape[0])
    f_fun = ca.Function("mpc_cost", [u, p], [cost])
    grad = ca.gradient(cost, u) + lam_x
    if g.shape[0]:
        grad += ca.mtimes(ca.jacobian(g, u).T, lam_g)
    return ca.Function(
        "mpc_post",
        [u, u_guess, p, lam_x, lam_g],
        [ca.horzcat(*ocp.states), cost, f_fun(u_guess, p), ca.norm_inf(grad)],
        ["u", "u_guess", "p", "lam_x", "lam_g"],
        ["states", "cost", "cost_guess", "stationarity"],
        {"cse": True},
    )


def _dense_blas() -> str | None:
    """Name of CasADi's BLAS plugin for dense MX products, or None (CasADi < 3.8)."""
    has_blas = getattr(ca, "has_blas", None)
    return "classic" if has_blas is not None and has_blas("classic") else None


def _gauss_newton_hessian(
    u: ca.SX, p: ca.SX, blocks: list[ca.SX], n_g: int, blas: str | None
) -> ca.Function:
    """Return the Gauss-Newton Hessian 2 lam_f J^T J of |res|^2 as a ``hess_lag`` function.

    ``blocks`` are residual blocks whose stacking is ``res`` up to row order; J^T J is
    the sum of the blocks' products, formed at run time rather than expanded
    symbolically.  With ``blas`` (a CasADi BLAS plugin name) the first block (the state
    residuals: each depends on every earlier input, a dense lower block triangle in
    single shooting, most of the work) is densified and multiplied by BLAS; the others
    are always multiplied as sparse matrices.
    """
    jacobians = [ca.jacobian(block, u) for block in blocks]
    if blas is not None:
        jacobians[0] = ca.densify(jacobians[0])
    jac = ca.Function("mpc_res_jac", [u, p], jacobians, {"cse": True})
    um, pm = ca.MX.sym("x", u.shape[0]), ca.MX.sym("p", p.shape[0])
    lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", n_g)
    jacobians = jac.call([um, pm])
    first = jacobians[0]
    product = ca.mtimes(first.T, first, blas) if blas is not None else ca.mtimes(first.T, first)
    for block in jacobians[1:]:
        product = ca.mac(block.T, block, product)
    return ca.Function(
        "mpc_gn_hess",
        [um, pm, lam_f, lam_g],
        [2.0 * lam_f * product],
        ["x", "p", "lam_f", "lam_g"],
        ["hess_gamma_x_x"],
    )


def _fused(solver: ca.Function, post: ca.Function, n_u: int, n_p: int, n_g: int) -> ca.Function:
    """One function for a batch: the solve followed by its post-processing."""
    u0, p = ca.MX.sym("u0", n_u), ca.MX.sym("p", n_p)
    lbx, ubx = ca.MX.sym("lbx", n_u), ca.MX.sym("ubx", n_u)
    lbg, ubg = ca.MX.sym("lbg", n_g), ca.MX.sym("ubg", n_g)
    lam_x0, lam_g0 = ca.MX.sym("lam_x0", n_u), ca.MX.sym("lam_g0", n_g)
    out = solver(x0=u0, p=p, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg, lam_x0=lam_x0, lam_g0=lam_g0)
    states, cost, cost_guess, stationarity = post(out["x"], u0, p, out["lam_x"], out["lam_g"])
    return ca.Function(
        "mpc_fused",
        [u0, p, lbx, ubx, lbg, ubg, lam_x0, lam_g0],
        [out["x"], out["lam_x"], out["lam_g"], states, cost, cost_guess, stationarity],
    )
