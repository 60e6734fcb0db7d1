"""Exact projection onto small convex polygons, vectorised over many robots.

Without its pair rows the barrier QP ``min 1/2 ||v - v_nom||^2`` separates robot by robot:
each robot's axis (boundary and octagon) rows, diagonal octagon rows and wheel rows bound
a convex polygon in its projection point velocity, and that robot's answer is its
nominal's projection onto the polygon (:func:`polygon_projection`).  Used by
:class:`safety.batched.BatchedUnicycleBarrier` and by the engine's separable path
(:mod:`safety.engine`, ``SolverSettings(separable=True)``).
"""

from __future__ import annotations

import functools
import math
from typing import Literal

import numpy as np
from numpy.typing import NDArray

__all__ = ["ROBOT_NORMALS", "polygon_projection"]

_S = float(np.sqrt(0.5))
_SCALAR_MAX = 32  # points up to which the scalar walk is the faster (measured)

#: The axis and diagonal rows' normals of one robot, in the constraint layout's order
#: (:mod:`safety.constraints`): ``v_x``, ``v_y``, ``(v_x + v_y)/sqrt 2``, ``(-v_x + v_y)/sqrt 2``.
ROBOT_NORMALS = np.array([[1.0, 0.0], [0.0, 1.0], [_S, _S], [-_S, _S]])


@functools.lru_cache(maxsize=4)
def _vertex_pairs(k: int) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """Pairs of the ``2 k`` half-planes whose lines may meet (not a row's two sides)."""
    a, b = np.triu_indices(2 * k, 1)
    keep = b != a + k
    return a[keep], b[keep]


def polygon_projection(
    z: NDArray[np.float64],
    normals: NDArray[np.float64],
    lower: NDArray[np.float64],
    upper: NDArray[np.float64],
    tol: float = 1e-10,
    *,
    multipliers: bool = False,
    method: Literal["auto", "scalar", "vectorised"] = "auto",
) -> tuple[NDArray[np.float64], ...]:
    """Project points onto planar polygons ``lower <= normals @ v <= upper``, exactly.

    Each polygon is the intersection of half-planes ``n_k . v <= c_k``. Its projection of
    ``z`` is ``z`` if ``z`` is inside; else, for a half-plane that ``z`` violates, ``z``'s
    projection onto that half-plane's line if it lies in the polygon (the polygon is inside
    the half-plane, so nothing in it is nearer); else a vertex (two lines' intersection,
    one of them violated by ``z``), the nearest one in the polygon. Every tier is
    vectorised over the points that reach it.

    Parameters
    ----------
    z : numpy.ndarray, shape (R, 2)
        The points (velocities [m/s]).
    normals : numpy.ndarray, shape (R, K, 2)
        Each point's K two-sided rows.
    lower, upper : numpy.ndarray, shape (R, K)
        Their finite bounds.
    tol : float, optional
        Relative rounding allowance of the feasibility tests.
    multipliers : bool, optional
        Also return the rows' multipliers at the projection (keyword only).
    method : {"auto", "scalar", "vectorised"}, optional
        ``"scalar"`` walks the tiers point by point in plain Python floats (no array
        temporaries: the fastest for a handful of points, as one barrier call has);
        ``"vectorised"`` runs each tier on all the points that reach it at once (the
        fastest from about 40 points on); ``"auto"`` (default) picks by ``R``.  Both
        compute the same projection (up to rounding).

    Returns
    -------
    v : numpy.ndarray, shape (R, 2)
        The projections (``z`` where a polygon is empty).
    found : numpy.ndarray of bool, shape (R,)
        False where no candidate is feasible (an empty polygon).
    y : numpy.ndarray, shape (R, K)
        Only with ``multipliers``: ``y`` with ``v - z + normals^T y = 0`` (the QP's
        stationarity; ``y > 0`` at an upper bound, ``< 0`` at a lower bound, 0 for rows
        not active), from the one or two lines the projection lies on.
    """
    if method == "auto":
        method = "scalar" if z.shape[0] <= _SCALAR_MAX else "vectorised"
    if method == "scalar":
        return _scalar(z, normals, lower, upper, tol, multipliers)
    if method != "vectorised":
        raise ValueError(f"method must be 'auto', 'scalar' or 'vectorised', got {method!r}")
    return _vectorised(z, normals, lower, upper, tol, multipliers)


