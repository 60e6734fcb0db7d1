"""Many independent unicycle certificates as one block-diagonal QP, solved exactly.

:class:`BatchedUnicycleBarrier` filters ``E`` groups of robots that never interact (the
arenas of ``E`` environments): every group has the rows of its own
:class:`~safety.barriers.UnicycleBarrier` (pairs within the group, boundary, speed octagon,
wheel rows), built with the same functions (:func:`safety.pairs.pair_terms`,
:func:`safety.pairs.binding_candidates`, :func:`safety.constraints.boundary_bounds`, the
wheel map of :mod:`safety.wheels`), stacked into one QP whose constraint matrix is
block-diagonal (one fixed sparsity pattern: all ``N (N - 1) / 2`` pair rows of a group,
those the screening proves non-binding with the bound ``+inf``, which with the octagon rows
changes no optimum, :mod:`safety.pairs`). Its cost ``1/2 ||v - v_nom||^2`` is a sum over
the groups, so its optimum is the stack of the groups' own optima. It is solved without an
iterative solver wherever the structure allows, which is almost everywhere:

1. a group whose nominal satisfies every row gets its nominal, bit for bit (as from its
   own filter);
2. without its pair rows a group's QP separates robot by robot: each robot's box, octagon
   and wheel rows bound a convex polygon in its projection point velocity, and the answer
   is the nominal's projection onto it, computed exactly and vectorised over all robots
   (:func:`safety.polygon.polygon_projection`, shared with the engine's separable
   path, :mod:`safety.engine`). Where that answer satisfies the group's kept pair rows it
   is feasible for the group's QP and optimal for a relaxation of it, hence the group's
   optimum; its rows are then measured (``feasibility_tol``, never trusted);
3. a group where a pair row binds (robots close and closing in: 3-5 % of the calls in
   the environments' random-action loops), or whose polygon is empty, is filtered by its
   own barrier (``barriers[e]``: OSQP on its persistent workspace, with its whole fallback
   chain); the report says which.

Equal within rounding, not to the bit: a group's answer is its own QP's optimum (tested
within 1e-6 against daqp per group and against the group's own filter; below 1e-14
measured), not the bits of its own OSQP solve. A block-diagonal OSQP solve of all groups
was measured first and gained only 1.6x over the separate solves at 8 groups of 6 robots:
ADMM's iterations are set by the slowest group and each costs the whole problem's size.

Only the certificates the environments use are supported: unicycle barriers with the
octagon speed rows and no prescale (``speed_limit="octagon"``), no static obstacles, all
``E`` built alike.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray

from safety.barriers import UnicycleBarrier
from safety.constraints import OCTAGON_FACE, boundary_bounds, boundary_corners
from safety.pairs import binding_candidates, pair_indices, pair_terms
from safety.polygon import ROBOT_NORMALS, polygon_projection
from safety.wheels import _wheel_entries, wheel_row_bound

__all__ = ["BatchReport", "BatchedUnicycleBarrier"]

_S = float(np.sqrt(0.5))


@dataclass(frozen=True, kw_only=True)
class BatchReport:
    """What one batched call did.

    Attributes
    ----------
    total_time : float
        Wall time of the call [s].
    batch : numpy.ndarray of bool, shape (E,)
        Groups answered by the batch (their feasible nominal, or the exact per-robot
        projections of the module notes).
    separate : numpy.ndarray of bool, shape (E,)
        Groups filtered by their own barrier instead (their reports are in
        ``barriers[e].last_report``).
    fallback_used : numpy.ndarray of bool, shape (E,)
        Groups whose own filter returned a fallback answer (never set for batch answers).
    max_correction : numpy.ndarray, shape (E,)
        Per group, ``max_i ||u_i - u_nom_i||`` of the projection points [m/s].
    max_violation : numpy.ndarray, shape (E,)
        Per group, the largest violation of its rows by the answer (row units, measured).
    """

    total_time: float
    batch: NDArray[np.bool_]
    separate: NDArray[np.bool_]
    fallback_used: NDArray[np.bool_]
    max_correction: NDArray[np.float64]
    max_violation: NDArray[np.float64]


def _same_build(first: UnicycleBarrier, other: UnicycleBarrier) -> bool:
    return (
        other.settings == first.settings
        and other.solver_settings == first.solver_settings
        and other.projection_distance == first.projection_distance
        and other.wheel_limits == first.wheel_limits
        and other.max_angular_speed == first.max_angular_speed
        and other._engine.solver == first._engine.solver
    )


class BatchedUnicycleBarrier:
    """``E`` unicycle certificates solved as one block-diagonal QP (module notes).

    Parameters
    ----------
    barriers : sequence of UnicycleBarrier
        One per group, all built with the same settings (``speed_limit="octagon"``).
        Each is also its group's fallback: a group the joint answer does not serve is
        filtered by its own barrier.

    Raises
    ------
    ValueError
        If ``barriers`` is empty, holds something else than unicycle barriers, mixes
        settings, or lacks the octagon speed rows.
    """

    def __init__(self, barriers: Sequence[UnicycleBarrier]) -> None:
        barriers = list(barriers)
        if not barriers or not all(isinstance(b, UnicycleBarrier) for b in barriers):
            raise ValueError(
                f"barriers must be a non-empty sequence of UnicycleBarrier, got {barriers!r}"
            )
        first = barriers[0]
        if not all(_same_build(first, b) for b in barriers[1:]):
            raise ValueError("barriers must all be built with the same settings")
        settings = first.settings
        if settings.speed_limit != "octagon":
            raise ValueError(
                "barriers must have the octagon speed rows without prescale "
                f"(speed_limit='octagon'), got speed_limit={settings.speed_limit!r}"
            )
        self.barriers = barriers
        self.n_groups = len(barriers)
        self.settings = settings
        self.solver_settings = first.solver_settings
        self.projection_distance = first.projection_distance
        self.max_angular_speed = first.max_angular_speed
        self._pair_rhs = first._pair_rhs
        self._wheel_map = first._wheel_map
        self._wheel_bound = (
            None
            if first.wheel_limits is None
            else wheel_row_bound(first.wheel_limits, self.solver_settings.feasibility_tol)
        )
        self._corners = boundary_corners(settings.boundary, settings.safety_radius)
        self._n: int | None = None
        self.last_report: BatchReport | None = None

    # -- the fixed pattern -------------------------------------------------------------
    def _build(self, n: int) -> None:
        """Build the block-diagonal pattern for groups of ``n`` robots (once per count)."""
        E, s = self.n_groups, self.settings
        limits = s.limits(n)
        i, j = pair_indices(n)
        p = i.size
        wheels = self._wheel_bound is not None
        rows_per = p + 4 * n + (2 * n if wheels else 0)
        cols_per = 2 * n
        robots = np.arange(n)
        axis0, diag0, wheel0 = p, p + 2 * n, p + 4 * n
        r_parts = [np.tile(np.arange(p), 4)]
        c_parts = [np.concatenate([2 * i, 2 * i + 1, 2 * j, 2 * j + 1])]
        v_parts = [np.zeros(4 * p)]
        r_parts += [axis0 + 2 * robots, axis0 + 2 * robots + 1]
        c_parts += [2 * robots, 2 * robots + 1]
        v_parts += [np.ones(n), np.ones(n)]
        plus, minus = diag0 + 2 * robots, diag0 + 2 * robots + 1
        r_parts += [plus, plus, minus, minus]
        c_parts += [2 * robots, 2 * robots + 1, 2 * robots, 2 * robots + 1]
        v_parts += [np.full(n, _S), np.full(n, _S), np.full(n, -_S), np.full(n, _S)]
        if wheels:
            w_row, w_col = _wheel_entries(n)
            r_parts.append(wheel0 + w_row)
            c_parts.append(w_col)
            v_parts.append(np.zeros(4 * n))
        row1, col1, val1 = (np.concatenate(x) for x in (r_parts, c_parts, v_parts))
        per = row1.size
        groups = np.repeat(np.arange(E), per)
        row = np.tile(row1, E) + rows_per * groups
        col = np.tile(col1, E) + cols_per * groups
        tags = np.arange(1, row.size + 1, dtype=np.float64)
        tagged = sp.csc_matrix((tags, (row, col)), shape=(E * rows_per, E * cols_per))
        tagged.sort_indices()
        where = np.empty(row.size, dtype=np.intp)
        where[tagged.data.astype(np.intp) - 1] = np.arange(row.size)
        where = where.reshape(E, per)
        data = np.empty(row.size)
        data[where.ravel()] = np.tile(val1, E)
        self._A = sp.csc_matrix((data, tagged.indices, tagged.indptr), shape=tagged.shape)
        self._pair_pos = where[:, : 4 * p]  # (E, 4 p): -ex, -ey (of i), ex, ey (of j)
        self._wheel_pos = where[:, per - 4 * n :] if wheels else None
        self._n, self._p, self._rows_per = n, p, rows_per
        self._i, self._j = i, j
        offsets = (n * np.arange(E))[:, None]
        self._gi = (offsets + i).ravel()
        self._gj = (offsets + j).ravel()
        self._speed_sum = np.tile(limits[i] + limits[j], E)
        face = limits * OCTAGON_FACE
        self._face2 = np.tile(np.repeat(face, 2), E)  # (E 2n,) interleaved
        lower = np.full((E, rows_per), -np.inf)
        upper = np.full((E, rows_per), np.inf)
        lower[:, diag0:wheel0] = -np.repeat(face, 2)
        upper[:, diag0:wheel0] = np.repeat(face, 2)
        if wheels:
            lower[:, wheel0:] = -self._wheel_bound
            upper[:, wheel0:] = self._wheel_bound
        self._lower, self._upper = lower, upper
        self._axis = slice(axis0, diag0)

    # -- one call ---------------------------------------------------------------------
    def __call__(self, dxu: ArrayLike, x: ArrayLike) -> NDArray[np.float64]:
        """Return every group's safe unicycle commands.

        Parameters
        ----------
        dxu : array_like, shape (E, 2, N)
            Nominal commands ``(v [m/s], omega [rad/s])`` of each group's robots.
        x : array_like, shape (E, 3, N)
            Poses ``(x [m], y [m], theta [rad])``.

        Returns
        -------
        numpy.ndarray, shape (E, 2, N)
            Safe commands; sets :attr:`last_report`.

        Raises
        ------
        ValueError
            On wrong shapes, NaN/inf entries, or a robot count the barriers cannot take.
        """
        t0 = time.perf_counter()
        u = np.asarray(dxu, dtype=np.float64)
        poses = np.asarray(x, dtype=np.float64)
        E = self.n_groups
        if u.ndim != 3 or u.shape[:2] != (E, 2) or u.shape[2] < 1:
            raise ValueError(f"dxu must have shape ({E}, 2, N) with N >= 1, got {u.shape}")
        if poses.shape != (E, 3, u.shape[2]):
            raise ValueError(f"x must have shape ({E}, 3, {u.shape[2]}), got {poses.shape}")
        if not (np.isfinite(u).all() and np.isfinite(poses).all()):
            raise ValueError("dxu and x must be finite (NaN or inf found)")
        n = u.shape[2]
        if n != self._n:
            self._build(n)
        d = self.projection_distance
        theta = np.ascontiguousarray(poses[:, 2, :])
        h = np.empty((E, 2, n))
        np.cos(theta, out=h[:, 0])
        np.sin(theta, out=h[:, 1])
        # the single barrier's maps (safety.transforms), element-wise over the groups
        points = h * d
        points += poses[:, :2]
        dw = d * u[:, 1]
        nominal = h * u[:, 0][:, None]
        nominal[:, 0] -= h[:, 1] * dw
        nominal[:, 1] += h[:, 0] * dw
        v_nom = nominal.transpose(0, 2, 1).reshape(-1)  # (E n 2,) interleaved per robot
        pair_e, coef = self._fill(points.transpose(1, 0, 2).reshape(2, -1), h)
        av = (self._A @ v_nom).reshape(E, -1)
        free = ((av <= self._upper) & (av >= self._lower)).all(axis=1)
        out = u.copy()
        correction = np.zeros(E)
        violation = np.zeros(E)
        batch = free.copy()
        separate = np.zeros(E, dtype=bool)
        fallback = np.zeros(E, dtype=bool)
        if not free.all():
            left = ~free
            good = self._decoupled(v_nom, coef, pair_e, left)
            if good.any():
                v = self._v
                safe = v.reshape(E, n, 2).transpose(0, 2, 1)[good]  # (g, 2, n)
                hg = h[good]
                back = np.empty_like(safe)
                along = hg * safe
                np.add(along[:, 0], along[:, 1], out=back[:, 0])
                np.subtract(hg[:, 0] * safe[:, 1], hg[:, 1] * safe[:, 0], out=back[:, 1])
                back[:, 1] /= d
                out[good] = back
                diff = safe - nominal[good]
                diff *= diff
                correction[good] = np.sqrt((diff[:, 0] + diff[:, 1]).max(axis=1))
                violation[good] = self._worst[good]
                batch |= good
                left &= ~good
            for e in np.flatnonzero(left):
                barrier = self.barriers[e]
                out[e] = barrier(u[e], poses[e])
                report = barrier.last_report
                assert report is not None
                separate[e] = True
                fallback[e] = report.fallback_used
                correction[e] = report.max_correction
                violation[e] = report.max_violation
        if self.max_angular_speed is not None:
            lim = self.max_angular_speed
            np.clip(out[:, 1], -lim, lim, out=out[:, 1])
        self.last_report = BatchReport(
            total_time=time.perf_counter() - t0,
            batch=batch,
            separate=separate,
            fallback_used=fallback,
            max_correction=correction,
            max_violation=violation,
        )
        return out

    def _fill(
        self, points: NDArray[np.float64], h: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64] | None, NDArray[np.float64] | None]:
        """Write this call's pair, boundary and wheel rows; return the pair and wheel terms."""
        s, E, p = self.settings, self.n_groups, self._p
        pair_e = None
        if p:
            pair_e, dist, rhs = pair_terms(
                points, self._gi, self._gj, s.safety_radius, s.barrier_gain
            )
            if self._pair_rhs is not None:
                rhs = self._pair_rhs(pair_e, rhs)
            ex, ey = pair_e[0].reshape(E, p), pair_e[1].reshape(E, p)
            data = self._A.data
            pos = self._pair_pos
            data[pos[:, :p]] = -2.0 * ex
            data[pos[:, p : 2 * p]] = -2.0 * ey
            data[pos[:, 2 * p : 3 * p]] = 2.0 * ex
            data[pos[:, 3 * p :]] = 2.0 * ey
            bound = np.where(binding_candidates(dist, rhs, self._speed_sum), rhs, np.inf)
            self._upper[:, :p] = bound.reshape(E, p)
        face2 = self._face2
        if self._corners is None:
            lo, hi = -face2, face2
        else:
            box_lo, box_hi = boundary_bounds(points, *self._corners, s.effective_boundary_gain)
            lo, hi = np.maximum(box_lo, -face2), np.minimum(box_hi, face2)
        self._lower[:, self._axis] = lo.reshape(E, -1)
        self._upper[:, self._axis] = hi.reshape(E, -1)
        coef = None
        if self._wheel_pos is not None:
            coef = h.transpose(0, 2, 1) @ self._wheel_map  # (E, n, 4): (L ux, L uy, R ux, R uy)
            self._A.data[self._wheel_pos] = coef.reshape(E, -1)
        return pair_e, coef

    def _decoupled(
        self,
        v_nom: NDArray[np.float64],
        coef: NDArray[np.float64] | None,
        pair_e: NDArray[np.float64] | None,
        groups: NDArray[np.bool_],
    ) -> NDArray[np.bool_]:
        """Solve ``groups`` without their pair rows, robot by robot; True where that is exact.

        Sets ``self._v`` (the answers, interleaved) and ``self._worst`` (each group's measured
        violation of all its rows). The relaxation's answer is the group's optimum where it
        satisfies the group's (kept) pair rows.
        """
        E, n, p = self.n_groups, self._n or 0, self._p
        lower, upper = self._lower, self._upper
        a0, d0 = self._axis.start, self._axis.stop
        robots = np.flatnonzero(np.repeat(groups, n))  # global robot indices
        k = 6 if coef is not None else 4
        normals = np.empty((robots.size, k, 2))
        normals[:, :4] = ROBOT_NORMALS
        lo = np.empty((robots.size, k))
        hi = np.empty((robots.size, k))
        g, r = np.divmod(robots, n)
        axis = a0 + 2 * r
        diag = d0 + 2 * r
        lo[:, 0], hi[:, 0] = lower[g, axis], upper[g, axis]
        lo[:, 1], hi[:, 1] = lower[g, axis + 1], upper[g, axis + 1]
        lo[:, 2], hi[:, 2] = lower[g, diag], upper[g, diag]
        lo[:, 3], hi[:, 3] = lower[g, diag + 1], upper[g, diag + 1]
        if coef is not None:
            normals[:, 4:] = coef.reshape(-1, 2, 2)[robots]
            wheel = d0 + 2 * n + 2 * r
            lo[:, 4], hi[:, 4] = lower[g, wheel], upper[g, wheel]
            lo[:, 5], hi[:, 5] = lower[g, wheel + 1], upper[g, wheel + 1]
        z = v_nom.reshape(-1, 2)[robots]
        answer, found = polygon_projection(z, normals, lo, hi)
        v = v_nom.copy()
        v.reshape(-1, 2)[robots] = answer
        ok = groups.copy()
        ok[groups] = found.reshape(-1, n).all(axis=1)
        av = (self._A @ v).reshape(E, -1)
        worst = np.maximum(np.maximum(av - upper, lower - av).max(axis=1), 0.0)
        if p:
            # a kept pair row violated (beyond rounding): the relaxation is not the optimum
            pairs = av[:, :p] > upper[:, :p]
            ok &= ~pairs.any(axis=1)
        ok &= worst <= self.solver_settings.feasibility_tol
        self._v, self._worst = v, worst
        return ok
