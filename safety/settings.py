"""Settings of the barrier certificates and of their QP solvers (validated dataclasses).

Notation used across the package (documented once here):

* ``v`` in R^{2N}: stacked single-integrator velocities ``[v1x, v1y, v2x, v2y, ...]`` [m/s];
* cost ``1/2 v^T P v + q^T v`` with ``P = I`` and ``q = -v_nominal`` (the Robotarium's
  ``||v - v_nominal||^2`` scaled by 1/2; same minimiser);
* constraints ``l <= A v <= u`` (two-sided rows, ``l``/``u`` may be -inf/+inf).

Rows, for points ``p_i`` [m], safety radius ``Ds`` [m], gain ``gamma`` [1/(m^4 s)],
boundary gain ``c`` [1/(m^2 s)] and box ``[xmin, xmax, ymin, ymax]`` [m]:

* pair ``i < j``: ``h_ij = ||p_i - p_j||^2 - Ds^2`` [m^2] and
  ``-2 (p_i - p_j)^T v_i + 2 (p_i - p_j)^T v_j <= gamma h_ij^3`` [m^2/s];
* boundary, per robot: ``c (x - xmin - Ds/2)^3 >= -v_x``, ``v_x <= c (xmax - Ds/2 - x)^3``
  and the same in ``y`` [m/s] (one two-sided row per axis);
* speed (octagon), per robot with limit ``m_i`` [m/s]: ``n_k^T v_i <= m_i cos(pi/8)``,
  ``n_k = (cos k pi/4, sin k pi/4)``, k = 0..7 (four two-sided rows; the axis ones are merged
  with the boundary rows).  The octagon lies inside the disc of radius ``m_i``;
* wheels (unicycles only, optional, see :class:`WheelLimits` and :mod:`safety.wheels`), per
  robot: ``-phi_max <= phi_L, phi_R <= phi_max`` [rad/s] with the wheel speeds written as
  linear functions of the projection point velocity ``v_i`` (two two-sided rows).
"""

from __future__ import annotations

import numbers
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
import qpsolvers
from numpy.typing import ArrayLike, NDArray

from safety._validation import as_box, check_choice, check_instance, check_integer, check_real
from safety.constants import ARENA, BASE_LENGTH, MAX_LINEAR_SPEED, MAX_WHEEL_SPEED, WHEEL_RADIUS

__all__ = [
    "SPEED_LIMIT_MODES",
    "BarrierSettings",
    "SolverSettings",
    "SpeedLimitMode",
    "WheelLimits",
]

SpeedLimitMode = Literal["prescale", "octagon", "both"]
SPEED_LIMIT_MODES: tuple[str, ...] = ("prescale", "octagon", "both")


def _speed_limits(value: float | ArrayLike) -> float | tuple[float, ...]:
    """``max_speed`` as one float, or a tuple with one positive float per robot."""
    expectation = "a finite number > 0 [m/s] or a 1-D array of them, one per robot"
    if isinstance(value, str | bytes | bool) or value is None:
        raise ValueError(f"max_speed must be {expectation}, got {value!r}")
    if isinstance(value, numbers.Real):
        return check_real(value, "max_speed")
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"max_speed must be {expectation}, got {value!r}") from exc
    if arr.ndim == 0:
        return check_real(float(arr), "max_speed")
    if arr.ndim != 1 or arr.size == 0:
        raise ValueError(f"max_speed must be {expectation}, got shape {arr.shape}")
    if not (np.isfinite(arr).all() and (arr > 0).all()):
        raise ValueError(f"max_speed must be {expectation}, got {arr.tolist()}")
    return tuple(float(a) for a in arr)


