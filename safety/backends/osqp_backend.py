"""OSQP (1.x API) with a persistent workspace: in-place updates, warm starts, polishing.

One :class:`OSQPBackend` holds one OSQP workspace per sparsity pattern.  Between
:meth:`OSQPBackend.setup` calls only values change (``update(q, l, u, Ax)``), so OSQP keeps
its symbolic factorisation and scaling, and each solve starts from the previous primal and
dual iterate (``warm_starting``).

Accuracy: ADMM runs to ``eps_abs``/``eps_rel`` and is then polished (active-set refinement,
exact to about 1e-9).  An answer counts as exact when polishing succeeded and both the
primal and the dual residual are below ``feasibility_tol`` (an approximate KKT certificate).
Otherwise -- polishing needs ADMM to have identified the active set, which degenerate jams
of many robots can delay for thousands of iterations -- the same QP is
handed to an exact active-set solver through qpsolvers (``refine_solver``, daqp by default)
and OSQP is warm-started from that answer; the refiner is also tried when ADMM hits its
iteration cap.  Without a refiner, a solved-but-uncertified answer is resumed with 100x
tighter tolerances (bounded by ``max_iter``) and polished again.

Speed: the public ``osqp.OSQP.update``/``solve`` wrappers cost about 25 us per call in
Python (clamping copies, a results namespace).  When the wrapped pybind11 solver object
exposes ``update_data_vec``/``update_data_mat``/``solve``/``info``/``solution`` (osqp 1.x),
they are called directly; otherwise the public API is used.  Both paths give identical
answers (tested).

Work: with a :class:`~safety.budget.WorkBudget`, a solve runs at most the iterations the
budget affords (``max_iter`` at most; the setting is changed only when the cap binds), the
dense refiner runs only if its cost fits, and what was done is charged.

Errors: any exception raised by OSQP (``OSQPException``, ``ValueError``, ``TypeError``,
``ZeroDivisionError``, ``MemoryError``, ...) in ``setup``, ``update``, ``warm_start`` or
``solve`` is reported as ``QPStatus.FAILED`` and the next ``setup`` starts afresh.

Quiet: OSQP 1.x prints a polish notice to stdout even with ``verbose=False``; every solve
with polishing on runs inside :data:`safety.backends._quiet.quiet_polish_notice`, which
drops that one line and nothing else (``verbose=True`` in ``solver_options`` keeps it).
"""

from __future__ import annotations

import contextlib
import time
from typing import Any

import numpy as np
import osqp
import scipy.sparse as sp
from numpy.typing import NDArray

from safety.backends._quiet import quiet_polish_notice
from safety.backends.base import QPResult, QPStatus
from safety.backends.qpsolvers_backend import QPSolversBackend
from safety.budget import WorkBudget
from safety.settings import SolverSettings

__all__ = ["OSQPBackend"]

_STATUS = {
    int(osqp.SolverStatus.OSQP_SOLVED): QPStatus.SOLVED,
    int(osqp.SolverStatus.OSQP_SOLVED_INACCURATE): QPStatus.INACCURATE,
    int(osqp.SolverStatus.OSQP_PRIMAL_INFEASIBLE): QPStatus.INFEASIBLE,
    int(osqp.SolverStatus.OSQP_PRIMAL_INFEASIBLE_INACCURATE): QPStatus.INFEASIBLE,
    int(osqp.SolverStatus.OSQP_MAX_ITER_REACHED): QPStatus.MAX_ITER,
    int(osqp.SolverStatus.OSQP_TIME_LIMIT_REACHED): QPStatus.MAX_ITER,
}
_POLISH_SUCCESS = 1
_POLISH_NO_ACTIVE_SET = 2
_REFINE_FACTOR = 1e-2
_FAST_API = ("update_data_vec", "update_data_mat", "solve", "info", "solution")


