"""The tracking MPC facade: ``solve`` one robot, ``solve_many`` a batch, warm starts per id."""

from __future__ import annotations

import time
from collections.abc import Hashable, Sequence
from dataclasses import dataclass
from typing import ClassVar

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from mpc.models import RobotModel, SingleIntegratorModel, UnicycleModel
from mpc.reference import Reference, as_reference
from mpc.settings import MPCSettings
from mpc.solution import MPCSolution, SolveStatus
from mpc.terminal import single_integrator_terminal_cost, unicycle_terminal_cost
from mpc.transcription import Transcription, transcribe

__all__ = ["SingleIntegratorMPC", "TrackingMPC", "UnicycleMPC"]

FloatArray = NDArray[np.float64]
_BOUND_SLACK = 1e-7  # absolute slack when checking solver output against the bounds


@dataclass
class _WarmStart:
    """Last plan of one robot: inputs (nu, N), multipliers, last applied input."""

    inputs: FloatArray
    lam_x: FloatArray
    lam_g: FloatArray
    last_input: FloatArray


class TrackingMPC:
    """Model-predictive position tracking for a robot model (base class).

    The optimal control problem is transcribed and handed to CasADi once, in the
    constructor; a call only fills in numbers.  Warm starts are kept per robot id.
    Use :class:`UnicycleMPC` or :class:`SingleIntegratorMPC`.

    Parameters
    ----------
    settings : MPCSettings, optional
        Horizon, limits, weights and solver; defaults to ``MPCSettings()``.
    """

    model_class: ClassVar[type[RobotModel]]

    def __init__(self, settings: MPCSettings | None = None) -> None:
        self.settings = settings if settings is not None else MPCSettings()
        if not isinstance(self.settings, MPCSettings):
            raise ValueError(f"settings must be an MPCSettings, got {type(self.settings).__name__}")
        self.model = self.model_class(self.settings)
        self.terminal_cost: FloatArray = self._terminal_cost()
        self._problem: Transcription = transcribe(self.model, self.settings, self.terminal_cost)
        self._solver: ca.Function = self._problem.solver
        self._post: ca.Function = self._problem.post
        self._fused: ca.Function = self._problem.fused
        self._reports_iterations = True
        if self.settings.codegen:
            from mpc.codegen import compiled_function

            self._fused = compiled_function(self._fused, self.settings, type(self).__name__)
            self._reports_iterations = False
        self._maps: dict[int, ca.Function] = {}
        self._warm: dict[Hashable, _WarmStart] = {}
        n, nu = self.settings.horizon, self.model.nu
        self._n_rows_stage = self.model.constraint_matrix().shape[0]
        self._dims = (n, nu, self.model.nx)

    def _terminal_cost(self) -> FloatArray:
        raise NotImplementedError

    # ------------------------------------------------------------------ public API
    @property
    def horizon(self) -> int:
        """Number of prediction steps N."""
        return self.settings.horizon

    @property
    def warm_ids(self) -> frozenset[Hashable]:
        """Robot ids that currently have a warm start."""
        return frozenset(self._warm)

    def reset(self, ids: Hashable | Sequence[Hashable] | None = None) -> None:
        """Drop warm starts (and the remembered previous input) of ``ids``; None drops all.

        Parameters
        ----------
        ids : hashable or sequence of hashables, optional
            Robot id(s) to forget (a list or tuple is a sequence of ids; a string is one
            id).  Unknown ids are ignored.
        """
        if ids is None:
            self._warm.clear()
            return
        if isinstance(ids, (str, bytes)) or not isinstance(ids, Sequence):
            ids = [ids]
        for robot in ids:
            self._warm.pop(robot, None)

    def solve(
        self,
        state: ArrayLike,
        reference: Reference | ArrayLike,
        v_max: float | None = None,
        omega_max: float | None = None,
        robot_id: Hashable = 0,
    ) -> MPCSolution:
        """Plan for one robot.

        Parameters
        ----------
        state : array_like
            Measured state, shape (nx,): (x m, y m, theta rad) or (x m, y m).
        reference : Reference or array_like
            What to track; a plain length-2 array is a fixed point (m).
        v_max : float, optional
            Speed limit for this call, m/s, in [0, settings.v_max]; None = settings.v_max.
        omega_max : float, optional
            Turn-rate limit for this call, rad/s, in [0, settings.omega_max] (unicycle);
            None = settings.omega_max.
        robot_id : hashable
            Key of this robot's warm start.

        Returns
        -------
        MPCSolution
            The plan; ``iterations`` is reported unless the solver is compiled.

        Raises
        ------
        ValueError
            On a state of the wrong shape or non-finite, a bad reference or limit.
        """
        nx = self.model.nx
        x = np.asarray(state, dtype=float)
        if x.shape != (nx,):
            raise ValueError(f"state must have shape ({nx},), got shape {x.shape}")
        return self._solve(x[:, None], [reference], [robot_id], v_max, omega_max, batched=False)[0]

    def solve_many(
        self,
        states: ArrayLike,
        references: Sequence[Reference | ArrayLike],
        ids: Sequence[Hashable] | None = None,
        v_max: float | ArrayLike | None = None,
        omega_max: float | ArrayLike | None = None,
    ) -> list[MPCSolution]:
        """Plan for M robots in one batched solver call (``casadi.Function.map``).

        Each robot's problem is independent; the answers equal a loop of :meth:`solve`
        with the same ids.  Each robot is warm-started from its own previous plan.

        Parameters
        ----------
        states : array_like
            Measured states, shape (nx, M), one column per robot.
        references : sequence of Reference or array_like
            M references (plain length-2 arrays are fixed points, m).
        ids : sequence of hashables, optional
            M distinct robot ids keying the warm starts; default 0..M-1.
        v_max : float or array_like, optional
            Speed limit(s) for this call, m/s: None (settings.v_max), one value, or M values,
            each in [0, settings.v_max].
        omega_max : float or array_like, optional
            Turn-rate limit(s) for this call, rad/s, like ``v_max``.

        Returns
        -------
        list of MPCSolution
            One plan per robot, in order; ``iterations`` is None (not reported by CasADi
            for mapped solves) and ``solve_time`` is the batch time divided by M.

        Raises
        ------
        ValueError
            On inputs of the wrong shape, non-finite values, duplicate ids or bad limits.
        """
        nx = self.model.nx
        x = np.asarray(states, dtype=float)
        if x.ndim != 2 or x.shape[0] != nx or x.shape[1] < 1:
            raise ValueError(f"states must have shape ({nx}, M) with M >= 1, got shape {x.shape}")
        m = x.shape[1]
        if isinstance(references, (Reference, np.ndarray)) or len(references) != m:
            raise ValueError(f"references must be a sequence of {m} references (one per column)")
        if ids is None:
            ids = list(range(m))
        else:
            ids = list(ids)
            if len(ids) != m:
                raise ValueError(f"ids must have {m} entries, got {len(ids)}")
            if len(set(ids)) != m:
                raise ValueError(f"ids must be distinct, got {ids!r}")
        return self._solve(x, list(references), ids, v_max, omega_max, batched=True)

    # ------------------------------------------------------------------ internals
    def _limits(self, value: float | ArrayLike | None, cap: float, m: int, name: str) -> FloatArray:
        if value is None:
            return np.full(m, cap)
        array = np.asarray(value, dtype=float)
        if array.ndim == 0:
            array = np.full(m, float(array))
        if array.shape != (m,):
            raise ValueError(
                f"{name} must be None, a scalar or {m} values, got shape {array.shape}"
            )
        if not np.all(np.isfinite(array)) or np.any(array < 0.0) or np.any(array > cap):
            raise ValueError(f"{name} must be finite and in [0, {cap}], got {array!r}")
        return array

    def _fused_map(self, m: int) -> ca.Function:
        if m not in self._maps:
            threads = min(self.settings.threads, m)
            if threads > 1:
                self._maps[m] = self._fused.map(m, "thread", threads)
            else:
                self._maps[m] = self._fused.map(m)
        return self._maps[m]

    def _guess(
        self,
        x0: FloatArray,
        refs: FloatArray,
        warm: list[_WarmStart | None],
        v_lim: FloatArray,
        w_lim: FloatArray,
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """Return initial inputs (nu, N, M), multipliers and previous inputs of a batch."""
        n, nu, _ = self._dims
        m = x0.shape[1]
        guess = np.empty((nu, n, m))
        lam_x = np.zeros((nu * n, m))
        lam_g = np.zeros((self._problem.n_rows, m))
        u_prev = np.zeros((nu, m))
        rows = self._n_rows_stage
        cold = [j for j, entry in enumerate(warm) if entry is None]
        if cold:
            guess[:, :, cold] = self.model.initial_guess(
                x0[:, cold], refs[:, :, cold], v_lim[cold], w_lim[cold]
            )
        for j, entry in enumerate(warm):
            if entry is not None:  # shift by one step, repeat the last input
                guess[:, :-1, j] = entry.inputs[:, 1:]
                guess[:, -1, j] = entry.inputs[:, -1]
                lam_x[:-nu, j] = entry.lam_x[nu:]
                if rows:
                    lam_g[:-rows, j] = entry.lam_g[rows:]
                u_prev[:, j] = entry.last_input
        return guess, lam_x, lam_g, u_prev

    def _solve(
        self,
        x0: FloatArray,
        references: list[Reference | ArrayLike],
        ids: list[Hashable],
        v_max: float | ArrayLike | None,
        omega_max: float | ArrayLike | None,
        batched: bool,
    ) -> list[MPCSolution]:
        settings, model = self.settings, self.model
        n, nu, _ = self._dims
        m = x0.shape[1]
        if not np.all(np.isfinite(x0)):
            raise ValueError(f"state(s) must be finite, got {x0!r}")
        v_lim = self._limits(v_max, settings.v_max, m, "v_max")
        w_lim = self._limits(omega_max, settings.omega_max, m, "omega_max")
        refs = np.empty((2, n + 1, m))
        for j, reference in enumerate(references):
            refs[:, :, j] = as_reference(reference, f"references[{j}]").positions(n, settings.dt)

        bounds = model.input_bounds(v_lim, w_lim)
        warm = [self._warm.get(robot) for robot in ids]
        guess, lam_x, lam_g, u_prev = self._guess(x0, refs, warm, v_lim, w_lim)
        guess = model.project(guess, *bounds)

        # Solver layout: U = (u_0, u_1, ...) and P = (x_0, r_0, ..., r_N, u_prev) per column.
        u_init = guess.transpose(1, 0, 2).reshape(nu * n, m)
        params = np.vstack([x0, refs.transpose(1, 0, 2).reshape(2 * (n + 1), m), u_prev])
        solver_box = model.solver_box(bounds[0], bounds[1])
        args = (
            u_init,
            params,
            np.tile(solver_box[0], (n, 1)),
            np.tile(solver_box[1], (n, 1)),
            np.tile(bounds[2], (n, 1)),
            np.tile(bounds[3], (n, 1)),
            lam_x,
            lam_g,
        )
        out, elapsed, iterations = self._call(args, m, batched)
        was_warm = np.array([entry is not None for entry in warm])
        return self._results(x0, ids, out, guess, was_warm, bounds, solver_box, elapsed, iterations)

    def _call(
        self, args: tuple[FloatArray, ...], m: int, batched: bool
    ) -> tuple[list[FloatArray], float, int | None]:
        """Run the solver; outputs (U, lam_x, lam_g, states, f, f_guess, stationarity)."""
        n, nu, nx = self._dims
        iterations: int | None = None
        start = time.perf_counter()
        try:
            if batched or not self._reports_iterations:
                fused = self._fused_map(m) if m > 1 else self._fused
                out = [o.full() for o in fused(*args)]
                elapsed = time.perf_counter() - start
            else:  # the bare nlpsol, to read its iteration count
                sol = self._solver(*args)
                elapsed = time.perf_counter() - start
                try:
                    iterations = int(self._solver.stats()["iter_count"])
                except (RuntimeError, KeyError):
                    iterations = None
                post = self._post(sol[0], args[0], args[1], sol[3], sol[4])
                out = [sol[0].full(), sol[3].full(), sol[4].full()] + [o.full() for o in post]
        except RuntimeError:  # a solver exception: every robot falls back
            elapsed = time.perf_counter() - start
            nan = np.full((1, m), np.nan)
            out = [
                np.full((nu * n, m), np.nan),
                args[6],
                args[7],
                np.full((nx, (n + 1) * m), np.nan),
                nan,
                nan,
                nan,
            ]
        return out, elapsed, iterations

    def _results(
        self,
        x0: FloatArray,
        ids: list[Hashable],
        out: list[FloatArray],
        guess: FloatArray,
        was_warm: NDArray[np.bool_],
        bounds: tuple[FloatArray, FloatArray, FloatArray, FloatArray],
        solver_box: tuple[FloatArray, FloatArray],
        elapsed: float,
        iterations: int | None,
    ) -> list[MPCSolution]:
        """Check each robot's answer, pick its plan or fallback, store warm starts."""
        model, tolerance = self.model, self.settings.tolerance
        n, nu, nx = self._dims
        m = x0.shape[1]
        u_opt, lam_x, lam_g, states_out, cost, cost_guess, stationarity = out
        predicted = states_out.reshape(nx, m, n + 1).transpose(0, 2, 1).copy()
        cost, cost_guess, stationarity = cost.ravel(), cost_guess.ravel(), stationarity.ravel()
        raw = u_opt.reshape(n, nu, m).transpose(1, 0, 2)

        with np.errstate(invalid="ignore"):
            good = (
                np.all(np.isfinite(u_opt), axis=0)
                & np.all(np.isfinite(predicted), axis=(0, 1))
                & np.isfinite(cost)
                & self._inside(raw, solver_box[0], solver_box[1], bounds[2], bounds[3])
            )
            # A warm plan must not cost more than the shifted previous plan it started from.
            good &= ~was_warm | (cost <= cost_guess + 1e-9 * np.maximum(1.0, np.abs(cost_guess)))
        plans = model.project(np.where(np.isfinite(raw), raw, 0.0), *bounds)
        repredict = ~good | (np.max(np.abs(plans - np.nan_to_num(raw)), axis=(0, 1)) > 1e-12)
        shifted = ~good & was_warm
        braked = ~good & ~was_warm
        plans[:, :, shifted] = guess[:, :, shifted]
        plans[:, :, braked] = 0.0
        if np.any(repredict):  # fallbacks and plans nudged into the bounds
            predicted[:, :, repredict] = model.rollout(x0[:, repredict], plans[:, :, repredict])
        cost = np.where(good, cost, np.where(shifted, cost_guess, np.nan))
        stationarity = np.where(good, stationarity, np.nan)
        converged = stationarity <= 10.0 * tolerance
        lam_x = np.where(good, np.nan_to_num(lam_x), 0.0)
        lam_g = np.where(good, np.nan_to_num(lam_g), 0.0)

        per_robot_time = elapsed / m
        solutions = []
        for j, robot in enumerate(ids):
            if good[j]:
                status = SolveStatus.OPTIMAL if converged[j] else SolveStatus.ITERATION_LIMIT
            elif shifted[j]:
                status = SolveStatus.FALLBACK_SHIFTED
            else:
                status = SolveStatus.FALLBACK_BRAKE
            plan = plans[:, :, j].copy()
            u0 = plan[:, 0].copy()
            self._warm[robot] = _WarmStart(plan, lam_x[:, j], lam_g[:, j], u0)
            solutions.append(
                MPCSolution(
                    u0=u0,
                    inputs=plan,
                    predicted_states=predicted[:, :, j],
                    status=status,
                    iterations=iterations,
                    solve_time=per_robot_time,
                    cost=float(cost[j]),
                    stationarity=float(stationarity[j]),
                )
            )
        return solutions

    def _inside(
        self, plans: FloatArray, lbu: FloatArray, ubu: FloatArray, lbg: FloatArray, ubg: FloatArray
    ) -> NDArray[np.bool_]:
        """Per robot: every input within the box and the rows up to a small slack."""
        with np.errstate(invalid="ignore"):
            box = np.all(
                (plans >= lbu[:, None, :] - _BOUND_SLACK)
                & (plans <= ubu[:, None, :] + _BOUND_SLACK),
                axis=(0, 1),
            )
            g_rows = self.model.constraint_matrix()
            if g_rows.shape[0] == 0:
                return np.asarray(box)
            rows = np.einsum("gi,inm->gnm", g_rows, plans)
            row_ok = np.all(
                (rows >= lbg[:, None, :] - _BOUND_SLACK) & (rows <= ubg[:, None, :] + _BOUND_SLACK),
                axis=(0, 1),
            )
        return np.asarray(box & row_ok)


class UnicycleMPC(TrackingMPC):
    """Tracking MPC of a unicycle, state (x, y, theta), input (v m/s, omega rad/s).

    Examples
    --------
    >>> from mpc import Reference, UnicycleMPC
    >>> mpc = UnicycleMPC()
    >>> plan = mpc.solve([0.0, 0.0, 0.0], Reference.moving([0.5, 0.2], [0.05, 0.0]))
    >>> plan.u0.shape
    (2,)
    """

    model_class = UnicycleModel

    def _terminal_cost(self) -> FloatArray:
        return unicycle_terminal_cost(self.settings)


class SingleIntegratorMPC(TrackingMPC):
    """Tracking MPC of a single integrator, state (x, y), input (vx, vy) m/s."""

    model_class = SingleIntegratorModel

    def _terminal_cost(self) -> FloatArray:
        return single_integrator_terminal_cost(self.settings)
