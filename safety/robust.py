"""Robust differential-drive barrier certificate (Robotarium v1's ``create_robust_barriers``).

The Robotarium's robust barrier (Emam, Glotfelter, Egerstedt et al.) works in wheel speeds
``u_i = (phi_L, phi_R)`` [rad/s] of each robot and keeps the projection points ``p_i``
(``d`` ahead of the centres) apart under any wheel-speed disturbance ``|delta| <= delta_max``
in each wheel.  With ``D = [[r/2, r/2], [-r/L, r/L]]`` (wheels to ``(v, omega)``) and
``M_i = [[cos th, -d sin th], [sin th, d cos th]]`` (``(v, omega)`` to the projection point's
velocity), the point moves with ``G_i u_i``, ``G_i = M_i D`` [m/rad].  Its QP is

    min_u  sum_i ||L (u_i - u_nom_i)||^2,   L = diag(1, d) D
    s.t.   c_ij^i u_i + c_ij^j u_j >= -gamma h_ij^3 + delta_max (||c_ij^i||_1 + ||c_ij^j||_1)
           (pairs i < j, c_ij^i = 2 e^T G_i, c_ij^j = -2 e^T G_j, e = p_i - p_j,
           h_ij = ||e||^2 - Ds^2; the last term is the worst case of the disturbance box)
           robot-obstacle rows alike, with the robot's term only;
           boundary rows on p_i as in :mod:`safety.settings` (margin ``Ds/2``, gain
           ``0.4 gamma``; ``..._with_boundary`` only; not robustified, as in the Robotarium);
           |phi_L|, |phi_R| <= phi_max.

Since ``||L (u - u_nom)|| = ||G_i (u - u_nom)||`` (a rotation) and ``G_i`` is invertible,
the same QP in the projection point velocities ``w_i = G_i u_i`` is the standard point
certificate with the pair right sides lowered by the robustness margin and the wheel rows of
:mod:`safety.wheels`: exactly what :class:`safety.engine.BarrierEngine` solves on its
persistent OSQP workspace.  An octagon speed row whose inscribed circle contains every
point velocity the wheels allow (radius ``r phi_max max(1, 2 d / L)``) is added: it is
implied by the wheel rows, so it changes no answer, but it makes the pair screening a proof.
"""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from safety._validation import check_instance, check_real
from safety.barriers import _EngineFacade, _PairRhs, _unicycle_call
from safety.constants import V1_BASE_LENGTH
from safety.constraints import OCTAGON_FACE
from safety.engine import BarrierEngine
from safety.pairs import pair_indices
from safety.settings import BarrierSettings, SolverSettings, WheelLimits
from safety.transforms import _si_to_uni
from safety.wheels import _wheel_map, wheel_row_bound

__all__ = ["RobustUnicycleBarrier"]

#: The Robotarium v1 robot's wheels (``base_length = 0.105`` m), the default of rps v1.
V1_WHEELS = WheelLimits(base_length=V1_BASE_LENGTH)
_COVER = 1.0 + 1e-6  # the implied octagon is this much larger than the wheels' reach