def _vectorised(
    z: NDArray[np.float64],
    normals: NDArray[np.float64],
    lower: NDArray[np.float64],
    upper: NDArray[np.float64],
    tol: float,
    multipliers: bool,
) -> tuple[NDArray[np.float64], ...]:
    """:func:`polygon_projection`, each tier vectorised over the points that reach it."""
    k = normals.shape[1]
    N = np.concatenate((normals, -normals), axis=1)  # (R, 2K, 2): N v <= c
    c = np.concatenate((upper, -lower), axis=1)
    limit = c + tol * np.maximum(1.0, np.abs(c))
    nx, ny = N[..., 0], N[..., 1]
    slack = c - (nx * z[:, :1] + ny * z[:, 1:])
    violated = slack < 0.0
    v = z.copy()
    found = np.ones(z.shape[0], dtype=bool)
    lam = np.zeros((z.shape[0], 2 * k)) if multipliers else None  # per half-plane, >= 0

    def done() -> tuple[NDArray[np.float64], ...]:
        if lam is None:
            return v, found
        return v, found, lam[:, :k] - lam[:, k:]

    out = np.flatnonzero(violated.any(axis=1))
    if out.size == 0:
        return done()
    # tier 2: the projection onto a violated half-plane's line, if it is in the polygon
    nxo, nyo, lim, zo = nx[out], ny[out], limit[out], z[out]
    step = slack[out] / (nxo * nxo + nyo * nyo)
    ex = zo[:, :1] + step * nxo  # (r, 2K): candidate m of each point
    ey = zo[:, 1:] + step * nyo
    rows = nxo[:, None, :] * ex[:, :, None] + nyo[:, None, :] * ey[:, :, None]
    ok = (rows <= lim[:, None, :]).all(axis=2) & violated[out]
    edge = ok.any(axis=1)
    m = ok.argmax(axis=1)
    at = np.arange(out.size)
    v[out[edge], 0] = ex[at, m][edge]
    v[out[edge], 1] = ey[at, m][edge]
    if lam is not None:
        lam[out[edge], m[edge]] = -step[at, m][edge]
    rest = out[~edge]
    if rest.size == 0:
        return done()
    # tier 3: the nearest vertex in the polygon on a violated half-plane's line
    a, b = _vertex_pairs(k)
    nxr, nyr, cr, zr = nx[rest], ny[rest], c[rest], z[rest]
    det = nxr[:, a] * nyr[:, b] - nyr[:, a] * nxr[:, b]
    with np.errstate(divide="ignore", invalid="ignore"):
        vx = (cr[:, a] * nyr[:, b] - cr[:, b] * nyr[:, a]) / det
        vy = (nxr[:, a] * cr[:, b] - nxr[:, b] * cr[:, a]) / det
        rows = nxr[:, None, :] * vx[:, :, None] + nyr[:, None, :] * vy[:, :, None]
        feasible = (rows <= limit[rest][:, None, :]).all(axis=2)
    vio = violated[rest]
    feasible &= vio[:, a] | vio[:, b]
    dist = np.where(feasible, (vx - zr[:, :1]) ** 2 + (vy - zr[:, 1:]) ** 2, np.inf)
    best = dist.argmin(axis=1)
    at = np.arange(rest.size)
    hit = np.isfinite(dist[at, best])
    v[rest[hit], 0] = vx[at, best][hit]
    v[rest[hit], 1] = vy[at, best][hit]
    found[rest[~hit]] = False
    if lam is not None and hit.any():
        # z - v = lam_a N_a + lam_b N_b (Cramer's rule on the vertex's two lines)
        h, ia, ib = rest[hit], a[best[hit]], b[best[hit]]
        sel = at[hit], best[hit]
        rx, ry = zr[hit, 0] - vx[sel], zr[hit, 1] - vy[sel]
        ax, ay, bx, by = nx[h, ia], ny[h, ia], nx[h, ib], ny[h, ib]
        d = det[sel]
        lam[h, ia] = (rx * by - ry * bx) / d
        lam[h, ib] = (ax * ry - ay * rx) / d
    return done()


