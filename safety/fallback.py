"""First fallback of the filter: the relaxed QP, built on the exact QP's own rows.

Let ``l <= A v <= u`` be the rows of the exact QP (:mod:`safety.constraints`).  A row is
*violated at rest* when ``v = 0`` breaks it (``u_r < 0`` or ``l_r > 0``): a pair already
inside its barrier (``gamma h^3 < 0``) or a robot outside its boundary margin.  Speed
(octagon) and wheel rows never are (their bounds straddle 0).  The relaxed QP keeps every
row that holds at rest hard; of the violated ones, the ``MAX_SLACK_ROWS`` most violated
rows with a nonzero coefficient get a slack ``s_k >= 0`` on their violated side, and the
others are *held*: their violated bound moves to 0, so they may not get worse (a held pair
may not come closer):

    min  1/2 ||v - v_nom||^2 + 1/2 rho ||s||^2
    s.t. l' <= A v <= u'                 (rows holding at rest; held rows; the hard side of
                                          a slack row: its octagon face or nothing)
         a_k v - s_k <= u_k   or   a_k v + s_k >= l_k      (slack rows, violated side)
         s >= 0.

``v = 0`` with ``s_k`` = the row's violation at rest is feasible, so the problem always has
a solution, and it never breaks a row that standing still satisfies.  With a large ``rho``
it violates the slack rows as little as possible.  The heavy weight makes the problem badly
scaled for ADMM, so the exact active-set refiner (daqp) is tried first, the configured
solver second, and the configured solver with the moderate weight ``min(rho, 100)`` third;
each attempt draws on the call's :class:`~safety.budget.WorkBudget` (a dense attempt that
does not fit is skipped, an OSQP attempt is cut short).

No answer is taken on the solver's word.  An answer is accepted only if it is finite, every
hard or held row holds within ``tol``, and no slack row is violated by more than
``sqrt(||s0||^2 + ||v_nom||^2 / rho) + tol``, a bound every optimum satisfies (compare its
cost with that of ``v = 0``, whose slacks are ``s0``).  In prescale mode the pairs left out
by the screening are checked at the answer too; if one is violated the problem is solved
again with every pair.  When nothing is accepted the filter uses the scaled nominal
(:mod:`safety.scaled`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from safety.backends.base import QPBackend, QPResult
from safety.budget import WorkBudget

__all__ = ["MAX_SLACK_ROWS", "RelaxedProblem", "RowSet", "relaxed_problem", "solve_relaxed"]

MAX_SLACK_ROWS = 256
"""At most this many violated rows get a slack; further violated rows are held."""


@dataclass(frozen=True, eq=False, kw_only=True)
class RowSet:
    """The exact QP's rows, as the fallbacks need them.

    Attributes
    ----------
    A : scipy.sparse.csc_matrix
        Constraint matrix, shape (m, 2N).
    lower, upper : numpy.ndarray
        Row bounds (may be infinite; ``lower > upper`` where no velocity fits).
    hard_lower, hard_upper : numpy.ndarray
        What remains of each row's bounds when its violated side is relaxed: the octagon
        face for a merged axis row, otherwise ``-inf`` / ``+inf``.
    """

    A: sp.csc_matrix
    lower: NDArray[np.float64]
    upper: NDArray[np.float64]
    hard_lower: NDArray[np.float64]
    hard_upper: NDArray[np.float64]

    def violation_at_rest(self) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        """Per row: how much ``v = 0`` violates it, and whether its upper side is the one."""
        above = np.maximum(-self.upper, 0.0)
        below = np.maximum(self.lower, 0.0)
        return np.maximum(above, below), above > 0.0


@dataclass(frozen=True, eq=False, kw_only=True)
class RelaxedProblem:
    """The rows of one relaxed QP (see the module notes) and what answers are checked against.

    The slack weight only enters the cost (:meth:`cost`), so one instance serves every
    attempt on the same rows.
    """

    A: sp.csc_matrix
    lower: NDArray[np.float64]
    upper: NDArray[np.float64]
    rows: RowSet
    kept_lower: NDArray[np.float64]
    kept_upper: NDArray[np.float64]
    slack_rows: NDArray[np.intp]
    slack_upper: NDArray[np.bool_]
    slack_at_rest: NDArray[np.float64]

    @property
    def size(self) -> int:
        """Nonzeros + rows + columns of the constraint matrix (see :mod:`safety.budget`)."""
        return int(self.A.nnz + self.A.shape[0] + self.A.shape[1])

    def cost(
        self, v_nom: NDArray[np.float64], penalty: float
    ) -> tuple[sp.csc_matrix, NDArray[np.float64], float]:
        """``P``, ``q`` for the slack weight ``penalty``, and the bound on slack-row violations."""
        nv, ns = v_nom.size, self.slack_rows.size
        P = sp.diags(np.concatenate([np.ones(nv), np.full(ns, penalty)]), format="csc")
        q = np.concatenate([-v_nom, np.zeros(ns)])
        s0 = self.slack_at_rest
        return P, q, float(np.sqrt(s0 @ s0 + (v_nom @ v_nom) / penalty))

    def check(self, v: NDArray[np.float64], bound: float, tol: float) -> tuple[bool, str]:
        """Whether the velocities ``v`` (2N,) are an acceptable answer, and why not."""
        if not np.isfinite(v).all():
            return False, "non-finite answer"
        av = self.rows.A @ v
        hard = max(
            float(np.max(av - self.kept_upper, initial=0.0)),
            float(np.max(self.kept_lower - av, initial=0.0)),
        )
        if not hard <= tol:
            return False, f"a hard row is violated by {hard:.3g}"
        k = self.slack_rows
        if k.size:
            soft = np.where(
                self.slack_upper, av[k] - self.rows.upper[k], self.rows.lower[k] - av[k]
            )
            worst = float(np.max(soft, initial=0.0))
            if not worst <= bound + tol:
                return False, f"a relaxed row is violated by {worst:.3g} > {bound:.3g}"
        return True, ""


def relaxed_problem(rows: RowSet) -> RelaxedProblem:
    """Build the rows of the relaxed QP of the module notes.

    Parameters
    ----------
    rows : RowSet
        The exact QP's rows.

    Returns
    -------
    RelaxedProblem
    """
    A = rows.A
    m = A.shape[0]
    violation, upper_side = rows.violation_at_rest()
    violated = np.flatnonzero(violation > 0.0)
    row_norm = np.bincount(A.indices, weights=A.data * A.data, minlength=m)
    movable = violated[row_norm[violated] > 0.0]
    order = np.argsort(-violation[movable], kind="stable")
    slack = np.sort(movable[order[:MAX_SLACK_ROWS]])
    ns = slack.size
    lower, upper = rows.lower.copy(), rows.upper.copy()
    held = np.setdiff1d(violated, slack, assume_unique=True)
    lower[held] = np.minimum(lower[held], 0.0)
    upper[held] = np.maximum(upper[held], 0.0)
    slack_upper = upper_side[slack]
    up_k, lo_k = slack[slack_upper], slack[~slack_upper]
    upper[up_k] = rows.hard_upper[up_k]
    lower[lo_k] = rows.hard_lower[lo_k]
    if ns:
        sign = np.where(slack_upper, -1.0, 1.0)
        soft_lower = np.where(slack_upper, -np.inf, rows.lower[slack])
        soft_upper = np.where(slack_upper, rows.upper[slack], np.inf)
        A_rel = sp.bmat(
            [
                [A, None],
                [A[slack], sp.diags(sign, format="csc")],
                [None, sp.identity(ns, format="csc")],
            ],
            format="csc",
        )
        lo_rel = np.concatenate([lower, soft_lower, np.zeros(ns)])
        up_rel = np.concatenate([upper, soft_upper, np.full(ns, np.inf)])
    else:
        A_rel, lo_rel, up_rel = A, lower, upper
    return RelaxedProblem(
        A=A_rel,
        lower=lo_rel,
        upper=up_rel,
        rows=rows,
        kept_lower=lower,
        kept_upper=upper,
        slack_rows=slack,
        slack_upper=slack_upper,
        slack_at_rest=violation[slack],
    )


def solve_relaxed(
    attempts: Sequence[tuple[QPBackend, float]],
    v_nom: NDArray[np.float64],
    rows: RowSet,
    all_rows: Callable[[], RowSet] | None,
    dropped_ok: Callable[[NDArray[np.float64]], bool] | None,
    tol: float,
    budget: WorkBudget,
) -> tuple[QPResult, str]:
    """Solve the relaxed QP, trying each (backend, slack weight) in turn until one is accepted.

    Parameters
    ----------
    attempts : sequence of (QPBackend, float)
        Backends (set up from scratch here) and slack weights ``rho``, tried in order.
    v_nom : numpy.ndarray, shape (2N,)
        Nominal velocities, interleaved [m/s].
    rows : RowSet
        The exact QP's rows (screened pairs).
    all_rows : callable or None
        Builds the rows with every pair, for an answer that violates a dropped pair (None:
        nothing was dropped, or dropped pairs are implied by the speed rows).
    dropped_ok : callable or None
        ``dropped_ok(v)``: whether the pairs left out of ``rows`` hold at ``v`` within ``tol``.
    tol : float
        Accepted violation of the hard and held rows (row units).
    budget : WorkBudget
        The call's remaining solver work.

    Returns
    -------
    tuple of (QPResult, str)
        The first accepted answer (``x`` restricted to the velocities ``v``), or a result with
        ``x = None``; and the reason the last answer was refused (empty when accepted).
    """
    iterations, solve_time = 0, 0.0
    last, reason = "no attempt", ""
    problems: dict[bool, RelaxedProblem] = {}
    tried: set[tuple[int, bool, float]] = set()
    for backend, penalty in attempts:
        use_all = False
        for _round in range(2):
            if use_all not in problems:
                source = all_rows() if use_all and all_rows is not None else rows
                problems[use_all] = relaxed_problem(source)
            problem = problems[use_all]
            # Without slacks the weight changes nothing: one attempt per backend.
            weight = penalty if problem.slack_rows.size else 0.0
            if (id(backend), use_all, weight) in tried:
                break
            tried.add((id(backend), use_all, weight))
            P, q, bound = problem.cost(v_nom, penalty)
            res = _attempt(backend, problem, P, q, budget)
            iterations += res.iterations
            solve_time += res.solve_time
            last = f"{backend.name}: {res.raw_status}"
            if res.x is None:
                reason = last
                break
            v = res.x[: v_nom.size]
            ok, reason = problem.check(v, bound, tol)
            if ok and not use_all and dropped_ok is not None and not dropped_ok(v):
                reason = "a screened-out pair is violated"
                if all_rows is not None:
                    use_all = True
                    continue
                ok = False
            if ok:
                return (
                    QPResult(
                        x=v,
                        y=None,
                        status=res.status,
                        iterations=iterations,
                        solve_time=solve_time,
                        primal_residual=0.0,
                        polished=res.polished,
                        raw_status=last,
                    ),
                    "",
                )
            break
    return (
        QPResult.failed(last, iterations=iterations, solve_time=solve_time),
        reason,
    )


def _attempt(
    backend: QPBackend,
    problem: RelaxedProblem,
    P: sp.csc_matrix,
    q: NDArray[np.float64],
    budget: WorkBudget,
) -> QPResult:
    """One relaxed solve within the budget; any exception of the backend is a failed attempt."""
    try:
        if not getattr(backend, "dense", False):
            if not budget.sparse_affordable(problem.size):
                return QPResult.failed("over the work budget")
            budget.charge_setup(problem.size)
        backend.setup(P, q, problem.A, problem.lower, problem.upper)
        return backend.solve(budget)
    except Exception as exc:  # a backend must never take the command path down
        return QPResult.failed(f"error: {exc!r}")
