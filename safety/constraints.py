"""Assembly of ``l <= A v <= u``: a fixed sparsity pattern whose values are updated in place.

Row order (see :mod:`safety.settings` for the row definitions):

1. ``K`` kept pair rows, in the Robotarium's ``i < j`` order;
2. if the boundary or the octagon is on, two axis rows per robot, ``v_ix`` then ``v_iy``
   (boundary and octagon faces k = 0, 2, 4, 6 merged into one two-sided row each);
3. if the octagon is on, two diagonal rows per robot, ``(v_ix + v_iy)/sqrt(2)`` then
   ``(-v_ix + v_iy)/sqrt(2)``, each within ``+-m_i cos(pi/8)`` (faces k = 1, 3, 5, 7);
4. if wheel limits are on (unicycles), two wheel rows per robot, ``phi_L`` then ``phi_R``
   [rad/s] as linear functions of ``v_i`` (:mod:`safety.wheels`), each within
   ``+-phi_max``.

Only the pair and wheel coefficients and the bounds change between calls; they are written
straight into the CSC ``data`` array and the ``l``/``u`` vectors, which a persistent solver
workspace then receives without any sparse-matrix construction.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from safety.pairs import pair_indices
from safety.wheels import _wheel_entries

__all__ = ["OCTAGON_FACE", "ConstraintLayout", "boundary_bounds"]

OCTAGON_FACE = float(np.cos(np.pi / 8.0))
"""Inradius of the unit-circumradius octagon: face offset ``m cos(pi/8)`` per unit limit."""

_S = float(np.sqrt(0.5))


def boundary_corners(
    boundary: tuple[float, float, float, float] | None, safety_radius: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
    """Return the corners of the box the boundary rows keep robots in (None: no boundary).

    Parameters
    ----------
    boundary : tuple of float or None
        ``(xmin, xmax, ymin, ymax)`` of the arena [m].
    safety_radius : float
        Centre distance ``Ds`` [m]; the box is shrunk by ``Ds / 2``.

    Returns
    -------
    tuple of numpy.ndarray or None
        ``(xmin + r, ymin + r)`` and ``(xmax - r, ymax - r)`` with ``r = Ds / 2`` [m], the
        corners :func:`boundary_bounds` takes.
    """
    if boundary is None:
        return None
    xmin, xmax, ymin, ymax = boundary
    r = 0.5 * safety_radius
    return np.array([xmin + r, ymin + r]), np.array([xmax - r, ymax - r])


def boundary_bounds(
    points: NDArray[np.float64],
    low_corner: NDArray[np.float64],
    high_corner: NDArray[np.float64],
    gain: float,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Lower and upper bounds of the boundary rows, interleaved ``[x0, y0, x1, y1, ...]``.

    Parameters
    ----------
    points : numpy.ndarray, shape (2, N)
        Point positions [m].
    low_corner, high_corner : numpy.ndarray, shape (2,)
        ``(xmin + r, ymin + r)`` and ``(xmax - r, ymax - r)`` [m]: the box shrunk by the
        margin ``r`` (``Ds / 2`` on the Robotarium).
    gain : float
        Boundary gain ``c`` [1/(m^2 s)].

    Returns
    -------
    lower, upper : numpy.ndarray, shape (2N,)
        ``-c (p - low)^3`` and ``c (high - p)^3`` [m/s].  ``lower < upper`` always holds
        when the shrunk box is non-empty (``a^3 + b^3 > 0`` for ``a + b > 0``).
    """
    pts = points.T
    lo_gap = pts - low_corner
    hi_gap = high_corner - pts
    lower = lo_gap * lo_gap
    lower *= lo_gap
    lower *= -gain
    upper = hi_gap * hi_gap
    upper *= hi_gap
    upper *= gain
    return lower.ravel(), upper.ravel()