@dataclass(frozen=True)
class BarrierSettings:
    """Physical parameters of a barrier certificate (the Robotarium's knobs).

    Attributes
    ----------
    safety_radius : float
        ``Ds`` [m]: the minimum distance kept between the filtered points (robot centres
        for the single integrator, projection points for the unicycle).
    barrier_gain : float
        ``gamma`` [1/(m^4 s)] of the pair rows ``... <= gamma h^3``.  Larger lets robots
        approach faster.
    boundary : tuple of 4 floats or None
        Box ``(xmin, xmax, ymin, ymax)`` [m] the points are kept in (with margin
        ``Ds / 2``); ``None`` disables the boundary rows.
    boundary_gain : float or None
        ``c`` [1/(m^2 s)] of the boundary rows; ``None`` means ``0.4 * barrier_gain`` as on
        the Robotarium.
    max_speed : float or tuple of float
        Speed limit per robot [m/s]: a scalar for all robots or one entry per robot (an
        array input is stored as a tuple; it fixes the robot count).
    speed_limit : {"prescale", "octagon", "both"}
        ``"prescale"`` (Robotarium v1): scale each nominal velocity to norm <= limit before
        the QP; the QP answer itself is not speed-limited.  ``"octagon"`` (Robotarium v2):
        hard octagon rows, so every answer satisfies ``||v_i|| <= limit_i``.  ``"both"``:
        prescale and octagon rows.
    """

    safety_radius: float = 0.17
    barrier_gain: float = 100.0
    boundary: tuple[float, float, float, float] | None = ARENA
    boundary_gain: float | None = None
    max_speed: float | tuple[float, ...] = MAX_LINEAR_SPEED
    speed_limit: SpeedLimitMode = "prescale"

    def __post_init__(self) -> None:
        object.__setattr__(self, "safety_radius", check_real(self.safety_radius, "safety_radius"))
        object.__setattr__(self, "barrier_gain", check_real(self.barrier_gain, "barrier_gain"))
        if self.boundary_gain is not None:
            object.__setattr__(
                self, "boundary_gain", check_real(self.boundary_gain, "boundary_gain")
            )
        object.__setattr__(self, "max_speed", _speed_limits(self.max_speed))
        check_choice(self.speed_limit, "speed_limit", SPEED_LIMIT_MODES)
        if self.boundary is not None:
            xmin, xmax, ymin, ymax = as_box(self.boundary, "boundary")
            if xmax - xmin <= self.safety_radius or ymax - ymin <= self.safety_radius:
                raise ValueError(
                    f"boundary must have both sides longer than safety_radius = "
                    f"{self.safety_radius} m (room for a robot), got {self.boundary!r}"
                )
            object.__setattr__(self, "boundary", (xmin, xmax, ymin, ymax))

    @property
    def effective_boundary_gain(self) -> float:
        """Boundary gain ``c`` [1/(m^2 s)] actually used (``0.4 * gamma`` by default)."""
        return 0.4 * self.barrier_gain if self.boundary_gain is None else float(self.boundary_gain)

    @property
    def prescale(self) -> bool:
        """Whether nominal velocities are scaled to the speed limit before the QP."""
        return self.speed_limit in ("prescale", "both")

    @property
    def octagon(self) -> bool:
        """Whether the QP carries the hard octagon speed rows."""
        return self.speed_limit in ("octagon", "both")

    @property
    def fixed_robot_count(self) -> int | None:
        """Robot count implied by a per-robot ``max_speed`` (None for a scalar)."""
        return len(self.max_speed) if isinstance(self.max_speed, tuple) else None

    def limits(self, num_robots: int) -> NDArray[np.float64]:
        """Per-robot speed limits [m/s] as an array of length ``num_robots``.

        Parameters
        ----------
        num_robots : int
            Number of robots N.

        Returns
        -------
        numpy.ndarray, shape (N,)
            Speed limit of each robot [m/s].

        Raises
        ------
        ValueError
            If a per-robot limit was given for a different number of robots.
        """
        if isinstance(self.max_speed, tuple):
            if len(self.max_speed) != num_robots:
                raise ValueError(
                    f"max_speed has {len(self.max_speed)} entries but the call has "
                    f"{num_robots} robots"
                )
            return np.array(self.max_speed, dtype=np.float64)
        return np.full(num_robots, float(self.max_speed))


