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
_max = np.maximum.reduce
_Bounds = tuple[FloatArray, FloatArray, FloatArray, FloatArray]
_SCALAR_COSTS = 32  # up to this many robots the cost check runs in Python floats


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
    #: ``box_lo <= lbu`` and ``ubu <= box_hi`` everywhere: a plan the model's box holds is
    #: inside the solver's box (set by :meth:`of`).
    box_implied: bool = False
    #: ``row_lo <= -ubg`` and ``ubg <= row_hi`` everywhere: rows with ``|G u| <= ubg``
    #: (those no projection rescales) are inside the row bounds.
    rows_implied: bool = False
    #: No box bound is zero: clipping a plan inside the box returns it bit for bit (a
    #: clip at a zero bound could swap the sign of a zero).
    exact_clip: bool = False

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

        box_lo, box_hi = rows(solver_box[0] - slack), rows(solver_box[1] + slack)
        row_lo, row_hi = rows(bounds[2] - slack), rows(ubg + slack)
        lbu_rows, ubu_rows, ubg_rows = rows(lbu), rows(ubu), rows(ubg)
        return cls(
            lbu=lbu_rows,
            ubu=ubu_rows,
            ubg=ubg_rows,
            box_lo=box_lo,
            box_hi=box_hi,
            row_lo=row_lo,
            row_hi=row_hi,
            box_implied=bool(np.all(box_lo <= lbu_rows) and np.all(ubu_rows <= box_hi)),
            rows_implied=bool(np.all(row_lo <= -ubg_rows) and np.all(ubg_rows <= row_hi)),
            exact_clip=bool(np.all(lbu_rows != 0.0) and np.all(ubu_rows != 0.0)),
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
        # (A, B) of the two-row product, per plan shape (see rows)
        self._factors: dict[tuple[int, ...], tuple[FloatArray, FloatArray]] = {}
        self._dims = dims
        self._limit = 10.0 * tolerance
        self._codes = np.array(codes, dtype=np.int8)
        # codes (0, 1): a comparison's booleans, as int8, are the codes themselves
        self._bool_codes = tuple(codes) == (0, 1)
        # (store, bounds) of the last accepted rows known inside those bounds (write_guess)
        self._inside: tuple[FloatArray, RowBounds] | None = None

    def rows(self, plans: FloatArray) -> FloatArray:
        """``G u_k`` ``(M, N, ng)`` of plans ``(M, N, nu)`` (the model's ``rows``, as rows).

        Row ``i`` is ``u_0 G[i, 0] + u_1 G[i, 1]``.  With two rows (the unicycle's wheel
        rows) it is computed as ``u * A + swap(u) * B`` on same-shape arrays
        (``A = (G00, G11)``, ``B = (G10, G01)``, ``swap`` exchanging ``u_0`` and ``u_1``):
        row 1 is then ``u_1 G11 + u_0 G01``, the same sum (floating-point addition
        commutes), without numpy's slow broadcasting of a length-2 axis (tested).
        """
        if self._ng != 2 or plans.shape[2] != 2:
            return plans[:, :, 0:1] * self._g0 + plans[:, :, 1:2] * self._g1
        shape = plans.shape
        factors = self._factors.get(shape)
        if factors is None:
            a = np.array((self._g0[0], self._g1[1]))
            b = np.array((self._g1[0], self._g0[1]))
            factors = self._factors[shape] = (
                np.ascontiguousarray(np.broadcast_to(a, shape)),
                np.ascontiguousarray(np.broadcast_to(b, shape)),
            )
        swapped = np.empty(shape)
        swapped[:, :, 0] = plans[:, :, 1]
        swapped[:, :, 1] = plans[:, :, 0]
        out = plans * factors[0]
        swapped *= factors[1]
        out += swapped
        return out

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
        # ubg / magnitude where over (there magnitude > ubg >= 0: no zero division), 1
        # elsewhere: np.where(over, ubg / magnitude, 1.0)'s values, dividing only where used
        ratio = np.divide(bounds.ubg, magnitude, out=np.ones(magnitude.shape), where=over)
        return u * np.minimum.reduce(ratio, axis=2, initial=1.0)[:, :, None]

    def write_guess(
        self, work: AnyWorkspace, previous: FloatArray, bounds: RowBounds
    ) -> FloatArray:
        """Write the shifted, projected plans and multipliers of ``previous`` into ``work``.

        ``previous`` holds the M warm-start rows.  Returns the previous inputs ``(M, nu)``
        of the rate cost (the stored plans' first inputs).

        Rows this batch's :meth:`accept` stored as plans inside ``bounds`` (clipped into the
        box, no row over its cap) are not projected again: every step of the shifted plan is
        a step of such a plan, and projecting a plan inside the bounds returns it bit for
        bit (with no zero box bound, :attr:`RowBounds.exact_clip`; tested).
        """
        n, nu, _ = self._dims
        m, size, ng = previous.shape[0], n * nu, self._ng
        u_init, _, _, _, _, _, lam_x0, lam_g0 = work.inputs
        # plans (N, nu) row-major: u_1 .. u_(N-1), then u_(N-1) again
        u_init[:, : size - nu] = previous[:, nu:size]
        u_init[:, size - nu :] = previous[:, size - nu : size]
        inside = self._inside
        if not (
            inside is not None
            and inside[0] is previous
            and inside[1] is bounds
            and bounds.exact_clip
        ):
            guess = u_init.reshape(m, n, nu)
            self.project(guess, bounds, out=guess)
        lam_x0[:, :-nu] = previous[:, size + nu : 2 * size]
        lam_x0[:, -nu:] = 0.0
        if ng:
            lam_g0[:, :-ng] = previous[:, 2 * size + ng :]
            lam_g0[:, -ng:] = 0.0
        return previous[:, :nu]

    def accept(
        self, work: AnyWorkspace, bounds: RowBounds
    ) -> tuple[FloatArray, FloatArray, NDArray[np.int8], FloatArray, FloatArray] | None:
        """Return the good answer of an evaluated ``work``, or None for the general path.

        Returns ``(plans (M, N, nu), warm-start rows, status codes, cost, stationarity)``
        when every output is finite, every plan is inside its bounds and no costlier than
        its guess, and projecting it moves no plan by more than 1e-12 (then the solver's
        prediction stands); the predictions are read by the caller from ``work``.

        The checks are the general path's; where one implies another (a plan the clip
        leaves unchanged is inside the solver's box, rows no projection rescales are
        inside the row bounds: :attr:`RowBounds.box_implied`, :attr:`RowBounds.rows_implied`)
        the implied one is skipped.
        """
        self._inside = None
        n, nu, _ = self._dims
        u, lam_x, lam_g, _, cost, cost_guess, stationarity = work.outputs
        # A sum is finite only if every term is (a finite sum that overflows is rejected
        # too, which only sends the batch to the general path).
        if not math.isfinite(_sum(work.output_buffer, axis=None)):
            return None
        m = u.shape[0]
        raw = u.reshape(m, n, nu)
        raw_rows = self.rows(raw)
        clipped = np.minimum(np.maximum(raw, bounds.lbu), bounds.ubu)
        same = bool(_all(np.equal(clipped, raw), axis=None))  # then G clipped == G raw
        if not (same and bounds.box_implied):
            inside = np.greater_equal(raw, bounds.box_lo)
            inside &= np.less_equal(raw, bounds.box_hi)
            if not _all(inside, axis=None):
                return None
        magnitude = np.abs(raw_rows if same else self.rows(clipped))
        rows_checked = False
        if same and bounds.rows_implied:
            # |G raw| <= ubg everywhere (nothing to rescale) puts every row inside
            rows_checked = not _any(np.greater(magnitude, bounds.ubg), axis=None)
        if not rows_checked:
            rows_inside = np.greater_equal(raw_rows, bounds.row_lo)
            rows_inside &= np.less_equal(raw_rows, bounds.row_hi)
            if not _all(rows_inside, axis=None):
                return None
        cost_now = cost[:, 0].copy()
        if not self._no_costlier(cost_now, cost_guess):
            return None
        plans = clipped if rows_checked else self._scale(clipped, magnitude, bounds)
        if not (same and plans is clipped) and _max(np.abs(plans - raw), axis=None) > 1e-12:
            return None  # a plan to be predicted again: the general path
        store = np.concatenate((plans.reshape(m, n * nu), lam_x, lam_g), axis=1)
        if plans is clipped:  # inside the box and no row over its cap: see write_guess
            self._inside = (store, bounds)
        over_limit = np.greater(stationarity[:, 0], self._limit)
        if self._bool_codes:
            codes = over_limit.view(np.int8)
        else:
            codes = self._codes[over_limit.astype(np.intp)]
        return plans, store, codes, cost_now, stationarity[:, 0].copy()

    @staticmethod
    def _no_costlier(cost: FloatArray, cost_guess: FloatArray) -> bool:
        """``all(cost <= cost_guess + 1e-9 max(1, |cost_guess|))`` of finite (M,) and (M, 1)."""
        if cost.shape[0] > _SCALAR_COSTS:
            return bool(
                _all(
                    cost <= cost_guess[:, 0] + 1e-9 * np.maximum(1.0, np.abs(cost_guess[:, 0])),
                    axis=None,
                )
            )
        # Python floats on a few numbers: the same products, sums and comparisons
        return all(
            c <= g + 1e-9 * max(1.0, abs(g))
            for c, g in zip(cost.tolist(), cost_guess[:, 0].tolist(), strict=True)
        )
