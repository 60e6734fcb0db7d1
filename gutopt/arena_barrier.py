"""The barrier certificate of the Robotarium's drive-to-start phase, on scipy alone.

rps V2.0.0 drives the robots onto the testbed with its ``create_uni_barrier_certificate()``
(no boundary rows): projection points ``d = 0.05`` m ahead of the centres kept
``Ds + 2 d = 0.25`` m apart with gain ``gamma = 100``, their velocities inside the octagon of
0.2 m/s.  :mod:`gutopt.arena` must import on numpy and scipy only (the Robotarium's
hardware has no OSQP), so this module solves that QP exactly as a least-distance program
with scipy's NNLS (Lawson & Hanson, *Solving Least Squares Problems*, ch. 23):

    min ||z||  s.t.  G z >= g          (z = v - v_nom, G = -A, g = A v_nom - b)

is solved by ``u = argmin_{u >= 0} ||E u - f||`` with ``E = [G^T; g^T]``,
``f = (0, ..., 0, 1)``: for the residual ``r = E u - f``, ``z = -r[:n] / r[n]``, and
``r = 0`` certifies infeasibility.  The octagon here is symmetric (every face at
``0.2 cos(pi/8)``; rps's first face sits at 0.2, see docs/safety.md).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import nnls

__all__ = ["least_distance", "start_phase_barrier"]

_FACES = np.array([[np.cos(k * np.pi / 4), np.sin(k * np.pi / 4)] for k in range(8)])


def least_distance(
    A: NDArray[np.float64], b: NDArray[np.float64], v_nom: NDArray[np.float64]
) -> NDArray[np.float64] | None:
    """Return ``argmin ||v - v_nom||`` subject to ``A v <= b``, or None if infeasible.

    Parameters
    ----------
    A : numpy.ndarray, shape (m, n)
        Rows.
    b : numpy.ndarray, shape (m,)
        Right sides.
    v_nom : numpy.ndarray, shape (n,)
        Unconstrained minimiser.

    Returns
    -------
    numpy.ndarray or None
        The minimiser, shape (n,).
    """
    slack = b - A @ v_nom
    if A.shape[0] == 0 or (slack >= 0.0).all():
        return v_nom.copy()
    n = v_nom.size
    E = np.vstack((-A.T, -slack[None, :]))
    f = np.zeros(n + 1)
    f[n] = 1.0
    u, _ = nnls(E, f, maxiter=50 * E.shape[1])
    r = E @ u - f
    if abs(r[n]) <= 1e-12:
        return None
    return v_nom - r[:n] / r[n]


def start_phase_barrier(
    dxu: NDArray[np.float64],
    poses: NDArray[np.float64],
    safety_radius: float = 0.15,
    barrier_gain: float = 100.0,
    projection_distance: float = 0.05,
    magnitude_limit: float = 0.2,
) -> NDArray[np.float64]:
    """Filter unicycle commands as rps V2's ``create_uni_barrier_certificate()`` means to.

    Parameters
    ----------
    dxu : numpy.ndarray, shape (2, N)
        Nominal ``(v [m/s], omega [rad/s])``.
    poses : numpy.ndarray, shape (3, N)
        Poses ``(x [m], y [m], theta [rad])``.
    safety_radius, barrier_gain, projection_distance, magnitude_limit : float
        rps V2's defaults: ``Ds`` [m], ``gamma`` [1/(m^4 s)], ``d`` [m], octagon limit
        [m/s].

    Returns
    -------
    numpy.ndarray, shape (2, N)
        Safe commands; zero for every robot if the QP is infeasible (as rps does).
    """
    n = dxu.shape[1]
    if n < 2:
        return dxu.copy()
    d = projection_distance
    c, s = np.cos(poses[2]), np.sin(poses[2])
    p = poses[:2] + d * np.vstack((c, s))
    v_nom = np.vstack((c * dxu[0] - d * s * dxu[1], s * dxu[0] + d * c * dxu[1]))
    i, j = np.triu_indices(n, 1)
    e = p[:, i] - p[:, j]
    h = (e * e).sum(axis=0) - (safety_radius + 2.0 * d) ** 2
    k = i.size
    A = np.zeros((k + 8 * n, 2 * n))
    rows = np.arange(k)
    A[rows, 2 * i], A[rows, 2 * i + 1] = -2.0 * e[0], -2.0 * e[1]
    A[rows, 2 * j], A[rows, 2 * j + 1] = 2.0 * e[0], 2.0 * e[1]
    robot = np.repeat(np.arange(n), 8)
    face = np.tile(np.arange(8), n)
    A[k + np.arange(8 * n), 2 * robot] = _FACES[face, 0]
    A[k + np.arange(8 * n), 2 * robot + 1] = _FACES[face, 1]
    b = np.concatenate((barrier_gain * h**3, np.full(8 * n, magnitude_limit * np.cos(np.pi / 8))))
    v = least_distance(A, b, v_nom.T.ravel())
    if v is None:
        return np.zeros((2, n))
    w = v.reshape(n, 2).T
    return np.vstack((c * w[0] + s * w[1], (-s * w[0] + c * w[1]) / d))
