"""Settings of the tracking MPC: horizon, limits, cost weights, solver.

All settings are frozen dataclasses validated in ``__post_init__``; a bad value raises
:class:`ValueError` naming the field, what was expected and what was got.

Robotarium defaults (``../shared/REFERENCE.md`` section 1): control period 0.033 s,
|v| <= 0.2 m/s, |omega| <= 3.636 rad/s, wheel radius 0.016 m, base length 0.11 m,
wheel speed <= 12.5 rad/s.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

import casadi

__all__ = ["CostWeights", "MPCSettings"]

Discretization = Literal["exact", "rk4", "euler"]
_DISCRETIZATIONS = ("exact", "rk4", "euler")


def _check_nonnegative(owner: str, name: str, value: float) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{owner}.{name} must be a real number, got {value!r}")
    if not math.isfinite(value) or value < 0.0:
        raise ValueError(f"{owner}.{name} must be finite and >= 0, got {value!r}")


def _check_positive(owner: str, name: str, value: float) -> None:
    _check_nonnegative(owner, name, value)
    if value <= 0.0:
        raise ValueError(f"{owner}.{name} must be > 0, got {value!r}")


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
        Position error weight, 1/m^2 (> 0).
    heading : float
        Bearing-alignment weight, 1/m^2 (unicycle only; makes the robot turn towards a
        target behind it instead of reversing to it).  0 disables it.
    heading_fade : float
        Distance to the reference below which the heading term fades out, m (> 0).
    speed : float
        Effort weight on the linear speed, s^2/m^2 (> 0).
    turn : float
        Effort weight on the turn rate, s^2/rad^2 (> 0; unicycle only).
    speed_rate : float
        Weight on the change of linear speed between steps, s^2/m^2.
    turn_rate : float
        Weight on the change of turn rate between steps, s^2/rad^2 (unicycle only).
    reverse : float
        Extra weight on backward speed, s^2/m^2 (unicycle only).
    terminal : float
        Dimensionless scale of the DARE terminal cost (1 = the LQR cost-to-go).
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
        for name in (
            "position",
            "heading",
            "speed",
            "turn",
            "speed_rate",
            "turn_rate",
            "reverse",
            "terminal",
        ):
            _check_nonnegative("CostWeights", name, getattr(self, name))
        _check_positive("CostWeights", "heading_fade", self.heading_fade)
        _check_positive("CostWeights", "position", self.position)
        _check_positive("CostWeights", "speed", self.speed)
        _check_positive("CostWeights", "turn", self.turn)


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
        Step length, s (the Robotarium control period 0.033 s).
    v_max : float
        Largest linear speed, m/s.  A call may lower it per robot (never raise it).
        For the single integrator it bounds the speed |u|.
    omega_max : float
        Largest turn rate, rad/s (unicycle): 2 v_max / diameter = 0.4 / 0.11 = 3.636...
        rad/s, which is also where the wheel polytope's vertex lies.  A call may lower it
        per robot.
    wheel_limits : bool
        Also impose the Robotarium wheel-speed polytope |2 v +- L omega| <= 2 r phi_max
        (unicycle), so that no command is thresholded by the simulator.
    wheel_radius : float
        Wheel radius r, m.
    base_length : float
        Distance between the wheels L, m.
    wheel_speed_max : float
        Largest wheel speed phi_max, rad/s.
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
        linearised for the terminal cost, m/s (> 0); None means ``v_max / 2``.
    speed_polygon_sides : int
        The single integrator's speed disc |u| <= v_max is replaced by the inscribed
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
        Stationarity / feasibility tolerance of the solver (dimensionless cost per unit
        input); a returned plan whose stationarity residual |grad L|_inf exceeds
        ``10 * tolerance`` is reported as not converged.
    dense_hessian : bool
        Form the state-residual block of the Gauss-Newton Hessian J^T J as a dense BLAS
        product (CasADi >= 3.8; about 1.4x faster Hessians at horizon 20, interpreted
        only: compiled code keeps the sparse product).  It sums J^T J in another order,
        so plans differ from the default by rounding, which the solver tolerance can
        amplify in the weakly determined last inputs of the horizon; the default (False)
        sums exactly as earlier versions did.
    solver_options : Mapping
        Extra ``nlpsol`` options, merged over the defaults.
    threads : int
        Threads for batched solves (``Function.map(..., "thread", threads)``); 1 means
        serial evaluation, which is best when episodes already run in parallel.
    codegen : bool
        Generate C code for the solver with CasADi, compile it with the system C
        compiler and load it (cached on disk by a hash of these settings; the first
        build takes 10-60 s).  Off by default: nothing is compiled unless asked.
    codegen_dir : str or None
        Cache directory for compiled solvers; None means ``$MPC_CODEGEN_DIR`` or
        ``~/.cache/mpc-codegen``.
    """

    horizon: int = 20
    dt: float = 0.033
    v_max: float = 0.2
    omega_max: float = 2.0 * 0.2 / 0.11  # 2 v_max / diameter = 3.636 rad/s
    wheel_limits: bool = True
    wheel_radius: float = 0.016
    base_length: float = 0.11
    wheel_speed_max: float = 12.5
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
    solver_options: Mapping[str, Any] = field(default_factory=dict)
    threads: int = 1
    codegen: bool = False
    codegen_dir: str | None = None

    def __post_init__(self) -> None:
        owner = "MPCSettings"
        for name in ("horizon", "max_iter", "threads", "speed_polygon_sides"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"{owner}.{name} must be an integer >= 1, got {value!r}")
        steps = self.line_search
        if isinstance(steps, bool) or not isinstance(steps, int) or steps < 0:
            raise ValueError(f"{owner}.line_search must be an integer >= 0, got {steps!r}")
        if self.speed_polygon_sides < 4 or self.speed_polygon_sides % 2:
            raise ValueError(
                f"{owner}.speed_polygon_sides must be even and >= 4, "
                f"got {self.speed_polygon_sides!r}"
            )
        for name in (
            "dt",
            "v_max",
            "omega_max",
            "wheel_radius",
            "base_length",
            "wheel_speed_max",
            "tolerance",
        ):
            _check_positive(owner, name, getattr(self, name))
        if self.nominal_speed is not None:
            _check_positive(owner, "nominal_speed", self.nominal_speed)
        if not isinstance(self.weights, CostWeights):
            raise ValueError(
                f"{owner}.weights must be a CostWeights, got {type(self.weights).__name__}"
            )
        if self.discretization not in _DISCRETIZATIONS:
            raise ValueError(
                f"{owner}.discretization must be one of {_DISCRETIZATIONS}, "
                f"got {self.discretization!r}"
            )
        if not isinstance(self.solver, str) or not casadi.has_nlpsol(self.solver):
            raise ValueError(
                f"{owner}.solver must name an available CasADi nlpsol plugin "
                f"(e.g. 'sqpmethod', 'ipopt'), got {self.solver!r}"
            )
        if not isinstance(self.qp_solver, str) or not casadi.has_conic(self.qp_solver):
            raise ValueError(
                f"{owner}.qp_solver must name an available CasADi conic plugin "
                f"(e.g. 'daqp', 'qpoases', 'osqp'), got {self.qp_solver!r}"
            )
        if not isinstance(self.solver_options, Mapping):
            raise ValueError(
                f"{owner}.solver_options must be a mapping, "
                f"got {type(self.solver_options).__name__}"
            )
        for name in ("wheel_limits", "codegen", "dense_hessian"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"{owner}.{name} must be bool, got {getattr(self, name)!r}")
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
        about 60 % of its time (see ``docs/readme/mpc.md``); statuses stay honest:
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
    def wheel_speed_cap(self) -> float:
        """Largest |v| allowed by the wheel polytope, r * phi_max, m/s."""
        return self.wheel_radius * self.wheel_speed_max

    @property
    def wheel_turn_cap(self) -> float:
        """Largest |omega| allowed by the wheel polytope, 2 r phi_max / L, rad/s."""
        return 2.0 * self.wheel_radius * self.wheel_speed_max / self.base_length

    @property
    def linearization_speed(self) -> float:
        """Speed of the terminal-cost linearisation, m/s (``nominal_speed`` or v_max/2)."""
        return self.nominal_speed if self.nominal_speed is not None else 0.5 * self.v_max
