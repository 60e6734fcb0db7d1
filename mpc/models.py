"""Robot models: discrete dynamics, cost residuals, input constraints, initial guesses.

A model supplies the symbolic pieces (CasADi SX) the transcription assembles into the
optimal control problem, and the numeric pieces (NumPy, vectorised over robots) the
controller needs without calling the solver: a rollout, a projection onto the input
bounds and a nominal feedback for cold starts.

Notation: state x (nx,), input u (2,), reference position r (2,), d = r - p the
position error, N the horizon, dt the step.  Input rows of ``bounds`` arrays are per
input component and robot: shape (2, M); constraint rows are per row and robot.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable
from typing import Any, cast

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from mpc.settings import MPCSettings

__all__ = ["RobotModel", "SingleIntegratorModel", "UnicycleModel", "unicycle_step"]

FloatArray = NDArray[np.float64]
_NORM_EPS = 1e-4  # m, smoothing of |d| in the heading term (keeps it C^2 at d = 0)
_WHEEL_MARGIN = 1e-9  # relative tightening of the wheel rows against rounding


#: The functions a discrete step needs, for symbolic (CasADi) and numeric (NumPy) use.
_CASADI = (ca.cos, ca.sin)
_NUMPY = (np.cos, np.sin)
Elementwise = Callable[[Any], Any]
Components = tuple[Any, ...]


def _sinc_taylor(z: Any) -> Any:
    """sin(z)/z to degree 4; relative error < z^6/5040 (< 1e-10 for |z| <= 0.06)."""
    z2 = z * z
    return 1.0 - z2 / 6.0 + z2 * z2 / 120.0


def _unicycle_rhs(theta: Any, v: Any, w: Any, cos: Elementwise, sin: Elementwise) -> Components:
    """Continuous unicycle: (x', y', theta') = (v cos theta, v sin theta, omega)."""
    return v * cos(theta), v * sin(theta), w


def unicycle_step(
    state: Components,
    inputs: Components,
    dt: float,
    method: str,
    functions: tuple[Elementwise, Elementwise],
) -> Components:
    """One discrete unicycle step, written once for CasADi expressions and NumPy arrays.

    Parameters
    ----------
    state : tuple
        ``(x [m], y [m], theta [rad])``: CasADi scalars, or NumPy arrays (one entry per
        robot).
    inputs : tuple
        ``(v [m/s], omega [rad/s])``, held over the step, of the same kind.
    dt : float
        Step length [s].
    method : {"exact", "rk4", "euler"}
        The discretisation (see :class:`~mpc.settings.MPCSettings`).
    functions : tuple
        ``(cos, sin)`` of the kind of the arguments (``casadi.cos``, ``numpy.cos``).

    Returns
    -------
    tuple
        The state after the step, of the same kind.
    """
    cos, sin = functions
    x, y, theta = state
    v, w = inputs
    if method == "exact":
        half = 0.5 * dt * w
        dist = dt * v * _sinc_taylor(half)
        mid = theta + half
        return x + dist * cos(mid), y + dist * sin(mid), theta + dt * w
    k1 = _unicycle_rhs(theta, v, w, cos, sin)
    if method == "euler":
        return x + dt * k1[0], y + dt * k1[1], theta + dt * k1[2]
    k2 = _unicycle_rhs(theta + 0.5 * dt * k1[2], v, w, cos, sin)
    k3 = _unicycle_rhs(theta + 0.5 * dt * k2[2], v, w, cos, sin)
    k4 = _unicycle_rhs(theta + dt * k3[2], v, w, cos, sin)
    return tuple(
        s + dt / 6.0 * (a + 2 * b + 2 * c + d)
        for s, a, b, c, d in zip(state, k1, k2, k3, k4, strict=True)
    )


class RobotModel(ABC):
    """Common interface of the robot models (see the module docstring for notation)."""

    #: Number of states.
    nx: int
    #: Number of inputs.
    nu: int = 2

    def __init__(self, settings: MPCSettings) -> None:
        self.settings = settings
        self._rows = self.constraint_matrix()
        # The columns of G, shaped to multiply an input component (N, M) row by row.
        self._row_coefficients = tuple(
            np.ascontiguousarray(self._rows[:, i, None, None]) for i in range(self.nu)
        )

    def rows(self, inputs: FloatArray) -> FloatArray:
        """Return the constraint rows ``G u`` (ng, N, M) of inputs (nu, N, M).

        Written out as ``G[:, 0] u_0 + G[:, 1] u_1`` (the value ``numpy.einsum`` gives).
        """
        g0, g1 = self._row_coefficients
        return cast(FloatArray, g0 * inputs[0] + g1 * inputs[1])

    # ---- the dynamics, once for both uses ---------------------------------------------
    @abstractmethod
    def discrete_step(
        self,
        state: Components,
        inputs: Components,
        functions: tuple[Elementwise, Elementwise],
    ) -> Components:
        """Discrete dynamics x_{k+1} = F(x_k, u_k) over one step dt, componentwise.

        The single definition behind :meth:`step` (CasADi, for the solver) and
        :meth:`rollout` (NumPy, vectorised over robots): both evaluate the same operations
        in the same order, so they agree to the last bit.
        """

    def step(self, x: ca.SX, u: ca.SX) -> ca.SX:
        """Discrete dynamics x_{k+1} = F(x_k, u_k) over one step dt (CasADi)."""
        state = tuple(x[i] for i in range(self.nx))
        return ca.vertcat(*self.discrete_step(state, (u[0], u[1]), _CASADI))

    def rollout(self, x0: FloatArray, inputs: FloatArray) -> FloatArray:
        """States (nx, N + 1, M) from x0 (nx, M) under inputs (nu, N, M) (NumPy twin of step)."""
        states = np.empty((self.nx, inputs.shape[1] + 1, x0.shape[1]))
        states[:, 0, :] = x0
        x = tuple(x0.astype(float))
        for k in range(inputs.shape[1]):
            x = self.discrete_step(x, (inputs[0, k], inputs[1, k]), _NUMPY)
            for i, row in enumerate(x):
                states[i, k + 1, :] = row
        return states

    # ---- symbolic pieces -------------------------------------------------------------

    @abstractmethod
    def state_residual(self, x: ca.SX, r: ca.SX) -> ca.SX:
        """Least-squares residual of the state part of the stage cost."""

    @abstractmethod
    def terminal_residual(self, x: ca.SX, r: ca.SX, factor: FloatArray) -> ca.SX:
        """Residual whose squared norm is the terminal cost; ``factor`` = chol(P)^T."""

    def input_residual(self, u: ca.SX, u_prev: ca.SX) -> ca.SX:
        """Residual of the input part of the stage cost (effort and rate)."""
        w = self.settings.weights
        return ca.vertcat(
            math.sqrt(w.speed) * u,
            math.sqrt(w.speed_rate) * (u - u_prev),
        )

    @abstractmethod
    def constraint_matrix(self) -> FloatArray:
        """Rows G of the linear input constraints lbg <= G u <= ubg of one step."""

    # ---- numeric pieces --------------------------------------------------------------
    @abstractmethod
    def input_bounds(
        self, max_speed: FloatArray, max_angular_speed: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """Per-robot (lbu, ubu, lbg, ubg), shapes (nu, M), (nu, M), (ng, M), (ng, M)."""

    @abstractmethod
    def nominal_input(
        self, x: FloatArray, r: FloatArray, max_speed: FloatArray, max_angular_speed: FloatArray
    ) -> FloatArray:
        """Return a simple feedback u (nu, M) towards r (2, M), for cold-start guesses."""

    def solver_box(self, lbu: FloatArray, ubu: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Return the input box given to the solver (default: the box itself)."""
        return lbu, ubu

    def project(
        self,
        inputs: FloatArray,
        lbu: FloatArray,
        ubu: FloatArray,
        lbg: FloatArray,
        ubg: FloatArray,
    ) -> FloatArray:
        """Move inputs (nu, N, M) into the bounds: clip the box, then scale to the rows.

        The box and the constraint rows are symmetric about zero input, so scaling an
        input towards zero keeps it inside the box; the result satisfies every bound.
        """
        # np.clip's value (NaN propagates alike), without its Python wrapper.
        u = np.minimum(np.maximum(inputs, lbu[:, None, :]), ubu[:, None, :])
        magnitude = np.abs(self.rows(u))
        cap = ubg[:, None, :]
        over = magnitude > cap
        if not over.any():  # the common case: nothing to scale
            return cast(FloatArray, u)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            ratio = np.where(over, cap / magnitude, 1.0)  # (only where over: finite, < 1)
        scale = np.min(ratio, axis=0, initial=1.0)
        return cast(FloatArray, u * scale[None, :, :])

    def initial_guess(
        self,
        x0: FloatArray,
        references: FloatArray,
        max_speed: FloatArray,
        max_angular_speed: FloatArray,
    ) -> FloatArray:
        """Cold-start inputs (nu, N, M): roll out :meth:`nominal_input` along the horizon.

        ``references`` has shape (2, N + 1, M).
        """
        horizon = self.settings.horizon
        guess = np.zeros((self.nu, horizon, x0.shape[1]))
        x = x0.copy()
        for k in range(horizon):
            u = self.nominal_input(x, references[:, k, :], max_speed, max_angular_speed)
            guess[:, k, :] = u
            x = self.rollout(x, u[:, None, :])[:, 1, :]
        return guess


class UnicycleModel(RobotModel):
    """Unicycle x = (x [m], y [m], theta [rad]), u = (v [m/s], omega [rad/s]).

    Continuous model: x' = v cos(theta), y' = v sin(theta), theta' = omega.
    """

    nx = 3

    def discrete_step(
        self,
        state: Components,
        inputs: Components,
        functions: tuple[Elementwise, Elementwise],
    ) -> Components:
        """Discrete dynamics per ``settings.discretization`` (:func:`unicycle_step`)."""
        settings = self.settings
        return unicycle_step(state, inputs, settings.dt, settings.discretization, functions)

    def _heading_residual(self, x: ca.SX, d: ca.SX) -> ca.SX:
        w = self.settings.weights
        if w.heading == 0.0:
            return ca.SX(0, 1)
        # s ~ |d| (smooth), h the heading; |d - s h|^2 = 2 |d|^2 (1 - cos phi).
        s = ca.sqrt(ca.sumsqr(d) + _NORM_EPS**2) - _NORM_EPS
        h = ca.vertcat(ca.cos(x[2]), ca.sin(x[2]))
        fade = s / ca.sqrt(s * s + w.heading_fade**2)
        return math.sqrt(0.5 * w.heading) * fade * (d - s * h)

    def state_residual(self, x: ca.SX, r: ca.SX) -> ca.SX:
        """Position error and bearing alignment (see :class:`~mpc.settings.CostWeights`)."""
        d = r - x[:2]
        return ca.vertcat(
            math.sqrt(self.settings.weights.position) * d, self._heading_residual(x, d)
        )

    def terminal_residual(self, x: ca.SX, r: ca.SX, factor: FloatArray) -> ca.SX:
        """DARE cost of the position error in the robot frame, plus the heading term."""
        d = r - x[:2]
        c, s = ca.cos(x[2]), ca.sin(x[2])
        body = ca.vertcat(c * d[0] + s * d[1], -s * d[0] + c * d[1])
        return ca.vertcat(ca.mtimes(ca.DM(factor), body), self._heading_residual(x, d))

    def input_residual(self, u: ca.SX, u_prev: ca.SX) -> ca.SX:
        """Effort, rate and reverse-speed residuals."""
        w = self.settings.weights
        residual = [
            math.sqrt(w.speed) * u[0],
            math.sqrt(w.turn) * u[1],
            math.sqrt(w.speed_rate) * (u[0] - u_prev[0]),
            math.sqrt(w.turn_rate) * (u[1] - u_prev[1]),
        ]
        if w.reverse > 0.0:
            residual.append(math.sqrt(w.reverse) * ca.fmin(u[0], 0.0))
        return ca.vertcat(*residual)

    def constraint_matrix(self) -> FloatArray:
        """Wheel rows [2, L; 2, -L] (|2 v +- L omega| <= 2 r phi_max), or none."""
        wheels = self.settings.wheel_limits
        if wheels is None:
            return np.zeros((0, 2))
        length = wheels.base_length
        return np.array([[2.0, length], [2.0, -length]])

    def input_bounds(
        self, max_speed: FloatArray, max_angular_speed: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """Box |v| <= max_speed, |omega| <= max_angular_speed and the wheel rows.

        The wheel rows are tightened by a relative 1e-9 (a 2e-10 m/s loss) so that wheel
        speeds recomputed downstream never exceed phi_max by a rounding error.
        """
        wheels = self.settings.wheel_limits
        ubu = np.vstack([max_speed, max_angular_speed]).astype(float)
        if wheels is None:
            ubg = np.zeros((0, max_speed.size))
        else:
            cap = 2.0 * wheels.wheel_radius * wheels.max_wheel_speed * (1.0 - _WHEEL_MARGIN)
            ubg = np.full((2, max_speed.size), cap)
        return -ubu, ubu, -ubg, ubg

    def solver_box(self, lbu: FloatArray, ubu: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Return the solver's box: bounds the wheel rows (nearly) imply are dropped.

        A box bound within 0.1 % of the largest |v| or |omega| the wheel polytope allows
        would cut a vertex of the polytope into a sliver and make the QPs degenerate; it
        is dropped (set to inf) in the solver and enforced afterwards by :meth:`project`,
        which moves the answer by at most 0.1 %.
        """
        wheels = self.settings.wheel_limits
        if wheels is None:
            return lbu, ubu
        caps = np.array([[wheels.max_linear_speed], [wheels.max_angular_speed]])
        relaxed = np.where(ubu >= (1.0 - 1e-3) * caps, np.inf, ubu)
        return -relaxed, relaxed

    def project(
        self,
        inputs: FloatArray,
        lbu: FloatArray,
        ubu: FloatArray,
        lbg: FloatArray,
        ubg: FloatArray,
    ) -> FloatArray:
        """As :meth:`RobotModel.project`; with no wheel rows, only the box clip."""
        if self.settings.wheel_limits is None:
            return cast(FloatArray, np.clip(inputs, lbu[:, None, :], ubu[:, None, :]))
        return super().project(inputs, lbu, ubu, lbg, ubg)

    def nominal_input(
        self, x: FloatArray, r: FloatArray, max_speed: FloatArray, max_angular_speed: FloatArray
    ) -> FloatArray:
        """Turn towards the bearing of r (ties at pi turn left) and drive when facing it."""
        wheels = self.settings.wheel_limits
        d = r - x[:2]
        dist = np.hypot(d[0], d[1])
        error = np.arctan2(d[1], d[0]) - x[2]
        error = np.arctan2(np.sin(error), np.cos(error))
        error = np.where(np.abs(error) > np.pi - 1e-6, np.pi, error)  # break the tie
        error = np.where(dist > 1e-9, error, 0.0)
        w_cap = (
            max_angular_speed
            if wheels is None
            else np.minimum(max_angular_speed, wheels.max_angular_speed)
        )
        omega = np.clip(4.0 * error, -0.9 * w_cap, 0.9 * w_cap)
        speed = np.minimum(max_speed, 4.0 * dist) * np.maximum(np.cos(error), 0.0)
        if wheels is not None:
            # leave room in the wheel polytope for the turn
            room = wheels.max_linear_speed - 0.5 * wheels.base_length * np.abs(omega)
            speed = np.minimum(speed, room)
        return np.vstack([np.maximum(speed, 0.0), omega])


class SingleIntegratorModel(RobotModel):
    """Single integrator x = (x, y) [m], u = (vx, vy) [m/s], x' = u.

    The speed disc |u| <= max_speed is replaced by the inscribed regular polygon with
    ``settings.speed_polygon_sides`` sides, so every returned input has |u| <= max_speed.
    """

    nx = 2

    def discrete_step(
        self,
        state: Components,
        inputs: Components,
        functions: tuple[Elementwise, Elementwise],
    ) -> Components:
        """Exact discretisation x_{k+1} = x_k + dt u_k."""
        dt = self.settings.dt
        return state[0] + dt * inputs[0], state[1] + dt * inputs[1]

    def state_residual(self, x: ca.SX, r: ca.SX) -> ca.SX:
        """Position error."""
        return math.sqrt(self.settings.weights.position) * (r - x)

    def terminal_residual(self, x: ca.SX, r: ca.SX, factor: FloatArray) -> ca.SX:
        """DARE cost of the position error."""
        return ca.mtimes(ca.DM(factor), r - x)

    def constraint_matrix(self) -> FloatArray:
        """Face normals of the speed polygon, one row per pair of opposite faces."""
        pairs = self.settings.speed_polygon_sides // 2
        angles = np.pi * np.arange(pairs) / pairs
        return np.column_stack([np.cos(angles), np.sin(angles)])

    def _face_distance(self, max_speed: FloatArray) -> FloatArray:
        # floored at the smallest normal double so that max_speed = 0 gives no equality rows
        distance = max_speed * math.cos(math.pi / self.settings.speed_polygon_sides)
        return cast(FloatArray, np.maximum(distance, np.finfo(float).tiny))

    def input_bounds(
        self, max_speed: FloatArray, max_angular_speed: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """No box; the polygon rows |n_i . u| <= max_speed cos(pi / sides)."""
        m = max_speed.size
        ubu = np.full((2, m), np.inf)
        rows = self.constraint_matrix().shape[0]
        ubg = np.broadcast_to(self._face_distance(max_speed), (rows, m)).astype(float)
        return -ubu, ubu, -ubg, ubg

    def project(
        self,
        inputs: FloatArray,
        lbu: FloatArray,
        ubu: FloatArray,
        lbg: FloatArray,
        ubg: FloatArray,
    ) -> FloatArray:
        """As :meth:`RobotModel.project`; a robot with max_speed = 0 gets exactly zero."""
        u = super().project(inputs, lbu, ubu, lbg, ubg)
        u[:, :, ubg[0] <= np.finfo(float).tiny] = 0.0
        return u

    def nominal_input(
        self, x: FloatArray, r: FloatArray, max_speed: FloatArray, max_angular_speed: FloatArray
    ) -> FloatArray:
        """Proportional feedback 4 (r - x) 1/s, scaled into the speed polygon."""
        u = 4.0 * (r - x)
        rows = np.abs(self.constraint_matrix() @ u)
        scale = np.minimum(
            1.0, self._face_distance(max_speed) / np.maximum(rows.max(axis=0), 1e-12)
        )
        return cast(FloatArray, u * scale)
