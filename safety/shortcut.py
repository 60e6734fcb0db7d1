"""The filter's QP for a few robots as one dense system: answers without a solver, certified.

:class:`DenseShortcut` sits in front of :class:`safety.engine.BarrierEngine` when
``SolverSettings(active_set=True)`` (the rps drop-ins and the closed loop's barrier,
``gutopt.episode.factory.make_barrier``).  For ``N <= MAX_ROBOTS`` it holds the exact QP,
**every** pair row included (no screening), as one dense one-sided system ``G v <= h`` with
the two-sided robot rows (axis rows with the boundary merged, octagon diagonals, and with a
``wheel_bound`` the wheel rows of :mod:`safety.wheels`) split into their two sides (so all
multipliers are ``>= 0``), and ``-h`` stored as an extra column of ``G`` so that ``G v - h``
is one matrix-vector product.  Variables are in planar order
``[v_0x .. v_(N-1)x, v_0y .. v_(N-1)y]``, which is the caller's 2xN array read row by row.
Rows: the pairs, then for each group of robot rows (axis, diagonal, wheel; 2N each) its
upper side and then its lower side.

One call writes only what changed: the pair coefficients (one matrix product of the
positions with a fixed matrix of +-2 and +-1 gives ``-2 e``, ``2 e`` and ``e`` of every pair,
``e = p_i - p_j`` rounded once as by a subtraction, and ``+-p_i`` for the wall rows; the
coefficients go in place by one indexed assignment), then every pair right side
``-gamma h_ij^3`` and wall bound ``max(c gap^3, -face)`` at once (one offset, one cube, one
gain, one max into G's last column, where the pair rows and the axis rows are adjacent),
and the wheel rows' heading-dependent coefficients (two indexed assignments); about 20
array operations, no sparse matrix, no solver object.  Then, with ``r = G v_nom - h``:

1. **active set** (first when the previous call had active rows): the previous call's
   active rows ``S`` are solved as equalities, ``(G_S G_S^T) y = r_S`` (Cholesky, LAPACK
   ``dposv``), ``v = v_nom - G_S^T y``.  ``v`` is returned only if ``y >= 0`` (to rounding,
   1e-9) and every row holds to ``feasibility_tol``: the KKT conditions of the strictly
   convex QP, so ``v`` is its unique optimum (:mod:`safety.active_set`);
2. **nominal**: ``max r <= 0``, every row holds at the nominal, which is then the optimum
   (returned bit for bit);
3. **updated active set**: when a certificate fails, rows with a negative multiplier are
   dropped and rows violated by ``v`` are added, and the new guess is certified the same way;
   without a previous set, the first guess is the rows the nominal violates (at most
   ``_ATTEMPTS`` guesses per start);
4. **dual active set**: daqp (a dual active-set method in C, a dependency) solves the dense
   QP from scratch; its nonzero multipliers are the guess, certified as in step 1 (its
   answer itself is never returned).  This catches the guesses step 3 cannot repair, e.g.
   a robot whose nominal violates three of its rows at once (dependent rows).

Anything else (no certified guess, a new robot count above ``MAX_ROBOTS``, static obstacle
points, any exception) returns None and the engine solves as always: screening, the
persistent OSQP workspace (warm-started from this path's last answer and multipliers),
fallbacks.  The engine's final multipliers become the next call's guess.  The rows are the
engine's, so the optimum is the engine's; answers agree to rounding.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray
from scipy.linalg.lapack import dposv

from safety.active_set import _DUAL_TOL
from safety.backends.base import QPStatus
from safety.constraints import OCTAGON_FACE, ConstraintLayout
from safety.pairs import pair_indices
from safety.report import Fallback, FilterReport
from safety.settings import BarrierSettings

try:  # a dependency of the package; without it the shortcut skips step 4
    import daqp as _daqp
except ImportError:  # pragma: no cover
    _daqp = None

__all__ = ["MAX_ROBOTS", "DenseShortcut"]

MAX_ROBOTS = 30
"""Largest robot count held dense (N = 30: 435 pair rows + 240 robot rows, 61 columns)."""

_PairRhs = Callable[[NDArray[np.float64], NDArray[np.float64]], NDArray[np.float64]]
_ATTEMPTS = 3  # active-set guesses per call before the engine takes over
_S = float(np.sqrt(0.5))
# Called as C functions, not through ndarray methods or the matmul ufunc: between two calls
# of a closed loop the caches are cold, and these paths touch the least code (measured).
_dot = np.dot
_max = np.maximum.reduce
_min = np.minimum.reduce


class DenseShortcut:
    """Solver-free, KKT-certified answers of the filter's QP for small robot counts.

    Parameters
    ----------
    settings : BarrierSettings
        The engine's rows and gains.
    feasibility_tol : float
        Accepted row violation of a certified answer (row units).
    active_tol : float
        A multiplier of the engine's answer above this marks its row active.
    wheel_bound : float or None
        ``phi_max`` of the engine's wheel rows [rad/s] (two per robot, coefficients given
        with every call); None: no wheel rows.
    """

    def __init__(
        self,
        settings: BarrierSettings,
        feasibility_tol: float,
        active_tol: float,
        wheel_bound: float | None = None,
    ):
        self._settings = settings
        self._wheel_bound = wheel_bound
        self._tol = feasibility_tol
        self._active_tol = active_tol
        self._r2 = settings.safety_radius * settings.safety_radius
        self._gain = settings.barrier_gain
        self._n: int | None = None
        self._fresh = False  # the stored answer is the last one returned (for this N)
        self._shift: NDArray[np.float64] | None = None
        #: Which path produced the last answer: "nominal", "active set", "updated active
        #: set", "dual active set", or "" (the engine's).
        self.path = ""
        self._report: FilterReport | None = None
        self._dual_work: tuple[NDArray[np.float64], ...] | None = None
        self._template: dict[str, object] | None = None  # the report's per-count fields
        self._dual_iterations = 0

    # -- per robot count --------------------------------------------------------------------
    def _reset(self, n: int, limits: NDArray[np.float64]) -> None:
        s = self._settings
        i, j = pair_indices(n)
        p, n2 = i.size, 2 * n
        robot_rows = s.boundary is not None or s.octagon
        wheels = self._wheel_bound is not None
        box = s.boundary is not None
        # Rows: the p pairs, then per group of two-sided robot rows (axis, diagonal, wheel;
        # 2N rows each, x rows then y rows / left then right) its upper side, then its lower
        # side.  ``two`` (the engine's signed multipliers) is in group order.
        groups = int(robot_rows) + int(s.octagon) + int(wheels)
        r = groups * n2
        m, width = p + 2 * r, n2 + 1
        upper = p + 2 * n2 * np.repeat(np.arange(groups), n2) + np.tile(np.arange(n2), groups)
        lower = upper + n2
        self._upper, self._lower = upper, lower
        self._n, self._p, self._r = n, p, r
        self._w0 = (int(robot_rows) + int(s.octagon)) * n2  # first wheel row of ``two``
        # positions @ D = [-2 e, 2 e, e] for every pair, e = p_i - p_j (x row, then y row),
        # then with a boundary [p_i, -p_i] for the wall rows; the +-1 and +-2 entries make
        # every value exact (one rounding, as p_i - p_j).
        k = np.arange(p)
        robots = np.arange(n)
        d3 = np.zeros((n, 3 * p + (n2 if box else 0)))
        d3[i, k], d3[j, k] = -2.0, 2.0
        d3[i, p + k], d3[j, p + k] = 2.0, -2.0
        d3[i, 2 * p + k], d3[j, 2 * p + k] = 1.0, -1.0
        if box:
            d3[robots, 3 * p + robots], d3[robots, 3 * p + n + robots] = 1.0, -1.0
        self._d3 = d3
        # Behind G in one buffer: e (2, p), then z = [h_ij (p), wall gaps (4N)].  Where each
        # entry of positions @ D goes (flat): the coefficients into G (row-major), e and the
        # walls' +-p_i into the scratch (the latter at z[p + side 2N + axis N + i], the
        # order of the axis rows in G).
        zlen = p + (2 * n2 if box else 0)
        e_at, z_at = m * width, m * width + 2 * p
        coef = np.tile(np.concatenate([k, k]), 2) * width + np.concatenate([i, j, n + i, n + j])
        parts = [coef.reshape(2, 2 * p), e_at + np.arange(2 * p).reshape(2, p)]
        if box:
            side_axis = np.arange(2)[:, None, None] * n2 + np.arange(2)[None, :, None] * n
            walls_at = z_at + p + side_axis + robots  # [side, axis, robot]
            parts.append(walls_at.transpose(1, 0, 2).reshape(2, n2))  # dot order [axis, side, i]
        self._pair_pos = np.hstack(parts).ravel()
        buffer = np.zeros(z_at + zlen)
        self._e = buffer[e_at:z_at].reshape(2, p)
        self._z = buffer[z_at:]
        self._z_pairs = self._z[:p]
        g = buffer[: m * width].reshape(m, width)
        face = np.full(n, np.inf) if not s.octagon else limits * OCTAGON_FACE
        lower_face = -np.concatenate([face, face])  # per axis row, planar order
        col = np.zeros(m)
        rows = iter(range(groups))
        if robot_rows:
            at = p + 2 * n2 * next(rows)
            g[at + np.arange(n2), np.arange(n2)] = 1.0
            col[at : at + n2] = lower_face  # -u with u = face (a boundary is merged per call)
        if s.octagon:
            at = p + 2 * n2 * next(rows)
            plus, minus = at + robots, at + n + robots
            g[plus, robots], g[plus, n + robots] = _S, _S
            g[minus, robots], g[minus, n + robots] = -_S, _S
            col[at : at + n2] = lower_face
        self._wheel_pos: tuple[NDArray[np.intp], NDArray[np.intp]] | None = None
        if wheels:
            assert self._wheel_bound is not None
            at = p + 2 * n2 * next(rows)
            # Wheel w of robot i: rows at + w N + i (upper side, coef) and 2N rows later
            # (lower side, -coef), entries at columns a N + i for a = ux, uy.  Flat positions
            # in the order of wheel_coef.ravel(), i.e. [robot, wheel, axis].
            ii, ww, aa = np.meshgrid(robots, [0, 1], [0, 1], indexing="ij")
            up = (at + ww * n + ii) * width + aa * n + ii
            self._wheel_pos = (up.ravel(), up.ravel() + n2 * width)
            self._wheel_neg = np.empty(4 * n)
            col[at : at + n2] = -self._wheel_bound
        g[lower, :n2] = -g[upper, :n2]
        col[lower] = col[upper]  # -u on the upper sides, l = -face on the lower ones
        g[:, n2] = col
        self._g = g
        self._g_flat = buffer
        self._g_vars = g[:, :n2]
        self._rhs_col = g[:p, n2]
        # Two nominal buffers [v_nom, 1], used in turn: the previous call's stays intact.
        self._bufs = [np.ones(width), np.ones(width)]
        self._buf_views = [b[:-1].reshape(2, n) for b in self._bufs]  # v_nom as (2, N)
        assert all(np.shares_memory(w, b) for w, b in zip(self._buf_views, self._bufs, strict=True))
        # The right sides written per call, z -> -h: pairs -gamma (|e|^2 - Ds^2)^3 and, with a
        # boundary, the wall rows max(c (p - hi)^3, -face) (upper side), max(c (lo - p)^3,
        # -face) (lower side), all from z by one offset, one cube, one gain and one max.
        self._box = box
        offset = np.full(zlen, self._r2)
        gains = np.full(zlen, -self._gain)
        floor = np.full(zlen, -np.inf)
        if box:
            assert s.boundary is not None
            xmin, xmax, ymin, ymax = s.boundary
            half = 0.5 * s.safety_radius
            hi = np.repeat([xmax - half, ymax - half], n)
            lo = np.repeat([xmin + half, ymin + half], n)
            offset[p:] = np.concatenate([hi, -lo])  # z = p - hi (upper), -p + lo (lower)
            gains[p:] = s.effective_boundary_gain
            floor[p:] = np.concatenate([lower_face, lower_face])
        self._offset, self._gains, self._floor = offset, gains, floor
        # G's last column over the pair rows and the axis rows (adjacent): written by one max.
        self._rhs_all = g[:zlen, n2]
        assert not zlen or np.shares_memory(self._rhs_all, g)  # a view, written in place
        self._active = np.zeros(0, dtype=np.intp)
        self._y = np.zeros(0)
        self._fresh = False

    # -- one call ---------------------------------------------------------------------------
    def solve(
        self,
        nominal: NDArray[np.float64],
        points: NDArray[np.float64],
        limits: NDArray[np.float64],
        scaled: NDArray[np.float64],
        pair_rhs: _PairRhs | None,
        t_start: float,
        wheel_coef: NDArray[np.float64] | None = None,
    ) -> NDArray[np.float64] | None:
        """Return the certified optimum as a new (2, N) array, or None (the engine decides).

        Parameters
        ----------
        nominal : numpy.ndarray, shape (2, N)
            The caller's nominal velocities [m/s] (validated, finite).
        points : numpy.ndarray, shape (2, N)
            Point positions [m] (validated, finite).
        limits : numpy.ndarray, shape (N,)
            Speed limits [m/s] (the engine's, for this N).
        scaled : numpy.ndarray, shape (2, N)
            The nominal after the prescale (``nominal`` itself without one).
        pair_rhs : callable or None
            Replaces the pair right sides, ``pair_rhs(e, gamma h^3)`` (as in the engine).
        t_start : float
            ``time.perf_counter()`` at the start of the call, for the report.
        wheel_coef : numpy.ndarray, shape (N, 2, 2), or None
            The wheel rows' coefficients ``[robot, (left, right), (ux, uy)]`` [rad/m] of this
            call (required with a ``wheel_bound``).

        Returns
        -------
        numpy.ndarray or None
            Safe velocities [m/s], or None when no guess was certified.
        """
        n = points.shape[1]
        if n != self._n:
            if n > MAX_ROBOTS:
                return None
            self._reset(n, limits)
        if not self._g.shape[0]:  # no rows at all: the engine reports it as skipped
            return None
        bufs, views = self._bufs, self._buf_views
        v = bufs[0]
        views[0][...] = scaled  # v[:-1] as (2, N)
        bufs.reverse()  # v stays intact until the call after next
        views.reverse()
        self._shift = None if scaled is nominal else (scaled - nominal).reshape(-1)
        z = self._z
        if z.size:
            # [-2e, 2e, e] (and the walls' +-p_i) in place, then every right side at once
            self._g_flat[self._pair_pos] = _dot(points, self._d3).reshape(-1)
            if self._p:
                e = self._e
                sq = e * e
                np.add(sq[0], sq[1], out=self._z_pairs)
            z -= self._offset
            cube = z * z
            cube *= z
            cube *= self._gains  # -gamma h^3 on the pairs, c gap^3 on the walls
            np.maximum(cube, self._floor, out=self._rhs_all)
            if pair_rhs is not None and self._p:
                np.negative(pair_rhs(e, np.negative(cube[: self._p])), out=self._rhs_col)
        wheel_pos = self._wheel_pos
        if wheel_pos is not None:
            assert wheel_coef is not None  # the engine checks it first
            c = wheel_coef.reshape(-1)
            g_flat = self._g_flat
            g_flat[wheel_pos[0]] = c
            g_flat[wheel_pos[1]] = np.negative(c, out=self._wheel_neg)
        r = _dot(self._g, v)  # G v_nom - h
        active = self._active
        if active.size:  # the previous active set first: in a closed loop it usually holds
            out = self._certify(r, v, active, "active set", t_start)
            if out is not None:
                return out
        if _max(r) <= 0.0:  # every row holds: the nominal is the optimum
            self._finish(t_start, "nominal", v, None, active[:0], self._y[:0], 0.0)
            return v[:-1].reshape(2, n).copy()
        out = self._certify(r, v, np.flatnonzero(r > 0.0), "updated active set", t_start)
        if out is None:
            out = self._dual(r, v, t_start)
        return out

    def _dual(
        self, r: NDArray[np.float64], v: NDArray[np.float64], t_start: float
    ) -> NDArray[np.float64] | None:
        """Step 4: daqp's active set of the whole dense QP, certified like any guess.

        daqp (a dual active-set method) solves ``min 1/2 ||z||^2 s.t. G z <= -r`` for the
        correction ``z = v - v_nom``; its nonzero multipliers name the guess.  Its answer is
        not used: the guess is solved and certified by :meth:`_certify`.
        """
        if _daqp is None:
            return None
        k = r.size
        if self._dual_work is None or self._dual_work[0].size != k:
            n2 = v.size - 1
            self._dual_work = (np.full(k, -1e30), np.eye(n2), np.zeros(n2))
        lower, eye, zero = self._dual_work
        _, _, flag, info = _daqp.solve(eye, zero, self._g_vars, -r, lower)
        if flag != 1:
            return None
        self._dual_iterations = int(info["iterations"])
        lam = np.asarray(info["lam"])
        return self._certify(r, v, np.flatnonzero(lam > 0.0), "dual active set", t_start)

    def _certify(
        self,
        r: NDArray[np.float64],
        v: NDArray[np.float64],
        active: NDArray[np.intp],
        path: str,
        t_start: float,
    ) -> NDArray[np.float64] | None:
        """Certify the guess ``active`` (step 1 of the module docstring), then updates (step 3)."""
        gv, tol = self._g_vars, self._tol
        v_nom = v[:-1]
        for _ in range(_ATTEMPTS):
            k = active.size
            if k == 0 or k > v_nom.size:
                return None
            rows = gv.take(active, axis=0)
            _, y, info = dposv(_dot(rows, rows.T), r.take(active))
            if info != 0:  # dependent rows: not a vertex guess
                return None
            if _min(y) >= -_DUAL_TOL:  # (a NaN fails)
                corr = _dot(y, rows)
                rx = _dot(gv, corr)
                np.subtract(r, rx, out=rx)  # G (v_nom - corr) - h
                worst = _max(rx)
                if worst <= tol:
                    self._finish(t_start, path, v, corr, active, y, float(worst))
                    out = v_nom - corr
                    return out.reshape(2, -1)
                if not math.isfinite(worst):
                    return None
                active = np.concatenate([active, np.flatnonzero(rx > tol)])
            else:
                active = active[y >= -_DUAL_TOL]
            if path == "active set":
                path = "updated active set"
        return None

    def _finish(
        self,
        t_start: float,
        path: str,
        v: NDArray[np.float64],
        corr: NDArray[np.float64] | None,
        active: NDArray[np.intp],
        y: NDArray[np.float64],
        worst: float,
    ) -> None:
        """Keep what the next call and the (lazy) report need."""
        self._fresh = True
        self.path = path
        self._v_last, self._corr, self._active, self._y = v, corr, active, y
        self._worst = max(worst, 0.0)
        self._times = (t_start, time.perf_counter())
        self._report = None

    # -- the report, built when asked -----------------------------------------------------
    @property
    def unchanged(self) -> bool:
        """Whether the last answer is the caller's nominal itself (no prescale, no row)."""
        return self.path == "nominal" and self._shift is None

    def report(self, solver: str) -> FilterReport:
        """Return the :class:`FilterReport` of this path's last answer (built once, when asked).

        Parameters
        ----------
        solver : str
            The engine's backend name.
        """
        if self._report is None:
            n = self._n or 0
            template = self._template
            if template is None or template["solver"] != solver or template["num_robots"] != n:
                template = self._template = {
                    "status": QPStatus.SOLVED,
                    "fallback": Fallback.NONE,
                    "solver": solver,
                    "iterations": 0,
                    "solve_time": 0.0,
                    "num_robots": n,
                    "num_rows": self._p + self._r,
                    "num_pairs": self._p,
                    "num_pairs_kept": self._p,
                    "workspace_rebuilt": False,
                    "num_wheel_rows": 2 * n if self._wheel_pos is not None else 0,
                    "detail": "",
                }
            corr, shift = self._corr, self._shift
            if shift is not None:
                corr = shift if corr is None else shift - corr
            correction = 0.0
            if corr is not None:
                sq = corr * corr
                correction = math.sqrt(float(_max(sq[:n] + sq[n:])))
            t0, t1 = self._times
            self._report = FilterReport.from_fields(
                template,
                total_time=t1 - t0,
                num_active=int(self._active.size),
                max_correction=correction,
                max_violation=self._worst,
                shortcut=self.path,
                iterations=self._dual_iterations if self.path == "dual active set" else 0,
            )
        return self._report

    # -- hand-over to and from the engine -------------------------------------------------
    def warm_start(
        self, n: int, layout: ConstraintLayout | None
    ) -> tuple[NDArray[np.float64], NDArray[np.float64] | None] | None:
        """Return the last answer and its multipliers in the engine's terms, if it is the latest.

        Parameters
        ----------
        n : int
            The robot count of the current call.
        layout : ConstraintLayout or None
            The engine's current layout (None: no multipliers).

        Returns
        -------
        tuple or None
            ``(x, y)``: interleaved velocities (2N,) and the multipliers of ``layout``'s rows
            (None without a layout); None when the engine's own state is the latest.
        """
        if not self._fresh or n != self._n:
            return None
        p, r = self._p, self._r
        x = self._v_last[:-1] if self._corr is None else self._v_last[:-1] - self._corr
        x = x.reshape(2, n).T.ravel()
        if layout is None or layout.num_robots != n:
            return x, None
        one = np.zeros(p + 2 * r)
        one[self._active] = self._y
        two = one[self._upper] - one[self._lower]
        y = np.zeros(layout.num_rows)
        y[: layout.num_pairs] = one[:p].take(layout.pair_index)
        if layout.robot_rows:
            y[layout.axis_start : layout.axis_start + 2 * n] = two[: 2 * n].reshape(2, n).T.ravel()
        d0 = 2 * n if layout.robot_rows else 0
        if layout.octagon:
            y[layout.diag_start : layout.diag_start + 2 * n] = (
                two[d0 : d0 + 2 * n].reshape(2, n).T.ravel()
            )
        if layout.wheels and self._wheel_pos is not None:
            w0 = self._w0
            y[layout.wheel_start :] = two[w0 : w0 + 2 * n].reshape(2, n).T.ravel()
        return x, y

    def forget(self) -> None:
        """Drop every per-count structure (after an exception: rebuilt on the next call)."""
        self._n = None
        self._fresh = False
        self.path = ""

    def absorb(self, layout: ConstraintLayout | None, y: NDArray[np.float64] | None) -> None:
        """Take the active rows of the engine's answer as the next guess.

        Parameters
        ----------
        layout : ConstraintLayout or None
            The engine's layout of that answer.
        y : numpy.ndarray or None
            Its multipliers (None after a fallback: no guess).
        """
        self._fresh = False
        self.path = ""
        self._active = np.zeros(0, dtype=np.intp)
        if layout is None or y is None or layout.num_robots != self._n:
            return
        n, p, r = self._n, self._p, self._r
        pairs = np.zeros(p)
        pairs[layout.pair_index] = y[: layout.num_pairs]
        two = np.zeros(r)
        if layout.robot_rows:
            two[: 2 * n] = y[layout.axis_start : layout.axis_start + 2 * n].reshape(n, 2).T.ravel()
        d0 = 2 * n if layout.robot_rows else 0
        if layout.octagon:
            two[d0 : d0 + 2 * n] = (
                y[layout.diag_start : layout.diag_start + 2 * n].reshape(n, 2).T.ravel()
            )
        if layout.wheels and self._wheel_pos is not None:
            w0 = self._w0
            two[w0 : w0 + 2 * n] = y[layout.wheel_start :].reshape(n, 2).T.ravel()
        one = np.zeros(p + 2 * r)
        one[:p] = pairs
        one[self._upper], one[self._lower] = two, -two
        self._active = np.flatnonzero(one > self._active_tol)
