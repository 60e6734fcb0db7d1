"""The constant-bearing reference points in scalar arithmetic (the closed loop's fast path).

:func:`cb_points_scalar` gives :func:`gutopt.pursuit.tactics.constant_bearing_points`' answer
to the last bit for a scalar pursuer speed: the same IEEE operations per pursuer, in the same
order, on Python floats instead of numpy's five-element arrays (only the two ``hypot`` calls
stay in numpy, whose ``hypot`` Python's ``math.hypot`` does not always equal). On the closed
loop's few pursuers the ~35 array operations of the vectorised form cost several times more
than the arithmetic itself.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from gutopt.geometry import Box

__all__ = ["cb_points_scalar"]


def cb_points_scalar(
    p: NDArray[np.float64],
    q: NDArray[np.float64],
    v: NDArray[np.float64],
    vp: float,
    box: Box,
    static_speed: float,
    at_target_range: float,
) -> NDArray[np.float64]:
    """CB intercept points [m], shape (2, N), for pursuers ``p`` at targets ``q`` moving at ``v``.

    Parameters
    ----------
    p, q : numpy.ndarray, shape (2, N)
        Pursuer and target positions [m] (finite; not validated).
    v : numpy.ndarray, shape (2, N)
        Target velocities [m/s].
    vp : float
        Pursuer speed [m/s], > 0.
    box : Box
        Intercept points outside it [m] fall back to the target itself.
    static_speed : float
        Targets slower than this [m/s] are steered at directly.
    at_target_range : float
        A pursuer this close to its target [m] steers at it directly.
    """
    n = p.shape[1]
    dx_a = q[0] - p[0]
    dy_a = q[1] - p[1]
    # numpy's hypot of the LOS offsets and of the target speeds, in one call
    norms = np.hypot(np.concatenate((dx_a, v[0])), np.concatenate((dy_a, v[1]))).tolist()
    dxs, dys = dx_a.tolist(), dy_a.tolist()
    qx, qy = q[0].tolist(), q[1].tolist()
    vx, vy = v[0].tolist(), v[1].tolist()
    xmin, xmax, ymin, ymax = box.xmin, box.xmax, box.ymin, box.ymax
    sqrt = math.sqrt
    out_x, out_y = [], []
    for k in range(n):
        dx, dy, r, speed = dxs[k], dys[k], norms[k], norms[n + k]
        v0, v1, q0, q1 = vx[k], vy[k], qx[k], qy[k]
        inv = 1.0 / (r if r > at_target_range else 1.0)
        cross = (dx * v1 - dy * v0) * inv
        along = (dx * v0 + dy * v1) * inv
        sin_d = cross / vp
        cos2 = 1.0 - sin_d * sin_d
        closing = vp * sqrt(cos2 if cos2 > 0.0 else 0.0) - along
        feasible = (
            cos2 > 0.0 and closing > 0.0 and speed >= static_speed and not r <= at_target_range
        )
        if feasible:
            t = r / closing
            px, py = q0 + v0 * t, q1 + v1 * t
            if xmin <= px <= xmax and ymin <= py <= ymax:
                out_x.append(px)
                out_y.append(py)
                continue
        out_x.append(q0)
        out_y.append(q1)
    return np.array((out_x, out_y), dtype=float).reshape(2, n)