def _scalar(
    z: NDArray[np.float64],
    normals: NDArray[np.float64],
    lower: NDArray[np.float64],
    upper: NDArray[np.float64],
    tol: float,
    multipliers: bool,
) -> tuple[NDArray[np.float64], ...]:
    """:func:`polygon_projection` point by point on Python floats (the same tiers).

    Rows are two-sided: a row ``lower <= n . v <= upper`` is violated by ``z`` on at most
    one side, whose line is the one to project on; feasibility tests allow the same
    relative ``tol`` as the vectorised tiers.
    """
    r_count, k = lower.shape
    table = np.empty((r_count, k, 6))  # per row: nx, ny, lower, upper, and the two with tol
    table[..., :2] = normals
    table[..., 2] = lower
    table[..., 3] = upper
    np.abs(table[..., 2:4], out=table[..., 4:])
    np.maximum(table[..., 4:], 1.0, out=table[..., 4:])
    table[..., 4:] *= tol
    table[..., 4] *= -1.0
    table[..., 4:] += table[..., 2:4]
    points = z.tolist()
    v = z.copy()
    found = np.ones(r_count, dtype=bool)
    y = np.zeros((r_count, k)) if multipliers else None
    for r, rows in enumerate(table.tolist()):
        zx, zy = points[r]
        violated = []  # (row, normal x, normal y, bound of the violated side, n . z)
        for m, (px, py, lo, hi, _, _) in enumerate(rows):
            t = px * zx + py * zy
            if t > hi:
                violated.append((m, px, py, hi, t))
            elif t < lo:
                violated.append((m, px, py, lo, t))
        if not violated:
            continue
        # tier 2: the projection onto a violated row's line, if it is in the polygon
        edge = None
        for m, px, py, c, t in violated:
            step = (c - t) / (px * px + py * py)
            x, w = zx + step * px, zy + step * py
            for qx, qy, _, _, lo, hi in rows:
                u = qx * x + qy * w
                if u > hi or u < lo:
                    break
            else:
                edge = (m, step, x, w)
                break
        if edge is not None:
            m, step, x, w = edge
            v[r] = x, w
            if y is not None:
                y[r, m] = -step
            continue
        # tier 3: the nearest vertex in the polygon on a violated row's line
        best, vertex = math.inf, None
        for m, px, py, c, _ in violated:
            for q, (qx, qy, lo_q, hi_q, _, _) in enumerate(rows):
                det = px * qy - py * qx
                if q == m or det == 0.0:
                    continue
                for cq in (lo_q, hi_q):
                    x = (c * qy - cq * py) / det
                    w = (px * cq - qx * c) / det
                    dist = (x - zx) ** 2 + (w - zy) ** 2
                    if not dist < best:
                        continue
                    for sx, sy, _, _, lo, hi in rows:
                        u = sx * x + sy * w
                        if u > hi or u < lo:
                            break
                    else:
                        best, vertex = dist, (m, q, px, py, qx, qy, det, x, w)
        if vertex is None:
            found[r] = False
            continue
        m, q, px, py, qx, qy, det, x, w = vertex
        v[r] = x, w
        if y is not None:  # z - v = y_m n_m + y_q n_q (Cramer's rule)
            rx, ry = zx - x, zy - w
            y[r, m] = (rx * qy - ry * qx) / det
            y[r, q] = (px * ry - py * rx) / det
    return (v, found) if y is None else (v, found, y)
