"""Terminal costs from the discrete algebraic Riccati equation (python-control).

Single integrator
    p_{k+1} = p_k + dt u_k is linear: A = I, B = dt I, Q = position I, R = speed I.  The
    terminal cost d_N^T P d_N with P = dare(A, B, Q, R) is the exact infinite-horizon
    cost-to-go, so while no constraint is active the MPC equals the LQR u = -K (p - r).

Unicycle
    Linearised for tracking a reference that moves straight at the nominal speed v0
    (``MPCSettings.linearization_speed``) along the robot's heading.  In that path frame
    the error e = (along-track, cross-track, heading) of the chosen discretisation obeys
    e_{k+1} = A e_k + B (u_k - (v0, 0)) with, for the exact discretisation::

        A = [[1, 0, 0], [0, 1, v0 dt], [0, 0, 1]]
        B = [[dt, 0], [0, v0 dt^2 / 2], [0, dt]]

    (A and B are taken by automatic differentiation of the discrete model itself, so rk4
    and euler get their own).  With Q = diag(position, position, 0) and
    R = diag(speed, turn), P3 = dare(A, B, Q, R); the terminal cost is the position
    block P = P3[:2, :2] applied to the final position error expressed in the robot frame
    (heading error zero by this choice of frame).  P penalises cross-track error more
    than along-track error, which a unicycle needs more effort to remove.

Rate weights do not enter the terminal cost.  Both costs are scaled by
``CostWeights.terminal``.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from mpc.models import UnicycleModel
from mpc.settings import MPCSettings

__all__ = [
    "single_integrator_terminal_cost",
    "unicycle_linearization",
    "unicycle_terminal_cost",
]


def single_integrator_terminal_cost(settings: MPCSettings) -> NDArray[np.float64]:
    """Terminal weight P (2x2) of the single integrator, DARE solution times scale [1/m^2]."""
    import control  # deferred: importing python-control takes about a second

    w = settings.weights
    eye = np.eye(2)
    p, _, _ = control.dare(eye, settings.dt * eye, w.position * eye, w.speed * eye)
    return np.asarray(w.terminal * p, dtype=float)


def unicycle_linearization(
    settings: MPCSettings,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Linearise the discrete unicycle about straight motion at the nominal speed.

    Returns
    -------
    A : ndarray
        (3, 3) state Jacobian of the discrete model at x = 0, u = (v0, 0).
    B : ndarray
        (3, 2) input Jacobian at the same point.
    """
    model = UnicycleModel(settings)
    x = ca.SX.sym("x", 3)
    u = ca.SX.sym("u", 2)
    step = model.step(x, u)
    jac = ca.Function("mpc_linearization", [x, u], [ca.jacobian(step, x), ca.jacobian(step, u)])
    a, b = jac(np.zeros(3), np.array([settings.linearization_speed, 0.0]))
    return np.array(a, dtype=float), np.array(b, dtype=float)


def unicycle_terminal_cost(settings: MPCSettings) -> NDArray[np.float64]:
    """Terminal weight P (2x2, robot frame) of the unicycle; see the module notes [1/m^2]."""
    import control  # deferred: importing python-control takes about a second

    w = settings.weights
    a, b = unicycle_linearization(settings)
    q = np.diag([w.position, w.position, 0.0])
    r = np.diag([w.speed, w.turn])
    p3, _, _ = control.dare(a, b, q, r)
    return np.asarray(w.terminal * p3[:2, :2], dtype=float)
