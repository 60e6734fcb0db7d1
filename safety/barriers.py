"""Public barrier certificates: single integrators and unicycles (via projection points).

Both are small facades over :class:`safety.engine.BarrierEngine`: they validate inputs,
map unicycles to their projection points, and expose the last :class:`FilterReport`.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from safety._validation import (
    as_finite_array,
    check_instance,
    check_real,
    check_same_count,
)
from safety.constants import ARENA, MAX_LINEAR_SPEED
from safety.engine import BarrierEngine
from safety.report import FilterReport
from safety.settings import BarrierSettings, SolverSettings, SpeedLimitMode, WheelLimits
from safety.transforms import _heading, _projection_points, _si_to_uni, _uni_to_si
from safety.wheels import _wheel_map, _wheel_rows, wheel_row_bound

__all__ = ["SingleIntegratorBarrier", "UnicycleBarrier"]

_PairRhs = Callable[[NDArray[np.float64], NDArray[np.float64]], NDArray[np.float64]]


def _unsafe_rhs(unsafe_gain: float | None, gain: float) -> _PairRhs | None:
    """Pair right sides with ``unsafe_gain h^3`` where ``h < 0`` (None: unchanged)."""
    if unsafe_gain is None:
        return None
    ratio = check_real(unsafe_gain, "unsafe_barrier_gain") / check_real(gain, "barrier_gain")

    def rhs(e: NDArray[np.float64], values: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.where(values < 0.0, values * ratio, values)

    return rhs


def _static_points(obstacles: ArrayLike | None) -> NDArray[np.float64] | None:
    """Return validated 2xM obstacle points, or None for no (or an empty) obstacle array."""
    if obstacles is None:
        return None
    arr = np.asarray(obstacles, dtype=np.float64)
    if arr.size == 0:
        return None
    return as_finite_array(arr, "obstacles", (2, 3))[:2]


@dataclass(slots=True, eq=False, kw_only=True)
class _UnicycleCall:
    """Validated unicycle inputs as the engine's points (static obstacles appended).

    ``commands`` (2, N) ``(v, omega)``; ``heading`` (2, N) ``(cos, sin)`` of the robots;
    ``nominal`` and ``points`` (2, N + M) projection point velocities and positions;
    ``wheel_coef`` (N + M, 2, 2) or None; ``num_static`` M.
    """

    commands: NDArray[np.float64]
    heading: NDArray[np.float64]
    nominal: NDArray[np.float64]
    points: NDArray[np.float64]
    wheel_coef: NDArray[np.float64] | None
    num_static: int


def _unicycle_call(
    dxu: ArrayLike,
    x: ArrayLike,
    obstacles: ArrayLike | None,
    projection_distance: float,
    wheel_map: NDArray[np.float64] | None,
) -> _UnicycleCall:
    """Validate a unicycle call and map it to projection points (both unicycle barriers)."""
    u = as_finite_array(dxu, "dxu", 2)
    poses = as_finite_array(x, "x", 3)
    check_same_count(u, "dxu", poses, "x")
    d = projection_distance
    h = _heading(poses)
    wheel_coef = None if wheel_map is None else _wheel_rows(h, wheel_map)
    nominal = _uni_to_si(u, h, d)
    points = _projection_points(poses, h, d)
    static = _static_points(obstacles)
    m = 0
    if static is not None:
        m = static.shape[1]
        points = np.hstack((points, static))
        nominal = np.hstack((nominal, np.zeros((2, m))))
        if wheel_coef is not None:
            wheel_coef = np.concatenate((wheel_coef, np.zeros((m, 2, 2))))
    return _UnicycleCall(
        commands=u, heading=h, nominal=nominal, points=points, wheel_coef=wheel_coef, num_static=m
    )


class _EngineFacade:
    """What both certificates expose of their :class:`~safety.engine.BarrierEngine`."""

    _engine: BarrierEngine

    @property
    def settings(self) -> BarrierSettings:
        """The validated physical settings.

        For :class:`UnicycleBarrier`, those of the inner point certificate
        (``safety_radius`` is the distance kept between projection points).
        """
        return self._engine.settings

    @property
    def solver_settings(self) -> SolverSettings:
        """The numerical settings."""
        return self._engine.solver_settings

    @property
    def last_report(self) -> FilterReport | None:
        """Report of the most recent call (None before the first).

        For :class:`UnicycleBarrier` the corrections are in projection point velocity.
        """
        return self._engine.last_report

    @property
    def last_fallback_used(self) -> bool:
        """Whether the most recent call's answer is a fallback (``last_report.fallback_used``).

        Read without building the report (False before the first call).
        """
        return self._engine.last_fallback_used

    @property
    def num_robots(self) -> int | None:
        """Robot count of the current workspace (None before the first call)."""
        return self._engine.num_robots


class SingleIntegratorBarrier(_EngineFacade):
    """Barrier certificate for single integrators, the Robotarium's rows solved exactly.

    ``barrier(dxi, x)`` returns the velocities closest to ``dxi`` (least squares) that
    satisfy the pair, boundary and speed rows of :mod:`safety.settings`.

    Parameters
    ----------
    safety_radius : float, optional
        Minimum centre distance ``Ds`` [m].
    barrier_gain : float, optional
        ``gamma`` [1/(m^4 s)].
    boundary : tuple of 4 floats or None, optional
        ``(xmin, xmax, ymin, ymax)`` [m]; None disables the boundary rows.
    boundary_gain : float or None, optional
        ``c`` [1/(m^2 s)]; None means ``0.4 * barrier_gain``.
    max_speed : float or array_like, optional
        Speed limit [m/s], scalar or one per robot (then the robot count is fixed).
    speed_limit : {"prescale", "octagon", "both"}, optional
        How the limit is applied (see :class:`BarrierSettings`).  Only ``"octagon"`` and
        ``"both"`` guarantee ``||v_i|| <= limit_i`` for the answer.
    solver : str, optional
        ``"osqp"`` (persistent workspace) or any qpsolvers name (``"daqp"``, ...).
    num_robots : int or None, optional
        Pin the robot count.  Unpinned (default), a call with a new count rebuilds the
        workspace transparently; pinned, it raises ``ValueError``.
    solver_settings : SolverSettings or None, optional
        Tolerances, screening and fallback settings.
    unsafe_barrier_gain : float or None, optional
        Gain [1/(m^4 s)] of the pair rows of pairs already closer than ``safety_radius``
        (``h < 0``): ``... <= unsafe_barrier_gain h^3`` pushes them apart faster (Robotarium
        v1's ``*_barrier_certificate2``).  None (default) uses ``barrier_gain`` everywhere.

    Raises
    ------
    ValueError
        On invalid settings or an unknown solver.

    Examples
    --------
    >>> import numpy as np
    >>> barrier = SingleIntegratorBarrier()
    >>> x = np.array([[0.0, 0.3], [0.0, 0.0]])
    >>> dxi = barrier(np.array([[0.1, -0.1], [0.0, 0.0]]), x)
    >>> bool(dxi[0, 0] < 0.1)
    True
    """

    def __init__(
        self,
        safety_radius: float = 0.17,
        barrier_gain: float = 100.0,
        boundary: tuple[float, float, float, float] | None = ARENA,
        boundary_gain: float | None = None,
        max_speed: float | ArrayLike = MAX_LINEAR_SPEED,
        speed_limit: SpeedLimitMode = "prescale",
        solver: str = "osqp",
        *,
        num_robots: int | None = None,
        solver_settings: SolverSettings | None = None,
        unsafe_barrier_gain: float | None = None,
    ) -> None:
        check_instance(solver_settings, SolverSettings, "solver_settings")
        self._pair_rhs = _unsafe_rhs(unsafe_barrier_gain, barrier_gain)
        settings = BarrierSettings(
            safety_radius=safety_radius,
            barrier_gain=barrier_gain,
            boundary=boundary,  # type: ignore[arg-type]  (validated by BarrierSettings)
            boundary_gain=boundary_gain,
            max_speed=max_speed,  # type: ignore[arg-type]
            speed_limit=speed_limit,
        )
        self._engine = BarrierEngine(
            settings, solver, solver_settings or SolverSettings(), num_robots
        )

    def __call__(self, dxi: ArrayLike, x: ArrayLike) -> NDArray[np.float64]:
        """Return safe single-integrator velocities.

        Parameters
        ----------
        dxi : array_like, shape (2, N)
            Nominal velocities [m/s], one column per robot.
        x : array_like, shape (2, N) or (3, N)
            Positions [m] (a third row, e.g. headings, is ignored).

        Returns
        -------
        numpy.ndarray, shape (2, N)
            Safe velocities [m/s] (a new array; the inputs are not modified).

        Raises
        ------
        ValueError
            On wrong shapes, NaN/inf entries, mismatched robot counts, or a robot count
            different from the pinned one.
        """
        t0 = time.perf_counter()
        v = as_finite_array(dxi, "dxi", 2)
        p = as_finite_array(x, "x", (2, 3))
        check_same_count(v, "dxi", p, "x")
        return self._engine.filter(v, p[:2], t0, pair_rhs=self._pair_rhs)


class UnicycleBarrier(_EngineFacade):
    """Barrier certificate for unicycles through the point ``d`` ahead of each robot.

    The unicycle commands are mapped to projection point velocities, filtered by the
    single-integrator certificate with radius ``point_safety_radius`` and the boundary
    margin ``point_safety_radius / 2`` on the projection points, and mapped back.  The
    speed limit applies to the projection point's velocity, which also bounds ``|v|``
    (``v`` is its heading component) and ``|omega| <= limit / d``.

    With ``wheel_limits``, the QP also carries the differential-drive wheel-speed polytope
    ``|phi_L|, |phi_R| <= phi_max`` as exact rows (linear in the point velocity, with
    heading-dependent coefficients; :mod:`safety.wheels`).  Every answer is then executable
    by the wheels as is: no actuator-limit violation, no thresholding by the simulator, so
    the safety guarantee holds for the motion the robot really performs.  The rows are
    satisfied by standing still, so they never make a safe state infeasible.

    Parameters
    ----------
    safety_radius : float, optional
        Minimum distance between robot centres ``Ds`` [m].
    barrier_gain : float, optional
        ``gamma`` [1/(m^4 s)] (Robotarium v2: 150).
    projection_distance : float, optional
        ``d`` [m] (Robotarium v2: 0.03).
    boundary : tuple of 4 floats or None, optional
        Box ``(xmin, xmax, ymin, ymax)`` [m] for the projection points.
    boundary_gain : float or None, optional
        ``c`` [1/(m^2 s)]; None means ``0.4 * barrier_gain``.
    max_speed : float or array_like, optional
        Speed limit of each projection point [m/s], scalar or one per robot.
    speed_limit : {"prescale", "octagon", "both"}, optional
        As for :class:`SingleIntegratorBarrier` (Robotarium v2 uses ``"octagon"``).
    solver : str, optional
        ``"osqp"`` or a qpsolvers name.
    point_safety_radius : float or None, optional
        Radius [m] kept between projection points.  None means ``Ds + 2 d``, which
        guarantees centre distances ``>= Ds`` (as Robotarium v2; v1 used ``Ds + d``).
    max_angular_speed : float or None, optional
        Clip ``omega`` to this [rad/s] after the filter (Robotarium v1: pi).  Clipping
        can break the guarantee; None (default) does not clip.
    wheel_limits : WheelLimits or None, optional
        Add the wheel-speed rows (hard, also in the relaxed fallback).  The rows are
        tightened by ``feasibility_tol`` plus a relative 1e-9, so that the solver's
        tolerance and the rounding of the (v, omega) round trip stay inside the limit:
        without a fallback, every returned command has ``|phi| <= max_wheel_speed``
        [rad/s] and a strict check such as the Robotarium's counts no actuator
        violation (see :func:`safety.wheels.wheel_speeds`).  None (default)
        keeps the Robotarium's rows.  (A later ``max_angular_speed`` clip keeps them: it moves
        both wheel speeds towards ``v / r``.)
    num_robots : int or None, optional
        Pin the robot count (see :class:`SingleIntegratorBarrier`).
    solver_settings : SolverSettings or None, optional
        Numerical settings.
    unsafe_barrier_gain : float or None, optional
        Gain of the pair rows of projection points closer than ``point_safety_radius``
        (see :class:`SingleIntegratorBarrier`).

    Raises
    ------
    ValueError
        On invalid settings or an unknown solver.
    """

    def __init__(
        self,
        safety_radius: float = 0.12,
        barrier_gain: float = 150.0,
        projection_distance: float = 0.03,
        boundary: Sequence[float] | None = ARENA,
        boundary_gain: float | None = None,
        max_speed: float | ArrayLike = MAX_LINEAR_SPEED,
        speed_limit: SpeedLimitMode = "octagon",
        solver: str = "osqp",
        *,
        point_safety_radius: float | None = None,
        max_angular_speed: float | None = None,
        wheel_limits: WheelLimits | None = None,
        num_robots: int | None = None,
        solver_settings: SolverSettings | None = None,
        unsafe_barrier_gain: float | None = None,
    ) -> None:
        check_instance(wheel_limits, WheelLimits, "wheel_limits")
        check_instance(solver_settings, SolverSettings, "solver_settings")
        self._pair_rhs = _unsafe_rhs(unsafe_barrier_gain, barrier_gain)
        self.wheel_limits = wheel_limits
        self.safety_radius = check_real(safety_radius, "safety_radius")
        self.projection_distance = check_real(projection_distance, "projection_distance")
        self._wheel_map = (
            None if wheel_limits is None else _wheel_map(self.projection_distance, wheel_limits)
        )
        radius = (
            self.safety_radius + 2.0 * self.projection_distance
            if point_safety_radius is None
            else check_real(point_safety_radius, "point_safety_radius")
        )
        self.max_angular_speed = (
            None
            if max_angular_speed is None
            else check_real(max_angular_speed, "max_angular_speed")
        )
        settings = BarrierSettings(
            safety_radius=radius,
            barrier_gain=barrier_gain,
            boundary=boundary,  # type: ignore[arg-type]  (validated by BarrierSettings)
            boundary_gain=boundary_gain,
            max_speed=max_speed,  # type: ignore[arg-type]
            speed_limit=speed_limit,
        )
        solver_settings = solver_settings or SolverSettings()
        wheel_bound = None
        if wheel_limits is not None:
            wheel_bound = wheel_row_bound(wheel_limits, solver_settings.feasibility_tol)
        self._engine = BarrierEngine(
            settings, solver, solver_settings, num_robots, wheel_bound=wheel_bound
        )
        # With the engine's dense shortcut, calls without obstacles take a leaner mapping.
        self._lean = solver_settings.active_set
        self._rot = np.array([[-self.projection_distance], [self.projection_distance]])

    def __call__(
        self, dxu: ArrayLike, x: ArrayLike, obstacles: ArrayLike | None = None
    ) -> NDArray[np.float64]:
        """Return safe unicycle commands.

        Parameters
        ----------
        dxu : array_like, shape (2, N)
            Nominal commands ``(v [m/s], omega [rad/s])``, one column per robot.
        x : array_like, shape (3, N)
            Poses ``(x [m], y [m], theta [rad])``.
        obstacles : array_like, shape (2, M), or None, optional
            Static obstacle points [m]: each projection point is kept
            ``point_safety_radius`` away from each of them, with the whole burden on the
            robot (the points never move; no pair rows between obstacles, no boundary rows
            for them).  Needs the octagon speed rows.  None or an empty array: none.

        Returns
        -------
        numpy.ndarray, shape (2, N)
            Safe commands ``(v [m/s], omega [rad/s])``; a nominal that satisfies every row
            is returned bit for bit (``omega`` clipped if ``max_angular_speed`` is set).

        Raises
        ------
        ValueError
            On wrong shapes, NaN/inf entries, mismatched robot counts, or a robot count
            different from the pinned one.
        """
        t0 = time.perf_counter()
        if self._lean and obstacles is None:
            return self._lean_call(dxu, x, t0)
        d = self.projection_distance
        call = _unicycle_call(dxu, x, obstacles, d, self._wheel_map)
        m = call.num_static
        safe = self._engine.filter(
            call.nominal, call.points, t0, call.wheel_coef, pair_rhs=self._pair_rhs, num_static=m
        )
        if m:
            safe = safe[:, :-m]
        # The round trip u -> point velocity -> u is exact only up to rounding: a nominal
        # that passed every row unchanged is returned bit for bit.
        u = call.commands
        out = u.copy() if self._engine.last_unchanged else _si_to_uni(safe, call.heading, d, None)
        if self.max_angular_speed is not None:
            np.clip(out[1], -self.max_angular_speed, self.max_angular_speed, out=out[1])
        return out

    def trusted_call(
        self,
        dxu: NDArray[np.float64],
        x: NDArray[np.float64],
        heading: NDArray[np.float64] | None = None,
    ) -> NDArray[np.float64]:
        """:meth:`__call__` without obstacles on a caller's own arrays, not re-validated.

        A closed loop's fast path: ``dxu`` (2, N) and ``x`` (3, N) must be finite float64
        arrays of one robot count (what :meth:`__call__` would accept as they are); the
        answer is :meth:`__call__`'s to the last bit (the same operations after the checks).

        Parameters
        ----------
        dxu : numpy.ndarray, shape (2, N)
            Nominal commands ``(v [m/s], omega [rad/s])``.
        x : numpy.ndarray, shape (3, N)
            Poses ``(x [m], y [m], theta [rad])``.
        heading : numpy.ndarray, shape (2, N), or None
            ``(numpy.cos(x[2]), numpy.sin(x[2]))`` if the caller has computed them (read,
            not kept); None: computed here.

        Returns
        -------
        numpy.ndarray, shape (2, N)
            Safe commands ``(v [m/s], omega [rad/s])``.
        """
        if not self._lean or type(self).__call__ is not UnicycleBarrier.__call__:
            return self(dxu, x)  # (a subclass's own call is its to make)
        return self._lean_arrays(dxu, x, time.perf_counter(), heading)

    def _lean_call(self, dxu: ArrayLike, x: ArrayLike, t0: float) -> NDArray[np.float64]:
        """:meth:`__call__` without obstacles, in fewer array operations.

        Bit for bit what the general path computes (the same products in the same order).
        """
        u = as_finite_array(dxu, "dxu", 2)
        poses = as_finite_array(x, "x", 3)
        if u.shape[1] != poses.shape[1]:
            check_same_count(u, "dxu", poses, "x")  # raises, naming both
        return self._lean_arrays(u, poses, t0)

    def _lean_arrays(
        self,
        u: NDArray[np.float64],
        poses: NDArray[np.float64],
        t0: float,
        heading: NDArray[np.float64] | None = None,
    ) -> NDArray[np.float64]:
        """:meth:`_lean_call` after its checks: finite float64 arrays of one robot count."""
        d = self.projection_distance
        h = _heading(poses) if heading is None else heading
        nominal = h * u[0]  # (cos v, sin v) + (-sin d omega, cos d omega)
        nominal += h[::-1] * (u[1] * self._rot)
        points = h * d
        points += poses[:2]
        engine = self._engine
        wheel_map = self._wheel_map
        coef = None if wheel_map is None else _wheel_rows(h, wheel_map)
        safe = engine.filter(nominal, points, t0, coef, pair_rhs=self._pair_rhs)
        out = u.copy() if engine.last_unchanged else _si_to_uni(safe, h, d, None)
        if self.max_angular_speed is not None:
            np.clip(out[1], -self.max_angular_speed, self.max_angular_speed, out=out[1])
        return out
