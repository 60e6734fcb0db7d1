"""The differential-drive wheel-speed polytope as rows in projection point velocity.

With ``v = cos(th) ux + sin(th) uy`` and ``omega = (-sin(th) ux + cos(th) uy) / d`` (see
:mod:`safety.transforms`), the wheel speeds of :class:`safety.settings.WheelLimits` are
linear in the projection point velocity ``u = (ux, uy)`` [m/s] of each robot.  With
``k = L / (2 d)``:

    phi_L = ((cos th + k sin th) ux + (sin th - k cos th) uy) / r,
    phi_R = ((cos th - k sin th) ux + (sin th + k cos th) uy) / r          [rad/s],

so ``|phi_L| <= phi_max`` and ``|phi_R| <= phi_max`` are two two-sided rows per robot (the
four inequalities ``|2 v +- L omega| <= 2 r phi_max``), with coefficients that depend on the
heading only.  They are exact: an answer within them is executed by the wheels as is, with
no thresholding by the simulator or the robot.

Feasibility: ``u = 0`` satisfies every wheel row, and it also satisfies the pair, boundary
and speed rows of a safe state (``h_ij >= 0``, points inside the box margins), so adding the
wheel rows never makes a safe state's QP infeasible; the relaxed fallback keeps them hard
(its ``v = 0`` point stays feasible), and braking to zero satisfies them trivially.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from safety._validation import as_finite_array, check_instance
from safety.settings import WheelLimits

__all__ = ["wheel_row_bound", "wheel_speeds"]


def _wheel_map(d: float, wheels: WheelLimits) -> NDArray[np.float64]:
    """Matrix ``M`` [1/m], shape (2, 4), with ``(cos th, sin th) @ M`` = a robot's wheel rows.

    The four entries are ``[(L, ux), (L, uy), (R, ux), (R, uy)]`` of the module's formulas.
    """
    k = wheels.base_length / (2.0 * d)
    return np.array([[1.0, -k, 1.0, k], [k, 1.0, -k, 1.0]]) / wheels.wheel_radius


def _wheel_rows(
    heading: NDArray[np.float64], wheel_map: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Coefficients of the wheel rows, shape (N, 2, 2): ``[robot, (L, R), (ux, uy)]`` [rad/m].

    Row ``w`` of robot ``i`` gives that wheel's speed ``coef[i, w] @ u_i`` [rad/s];
    ``wheel_map`` is :func:`_wheel_map` of the projection distance and the wheels.
    """
    return (heading.T @ wheel_map).reshape(-1, 2, 2)


def _wheel_entries(num_robots: int) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """Row and column of each entry of ``_wheel_rows(...).ravel()`` in the ``2N x 2N`` block.

    The block is block-diagonal: robot ``i`` owns rows ``2i`` (left wheel), ``2i + 1``
    (right wheel) and columns ``2i`` (ux), ``2i + 1`` (uy).
    """
    n = int(num_robots)
    robot = np.repeat(np.arange(n), 4)
    rows = 2 * robot + np.tile([0, 0, 1, 1], n)
    cols = 2 * robot + np.tile([0, 1, 0, 1], n)
    return rows, cols


def wheel_row_bound(wheels: WheelLimits, feasibility_tol: float) -> float:
    """Bound of the wheel rows in the QP: ``phi_max`` tightened against rounding [rad/s].

    Tightened by ``feasibility_tol`` (the accepted row violation) plus a relative 1e-9 (the
    rounding of the (v, omega) round trip), so that every answer accepted without a
    fallback drives its wheels at most at ``phi_max``.
    """
    return wheels.max_wheel_speed * (1.0 - 1e-9) - feasibility_tol


def wheel_speeds(dxu: ArrayLike, wheels: WheelLimits) -> NDArray[np.float64]:
    """Wheel speeds commanded by unicycle commands.

    Parameters
    ----------
    dxu : array_like, shape (2, N)
        Commands ``(v [m/s], omega [rad/s])``, one column per robot.
    wheels : WheelLimits
        Wheel radius and base length.

    Returns
    -------
    numpy.ndarray, shape (2, N)
        ``(phi_L, phi_R)`` [rad/s] per robot; executable when both are within
        ``+-wheels.max_wheel_speed``.

    Raises
    ------
    ValueError
        On a wrong shape, a non-finite entry, or ``wheels`` not a :class:`WheelLimits`.
    """
    u = as_finite_array(dxu, "dxu", 2)
    check_instance(wheels, WheelLimits, "wheels", optional=False)
    half_turn = 0.5 * wheels.base_length * u[1]
    return np.vstack([u[0] - half_turn, u[0] + half_turn]) / wheels.wheel_radius