class OSQPBackend:
    """Persistent OSQP workspace for a fixed sparsity pattern.

    Parameters
    ----------
    settings : SolverSettings
        Tolerances, iteration cap, polishing, refiner and extra OSQP options
        (``solver_options``).
    fast_path : bool, optional
        Call the pybind11 solver object directly when available (default True).
    """

    name = "osqp"

    def __init__(self, settings: SolverSettings, *, fast_path: bool = True) -> None:
        self._settings = settings
        self._want_fast = fast_path
        self._solver: osqp.OSQP | None = None
        self._raw: Any = None
        self._infinity = 1e30
        self._P: sp.csc_matrix | None = None
        self._A: sp.csc_matrix | None = None
        self._q = np.zeros(0)
        self._lower = np.zeros(0)
        self._upper = np.zeros(0)
        self._lo_buf = np.zeros(0)
        self._hi_buf = np.zeros(0)
        self._options: dict[str, Any] = {
            "verbose": False,
            "eps_abs": settings.eps_abs,
            "eps_rel": settings.eps_rel,
            "eps_prim_inf": 1e-6,
            "eps_dual_inf": 1e-6,
            "max_iter": settings.max_iter,
            "polishing": settings.polish,
            "polish_refine_iter": 5,
            "check_termination": settings.check_termination,
            "warm_starting": True,
        }
        if settings.time_limit is not None:
            self._options["time_limit"] = settings.time_limit
        self._options.update(settings.solver_options)
        self._check_options()
        quiet = self._options.get("polishing") and not self._options.get("verbose")
        self._stdout_guard: contextlib.AbstractContextManager[Any] = (
            quiet_polish_notice if quiet else contextlib.nullcontext()
        )
        self._error = ""
        self._max_iter = int(self._options["max_iter"])
        self._iter_setting = self._max_iter
        self._size = 1
        refine = settings.refine_solver
        self._refiner = QPSolversBackend(refine) if refine is not None and settings.polish else None

    def _check_options(self) -> None:
        """Raise ValueError now, not in the control loop, if OSQP rejects the options."""
        one = sp.csc_matrix(np.ones((1, 1)))
        try:
            probe = osqp.OSQP(algebra="builtin")
            probe.setup(one, np.zeros(1), one, -np.ones(1), np.ones(1), **self._options)
        except (osqp.OSQPException, ValueError, TypeError, AssertionError) as exc:
            raise ValueError(
                f"solver_options must be settings OSQP accepts, got {self._options!r} "
                f"(OSQP rejected them: {exc!r})"
            ) from exc

    @property
    def uses_fast_path(self) -> bool:
        """Whether the pybind11 solver object is called directly."""
        return self._raw is not None

    def setup(
        self,
        P: sp.csc_matrix,
        q: NDArray[np.float64],
        A: sp.csc_matrix,
        lower: NDArray[np.float64],
        upper: NDArray[np.float64],
    ) -> None:
        """Build a new workspace (new pattern); the next solve starts cold.

        Parameters
        ----------
        P : scipy.sparse.csc_matrix
            Cost matrix (upper triangle used).
        q : numpy.ndarray
            Linear cost.
        A : scipy.sparse.csc_matrix
            Constraint matrix; kept by reference, its ``data`` may be updated in place.
        lower, upper : numpy.ndarray
            Row bounds (``l <= u`` required).
        """
        try:
            solver = osqp.OSQP(algebra="builtin")
            solver.setup(P, q, A, lower, upper, **self._options)
            infinity = float(solver.constant("OSQP_INFTY"))
        except Exception as exc:  # any OSQP failure is reported by solve(), never raised
            self._solver, self._raw, self._error = None, None, f"osqp setup error: {exc!r}"
            return
        self._error = ""
        self._iter_setting = self._max_iter
        self._size = A.nnz + A.shape[0] + A.shape[1]
        self._solver = solver
        self._P, self._A, self._q = P, A, q
        self._lower, self._upper = lower, upper
        self._infinity = infinity
        self._lo_buf = np.empty(A.shape[0])
        self._hi_buf = np.empty(A.shape[0])
        raw = getattr(solver, "_solver", None)
        fast = self._want_fast and raw is not None and all(hasattr(raw, a) for a in _FAST_API)
        self._raw = raw if fast else None

    def update(
        self,
        q: NDArray[np.float64],
        A_data: NDArray[np.float64] | None,
        lower: NDArray[np.float64],
        upper: NDArray[np.float64],
    ) -> None:
        """Replace values in place (the pattern of ``A`` must not change).

        Parameters
        ----------
        q : numpy.ndarray
            Linear cost.
        A_data : numpy.ndarray or None
            New CSC data of ``A`` in the setup pattern's order, or None if unchanged.
        lower, upper : numpy.ndarray
            Row bounds (``l <= u`` required; checked by the caller).
        """
        self._q, self._lower, self._upper = q, lower, upper
        if self._solver is None or self._A is None:
            return
        try:
            if A_data is not None and A_data is not self._A.data:
                self._A.data[:] = A_data
            raw = self._raw
            if raw is None:
                if A_data is None:
                    self._solver.update(q=q, l=lower, u=upper)
                else:
                    self._solver.update(q=q, l=lower, u=upper, Ax=self._A.data)
                return
            inf = self._infinity
            np.maximum(lower, -inf, out=self._lo_buf)
            np.minimum(upper, inf, out=self._hi_buf)
            raw.update_data_vec(q=q, l=self._lo_buf, u=self._hi_buf)
            if A_data is not None:
                raw.update_data_mat(P_x=None, P_i=None, A_x=self._A.data, A_i=None)
        except Exception as exc:
            self._solver, self._raw, self._error = None, None, f"osqp update error: {exc!r}"

    def warm_start(self, x: NDArray[np.float64] | None, y: NDArray[np.float64] | None) -> None:
        """Set the next starting iterate (None keeps OSQP's own for that part).

        Parameters
        ----------
        x : numpy.ndarray or None
            Primal start.
        y : numpy.ndarray or None
            Dual start (one entry per row).
        """
        if self._solver is not None and (x is not None or y is not None):
            try:
                self._solver.warm_start(x=x, y=y)
            except Exception as exc:
                self._solver, self._raw = None, None
                self._error = f"osqp warm start error: {exc!r}"

    def _run(self) -> tuple[Any, NDArray[np.float64], NDArray[np.float64]]:
        """One OSQP solve; returns (info, x, y) with copies of the iterates."""
        raw = self._raw
        if raw is None:
            assert self._solver is not None
            with self._stdout_guard:
                res = self._solver.solve(raise_error=False)
            return res.info, np.array(res.x), np.array(res.y)
        with self._stdout_guard:
            raw.solve()
        sol = raw.solution
        return raw.info, np.array(sol.x), np.array(sol.y)

    def _limit_iterations(self, cap: int) -> None:
        """Set OSQP's ``max_iter`` to ``cap`` (only when it differs from the current one)."""
        if cap != self._iter_setting:
            assert self._solver is not None
            self._solver.update_settings(max_iter=cap)
            self._iter_setting = cap

    def solve(self, budget: WorkBudget | None = None) -> QPResult:
        """Solve and polish; refine exactly if polishing fails.

        Parameters
        ----------
        budget : WorkBudget or None, optional
            Caps the iterations (and the refinement) of this solve; None: ``max_iter``.

        Returns
        -------
        QPResult
            The answer.  ``primal_residual`` is OSQP's primal residual ``||A x - z||_inf``
            with ``z`` in ``[l, u]`` (the filter measures the rows itself before using
            it).  Solver exceptions and an exhausted budget are reported as
            ``QPStatus.FAILED``.
        """
        if self._solver is None:
            return QPResult.failed(self._error)
        cap = self._max_iter if budget is None else budget.iterations(self._size, self._max_iter)
        if cap < 1:
            return QPResult.failed("work budget exhausted")
        t0 = time.perf_counter()
        try:
            self._limit_iterations(cap)
            info, x, y = self._run()
            iterations = int(info.iter)
            if budget is not None:
                budget.charge_iterations(iterations, self._size)
            solve_time = float(info.solve_time + info.polish_time)
            status = _STATUS.get(int(info.status_val), QPStatus.FAILED)
            residual = float(info.prim_res)
            polished = self._certified(info)
            raw_status = str(info.status)
            unfinished = status is QPStatus.MAX_ITER or (
                status.usable and self._settings.polish and not polished
            )
            if unfinished:
                refined = self._refine(tighten=status.usable, budget=budget)
                if refined is not None:
                    return QPResult(
                        x=refined.x,
                        y=refined.y,
                        status=QPStatus.SOLVED,
                        iterations=iterations + refined.iterations,
                        solve_time=solve_time + refined.solve_time,
                        primal_residual=refined.primal_residual,
                        polished=True,
                        raw_status=f"{raw_status}; refined ({refined.raw_status})",
                    )
        except Exception as exc:  # reported, never raised: see the module notes
            self._solver, self._raw = None, None
            self._error = f"osqp error in an earlier solve: {exc!r}"
            return QPResult.failed(f"osqp error: {exc!r}", solve_time=time.perf_counter() - t0)
        if status.usable and not (np.isfinite(x).all() and np.isfinite(residual)):
            status = QPStatus.FAILED
        if not status.usable:
            return QPResult.failed(
                raw_status, status=status, iterations=iterations, solve_time=solve_time
            )
        return QPResult(
            x=x,
            y=y,
            status=status,
            iterations=iterations,
            solve_time=solve_time,
            primal_residual=residual,
            polished=polished,
            raw_status=raw_status,
        )

    def _certified(self, info: Any) -> bool:
        """Polished with primal and dual residuals below ``feasibility_tol`` (near-exact KKT)."""
        tol = self._settings.feasibility_tol
        return (
            int(info.status_polish) in (_POLISH_SUCCESS, _POLISH_NO_ACTIVE_SET)
            and float(info.prim_res) <= tol
            and float(info.dual_res) <= tol
        )

    def _refine(self, tighten: bool, budget: WorkBudget | None = None) -> QPResult | None:
        """Exact answer after a failed polish or an iteration cap, or None.

        The refiner solves the same QP when configured and its dense cost fits in the
        budget; otherwise, if ``tighten``, OSQP resumes with tighter tolerances (within
        the budget's iterations).
        """
        assert self._solver is not None and self._A is not None and self._P is not None
        m, n = self._A.shape
        if self._refiner is not None and (budget is None or budget.dense_affordable(m, n)):
            self._refiner.setup(self._P, self._q, self._A, self._lower, self._upper)
            res = self._refiner.solve(budget)
            if res.x is not None and res.y is not None:
                self._solver.warm_start(x=res.x, y=res.y)
                return res
            return None
        if not tighten:
            return None
        cap = self._max_iter if budget is None else budget.iterations(self._size, self._max_iter)
        if cap < 1:
            return None
        s = self._settings
        self._limit_iterations(cap)
        self._solver.update_settings(
            eps_abs=s.eps_abs * _REFINE_FACTOR, eps_rel=s.eps_rel * _REFINE_FACTOR
        )
        try:
            info, x, y = self._run()
        finally:
            self._solver.update_settings(eps_abs=s.eps_abs, eps_rel=s.eps_rel)
        if budget is not None:
            budget.charge_iterations(int(info.iter), self._size)
        if not self._certified(info) or not np.isfinite(x).all():
            return None
        return QPResult(
            x=x,
            y=y,
            status=QPStatus.SOLVED,
            iterations=int(info.iter),
            solve_time=float(info.solve_time + info.polish_time),
            primal_residual=float(info.prim_res),
            polished=True,
            raw_status="osqp tightened",
        )
