"""The filter itself: screening, in-place assembly, persistent solve, fallback, report.

:class:`BarrierEngine` works on points and single-integrator velocities only; the public
barriers in :mod:`safety.barriers` validate inputs and map unicycles to projection points
(and, with wheel limits, hand over the heading-dependent wheel-row coefficients).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from safety._validation import check_instance, check_integer
from safety.active_set import active_set_solve
from safety.backends import (
    QPBackend,
    QPResult,
    QPSolversBackend,
    QPStatus,
    make_backend,
    max_row_violation,
)
from safety.budget import WorkBudget
from safety.constraints import OCTAGON_FACE, ConstraintLayout, boundary_bounds
from safety.fallback import RowSet, solve_relaxed
from safety.pairs import binding_candidates, pair_indices, pair_lhs, pair_terms, with_margin
from safety.report import Fallback, FilterReport
from safety.scaled import scaled_nominal
from safety.settings import BarrierSettings, SolverSettings

__all__ = ["BarrierEngine"]

_RELAXED_TOL_FACTOR = 100.0  # fallback answers are accepted with 100x feasibility_tol
_MODERATE_PENALTY = 100.0  # slack weight of the last relaxed attempt (well scaled for ADMM)
_SHRINK_INTERVAL = 50  # calls between checks whether the kept pair set became too large
_SHRINK_SLACK = 8  # ... it is rebuilt when larger than 1.5x the fresh set plus this


class BarrierEngine:
    """Stateful barrier-certificate QP for a varying set of points.

    Parameters
    ----------
    settings : BarrierSettings
        Rows and gains.
    solver : str
        Backend name (see :func:`safety.backends.make_backend`).
    solver_settings : SolverSettings
        Numerical settings.
    num_robots : int or None
        Pin the robot count: calls with another count raise ``ValueError``.  ``None`` (the
        default) rebuilds the workspace transparently whenever the count changes.
    wheel_bound : float or None
        ``phi_max`` [rad/s]: add two hard wheel rows per robot, ``|coef_i u_i| <= phi_max``,
        whose coefficients every call passes as ``wheel_coef`` (see :mod:`safety.wheels`).
        None (default) leaves them out.

    Raises
    ------
    ValueError
        On an unknown solver, or a pinned count that contradicts a per-robot speed limit.
    """

    def __init__(
        self,
        settings: BarrierSettings,
        solver: str,
        solver_settings: SolverSettings,
        num_robots: int | None = None,
        wheel_bound: float | None = None,
    ) -> None:
        check_instance(settings, BarrierSettings, "settings", optional=False)
        check_instance(solver_settings, SolverSettings, "solver_settings", optional=False)
        # Backends are created (and their options validated) here, never in the loop; a
        # backend object survives robot-count changes (setup() builds a new workspace).
        self._backend: QPBackend = make_backend(solver, solver_settings)
        self._relaxed_chain = self._make_relaxed_chain(solver, solver_settings)
        fixed = settings.fixed_robot_count
        if num_robots is not None:
            num_robots = check_integer(num_robots, "num_robots", minimum=0)
            if fixed is not None and fixed != num_robots:
                raise ValueError(
                    f"num_robots must be None or the {fixed} robots of the per-robot "
                    f"max_speed, got {num_robots}"
                )
        self.settings = settings
        self.solver = solver
        self.solver_settings = solver_settings
        self.pinned = int(num_robots) if num_robots is not None else fixed
        self.wheel_bound = wheel_bound
        self.last_report: FilterReport | None = None
        # Screening bounds are computed without the wheel rows; those only shrink the
        # feasible set, so the bounds (and the prescale check at the answer) stay valid.
        self._verify = solver_settings.prune_pairs and not settings.octagon
        self._corners: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None
        if settings.boundary is not None:
            xmin, xmax, ymin, ymax = settings.boundary
            r = 0.5 * settings.safety_radius
            self._corners = (np.array([xmin + r, ymin + r]), np.array([xmax - r, ymax - r]))
        self._n: int | None = None
        if self.pinned is not None:
            self._reset(self.pinned)

    @property
    def num_robots(self) -> int | None:
        """Robot count the current workspace was built for (None before the first call)."""
        return self._n

    def _reset(self, n: int) -> None:
        s = self.settings
        self._n = n
        self._i, self._j = pair_indices(n)
        self._limits = s.limits(n)
        self._face = self._limits * OCTAGON_FACE if s.octagon else None
        self._face2 = np.repeat(self._face, 2) if self._face is not None else None
        self._speed_sum = self._limits[self._i] + self._limits[self._j]
        self._layout: ConstraintLayout | None = None
        self._backend_layout: ConstraintLayout | None = None
        self._constant_rows: ConstraintLayout | None = None
        self._kept = np.zeros(self._i.size, dtype=bool)
        self._calls_since_rebuild = 0
        self._P = sp.identity(2 * n, format="csc")
        self._x_prev: NDArray[np.float64] | None = None
        self._y_prev: NDArray[np.float64] | None = None
        self._stale_iterate = False

    # -- per-call pieces -------------------------------------------------------------
    def _prescale(self, nominal: NDArray[np.float64]) -> NDArray[np.float64]:
        norms = np.hypot(nominal[0], nominal[1])
        over = norms > self._limits
        if not over.any():
            return nominal
        factor = np.ones_like(norms)
        factor[over] = self._limits[over] / norms[over]
        return nominal * factor

    def _choose_pairs(
        self,
        dist: NDArray[np.float64],
        rhs: NDArray[np.float64],
        extra: NDArray[np.bool_] | None = None,
    ) -> bool:
        """Make the kept set contain every pair that may bind (and ``extra``); True if rebuilt.

        Candidates use ``S_ij = m_i + m_j`` (see :mod:`safety.pairs`).  The set only grows
        between rebuilds; a rebuild takes the candidates within ``screen_margin``, and every
        ``_SHRINK_INTERVAL`` calls an oversized set is rebuilt smaller.
        """
        prune = self.solver_settings.prune_pairs
        if not prune:
            need = np.ones(dist.size, dtype=bool)
        else:
            need = binding_candidates(dist, rhs, self._speed_sum)
            if extra is not None:
                need |= extra
        if self._layout is not None and not (need & ~self._kept).any():
            self._calls_since_rebuild += 1
            if not prune or self._calls_since_rebuild < _SHRINK_INTERVAL:
                return False
            self._calls_since_rebuild = 0
            fresh = self._with_margin(need, dist)
            if self._kept.sum() <= 1.5 * fresh.sum() + _SHRINK_SLACK:
                return False
            need = fresh
        elif prune:
            need = self._with_margin(need, dist)
        self._calls_since_rebuild = 0
        self._kept = need
        old = self._layout
        self._layout = ConstraintLayout(
            self._n or 0,
            np.flatnonzero(need),
            robot_rows=self.settings.boundary is not None or self.settings.octagon,
            octagon=self.settings.octagon,
            wheel_bound=self.wheel_bound,
        )
        if old is not None and self._y_prev is not None:
            self._y_prev = self._layout.map_duals(old, self._y_prev)
        else:
            self._y_prev = None
        return True

    def _with_margin(self, need: NDArray[np.bool_], dist: NDArray[np.float64]) -> NDArray[np.bool_]:
        s = self.settings
        margin = self.solver_settings.screen_margin
        return need | with_margin(dist, self._speed_sum, s.safety_radius, s.barrier_gain, margin)

    def _fill(
        self,
        e: NDArray[np.float64],
        rhs: NDArray[np.float64],
        box: tuple[NDArray[np.float64], NDArray[np.float64]] | None,
        wheel_coef: NDArray[np.float64] | None,
        face: NDArray[np.float64] | None,
    ) -> None:
        """Write this call's values into the current layout."""
        layout = self._layout
        assert layout is not None
        layout.set_pairs(e, rhs)
        if layout.wheels:
            assert wheel_coef is not None
            layout.set_wheels(wheel_coef)
        # Without a boundary the per-robot rows are the octagon's constant bounds: written once
        # per layout.
        constant = box is None and face is self._face
        if layout.robot_rows and not (constant and self._constant_rows is layout):
            face2 = self._face2 if face is self._face else np.repeat(face, 2)
            if face2 is None:
                assert box is not None
                ax_lo, ax_hi = box
            elif box is None:
                ax_lo, ax_hi = -face2, face2
            else:
                ax_lo, ax_hi = np.maximum(box[0], -face2), np.minimum(box[1], face2)
            layout.set_robot_rows(ax_lo, ax_hi, face)
            self._constant_rows = layout if constant else None

    def _pin_static(
        self,
        n: int,
        num_static: int,
        box: tuple[NDArray[np.float64], NDArray[np.float64]] | None,
    ) -> tuple[tuple[NDArray[np.float64], NDArray[np.float64]] | None, NDArray[np.float64]]:
        """Box and octagon faces with the last ``num_static`` points held still.

        Their octagon faces become 0 (velocity exactly zero, a hard row also in the relaxed
        fallback) and their boundary rows are lifted (a static point may sit on a wall).
        """
        if self._face is None:
            raise ValueError(
                f"num_static must be 0 without the octagon speed rows (speed_limit="
                f"'octagon' or 'both'), got {num_static}"
            )
        face = self._face.copy()
        face[n - num_static :] = 0.0
        if box is not None:
            lo, hi = box[0].copy(), box[1].copy()
            lo[2 * (n - num_static) :] = -np.inf
            hi[2 * (n - num_static) :] = np.inf
            box = (lo, hi)
        return box, face

    def _solve_exact(self, v_nom: NDArray[np.float64], budget: WorkBudget) -> QPResult:
        layout = self._layout
        assert layout is not None
        if layout.num_rows == 0:
            return QPResult(v_nom, None, QPStatus.SKIPPED, 0, 0.0, 0.0, True, "no rows")
        lower, upper = layout.lower, layout.upper
        warm = self.solver_settings.active_set
        if warm:
            dense = layout.dense()
            av = dense @ v_nom
        else:
            if (lower > upper).any():
                return QPResult(None, None, QPStatus.INFEASIBLE, 0, 0.0, np.inf, False, "l > u")
            av = layout.A @ v_nom
        if ((av <= upper) & (av >= lower)).all():
            # The unconstrained minimiser is feasible, hence the optimum: no solve needed.
            self._stale_iterate = True
            return QPResult(
                v_nom,
                np.zeros(layout.num_rows),
                QPStatus.SOLVED,
                0,
                0.0,
                0.0,
                True,
                "nominal feasible",
            )
        tol = self.solver_settings.feasibility_tol
        if warm:
            if self._y_prev is not None and self._y_prev.shape == (layout.num_rows,):
                # Closed loops keep their active set for many calls: try the previous one.
                guess = active_set_solve(dense, lower, upper, v_nom, self._y_prev, tol, av)
                if guess is not None:
                    self._stale_iterate = True
                    return QPResult(
                        *guess[:2], QPStatus.SOLVED, 0, 0.0, guess[2], True, "active set"
                    )
            if (lower > upper).any():  # (a feasible answer above implies l <= u)
                return QPResult(None, None, QPStatus.INFEASIBLE, 0, 0.0, np.inf, False, "l > u")
        backend, q = self._backend, -v_nom
        try:
            if self._backend_layout is not layout:
                self._backend_layout = None
                if not getattr(backend, "dense", False):
                    size = layout.A.nnz + layout.num_rows + 2 * (self._n or 0)
                    if not budget.sparse_affordable(size):
                        return QPResult(
                            None,
                            None,
                            QPStatus.FAILED,
                            0,
                            0.0,
                            np.inf,
                            False,
                            "over the work budget",
                        )
                    budget.charge_setup(size)
                backend.setup(self._P, q, layout.A, lower, upper)
                self._backend_layout = layout
                if self._x_prev is not None:
                    backend.warm_start(self._x_prev, self._y_prev)
            else:
                backend.update(q, layout.A.data if layout.matrix_varies else None, lower, upper)
                if self._stale_iterate and self._x_prev is not None:
                    y = self._y_prev if self._y_prev is not None else np.zeros(layout.num_rows)
                    backend.warm_start(self._x_prev, y)
            self._stale_iterate = False
            result = backend.solve(budget)
        except Exception as exc:  # a backend must never take the command path down
            result = QPResult(
                None, None, QPStatus.FAILED, 0, 0.0, np.inf, False, f"backend error: {exc!r}"
            )
        if result.status is QPStatus.FAILED:
            self._backend_layout = None  # start from a fresh workspace next time
        elif warm and result.status.usable and result.x is not None and result.y is not None:
            # OSQP's active set, solved exactly: its answer to rounding (kept if certified).
            y = np.where(np.abs(result.y) > self.solver_settings.active_tol, result.y, 0.0)
            exact = active_set_solve(dense, lower, upper, v_nom, y, tol, av)
            if exact is not None:
                result = QPResult(
                    exact[0],
                    exact[1],
                    QPStatus.SOLVED,
                    result.iterations,
                    result.solve_time,
                    exact[2],
                    True,
                    f"{result.raw_status}; active set",
                )
        return result

    def _check(self, res: QPResult) -> tuple[bool, float, str]:
        """Whether the exact QP's answer may be returned, measured on the rows it solved.

        Returns (accepted, measured violation of the solved rows, reason if refused).  The
        solver's status must be usable, but its residual is not trusted: the rows are
        evaluated at the answer.
        """
        if not res.status.usable or res.x is None:
            return False, np.inf, f"{res.status.value}: {res.raw_status}"
        x = res.x
        layout = self._layout
        assert layout is not None
        violation = layout.violation(x) if x.shape == (2 * (self._n or 0),) else np.nan
        if not violation <= self.solver_settings.feasibility_tol:  # NaN (x not finite) too
            if not np.isfinite(violation):
                return False, np.inf, f"{res.raw_status}: the answer is not finite"
            return (
                False,
                violation,
                f"{res.raw_status}: the answer violates a row by {violation:.3g} "
                f"(solver residual {res.primal_residual:.3g})",
            )
        return True, violation, ""

    @staticmethod
    def _make_relaxed_chain(solver: str, ss: SolverSettings) -> list[tuple[QPBackend, float]]:
        """Return the (backend, slack weight) attempts of the relaxed QP (`safety.fallback`)."""
        chain: list[tuple[QPBackend, float]] = []
        rho = ss.slack_penalty
        if ss.refine_solver is not None and ss.refine_solver != solver:
            chain.append((QPSolversBackend(ss.refine_solver), rho))  # its default options
        own = make_backend(solver, ss)
        chain.append((own, rho))
        if rho > _MODERATE_PENALTY:
            chain.append((own, _MODERATE_PENALTY))
        return chain

    def _violation(
        self, v: NDArray[np.float64], e: NDArray[np.float64], rhs: NDArray[np.float64]
    ) -> float:
        """Measured violation of every exact-QP row (dropped pairs included) by ``v``."""
        layout = self._layout
        assert layout is not None
        worst = layout.violation(v)
        if rhs.size and not self._kept.all():
            lhs = pair_lhs(e, self._i, self._j, v.reshape(-1, 2).T)
            worst = max(worst, float(np.max(lhs - rhs)))
        return worst

    def _row_set(self, layout: ConstraintLayout, face: NDArray[np.float64] | None) -> RowSet:
        """Return the rows of ``layout`` with the bounds that stay hard when relaxed."""
        hard_lo = np.full(layout.num_rows, -np.inf)
        hard_hi = np.full(layout.num_rows, np.inf)
        if face is not None:
            face2 = self._face2 if face is self._face else np.repeat(face, 2)
            hard_lo[layout.axis_start : layout.diag_start] = -face2
            hard_hi[layout.axis_start : layout.diag_start] = face2
        rest = slice(layout.diag_start, None)
        hard_lo[rest], hard_hi[rest] = layout.lower[rest], layout.upper[rest]
        return RowSet(layout.A, layout.lower, layout.upper, hard_lo, hard_hi)

    def _all_pair_rows(
        self,
        e: NDArray[np.float64],
        rhs: NDArray[np.float64],
        box: tuple[NDArray[np.float64], NDArray[np.float64]] | None,
        wheel_coef: NDArray[np.float64] | None,
        face: NDArray[np.float64] | None,
    ) -> RowSet:
        """Return the exact QP's rows with every pair (prescale-mode relaxed re-solve)."""
        full = ConstraintLayout(
            self._n or 0,
            np.arange(self._i.size),
            robot_rows=self.settings.boundary is not None or self.settings.octagon,
            octagon=self.settings.octagon,
            wheel_bound=self.wheel_bound,
        )
        current = self._layout
        try:
            self._layout = full
            self._fill(e, rhs, box, wheel_coef, face)
        finally:
            self._layout = current
        return self._row_set(full, face)

    def _fallback(
        self,
        v_flat: NDArray[np.float64],
        e: NDArray[np.float64],
        rhs: NDArray[np.float64],
        box: tuple[NDArray[np.float64], NDArray[np.float64]] | None,
        wheel_coef: NDArray[np.float64] | None,
        face: NDArray[np.float64] | None,
        budget: WorkBudget,
    ) -> tuple[Fallback, NDArray[np.float64], QPResult | None, str]:
        """Relaxed QP, then the scaled nominal; returns (fallback, v, relaxed result, why)."""
        layout = self._layout
        assert layout is not None
        rows = self._row_set(layout, face)
        tol = _RELAXED_TOL_FACTOR * self.solver_settings.feasibility_tol
        screened = self._verify and not self._kept.all()

        def dropped_ok(v: NDArray[np.float64]) -> bool:
            lhs = pair_lhs(e, self._i, self._j, v.reshape(-1, 2).T)
            return not (~self._kept & (lhs > rhs + tol)).any()

        relaxed: QPResult | None = None
        why = ""
        try:
            relaxed, why = solve_relaxed(
                self._relaxed_chain,
                v_flat,
                rows,
                (lambda: self._all_pair_rows(e, rhs, box, wheel_coef, face)) if screened else None,
                dropped_ok if screened else None,
                tol,
                budget,
            )
            if relaxed.x is not None:
                return Fallback.RELAXED, relaxed.x, relaxed, ""
        except Exception as exc:  # never let the fallback take the command path down
            why = f"relaxed QP error: {exc!r}"
        try:
            v = scaled_nominal(layout.A, layout.lower, layout.upper, v_flat)
            held = max_row_violation(
                layout.A, v, np.minimum(layout.lower, 0.0), np.maximum(layout.upper, 0.0)
            )
            if np.isfinite(v).all() and held <= tol:
                return (Fallback.SCALED if v.any() else Fallback.BRAKE), v, relaxed, why
        except Exception as exc:
            why = f"{why}; scaled nominal error: {exc!r}"
        return Fallback.BRAKE, np.zeros_like(v_flat), relaxed, why

    def _empty(self, t_start: float) -> NDArray[np.float64]:
        self.last_report = FilterReport(
            QPStatus.SKIPPED,
            Fallback.NONE,
            self.solver,
            0,
            0.0,
            time.perf_counter() - t_start,
            0,
            0,
            0,
            0,
            0,
            0.0,
            0.0,
            False,
            0,
        )
        return np.zeros((2, 0))

    # -- the call ------------------------------------------------------------------
    def filter(
        self,
        nominal: NDArray[np.float64],
        points: NDArray[np.float64],
        t_start: float,
        wheel_coef: NDArray[np.float64] | None = None,
        pair_rhs: Callable[[NDArray[np.float64], NDArray[np.float64]], NDArray[np.float64]]
        | None = None,
        num_static: int = 0,
    ) -> NDArray[np.float64]:
        """Filter validated single-integrator velocities of validated points.

        Parameters
        ----------
        nominal : numpy.ndarray, shape (2, N)
            Nominal point velocities [m/s] (finite).
        points : numpy.ndarray, shape (2, N)
            Point positions [m] (finite).
        t_start : float
            ``time.perf_counter()`` at the start of the public call (for the report).
        wheel_coef : numpy.ndarray, shape (N, 2, 2), or None
            Wheel-row coefficients ``[robot, (left, right), (ux, uy)]`` [rad/m] of this call;
            required when the engine has a ``wheel_bound``, ignored otherwise.
        pair_rhs : callable or None
            ``pair_rhs(e, rhs) -> rhs``: replaces the right sides ``gamma h^3`` [m^2/s] of
            the pair rows (all pairs, :func:`safety.pairs.pair_terms` order) for this call,
            e.g. a robustness margin or a second gain inside the unsafe set.  The screening,
            the fallback and the report all use the replaced values.
        num_static : int
            The last ``num_static`` points are static obstacles: velocity held at exactly 0,
            no boundary rows (needs the octagon rows).  Their nominal must be 0.

        Returns
        -------
        numpy.ndarray, shape (2, N)
            Safe velocities [m/s]; sets :attr:`last_report`.

        Raises
        ------
        ValueError
            If N differs from a pinned robot count (or from a per-robot limit's length).
        """
        n = points.shape[1]
        if n != self._n:
            if self.pinned is not None:
                raise ValueError(f"the number of robots must be the pinned {self.pinned}, got {n}")
            self._reset(n)
        s, ss = self.settings, self.solver_settings
        if n == 0:
            return self._empty(t_start)
        v_nom = self._prescale(nominal) if s.prescale else nominal
        v_flat = v_nom.T.ravel()
        e, dist, rhs = pair_terms(points, self._i, self._j, s.safety_radius, s.barrier_gain)
        if pair_rhs is not None:
            rhs = pair_rhs(e, rhs)
        box = None
        if self._corners is not None:
            box = boundary_bounds(points, *self._corners, s.effective_boundary_gain)
        face = self._face
        if num_static:
            box, face = self._pin_static(n, num_static, box)
        rebuilt = self._choose_pairs(dist, rhs)
        iterations, solve_time = 0, 0.0
        if self.wheel_bound is not None and (wheel_coef is None or wheel_coef.shape != (n, 2, 2)):
            got = None if wheel_coef is None else f"shape {wheel_coef.shape}"
            raise ValueError(f"wheel_coef must be an array of shape ({n}, 2, 2), got {got}")
        budget = WorkBudget(ss.work_limit)
        budget.reserve_fallback()
        lhs: NDArray[np.float64] | None = None
        for attempt in range(3):
            self._fill(e, rhs, box, wheel_coef, face)
            res = self._solve_exact(v_flat, budget)
            iterations += res.iterations
            solve_time += res.solve_time
            accepted, layout_violation, why = self._check(res)
            lhs = None
            if not (self._verify and accepted):
                break
            # Prescale only: the answer is not speed-limited, so the screening is checked at
            # the answer; missed pairs are added (finally: all pairs) and the QP re-solved.
            assert res.x is not None
            lhs = pair_lhs(e, self._i, self._j, res.x.reshape(-1, 2).T)
            missed = ~self._kept & (lhs > rhs + ss.feasibility_tol)
            if not missed.any():
                break
            if attempt == 1:
                missed = np.ones_like(missed)
            rebuilt = self._choose_pairs(dist, rhs, extra=missed) or rebuilt
        layout = self._layout
        assert layout is not None

        fallback = Fallback.NONE
        if accepted:
            assert res.x is not None
            v = res.x
            # Measured on the rows of the solved QP; screened-out pairs were checked at the
            # answer (prescale) or are implied by the octagon rows (a proof, safety.pairs).
            violation = layout_violation
            if lhs is not None:
                violation = max(violation, float((lhs - rhs).max(initial=0.0)))
            y = res.y
            active = 0 if y is None else int(np.count_nonzero(np.abs(y) > ss.active_tol))
            self._x_prev, self._y_prev = v, y
            why = ""
        else:
            active = 0
            self._stale_iterate = True
            budget.release()
            fallback, v, relaxed, refused = self._fallback(
                v_flat, e, rhs, box, wheel_coef, face, budget
            )
            if relaxed is not None:
                iterations += relaxed.iterations
                solve_time += relaxed.solve_time
            if refused:
                why = f"{why}; relaxed: {refused}"
            violation = self._violation(v, e, rhs)
            self._x_prev, self._y_prev = v, None
        out = v.reshape(n, 2).T.copy()
        diff = out - nominal
        diff *= diff
        correction = math.sqrt(float((diff[0] + diff[1]).max()))
        self.last_report = FilterReport(
            status=res.status,
            fallback=fallback,
            solver=self.solver,
            iterations=iterations,
            solve_time=solve_time,
            total_time=time.perf_counter() - t_start,
            num_robots=n,
            num_rows=layout.num_rows,
            num_pairs=int(self._i.size),
            num_pairs_kept=layout.num_pairs,
            num_active=active,
            max_correction=correction,
            max_violation=violation,
            workspace_rebuilt=rebuilt,
            num_wheel_rows=layout.num_wheel_rows,
            detail=why,
        )
        return out
