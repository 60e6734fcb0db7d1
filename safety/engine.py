"""The filter itself: screening, in-place assembly, persistent solve, fallback, report.

:class:`BarrierEngine` works on points and single-integrator velocities only; the public
barriers in :mod:`safety.barriers` validate inputs and map unicycles to projection points
(and, with wheel limits, hand over the heading-dependent wheel-row coefficients).

One call (:meth:`BarrierEngine.filter`) is a pipeline of six stages:

1. **workspace**: a new robot count gets a fresh layout (:meth:`~BarrierEngine._workspace`);
   then, with ``SolverSettings(active_set=True)``, the dense shortcut
   (:mod:`safety.shortcut`) may answer at once, certified; otherwise the engine goes on,
   warm-started from the shortcut's last answer;
2. **prepare**: prescale the nominal, compute the pair terms, the boundary bounds and the
   static points' rows (:meth:`~BarrierEngine._prepare`, a :class:`_Call`);
3. **screen and solve**: choose the pairs that may bind, solve the exact QP (without a
   solver where the nominal is feasible, or, with ``SolverSettings(separable=True)`` and
   the octagon rows, where the per-robot projections of the QP without its pair rows
   satisfy every pair row: :meth:`~BarrierEngine._separable`), check the answer, and in
   prescale mode add the pairs it violates and solve again
   (:meth:`~BarrierEngine._solve_screened`, an :class:`_Exact`);
4. **accept** the checked answer (:meth:`~BarrierEngine._accept`), or
5. **fall back** to the relaxed QP, then the scaled nominal
   (:meth:`~BarrierEngine._fall_back`), either way an :class:`_Answer`;
6. **report** what happened (:meth:`~BarrierEngine._report`, a :class:`FilterReport`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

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
from safety.constraints import (
    OCTAGON_FACE,
    ConstraintLayout,
    boundary_bounds,
    boundary_corners,
)
from safety.fallback import RowSet, solve_relaxed
from safety.pairs import binding_candidates, pair_indices, pair_lhs, pair_terms, with_margin
from safety.polygon import ROBOT_NORMALS, polygon_projection
from safety.report import Fallback, FilterReport
from safety.scaled import scaled_nominal
from safety.settings import BarrierSettings, SolverSettings
from safety.shortcut import DenseShortcut

__all__ = ["BarrierEngine"]

_RELAXED_TOL_FACTOR = 100.0  # fallback answers are accepted with 100x feasibility_tol
_MODERATE_PENALTY = 100.0  # slack weight of the last relaxed attempt (well scaled for ADMM)
_SHRINK_INTERVAL = 50  # calls between checks whether the kept pair set became too large
_SHRINK_SLACK = 8  # ... it is rebuilt when larger than 1.5x the fresh set plus this

# Report names of the engine's own solver-free answers (QPResult.raw_status).
_SHORTCUTS = {"nominal feasible": "nominal", "active set": "active set", "separable": "separable"}

_Box = tuple[NDArray[np.float64], NDArray[np.float64]]
_PairRhs = Callable[[NDArray[np.float64], NDArray[np.float64]], NDArray[np.float64]]


@dataclass(slots=True, eq=False, kw_only=True)
class _Call:
    """The values of one call's rows (everything but the pair screening).

    ``nominal`` is the caller's (2, N); ``v_nom`` the interleaved (2N,) nominal after the
    prescale; ``e``, ``dist``, ``rhs`` the pair terms of every pair
    (:func:`safety.pairs.pair_terms`, right sides possibly replaced); ``box`` the boundary
    rows' bounds; ``face`` the octagon faces (the engine's own array unless static points
    changed it); ``wheel_coef`` the wheel rows' coefficients.
    """

    nominal: NDArray[np.float64]
    v_nom: NDArray[np.float64]
    e: NDArray[np.float64]
    dist: NDArray[np.float64]
    rhs: NDArray[np.float64]
    box: _Box | None
    face: NDArray[np.float64] | None
    wheel_coef: NDArray[np.float64] | None


@dataclass(slots=True, eq=False, kw_only=True)
class _Exact:
    """The exact QP after the screening: its last result and whether it passed the check.

    ``violation`` is the measured violation of the solved rows; ``lhs`` the left sides of
    every pair row at the answer when the prescale check computed them (else None);
    ``iterations`` and ``solve_time`` [s] are summed over the attempts.
    """

    result: QPResult
    accepted: bool
    violation: float
    why: str
    lhs: NDArray[np.float64] | None
    iterations: int
    solve_time: float
    rebuilt: bool


@dataclass(slots=True, eq=False, kw_only=True)
class _Answer:
    """The velocities returned (interleaved, (2N,)) and how they were obtained."""

    v: NDArray[np.float64]
    fallback: Fallback
    violation: float
    num_active: int
    iterations: int
    solve_time: float
    detail: str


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
        self._last_report: FilterReport | None = None
        # With active_set, small QPs are first tried dense (safety.shortcut).
        self._shortcut: DenseShortcut | None = None
        if solver_settings.active_set:
            self._shortcut = DenseShortcut(
                settings,
                solver_settings.feasibility_tol,
                solver_settings.active_tol,
                wheel_bound,
            )
        self._from_shortcut = False
        self._prescale_on = settings.prescale
        #: Whether the last answer was the caller's nominal, bit for bit.
        self.last_unchanged = False
        # Screening bounds are computed without the wheel rows; those only shrink the
        # feasible set, so the bounds (and the prescale check at the answer) stay valid.
        self._verify = solver_settings.prune_pairs and not settings.octagon
        self._corners = boundary_corners(settings.boundary, settings.safety_radius)
        self._n: int | None = None
        if self.pinned is not None:
            self._reset(self.pinned)

    @property
    def num_robots(self) -> int | None:
        """Robot count the current workspace was built for (None before the first call)."""
        return self._n

    @property
    def last_report(self) -> FilterReport | None:
        """Report of the most recent call (None before the first; built when first asked)."""
        if self._from_shortcut:
            assert self._shortcut is not None
            return self._shortcut.report(self.solver)
        return self._last_report

    @property
    def last_fallback_used(self) -> bool:
        """``last_report.fallback_used`` without building the report (False before any call).

        A shortcut answer is the exact QP's optimum (its report's fallback is always
        ``Fallback.NONE``), so the closed loop's per-step question needs no report.
        """
        if self._from_shortcut:
            return False
        report = self._last_report
        return report is not None and report.fallback_used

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
        self._robot_normals: NDArray[np.float64] | None = None  # the separable path's
        self._x_prev: NDArray[np.float64] | None = None
        self._y_prev: NDArray[np.float64] | None = None
        self._stale_iterate = False

    # -- the call, as its pipeline -----------------------------------------------------
    def filter(
        self,
        nominal: NDArray[np.float64],
        points: NDArray[np.float64],
        t_start: float,
        wheel_coef: NDArray[np.float64] | None = None,
        pair_rhs: _PairRhs | None = None,
        num_static: int = 0,
    ) -> NDArray[np.float64]:
        """Filter validated single-integrator velocities of validated points.

        Parameters
        ----------
        nominal : numpy.ndarray, shape (2, N)
            Nominal point velocities (finite) [m/s].
        points : numpy.ndarray, shape (2, N)
            Point positions (finite) [m].
        t_start : float
            ``time.perf_counter()`` at the start of the public call, for the report [s].
        wheel_coef : numpy.ndarray, shape (N, 2, 2), or None
            Wheel-row coefficients ``[robot, (left, right), (ux, uy)]`` of this call;
            required when the engine has a ``wheel_bound``, ignored otherwise [rad/m].
        pair_rhs : callable or None
            ``pair_rhs(e, rhs) -> rhs``: replaces the right sides ``gamma h^3`` of the pair
            rows (all pairs, :func:`safety.pairs.pair_terms` order) for this call, e.g. a
            robustness margin or a second gain inside the unsafe set [m^2/s].  The
            screening, the fallback and the report all use the replaced values.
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
            If N differs from a pinned robot count (or from a per-robot limit's length), if
            the wheel coefficients are missing or misshapen, or if static points come
            without octagon rows.
        """
        n = points.shape[1]
        if n != self._n:
            self._workspace(n)
        self._from_shortcut = False
        if self.wheel_bound is not None and (wheel_coef is None or wheel_coef.shape != (n, 2, 2)):
            got = None if wheel_coef is None else f"shape {wheel_coef.shape}"
            raise ValueError(f"wheel_coef must be an array of shape ({n}, 2, 2), got {got}")
        if n == 0:
            self._last_report = FilterReport.empty(self.solver, time.perf_counter() - t_start)
            self.last_unchanged = True
            return np.zeros((2, 0))
        shortcut = self._shortcut
        if shortcut is not None and not num_static:
            scaled = self._prescale(nominal) if self._prescale_on else nominal
            try:
                out = shortcut.solve(
                    nominal, points, self._limits, scaled, pair_rhs, t_start, wheel_coef
                )
            except Exception:  # never the command path's problem: the engine answers
                shortcut.forget()
                out = None
            if out is not None:
                self._from_shortcut = True
                self.last_unchanged = shortcut.unchanged
                return out
            warm = shortcut.warm_start(n, self._layout)
            if warm is not None:  # the shortcut answered last: warm-start from its answer
                self._x_prev, self._y_prev = warm
                self._stale_iterate = True
        call = self._prepare(nominal, points, wheel_coef, pair_rhs, num_static)
        budget = WorkBudget(self.solver_settings.work_limit)
        budget.reserve_fallback()
        exact = self._solve_screened(call, budget)
        if exact.accepted:
            answer = self._accept(call, exact)
        else:
            budget.release()
            answer = self._fall_back(call, exact, budget)
        out = answer.v.reshape(n, 2).T.copy()
        report = self._report(out, call, exact, answer, t_start)
        self._last_report = report
        self.last_unchanged = report.max_correction == 0.0
        if shortcut is not None:
            accepted = answer.fallback is Fallback.NONE
            shortcut.absorb(self._layout, self._y_prev if accepted else None)
        return out

    def _workspace(self, n: int) -> None:
        """Stage 1: keep the workspace for ``n`` robots, or build a fresh one."""
        if n != self._n:
            if self.pinned is not None:
                raise ValueError(f"the number of robots must be the pinned {self.pinned}, got {n}")
            self._reset(n)

    def _prepare(
        self,
        nominal: NDArray[np.float64],
        points: NDArray[np.float64],
        wheel_coef: NDArray[np.float64] | None,
        pair_rhs: _PairRhs | None,
        num_static: int,
    ) -> _Call:
        """Stage 2: the prescaled nominal, the pair terms, the boundary and static rows."""
        s, n = self.settings, points.shape[1]
        v_nom = self._prescale(nominal) if s.prescale else nominal
        e, dist, rhs = pair_terms(points, self._i, self._j, s.safety_radius, s.barrier_gain)
        if pair_rhs is not None:
            rhs = pair_rhs(e, rhs)
        box = None
        if self._corners is not None:
            box = boundary_bounds(points, *self._corners, s.effective_boundary_gain)
        face = self._face
        if num_static:
            box, face = self._pin_static(n, num_static, box)
        return _Call(
            nominal=nominal,
            v_nom=v_nom.T.ravel(),
            e=e,
            dist=dist,
            rhs=rhs,
            box=box,
            face=face,
            wheel_coef=wheel_coef,
        )

    def _solve_screened(self, call: _Call, budget: WorkBudget) -> _Exact:
        """Stage 3: the exact QP over the pairs that may bind, checked at its answer.

        In prescale mode the answer is not speed-limited, so the screening is checked at
        the answer: pairs it violates are added (on the third attempt: all pairs) and the
        QP is solved again.  With octagon rows the screening is a proof (:mod:`safety.pairs`).
        """
        tol = self.solver_settings.feasibility_tol
        rebuilt = self._choose_pairs(call.dist, call.rhs)
        iterations, solve_time = 0, 0.0
        for attempt in range(3):
            self._fill(call)
            res = self._solve_exact(call.v_nom, budget)
            iterations += res.iterations
            solve_time += res.solve_time
            accepted, violation, why = self._check(res)
            lhs = None
            if not (self._verify and accepted):
                break
            assert res.x is not None  # accepted
            lhs = pair_lhs(call.e, self._i, self._j, res.x.reshape(-1, 2).T)
            missed = ~self._kept & (lhs > call.rhs + tol)
            if not missed.any():
                break
            if attempt == 1:
                missed = np.ones_like(missed)
            rebuilt = self._choose_pairs(call.dist, call.rhs, extra=missed) or rebuilt
        return _Exact(
            result=res,
            accepted=accepted,
            violation=violation,
            why=why,
            lhs=lhs,
            iterations=iterations,
            solve_time=solve_time,
            rebuilt=rebuilt,
        )

    def _accept(self, call: _Call, exact: _Exact) -> _Answer:
        """Stage 4: the exact QP's checked answer; it warm-starts the next call."""
        res = exact.result
        assert res.x is not None  # accepted
        # Measured on the rows of the solved QP; screened-out pairs were checked at the
        # answer (prescale) or are implied by the octagon rows (a proof, safety.pairs).
        violation = exact.violation
        if exact.lhs is not None:
            violation = max(violation, float((exact.lhs - call.rhs).max(initial=0.0)))
        y = res.y
        active = (
            0 if y is None else int(np.count_nonzero(np.abs(y) > self.solver_settings.active_tol))
        )
        self._x_prev, self._y_prev = res.x, y
        return _Answer(
            v=res.x,
            fallback=Fallback.NONE,
            violation=violation,
            num_active=active,
            iterations=exact.iterations,
            solve_time=exact.solve_time,
            detail="",
        )

    def _fall_back(self, call: _Call, exact: _Exact, budget: WorkBudget) -> _Answer:
        """Stage 5: the relaxed QP, then the scaled nominal, then the brake (reported)."""
        self._stale_iterate = True
        fallback, v, relaxed, refused = self._fallback_chain(call, budget)
        iterations, solve_time, why = exact.iterations, exact.solve_time, exact.why
        if relaxed is not None:
            iterations += relaxed.iterations
            solve_time += relaxed.solve_time
        if refused:
            why = f"{why}; relaxed: {refused}"
        self._x_prev, self._y_prev = v, None
        return _Answer(
            v=v,
            fallback=fallback,
            violation=self._violation(v, call),
            num_active=0,
            iterations=iterations,
            solve_time=solve_time,
            detail=why,
        )

    def _report(
        self,
        out: NDArray[np.float64],
        call: _Call,
        exact: _Exact,
        answer: _Answer,
        t_start: float,
    ) -> FilterReport:
        """Stage 6: what the call did."""
        layout = self._layout
        assert layout is not None
        diff = out - call.nominal
        diff *= diff
        return FilterReport(
            status=exact.result.status,
            fallback=answer.fallback,
            solver=self.solver,
            iterations=answer.iterations,
            solve_time=answer.solve_time,
            total_time=time.perf_counter() - t_start,
            num_robots=out.shape[1],
            num_rows=layout.num_rows,
            num_pairs=int(self._i.size),
            num_pairs_kept=layout.num_pairs,
            num_active=answer.num_active,
            max_correction=math.sqrt(float((diff[0] + diff[1]).max())),
            max_violation=answer.violation,
            workspace_rebuilt=exact.rebuilt,
            num_wheel_rows=layout.num_wheel_rows,
            detail=answer.detail,
            shortcut=_SHORTCUTS.get(exact.result.raw_status, "") if exact.accepted else "",
        )

    # -- screening and assembly -----------------------------------------------------------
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

    def _fill(self, call: _Call) -> None:
        """Write this call's values into the current layout."""
        layout = self._layout
        assert layout is not None
        layout.set_pairs(call.e, call.rhs)
        if layout.wheels:
            assert call.wheel_coef is not None  # checked in _prepare
            layout.set_wheels(call.wheel_coef)
        box, face = call.box, call.face
        # Without a boundary the per-robot rows are the octagon's constant bounds: written once
        # per layout.
        constant = box is None and face is self._face
        if layout.robot_rows and not (constant and self._constant_rows is layout):
            face2 = self._face2 if face is self._face else np.repeat(face, 2)
            if face2 is None:
                assert box is not None  # robot rows come from the boundary or the octagon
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

    # -- the exact QP -----------------------------------------------------------------------
    def _solve_exact(self, v_nom: NDArray[np.float64], budget: WorkBudget) -> QPResult:
        """Solve the exact QP on the current layout: without a solver where possible."""
        layout = self._layout
        assert layout is not None
        if layout.num_rows == 0:
            return QPResult(
                x=v_nom,
                y=None,
                status=QPStatus.SKIPPED,
                primal_residual=0.0,
                polished=True,
                raw_status="no rows",
            )
        dense = layout.dense() if self.solver_settings.active_set else None
        av = dense @ v_nom if dense is not None else layout.A @ v_nom
        shortcut = self._without_solver(layout, v_nom, dense, av)
        if shortcut is not None:
            return shortcut
        result = self._backend_solve(layout, v_nom, budget)
        if dense is not None and result.status.usable and result.x is not None:
            result = self._polished(result, layout, dense, v_nom, av)
        return result

    def _without_solver(
        self,
        layout: ConstraintLayout,
        v_nom: NDArray[np.float64],
        dense: NDArray[np.float64] | None,
        av: NDArray[np.float64],
    ) -> QPResult | None:
        """Return the answer when no solve is needed, else None.

        That is a feasible nominal, the separable answer (with ``separable``, see
        :meth:`_separable`), the previous call's active set (with ``active_set``), or rows
        that no velocity satisfies (``l > u``).
        """
        lower, upper = layout.lower, layout.upper
        if ((av <= upper) & (av >= lower)).all():
            # The unconstrained minimiser is feasible, hence the optimum: no solve needed.
            self._stale_iterate = True
            return QPResult(
                x=v_nom,
                y=np.zeros(layout.num_rows),
                status=QPStatus.SOLVED,
                primal_residual=0.0,
                polished=True,
                raw_status="nominal feasible",
            )
        if self.solver_settings.separable and layout.octagon:
            separable = self._separable(layout, v_nom)
            if separable is not None:
                self._stale_iterate = True
                return separable
        previous = self._y_prev
        if dense is not None and previous is not None and previous.shape == (layout.num_rows,):
            # Closed loops keep their active set for many calls: try the previous one.
            tol = self.solver_settings.feasibility_tol
            guess = active_set_solve(dense, lower, upper, v_nom, previous, tol, av)
            if guess is not None:
                self._stale_iterate = True
                return QPResult(
                    x=guess.x,
                    y=guess.y,
                    status=QPStatus.SOLVED,
                    primal_residual=guess.primal_residual,
                    polished=True,
                    raw_status="active set",
                )
        if (lower > upper).any():
            return QPResult.failed("l > u", status=QPStatus.INFEASIBLE)
        return None

    def _separable(self, layout: ConstraintLayout, v_nom: NDArray[np.float64]) -> QPResult | None:
        """Return the exact QP's optimum from its relaxation without pair rows, or None.

        Without the pair rows, the cost ``1/2 ||v - v_nom||^2`` and every other row
        (axis, octagon, wheel) are per robot, so the relaxed QP separates into one
        projection of each robot's nominal onto its convex polygon, solved exactly
        (:func:`safety.polygon.polygon_projection`).  The relaxation's feasible set
        contains the full QP's, so its optimum costs at most the full optimum; if it is
        also feasible for the full QP (every kept pair row holds at it, measured here with
        no tolerance; the pairs left out by the screening are implied by the octagon rows,
        :mod:`safety.pairs`), it is the full QP's optimum (unique: the cost is strictly
        convex).  Its per-robot rows are measured too (within ``feasibility_tol``; the
        projection is exact up to rounding).  None when a polygon is empty, a pair row
        is violated, or the measurement fails: the solver then runs as before.  The
        multipliers (of the polygon rows; 0 for the pairs) warm-start later calls.
        """
        n = self._n or 0
        a = layout.axis_start
        groups = 3 if layout.wheels else 2  # axis, diagonal (, wheel) rows, 2 per robot
        normals = self._robot_normals
        if normals is None or normals.shape[1] != 2 * groups:
            normals = np.empty((n, 2 * groups, 2))
            normals[:, :4] = ROBOT_NORMALS
            self._robot_normals = normals
        if layout.wheels:
            normals[:, 4:] = layout.wheel_coefficients()
        # the per-robot rows, grouped by robot: (axis x, axis y, diag +, diag -, left, right)
        lower, upper = layout.lower, layout.upper
        lo = lower[a:].reshape(groups, n, 2).transpose(1, 0, 2).reshape(n, -1)
        hi = upper[a:].reshape(groups, n, 2).transpose(1, 0, 2).reshape(n, -1)
        v, found, y_robot = polygon_projection(
            v_nom.reshape(n, 2), normals, lo, hi, multipliers=True
        )
        if not found.all():
            return None
        x = v.ravel()
        av = layout.row_values(x)
        p = layout.num_pairs
        if (av[:p] > upper[:p]).any():
            return None  # a pair row binds: the relaxation is not the optimum
        violation = float(np.maximum(av - upper, lower - av).max(initial=0.0))
        if not violation <= self.solver_settings.feasibility_tol:
            return None
        y = np.zeros(layout.num_rows)
        y[a:] = y_robot.reshape(n, groups, 2).transpose(1, 0, 2).ravel()
        return QPResult(
            x=x,
            y=y,
            status=QPStatus.SOLVED,
            primal_residual=violation,
            polished=True,
            raw_status="separable",
        )

    def _backend_solve(
        self, layout: ConstraintLayout, v_nom: NDArray[np.float64], budget: WorkBudget
    ) -> QPResult:
        """One solve on the persistent workspace (set up for a new layout, else updated)."""
        backend, q = self._backend, -v_nom
        lower, upper = layout.lower, layout.upper
        try:
            if self._backend_layout is not layout:
                self._backend_layout = None
                if not getattr(backend, "dense", False):
                    size = layout.A.nnz + layout.num_rows + 2 * (self._n or 0)
                    if not budget.sparse_affordable(size):
                        return QPResult.failed("over the work budget")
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
            result = QPResult.failed(f"backend error: {exc!r}")
        if result.status is QPStatus.FAILED:
            self._backend_layout = None  # start from a fresh workspace next time
        return result

    def _polished(
        self,
        result: QPResult,
        layout: ConstraintLayout,
        dense: NDArray[np.float64],
        v_nom: NDArray[np.float64],
        av: NDArray[np.float64],
    ) -> QPResult:
        """Solve the solver's active set exactly: its answer to rounding, if certified."""
        if result.y is None:
            return result
        tol = self.solver_settings.feasibility_tol
        y = np.where(np.abs(result.y) > self.solver_settings.active_tol, result.y, 0.0)
        exact = active_set_solve(dense, layout.lower, layout.upper, v_nom, y, tol, av)
        if exact is None:
            return result
        return QPResult(
            x=exact.x,
            y=exact.y,
            status=QPStatus.SOLVED,
            iterations=result.iterations,
            solve_time=result.solve_time,
            primal_residual=exact.primal_residual,
            polished=True,
            raw_status=f"{result.raw_status}; active set",
        )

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

    # -- the fallbacks ------------------------------------------------------------------------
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

    def _violation(self, v: NDArray[np.float64], call: _Call) -> float:
        """Measured violation of every exact-QP row (dropped pairs included) by ``v``."""
        layout = self._layout
        assert layout is not None
        worst = layout.violation(v)
        if call.rhs.size and not self._kept.all():
            lhs = pair_lhs(call.e, self._i, self._j, v.reshape(-1, 2).T)
            worst = max(worst, float(np.max(lhs - call.rhs)))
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
        return RowSet(
            A=layout.A,
            lower=layout.lower,
            upper=layout.upper,
            hard_lower=hard_lo,
            hard_upper=hard_hi,
        )

    def _all_pair_rows(self, call: _Call) -> RowSet:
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
            self._fill(call)
        finally:
            self._layout = current
        return self._row_set(full, call.face)

    def _fallback_chain(
        self, call: _Call, budget: WorkBudget
    ) -> tuple[Fallback, NDArray[np.float64], QPResult | None, str]:
        """Relaxed QP, then the scaled nominal; returns (fallback, v, relaxed result, why)."""
        layout = self._layout
        assert layout is not None
        v_flat = call.v_nom
        rows = self._row_set(layout, call.face)
        tol = _RELAXED_TOL_FACTOR * self.solver_settings.feasibility_tol
        screened = self._verify and not self._kept.all()

        def dropped_ok(v: NDArray[np.float64]) -> bool:
            lhs = pair_lhs(call.e, self._i, self._j, v.reshape(-1, 2).T)
            return not (~self._kept & (lhs > call.rhs + tol)).any()

        relaxed: QPResult | None = None
        why = ""
        try:
            relaxed, why = solve_relaxed(
                self._relaxed_chain,
                v_flat,
                rows,
                (lambda: self._all_pair_rows(call)) if screened else None,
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
