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

import numpy as np
from numpy.typing import NDArray

__all__ = ["ROBOT_NORMALS", "polygon_projection"]

_S = float(np.sqrt(0.5))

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