@dataclass(frozen=True)
class SolverSettings:
    """Numerical settings of the QP solve, the pair screening and the fallbacks.

    Attributes
    ----------
    eps_abs, eps_rel : float
        OSQP absolute / relative termination tolerances (row units).  With polishing the
        answer is exact to about 1e-9; without, its error is of order ``eps``.
    max_iter : int
        OSQP iteration cap per solve (a capped solve goes to the fallback).
    polish : bool
        Run OSQP's polishing step (active-set refinement) after ADMM.
    check_termination : int
        OSQP checks convergence every this many iterations (small helps warm starts).
    time_limit : float or None
        Optional OSQP wall-time cap per solve [s].
    prune_pairs : bool
        Leave out pairs that provably cannot bind (see ``safety.pairs``).  ``False`` keeps
        all N(N-1)/2 pair rows and one sparsity pattern per robot count.
    screen_margin : float
        Hysteresis [m] of the pair screening: when the kept set must grow, pairs up to this
        much farther than the binding threshold are included too, so that the workspace is
        rebuilt rarely.
    feasibility_tol : float
        Largest row violation (row units) an answer may have to be accepted; otherwise the
        fallback runs.
    slack_penalty : float
        Weight ``rho`` of the relaxed fallback problem ``||v - v_nominal||^2 + rho ||s||^2``
        (dimensionless relative to the velocity cost).
    active_tol : float
        A row counts as active in the report when its multiplier exceeds this.
    refine_solver : str or None
        Exact qpsolvers backend used when OSQP's polishing fails (``"daqp"``; None, or a
        solver that is not installed, resumes OSQP with tighter tolerances instead).
    solver_options : Mapping
        Extra keyword arguments for the backend: OSQP settings (``rho``, ``alpha``, ...) for
        ``"osqp"``, solver options for a qpsolvers backend.
    active_set : bool
        Before calling the solver, try the previous call's active set (one small dense
        solve, accepted only with a KKT certificate, :mod:`safety.active_set`), and polish
        the solver's answer on its own active set the same way: in closed loops most calls
        then need no iterative solve (the rps drop-ins and the closed loop's barrier turn
        it on).  For N <= 30 this runs on the whole QP held dense, wheel rows included
        (:mod:`safety.shortcut`: the nominal, the previous active set, an updated guess,
        daqp's active set, all certified) before the engine and its backend are asked.
        ``False`` (default) always runs the backend and returns its answer as is, bit for
        bit as before.
    work_limit : float or None
        Deterministic cap on the solver work of one call, in nonzero-iterations (see
        :mod:`safety.budget`): OSQP solves are cut short and dense solves (daqp) skipped when
        the call's work would exceed it; the exact QP may use 70 % of it.  The default
        keeps one call at N = 100 under about 50 ms in any configuration (jams included,
        ``benchmarks/bench_safety_worst.py``) and never binds in sparse crowds of N <= 50.
        None removes the cap (then a jam of 100 robots can take seconds).  Sparse
        qpsolvers backends (clarabel, proxqp, ...) are not metered.
    separable : bool
        With the octagon speed rows, before the solver runs (and after a feasible nominal),
        try the QP without its pair rows: it separates robot by robot into projecting each
        robot's nominal onto a small convex polygon (its axis, octagon and wheel rows),
        solved exactly (:func:`safety.polygon.polygon_projection`).  The answer is accepted
        only if it satisfies every kept pair row (measured, no tolerance) and every other
        row within ``feasibility_tol``; it is then the exact optimum (feasible for the full
        QP and optimal for a relaxation of it), reported as ``shortcut="separable"``.
        Otherwise the solver runs as before.  ``True`` changes answers only within the
        solver's tolerance (the exact optimum instead of the solver's bits).  ``False``
        (default) always asks the solver when the nominal is infeasible, bit for bit as
        before: in the 5v1 closed loop the path answered about half of the calls, only
        1.06x faster there than the warm OSQP solve it replaces, and the failed attempts
        made the filter 0.80x overall (docs/safety.md).
    """

    eps_abs: float = 1e-5
    eps_rel: float = 1e-5
    max_iter: int = 4000
    polish: bool = True
    check_termination: int = 5
    time_limit: float | None = None
    prune_pairs: bool = True
    screen_margin: float = 0.05
    feasibility_tol: float = 1e-6
    slack_penalty: float = 1e6
    active_tol: float = 1e-9
    refine_solver: str | None = "daqp"
    solver_options: Mapping[str, Any] = field(default_factory=dict)
    active_set: bool = False
    work_limit: float | None = 6e6
    separable: bool = False

    def __post_init__(self) -> None:
        check_instance(self.separable, bool, "separable", optional=False)
        for name in ("eps_abs", "eps_rel", "feasibility_tol", "slack_penalty", "active_tol"):
            object.__setattr__(self, name, check_real(getattr(self, name), name))
        object.__setattr__(
            self,
            "screen_margin",
            check_real(self.screen_margin, "screen_margin", strict=False),
        )
        for name in ("max_iter", "check_termination"):
            object.__setattr__(self, name, check_integer(getattr(self, name), name, minimum=1))
        if self.time_limit is not None:
            object.__setattr__(self, "time_limit", check_real(self.time_limit, "time_limit"))
        check_instance(self.refine_solver, str, "refine_solver")
        if self.refine_solver not in qpsolvers.available_solvers:  # documented: not installed
            object.__setattr__(self, "refine_solver", None)
        check_instance(self.solver_options, Mapping, "solver_options", optional=False)
        if self.work_limit is not None:
            object.__setattr__(self, "work_limit", check_real(self.work_limit, "work_limit"))


