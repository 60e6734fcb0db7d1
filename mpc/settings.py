"""Settings of the tracking MPC: horizon, limits, wheels, cost weights, solver.

All settings are frozen dataclasses validated in ``__post_init__`` (:mod:`mpc._validation`);
a bad value raises :class:`ValueError` naming the field, what was expected and what was got.

The defaults are the Robotarium's GRITSBot (:mod:`mpc.constants`): control period
0.033 s, |v| <= 0.2 m/s, |omega| <= 3.636 rad/s, wheel radius 0.016 m, base length 0.11 m,
wheel speed <= 12.5 rad/s.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

import casadi

from mpc._validation import (
    check_bool,
    check_choice,
    check_instance,
    check_integer,
    check_real,
)
from mpc.constants import (
    BASE_LENGTH,
    DT,
    MAX_ANGULAR_SPEED,
    MAX_LINEAR_SPEED,
    MAX_WHEEL_SPEED,
    WHEEL_RADIUS,
)

__all__ = ["CostWeights", "MPCSettings", "WheelLimits"]

Discretization = Literal["exact", "rk4", "euler"]
_DISCRETIZATIONS = ("exact", "rk4", "euler")


@dataclass(frozen=True)
class WheelLimits:
    """Differential-drive wheel model whose wheel-speed limits become input constraints.

    A unicycle input ``(v, omega)`` drives the wheels at
    ``phi_L, phi_R = (2 v -+ L omega) / (2 r)`` [rad/s]; the MPC keeps
    ``|2 v +- L omega| <= 2 r phi_max`` (both wheels within ``phi_max``), a diamond in the
    ``(v, omega)`` plane with vertices ``v = +-r phi_max`` and ``omega = +-2 r phi_max / L``.
    Same fields and defaults as :class:`safety.WheelLimits` (``mpc`` stands alone, so it has
    its own copy; tested equal).

    Attributes
    ----------
    wheel_radius : float
        ``r`` [m].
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
            value = check_real(getattr(self, name), f"WheelLimits.{name}")
            object.__setattr__(self, name, value)

    @property
    def max_linear_speed(self) -> float:
        """Largest ``|v|`` the wheels allow (at ``omega = 0``), ``r phi_max`` [m/s]."""
        return self.wheel_radius * self.max_wheel_speed

    @property
    def max_angular_speed(self) -> float:
        """Largest ``|omega|`` the wheels allow (at ``v = 0``), ``2 r phi_max / L`` [rad/s]."""
        return 2.0 * self.wheel_radius * self.max_wheel_speed / self.base_length


@dataclass(frozen=True)
class CostWeights:
    """Weights of the least-squares tracking cost (all per prediction step).

    The stage cost at step k (states k = 1..N-1, inputs k = 0..N-1) is::

        position * |d_k|^2                                  d_k = r_k - p_k
      + heading  * |d_k|^2 (1 - cos phi_k) * fade(|d_k|)    (unicycle only)
      + speed * v_k^2 + turn * omega_k^2                    (SI: speed * |u_k|^2)
      + speed_rate * (v_k - v_{k-1})^2 + turn_rate * (omega_k - omega_{k-1})^2
      + reverse * min(v_k, 0)^2                             (unicycle only)

    where p_k is the predicted position, r_k the reference, phi_k the angle between the
    heading and the bearing to r_k, fade(s) = s^2 / (s^2 + heading_fade^2) switches the
    heading term off within ``heading_fade`` of the reference (no spinning in place at the
    goal) and u_{-1} is the input returned at the previous call for that robot.  The
    terminal cost is the discrete LQR cost-to-go (see :mod:`mpc.terminal`) times
    ``terminal`` plus the heading term at step N.

    Attributes
    ----------
    position : float
        Position error weight (> 0) [1/m^2].
    heading : float
        Bearing-alignment weight (unicycle only; makes the robot turn towards a target
        behind it instead of reversing to it; 0 disables it) [1/m^2].
    heading_fade : float
        Distance to the reference below which the heading term fades out (> 0) [m].
    speed : float
        Effort weight on the linear speed (> 0) [s^2/m^2].
    turn : float
        Effort weight on the turn rate (> 0; unicycle only) [s^2/rad^2].
    speed_rate : float
        Weight on the change of linear speed between steps [s^2/m^2].
    turn_rate : float
        Weight on the change of turn rate between steps (unicycle only) [s^2/rad^2].
    reverse : float
        Extra weight on backward speed (unicycle only) [s^2/m^2].
    terminal : float
        Scale of the DARE terminal cost (1 = the LQR cost-to-go).
    """

    position: float = 3.0
    heading: float = 30.0
    heading_fade: float = 0.05
    speed: float = 0.1
    turn: float = 0.005
    speed_rate: float = 0.05
    turn_rate: float = 0.002
    reverse: float = 10.0
    terminal: float = 1.0

    def __post_init__(self) -> None:
        positive = ("position", "heading_fade", "speed", "turn")
        for name in (*positive, "heading", "speed_rate", "turn_rate", "reverse", "terminal"):
            value = check_real(getattr(self, name), f"CostWeights.{name}", strict=name in positive)
            object.__setattr__(self, name, value)