class RobustUnicycleBarrier(_EngineFacade):
    """Barrier certificate robust to bounded wheel-speed disturbances, in wheel-speed rows.

    Parameters
    ----------
    safety_radius : float, optional
        ``Ds`` [m] kept between projection points (and to obstacle points).
    barrier_gain : float, optional
        ``gamma`` [1/(m^4 s)].
    projection_distance : float, optional
        ``d`` [m].
    disturbance : float, optional
        ``delta_max`` [rad/s]: bound of the disturbance of each wheel speed (>= 0).
    wheel_limits : WheelLimits or None, optional
        Wheel radius, base length and ``phi_max`` (the hard wheel rows).  None means the
        Robotarium v1 robot: ``WheelLimits(base_length=0.105)`` (r = 0.016 m,
        phi_max = 12.5 rad/s).
    boundary : sequence of 4 floats or None, optional
        ``(xmin, xmax, ymin, ymax)`` [m] for the projection points; None: no boundary rows.
    solver : str, optional
        ``"osqp"`` (persistent workspace) or a qpsolvers name.
    solver_settings : SolverSettings or None, optional
        Numerical settings.

    Raises
    ------
    ValueError
        On invalid settings.

    Notes
    -----
    With a disturbance margin the QP can be infeasible even at standstill (robots already
    close); the engine then returns its reported relaxed answer (``last_report.fallback``),
    wheel rows still hard.  ``last_report`` corrections are in projection point velocity.
    """

    def __init__(
        self,
        safety_radius: float = 0.17,
        barrier_gain: float = 150.0,
        projection_distance: float = 0.05,
        disturbance: float = 5.0,
        wheel_limits: WheelLimits | None = None,
        boundary: Sequence[float] | None = None,
        solver: str = "osqp",
        *,
        solver_settings: SolverSettings | None = None,
    ) -> None:
        wheels = V1_WHEELS if wheel_limits is None else wheel_limits
        check_instance(wheels, WheelLimits, "wheel_limits")
        self.wheel_limits = wheels
        self.projection_distance = d = check_real(projection_distance, "projection_distance")
        self.disturbance = check_real(disturbance, "disturbance", strict=False)
        self._wheel_map = _wheel_map(d, wheels)
        r, base = wheels.wheel_radius, wheels.base_length
        # Wheels to projection point velocity in the robot frame: (v, d omega) = K u.
        self._body = np.array([[r / 2.0, r / 2.0], [-d * r / base, d * r / base]])
        reach = wheels.max_linear_speed * max(1.0, 2.0 * d / base)
        settings = BarrierSettings(
            safety_radius=safety_radius,
            barrier_gain=barrier_gain,
            boundary=boundary,  # type: ignore[arg-type]  (validated by BarrierSettings)
            max_speed=_COVER * reach / OCTAGON_FACE,
            speed_limit="octagon",
        )
        solver_settings = solver_settings or SolverSettings()
        bound = wheel_row_bound(wheels, solver_settings.feasibility_tol)
        self._engine = BarrierEngine(settings, solver, solver_settings, None, wheel_bound=bound)

    def _margin_rhs(self, heading: NDArray[np.float64], num_robots: int) -> _PairRhs:
        """``pair_rhs`` lowering each pair's right side by its worst-case disturbance term."""
        # G_i = R(th_i) K: wheel speeds to world-frame point velocity, shape (n, 2, 2).
        c, s = heading
        rot = np.empty((c.size, 2, 2))
        rot[:, 0, 0], rot[:, 0, 1], rot[:, 1, 0], rot[:, 1, 1] = c, -s, s, c
        g = rot @ self._body
        n_all = c.size
        if n_all > num_robots:  # obstacle points: no wheels, no disturbance
            g[num_robots:] = 0.0
        i, j = pair_indices(n_all)
        both_static = (i >= num_robots) & (j >= num_robots)
        delta = self.disturbance

        def rhs(e: NDArray[np.float64], values: NDArray[np.float64]) -> NDArray[np.float64]:
            ci = np.einsum("kp,pkl->pl", e, g[i])  # e^T G_i, shape (P, 2)
            cj = np.einsum("kp,pkl->pl", e, g[j])
            margin = 2.0 * delta * (np.abs(ci).sum(axis=1) + np.abs(cj).sum(axis=1))
            out = values - margin
            out[both_static] = np.inf  # two obstacle points: no row
            return out

        return rhs

    def __call__(
        self, dxu: ArrayLike, x: ArrayLike, obstacles: ArrayLike | None = None
    ) -> NDArray[np.float64]:
        """Return safe unicycle commands.

        Parameters
        ----------
        dxu : array_like, shape (2, N)
            Nominal commands ``(v [m/s], omega [rad/s])``.
        x : array_like, shape (3, N)
            Poses ``(x [m], y [m], theta [rad])``.
        obstacles : array_like, shape (2, M), or None, optional
            Static obstacle points [m] (None or empty: none).

        Returns
        -------
        numpy.ndarray, shape (2, N)
            Safe commands ``(v [m/s], omega [rad/s])``, within the wheel limits.

        Raises
        ------
        ValueError
            On wrong shapes, NaN/inf entries or mismatched robot counts.
        """
        t0 = time.perf_counter()
        d = self.projection_distance
        call = _unicycle_call(dxu, x, obstacles, d, self._wheel_map)
        h, m = call.heading, call.num_static
        n = h.shape[1]
        heading_all = np.hstack((h, np.tile([[1.0], [0.0]], m))) if m else h
        safe = self._engine.filter(
            call.nominal,
            call.points,
            t0,
            call.wheel_coef,
            pair_rhs=self._margin_rhs(heading_all, n),
            num_static=m,
        )
        return _si_to_uni(safe[:, :n], h, d, None)