@dataclass(frozen=True)
class WheelLimits:
    """Differential-drive wheel model whose wheel-speed limits become hard QP rows.

    A unicycle command ``(v, omega)`` drives the wheels at

        phi_L = (2 v - L omega) / (2 r),   phi_R = (2 v + L omega) / (2 r)   [rad/s],

    and the robot can execute it only if ``|phi_L| <= phi_max`` and ``|phi_R| <= phi_max``:
    a diamond in the ``(v, omega)`` plane with vertices ``v = +-r phi_max`` and
    ``omega = +-2 r phi_max / L``.  The defaults are the Robotarium v2 GRITSBot
    (:mod:`safety.constants`, from rps V2.0.0); v1 used ``base_length = 0.105``.

    Attributes
    ----------
    wheel_radius : float
        ``r``, the wheel radius [m].
    base_length : float
        ``L``, the distance between the wheels [m].
    max_wheel_speed : float
        ``phi_max``, the largest wheel speed the robot accepts [rad/s].
    """

    wheel_radius: float = WHEEL_RADIUS
    base_length: float = BASE_LENGTH
    max_wheel_speed: float = MAX_WHEEL_SPEED

    def __post_init__(self) -> None:
        for name in ("wheel_radius", "base_length", "max_wheel_speed"):
            object.__setattr__(self, name, check_real(getattr(self, name), name))

    @property
    def max_linear_speed(self) -> float:
        """Largest ``|v|`` [m/s] the wheels allow (at ``omega = 0``): ``r phi_max``."""
        return self.wheel_radius * self.max_wheel_speed

    @property
    def max_angular_speed(self) -> float:
        """Largest ``|omega|`` [rad/s] the wheels allow (at ``v = 0``): ``2 r phi_max / L``."""
        return 2.0 * self.wheel_radius * self.max_wheel_speed / self.base_length