@dataclass(frozen=True)
class MPCSettings:
    """Horizon, limits, weights and solver of one compiled tracking MPC.

    The optimal control problem is built once from these settings; only the state,
    the reference and the speed limits change from call to call.

    Attributes
    ----------
    horizon : int
        Number of prediction steps N (>= 1).
    dt : float
        Step length (the Robotarium control period 0.033 s) [s].
    max_speed : float
        Largest linear speed; a call may lower it per robot (never raise it).  For the
        single integrator it bounds the speed |u| [m/s].
    max_angular_speed : float
        Largest turn rate (unicycle): 2 max_speed / diameter = 0.4 / 0.11 = 3.636..., which
        is also where the wheel polytope's vertex lies.  A call may lower it per robot
        [rad/s].
    wheel_limits : WheelLimits or None
        The wheel model whose polytope |2 v +- L omega| <= 2 r phi_max is imposed
        (unicycle), so that no command is thresholded by the simulator; None: no wheel
        rows.  Default: the Robotarium's wheels, ``WheelLimits()``.
    weights : CostWeights
        Cost weights.
    discretization : {"exact", "rk4", "euler"}
        Discretisation of the continuous model at ``dt``: ``"exact"`` integrates the
        unicycle exactly for inputs held constant over a step (a degree-4 Taylor sinc,
        relative error < 1e-10 for |omega dt| <= 0.12 rad), ``"rk4"`` one Runge-Kutta-4
        step, ``"euler"`` forward Euler as the Robotarium simulator steps.  Irrelevant
        for the single integrator (all three coincide).
    nominal_speed : float or None
        Forward speed of the straight-line motion about which the unicycle is
        linearised for the terminal cost (> 0); None means ``max_speed / 2`` [m/s].
    speed_polygon_sides : int
        The single integrator's speed disc |u| <= max_speed is replaced by the inscribed
        regular polygon with this many sides (even, >= 4); it loses at most a factor
        cos(pi / sides) of speed in the worst direction.
    solver : str
        CasADi ``nlpsol`` plugin.  ``"sqpmethod"`` (default) gets the Gauss-Newton
        Hessian of the least-squares cost; other plugins (e.g. ``"ipopt"``) use their
        own Hessian handling.
    qp_solver : str
        CasADi ``conic`` plugin used by ``sqpmethod`` (default ``"daqp"``).
    max_iter : int
        Largest number of SQP iterations per solve.  ``max_iter=1`` is the real-time
        iteration scheme (see :meth:`real_time`): one Gauss-Newton step per call from
        the shifted previous plan; a plan that is not yet stationary is reported as
        ``ITERATION_LIMIT``, and one that would cost more than the shifted plan is
        replaced by it (``FALLBACK_SHIFTED``).
    line_search : int
        Largest number of backtracking steps (each halves the step) of ``sqpmethod``'s
        line search; 0 (default) takes full Gauss-Newton steps.  The real-time iteration
        needs some: a first step after a jump of the reference often overshoots.
    tolerance : float
        Stationarity / feasibility tolerance of the solver (cost per unit input); a
        returned plan whose stationarity residual |grad L|_inf exceeds
        ``10 * tolerance`` is reported as not converged.
    dense_hessian : bool
        Form the state-residual block of the Gauss-Newton Hessian J^T J as a dense BLAS
        product (CasADi >= 3.8; about 1.4x faster Hessians at horizon 20, interpreted
        only: compiled code keeps the sparse product).  It sums J^T J in another order,
        so plans differ from the default by rounding, which the solver tolerance can
        amplify in the weakly determined last inputs of the horizon; the default (False)
        sums exactly as earlier versions did.
    qp_warm_start : bool
        Compiled solver with DAQP only (``codegen=True``, ``qp_solver="daqp"``; ignored
        otherwise): start each QP from the working set of the multipliers ``sqpmethod``
        passes it (the previous iteration's, or the shifted warm start's), instead of
        CasADi's empty working set (a patch of the generated C, :mod:`mpc._csource`).  The
        QPs and their optima are the same, the active-set path is shorter, so plans differ
        from the interpreted solver's by rounding (tested to 1e-9 on the inputs); see
        ``docs/mpc.md`` for the measured speed.
    solver_options : Mapping
        Extra ``nlpsol`` options, merged over the defaults.
    threads : int
        Threads for batched solves; 1 (default) means serial evaluation, which is best
        when episodes already run in parallel.  Interpreted, CasADi's
        ``Function.map(..., "thread", threads)``; with ``codegen``, the batch's robots are
        split into ``threads`` row blocks, each solved by its own loaded copy of the
        compiled library in its own thread (:mod:`mpc.threads`: one loaded library must
        not run in two threads, its memory is static).  Same answers to the last bit.
    codegen : bool
        Generate C code for the solver with CasADi, compile it with the system C
        compiler and load it (cached on disk by a hash of the generated source; the first
        build takes seconds, see ``docs/mpc.md``).  Off by default: nothing is compiled unless
        asked.
    codegen_dir : str or None
        Cache directory for compiled solvers; None means ``$MPC_CODEGEN_DIR`` or
        ``~/.cache/mpc-codegen``.
    """

    horizon: int = 20
    dt: float = DT
    max_speed: float = MAX_LINEAR_SPEED
    max_angular_speed: float = MAX_ANGULAR_SPEED
    wheel_limits: WheelLimits | None = field(default_factory=WheelLimits)
    weights: CostWeights = field(default_factory=CostWeights)
    discretization: Discretization = "exact"
    nominal_speed: float | None = None
    speed_polygon_sides: int = 16
    solver: str = "sqpmethod"
    qp_solver: str = "daqp"
    max_iter: int = 20
    line_search: int = 0
    tolerance: float = 1e-3
    dense_hessian: bool = False
    qp_warm_start: bool = False
    solver_options: Mapping[str, Any] = field(default_factory=dict)
    threads: int = 1
    codegen: bool = False
    codegen_dir: str | None = None

    def __post_init__(self) -> None:
        owner = "MPCSettings"
        minimum = {"horizon": 1, "max_iter": 1, "threads": 1, "line_search": 0}
        for name, least in minimum.items():
            value = check_integer(getattr(self, name), f"{owner}.{name}", minimum=least)
            object.__setattr__(self, name, value)
        sides = self.speed_polygon_sides
        if check_integer(sides, f"{owner}.speed_polygon_sides", minimum=4) % 2:
            raise ValueError(f"{owner}.speed_polygon_sides must be even and >= 4, got {sides!r}")
        object.__setattr__(self, "speed_polygon_sides", int(sides))
        for name in ("dt", "max_speed", "max_angular_speed", "tolerance"):
            object.__setattr__(self, name, check_real(getattr(self, name), f"{owner}.{name}"))
        if self.nominal_speed is not None:
            speed = check_real(self.nominal_speed, f"{owner}.nominal_speed")
            object.__setattr__(self, "nominal_speed", speed)
        if self.wheel_limits is not None:
            check_instance(self.wheel_limits, WheelLimits, f"{owner}.wheel_limits")
        check_instance(self.weights, CostWeights, f"{owner}.weights")
        check_choice(self.discretization, f"{owner}.discretization", _DISCRETIZATIONS)
        if not isinstance(self.solver, str) or not casadi.has_nlpsol(self.solver):
            raise ValueError(
                f"{owner}.solver must be an available CasADi nlpsol plugin "
                f"(e.g. 'sqpmethod', 'ipopt'), got {self.solver!r}"
            )
        if not isinstance(self.qp_solver, str) or not casadi.has_conic(self.qp_solver):
            raise ValueError(
                f"{owner}.qp_solver must be an available CasADi conic plugin "
                f"(e.g. 'daqp', 'qpoases', 'osqp'), got {self.qp_solver!r}"
            )
        check_instance(self.solver_options, Mapping, f"{owner}.solver_options")
        for name in ("codegen", "dense_hessian", "qp_warm_start"):
            check_bool(getattr(self, name), f"{owner}.{name}")
        if self.codegen_dir is not None and not isinstance(self.codegen_dir, str):
            raise ValueError(f"{owner}.codegen_dir must be a str or None, got {self.codegen_dir!r}")
        # Freeze the options mapping (a copy, so later edits of the caller's dict are moot).
        object.__setattr__(self, "solver_options", dict(self.solver_options))

    @classmethod
    def real_time(cls, **overrides: Any) -> MPCSettings:
        """Return settings of the real-time iteration scheme (RTI).

        One Gauss-Newton SQP step per call (``max_iter=1``) from the shifted previous
        plan, shortened by up to 8 halvings when the full step would raise the cost
        (``line_search=8``).  In closed loop it tracks as the converged solve does at
        about 60 % of its time (see ``docs/mpc.md``); statuses stay honest:
        ``ITERATION_LIMIT`` when the plan is not yet stationary.

        Parameters
        ----------
        **overrides
            Any other :class:`MPCSettings` fields (e.g. ``horizon``, ``codegen``).
        """
        fields: dict[str, Any] = {"max_iter": 1, "line_search": 8}
        fields.update(overrides)
        return cls(**fields)

    @property
    def linearization_speed(self) -> float:
        """Speed of the terminal-cost linearisation (``nominal_speed`` or max_speed / 2) [m/s]."""
        return self.nominal_speed if self.nominal_speed is not None else 0.5 * self.max_speed