class ConstraintLayout:
    """Sparsity pattern and in-place values of ``l <= A v <= u`` for one robot count.

    Parameters
    ----------
    num_robots : int
        Number of robots N (>= 1).
    pair_index : numpy.ndarray of int
        Sorted positions, in :func:`safety.pairs.pair_indices` order, of the kept pairs.
    robot_rows : bool
        Include the two axis rows per robot (needed for the boundary or the octagon).
    octagon : bool
        Include the two diagonal octagon rows per robot.
    wheel_bound : float or None
        ``phi_max`` [rad/s]: include the two wheel rows per robot with this bound (their
        coefficients are written by :meth:`set_wheels`); None leaves them out.

    Attributes
    ----------
    A : scipy.sparse.csc_matrix
        The constraint matrix; its ``data`` array is overwritten by :meth:`set_pairs` and
        :meth:`set_wheels`.
    lower, upper : numpy.ndarray
        Row bounds ``l`` and ``u`` (``-inf``/``+inf`` where absent).
    """

    def __init__(
        self,
        num_robots: int,
        pair_index: NDArray[np.intp],
        *,
        robot_rows: bool,
        octagon: bool,
        wheel_bound: float | None = None,
    ) -> None:
        n = int(num_robots)
        all_i, all_j = pair_indices(n)
        self.num_robots = n
        self.pair_index = np.asarray(pair_index, dtype=np.intp)
        self.octagon = bool(octagon)
        self.robot_rows = bool(robot_rows or octagon)
        i, j = all_i[self.pair_index], all_j[self.pair_index]
        k = len(self.pair_index)
        self.num_pairs = k
        self.axis_start = k
        self.diag_start = k + (2 * n if self.robot_rows else 0)
        self.wheel_start = self.diag_start + (2 * n if self.octagon else 0)
        self.wheels = wheel_bound is not None
        self.num_wheel_rows = 2 * n if self.wheels else 0
        self.num_rows = self.wheel_start + self.num_wheel_rows

        pr = np.arange(k)
        rows = [pr, pr, pr, pr]
        cols = [2 * i, 2 * i + 1, 2 * j, 2 * j + 1]
        vals = [np.zeros(k)] * 4
        robots = np.arange(n)
        if self.robot_rows:
            rows += [self.axis_start + 2 * robots, self.axis_start + 2 * robots + 1]
            cols += [2 * robots, 2 * robots + 1]
            vals += [np.ones(n), np.ones(n)]
        if self.octagon:
            plus, minus = self.diag_start + 2 * robots, self.diag_start + 2 * robots + 1
            rows += [plus, plus, minus, minus]
            cols += [2 * robots, 2 * robots + 1, 2 * robots, 2 * robots + 1]
            vals += [np.full(n, _S), np.full(n, _S), np.full(n, -_S), np.full(n, _S)]
        if self.wheels:
            # Fixed pattern: 4 entries per robot, also where a heading makes one exactly 0.
            w_row, w_col = _wheel_entries(n)
            rows.append(self.wheel_start + w_row)
            cols.append(w_col)
            vals.append(np.zeros(4 * n))
        row = np.concatenate(rows)
        col = np.concatenate(cols)
        # Tag every entry with its input position to learn where CSC conversion puts it.
        tags = np.arange(1, row.size + 1, dtype=np.float64)
        tagged = sp.csc_matrix((tags, (row, col)), shape=(self.num_rows, 2 * n))
        tagged.sort_indices()
        where = np.empty(row.size, dtype=np.intp)
        where[tagged.data.astype(np.intp) - 1] = np.arange(row.size)
        # Pair coefficients in data order: data[pos] = coef * e_all.ravel()[src], where
        # e_all is the 2xP array of all pairs' differences (x row first, then y row).
        total = all_i.size
        self._pair_pos = where[: 4 * k]
        src_x, src_y = self.pair_index, total + self.pair_index
        self._pair_src = np.concatenate([src_x, src_y, src_x, src_y])
        self._pair_coef = np.repeat([-2.0, -2.0, 2.0, 2.0], k)
        self._pair_buf = np.empty(4 * k)
        # Wheel coefficients in data order: data[pos] = coef.ravel() (the last 4N entries).
        self._wheel_pos = where[row.size - 4 * n :] if self.wheels else where[:0]
        data = np.empty(row.size)
        data[where] = np.concatenate(vals)
        self.A = sp.csc_matrix((data, tagged.indices, tagged.indptr), shape=tagged.shape)
        # Column of every stored entry (CSC order), for the matrix-free row check below, and
        # the dense twin of A for the active-set step: entry k of A.data lives at flat index
        # _flat[k] (row-major), every other entry is a structural zero.
        self._data_col = np.repeat(np.arange(2 * n), np.diff(tagged.indptr))
        self._flat = tagged.indices * (2 * n) + self._data_col
        self._dense: NDArray[np.float64] | None = None  # allocated on first use
        self.lower = np.full(self.num_rows, -np.inf)
        self.upper = np.full(self.num_rows, np.inf)
        if wheel_bound is not None:
            self.lower[self.wheel_start :] = -wheel_bound
            self.upper[self.wheel_start :] = wheel_bound

    def dense(self) -> NDArray[np.float64]:
        """Return ``A`` as a dense array with the current values (a buffer reused each call).

        Returns
        -------
        numpy.ndarray, shape (num_rows, 2N)
            The constraint matrix.
        """
        if self._dense is None:
            self._dense = np.zeros((self.num_rows, self.A.shape[1]))
        self._dense.flat[self._flat] = self.A.data
        return self._dense

    def violation(self, v: NDArray[np.float64]) -> float:
        """Largest violation of ``l <= A v <= u`` by ``v`` (0 if every row holds; NaN stays NaN).

        Evaluated from the stored entries (``bincount`` over rows), a few microseconds for
        the filter's sizes: the filter measures every answer itself instead of trusting a
        solver's reported residual.

        Parameters
        ----------
        v : numpy.ndarray, shape (2N,)
            Interleaved velocities [m/s].

        Returns
        -------
        float
            The violation in row units.
        """
        if self.num_rows == 0:
            return 0.0
        av = self.row_values(v)
        return float(np.maximum(av - self.upper, self.lower - av).max(initial=0.0))

    def row_values(self, v: NDArray[np.float64]) -> NDArray[np.float64]:
        """Return ``A v``, evaluated as :meth:`violation` does (the same rounding).

        Parameters
        ----------
        v : numpy.ndarray, shape (2N,)
            Interleaved velocities [m/s].

        Returns
        -------
        numpy.ndarray, shape (num_rows,)
            Every row's left side (row units).
        """
        return np.bincount(
            self.A.indices, weights=self.A.data * v.take(self._data_col), minlength=self.num_rows
        )

    def wheel_coefficients(self) -> NDArray[np.float64]:
        """Return the wheel rows' current coefficients (as written by :meth:`set_wheels`).

        Returns
        -------
        numpy.ndarray, shape (N, 2, 2)
            ``[robot, (left, right), (ux, uy)]`` [rad/m]; shape (N, 0, 2) without wheel rows.
        """
        return self.A.data[self._wheel_pos].reshape(self.num_robots, -1, 2)

    @property
    def matrix_varies(self) -> bool:
        """Whether some coefficients of ``A`` change between calls (pair or wheel rows)."""
        return self.num_pairs > 0 or self.wheels

    def set_pairs(self, e_all: NDArray[np.float64], rhs_all: NDArray[np.float64]) -> None:
        """Write the kept pairs' coefficients and right sides in place.

        Parameters
        ----------
        e_all : numpy.ndarray, shape (2, P)
            ``p_i - p_j`` [m] for all pairs.
        rhs_all : numpy.ndarray, shape (P,)
            ``gamma h^3`` [m^2/s] for all pairs.
        """
        if self.num_pairs == 0:
            return
        buf = self._pair_buf
        e_all.take(self._pair_src, out=buf)
        buf *= self._pair_coef
        self.A.data[self._pair_pos] = buf
        rhs_all.take(self.pair_index, out=self.upper[: self.num_pairs])

    def set_robot_rows(
        self,
        axis_lower: NDArray[np.float64],
        axis_upper: NDArray[np.float64],
        face: NDArray[np.float64] | None,
    ) -> None:
        """Write the bounds of the per-robot rows in place.

        Parameters
        ----------
        axis_lower, axis_upper : numpy.ndarray, shape (2N,)
            Bounds of the axis rows, interleaved ``[x0, y0, x1, ...]`` [m/s].
        face : numpy.ndarray, shape (N,), or None
            Octagon face offsets ``m_i cos(pi/8)`` [m/s] (needed with the octagon).
        """
        if self.robot_rows:
            a, b = self.axis_start, self.diag_start
            self.lower[a:b] = axis_lower
            self.upper[a:b] = axis_upper
        if self.octagon and face is not None:
            both = np.repeat(face, 2)
            self.upper[self.diag_start : self.wheel_start] = both
            self.lower[self.diag_start : self.wheel_start] = -both

    def set_wheels(self, coef: NDArray[np.float64]) -> None:
        """Write the wheel rows' coefficients in place.

        Parameters
        ----------
        coef : numpy.ndarray, shape (N, 2, 2)
            ``[robot, (left, right), (ux, uy)]`` [rad/m], from
            :func:`safety.wheels._wheel_rows`.
        """
        self.A.data[self._wheel_pos] = coef.ravel()

    def map_duals(self, old: ConstraintLayout, y_old: NDArray[np.float64]) -> NDArray[np.float64]:
        """Carry row multipliers over from another layout of the same robot count.

        Parameters
        ----------
        old : ConstraintLayout
            The previous layout.
        y_old : numpy.ndarray, shape (old.num_rows,)
            Its multipliers.

        Returns
        -------
        numpy.ndarray, shape (num_rows,)
            Multipliers for this layout (zero for rows that did not exist).
        """
        y = np.zeros(self.num_rows)
        if old.num_robots != self.num_robots or y_old.shape != (old.num_rows,):
            return y
        _, new_at, old_at = np.intersect1d(
            self.pair_index, old.pair_index, assume_unique=True, return_indices=True
        )
        y[new_at] = y_old[old_at]
        if self.robot_rows and old.robot_rows:
            n2 = 2 * self.num_robots
            y[self.axis_start : self.axis_start + n2] = y_old[old.axis_start : old.axis_start + n2]
        if self.octagon and old.octagon:
            n2 = 2 * self.num_robots
            y[self.diag_start : self.diag_start + n2] = y_old[old.diag_start : old.diag_start + n2]
        if self.wheels and old.wheels:
            y[self.wheel_start :] = y_old[old.wheel_start :]
        return y
