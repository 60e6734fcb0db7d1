"""The closed loop's common batch, in the solver's own layout: every robot warm, every answer good.

A closed loop solves the same robots every step, each warm-started from its shifted previous
plan, and almost every answer passes every check at once.  :class:`SteadyBatch` does that
case with the arrays the solver reads and writes (one row per robot,
:class:`mpc.workspace.Workspace`): the shifted guess and multipliers are written straight
into the solver's input rows, the answer is checked and projected in its output rows, and
the warm-start rows are stored without transposing anything.  The operations are the
general path's (:class:`mpc.TrackingMPC`), element by element and in the same order (a
product or a sum of the same two numbers, a min / max / comparison), so the numbers are the
same to the last bit; only the memory layout differs (tested against the general path).

Anything else (a cold robot, a failed or non-finite solve, a plan outside its bounds or
costlier than its guess, a projection that moves a plan by more than 1e-12) is left to the
general path, which gets the guess and the evaluated solver from here.

Layout (one row per robot): a plan is ``(N, nu)`` (u_0, u_1, ...), rows ``G u_k`` are
``(N, ng)``; per-robot bounds are repeated over the horizon, ``(M, N, nu)`` and
``(M, N, ng)``.  A warm-start row is ``(plan (N, nu) row-major, lam_x, lam_g)``
(:mod:`mpc.warm`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mpc.threads import AnyWorkspace

__all__ = ["RowBounds", "SteadyBatch"]

FloatArray = NDArray[np.float64]
# Reductions called as ufunc methods: on arrays this small ndarray.all / any / sum cost
# twice as much (measured).
_all = np.logical_and.reduce
_any = np.logical_or.reduce
_sum = np.add.reduce
_Bounds = tuple[FloatArray, FloatArray, FloatArray, FloatArray]


@dataclass(frozen=True, kw_only=True)
class RowBounds:
    """One batch's bounds as rows: ``(M, N, nu)`` boxes and ``(M, N, ng)`` row bounds.

    ``lbu``/``ubu``/``ubg`` project (the model's box and row caps); ``box_lo``/``box_hi``
    and ``row_lo``/``row_hi`` are the acceptance limits (the solver's box and the rows,
    widened by the slack).
    """

    lbu: FloatArray
    ubu: FloatArray
    ubg: FloatArray
    box_lo: FloatArray
    box_hi: FloatArray
    row_lo: FloatArray
    row_hi: FloatArray

    @classmethod
    def of(
        cls,
        bounds: _Bounds,
        solver_box: tuple[FloatArray, FloatArray],
        slack: float,
        horizon: int,
    ) -> RowBounds:
        """Build the rows of the general path's column bounds (each ``(nu or ng, M)``)."""
        lbu, ubu, _, ubg = bounds

        def rows(column_bounds: FloatArray) -> FloatArray:
            # (k, M) -> (M, N, k), one copy per step of the horizon: same-shape operands
            # are what numpy's loops run fastest on
            k, m = column_bounds.shape
            return np.ascontiguousarray(
                np.broadcast_to(column_bounds.T[:, None, :], (m, horizon, k))
            )

        return cls(
            lbu=rows(lbu),
            ubu=rows(ubu),
            ubg=rows(ubg),
            box_lo=rows(solver_box[0] - slack),
            box_hi=rows(solver_box[1] + slack),
            row_lo=rows(bounds[2] - slack),
            row_hi=rows(ubg + slack),
        )


class SteadyBatch:
    """The warm, good batch of a :class:`mpc.TrackingMPC` (see the module notes).

    Parameters
    ----------
    g_rows : ndarray
        ``(ng, nu)`` constraint rows ``G`` of one step (``nu = 2``).
    dims : tuple of int
        ``(N, nu, nx)``.
    tolerance : float
        The settings' stationarity tolerance (optimal: ``<= 10 * tolerance``).
    codes : tuple of int
        The status codes ``(optimal, iteration limit)``.
    """

    def __init__(
        self,
        g_rows: FloatArray,
        dims: tuple[int, int, int],
        tolerance: float,
        codes: tuple[int, int],
    ) -> None:
        self._g0 = np.ascontiguousarray(g_rows[:, 0])
        self._g1 = np.ascontiguousarray(g_rows[:, 1])
        self._ng = g_rows.shape[0]
        self._dims = dims
        self._limit = 10.0 * tolerance
        self._codes = np.array(codes, dtype=np.int8)

    def rows(self, plans: FloatArray) -> FloatArray:
        """``G u_k`` ``(M, N, ng)`` of plans ``(M, N, nu)`` (the model's ``rows``, as rows)."""
        return plans[:, :, 0:1] * self._g0 + plans[:, :, 1:2] * self._g1

    def project(
        self, plans: FloatArray, bounds: RowBounds, out: FloatArray | None = None
    ) -> FloatArray:
        """Apply the model's ``project`` to plans ``(M, N, nu)``: clip the box, scale to rows.

        With ``out`` (which may be ``plans``) the result is written there and returned.
        """
        u = np.minimum(np.maximum(plans, bounds.lbu, out=out), bounds.ubu, out=out)
        scaled = self._scale(u, np.abs(self.rows(u)), bounds)
        if out is not None and scaled is not u:
            out[:] = scaled
            return out
        return scaled

    def _scale(self, u: FloatArray, magnitude: FloatArray, bounds: RowBounds) -> FloatArray:
        over = magnitude > bounds.ubg
        if not _any(over, axis=None):
            return u
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            ratio = np.where(over, bounds.ubg / magnitude, 1.0)
        return u * np.min(ratio, axis=2, initial=1.0)[:, :, None]

    def write_guess(
        self, work: AnyWorkspace, previous: FloatArray, bounds: RowBounds
    ) -> FloatArray:
        """Write the shifted, projected plans and multipliers of ``previous`` into ``work``.

        ``previous`` holds the M warm-start rows.  Returns the previous inputs ``(M, nu)``
        of the rate cost (the stored plans' first inputs).
        """
        n, nu, _ = self._dims
        m, size, ng = previous.shape[0], n * nu, self._ng
        u_init, _, _, _, _, _, lam_x0, lam_g0 = work.inputs
        stored = previous[:, :size].reshape(m, n, nu)
        guess = u_init.reshape(m, n, nu)
        guess[:, :-1] = stored[:, 1:]
        guess[:, -1] = stored[:, -1]
        self.project(guess, bounds, out=guess)
        lam_x0[:, :-nu] = previous[:, size + nu : 2 * size]
        lam_x0[:, -nu:] = 0.0
        if ng:
            lam_g0[:, :-ng] = previous[:, 2 * size + ng :]
            lam_g0[:, -ng:] = 0.0
        return stored[:, 0]

    def accept(
        self, work: AnyWorkspace, bounds: RowBounds
    ) -> tuple[FloatArray, FloatArray, NDArray[np.int8], FloatArray, FloatArray] | None:
        """Return the good answer of an evaluated ``work``, or None for the general path.

        Returns ``(plans (M, N, nu), warm-start rows, status codes, cost, stationarity)``
        when every output is finite, every plan is inside its bounds and no costlier than
        its guess, and projecting it moves no plan by more than 1e-12 (then the solver's
        prediction stands); the predictions are read by the caller from ``work``.
        """
        n, nu, _ = self._dims
        u, lam_x, lam_g, _, cost, cost_guess, stationarity = work.outputs
        # A sum is finite only if every term is (a finite sum that overflows is rejected
        # too, which only sends the batch to the general path).
        if not math.isfinite(_sum(work.output_buffer, axis=None)):
            return None
        m = u.shape[0]
        raw = u.reshape(m, n, nu)
        raw_rows = self.rows(raw)
        inside = np.greater_equal(raw, bounds.box_lo)
        inside &= np.less_equal(raw, bounds.box_hi)
        rows_inside = np.greater_equal(raw_rows, bounds.row_lo)
        rows_inside &= np.less_equal(raw_rows, bounds.row_hi)
        if not (
            _all(inside, axis=None)
            and _all(rows_inside, axis=None)
            and _all(cost <= cost_guess + 1e-9 * np.maximum(1.0, np.abs(cost_guess)), axis=None)
        ):
            return None
        clipped = np.minimum(np.maximum(raw, bounds.lbu), bounds.ubu)
        same = bool(_all(np.equal(clipped, raw), axis=None))  # then G clipped == G raw
        plans = self._scale(clipped, np.abs(raw_rows if same else self.rows(clipped)), bounds)
        if not (same and plans is clipped) and np.abs(plans - raw).max() > 1e-12:
            return None  # a plan to be predicted again: the general path
        size = n * nu
        store = np.empty((m, 2 * size + lam_g.shape[1]))
        store[:, :size] = plans.reshape(m, size)
        store[:, size : 2 * size] = lam_x
        store[:, 2 * size :] = lam_g
        codes = self._codes[(stationarity[:, 0] > self._limit).astype(np.intp)]
        return plans, store, codes, cost[:, 0].copy(), stationarity[:, 0].copy()
