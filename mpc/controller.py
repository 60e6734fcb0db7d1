"""The tracking MPC facade: ``solve`` one robot, ``solve_many`` a batch, warm starts per id."""

from __future__ import annotations

import math
import time
from collections.abc import Hashable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import ClassVar

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from mpc._validation import as_numeric_array, check_hashable, check_instance
from mpc.codegen import BuildReport, load_compiled, load_instances
from mpc.models import RobotModel, SingleIntegratorModel, UnicycleModel
from mpc.reference import Reference, as_reference, moving_positions
from mpc.settings import MPCSettings
from mpc.solution import STATUS_ORDER, BatchSolution, MPCSolution, SolveStatus
from mpc.steady import RowBounds, SteadyBatch
from mpc.terminal import single_integrator_terminal_cost, unicycle_terminal_cost
from mpc.threads import AnyWorkspace, ThreadedWorkspace, worker_pool
from mpc.transcription import Transcription, transcribe
from mpc.warm import WarmStarts
from mpc.workspace import Workspace

__all__ = ["SingleIntegratorMPC", "TrackingMPC", "UnicycleMPC"]

FloatArray = NDArray[np.float64]
_Bounds = tuple[FloatArray, FloatArray, FloatArray, FloatArray]
_BOUND_SLACK = 1e-7  # absolute slack when checking solver output against the bounds
_OPTIMAL, _ITERATION_LIMIT, _SHIFTED, _BRAKE = (
    STATUS_ORDER.index(s)
    for s in (
        SolveStatus.OPTIMAL,
        SolveStatus.ITERATION_LIMIT,
        SolveStatus.FALLBACK_SHIFTED,
        SolveStatus.FALLBACK_BRAKE,
    )
)


@dataclass(slots=True, eq=False)
class _BatchOutputs:
    """What the solver returned for a batch of M robots (copies, one column per robot).

    ``inputs`` (nu, N, M) plans; ``lam_x`` (nu N, M) and ``lam_g`` (ng N, M) multipliers;
    ``states`` (nx, N + 1, M) predictions; ``cost``, ``cost_guess`` (the cost of the
    initial guess) and ``stationarity`` (M,); ``finite``: every one of them is finite.
    """

    inputs: FloatArray
    lam_x: FloatArray
    lam_g: FloatArray
    states: FloatArray
    cost: FloatArray
    cost_guess: FloatArray
    stationarity: FloatArray
    finite: bool

    @classmethod
    def read(cls, work: AnyWorkspace, m: int, dims: tuple[int, int, int]) -> _BatchOutputs:
        """Copy the outputs of an evaluated fused solver (rows per robot) into columns."""
        n, nu, nx = dims
        u, lam_x, lam_g, states, cost, cost_guess, stationarity = work.outputs
        return cls(
            inputs=u.reshape(m, n, nu).T.copy(),
            lam_x=lam_x.T.copy(),
            lam_g=lam_g.T.copy(),
            states=states.reshape(m, n + 1, nx).T.copy(),
            cost=cost[:, 0].copy(),
            cost_guess=cost_guess[:, 0].copy(),
            stationarity=stationarity[:, 0].copy(),
            finite=bool(np.isfinite(work.output_buffer).all()),
        )

    @classmethod
    def failed(cls, m: int, dims: tuple[int, int, int], n_rows: int) -> _BatchOutputs:
        """Return the outputs of a failed evaluation: NaN plans and costs, zero multipliers."""
        n, nu, nx = dims
        return cls(
            inputs=np.full((nu, n, m), np.nan),
            lam_x=np.zeros((nu * n, m)),
            lam_g=np.zeros((n_rows, m)),
            states=np.full((nx, n + 1, m), np.nan),
            cost=np.full(m, np.nan),
            cost_guess=np.full(m, np.nan),
            stationarity=np.full(m, np.nan),
            finite=False,
        )


class TrackingMPC:
    """Model-predictive position tracking for a robot model (base class).

    The optimal control problem is transcribed and handed to CasADi once, in the
    constructor; a call only fills in numbers, written straight into arrays bound to the
    solver once per batch size (:class:`mpc.workspace.Workspace`, no per-call conversion).
    Warm starts are kept per robot id.  An instance holds per-call state: call it from
    one thread at a time (one instance per thread).  Use :class:`UnicycleMPC` or
    :class:`SingleIntegratorMPC`.

    Parameters
    ----------
    settings : MPCSettings, optional
        Horizon, limits, weights and solver; defaults to ``MPCSettings()``.

    Attributes
    ----------
    settings : MPCSettings
        The settings the problem was built from.
    model : RobotModel
        Dynamics, residuals and bounds.
    terminal_cost : ndarray
        ``(2, 2)`` DARE terminal weight [1/m^2].
    codegen_report : mpc.codegen.BuildReport or None
        With ``settings.codegen``: the compiled library and its first-use compile time
        (0 when it came from the cache) [s]; None otherwise.
    """

    model_class: ClassVar[type[RobotModel]]

    def __init__(self, settings: MPCSettings | None = None) -> None:
        self.settings = check_instance(
            settings if settings is not None else MPCSettings(), MPCSettings, "settings"
        )
        self.model = self.model_class(self.settings)
        self.terminal_cost: FloatArray = self._terminal_cost()
        self._problem: Transcription = transcribe(self.model, self.settings, self.terminal_cost)
        self._fused: ca.Function = self._problem.fused
        self.codegen_report: BuildReport | None = None
        # With codegen and threads > 1: one loaded instance of the library per thread.
        self._instances: list[ca.Function] = []
        self._pool: ThreadPoolExecutor | None = None  # their worker threads, made on first use
        if self.settings.codegen:
            self._fused, self.codegen_report = load_compiled(
                self._fused, self.settings, type(self).__name__
            )
            if self.settings.threads > 1:
                copies = load_instances(
                    self.codegen_report, self._fused.name(), self.settings.threads - 1
                )
                self._instances = [self._fused, *copies]
        self._maps: dict[int, ca.Function] = {}
        self._workspaces: dict[int, AnyWorkspace] = {}
        # The bounds written into each workspace's bound arrays, by batch size: rewritten
        # only when a call's limits differ (they are constant in a closed loop).
        self._written_bounds: dict[int, bytes] = {}
        self._warm = WarmStarts()
        n, nu = self.settings.horizon, self.model.nu
        self._g_rows: FloatArray = self.model.constraint_matrix()
        self._n_rows_stage = self._g_rows.shape[0]
        self._dims = (n, nu, self.model.nx)
        self._steps = np.arange(n + 1) * self.settings.dt
        self._zero_steps = np.zeros((1, n + 1, 1))  # 0 * t_k of a fixed reference point
        self._checked_ids: tuple[Hashable, ...] = ()  # the last ids found valid (see _ids)
        self._full_limits: dict[tuple[float, int], FloatArray] = {}  # (see _limits)
        # The last call's limits and the bounds computed from them (see _bounds).
        self._bounds_key: bytes | None = None
        self._bounds_value: tuple[_Bounds, tuple[FloatArray, FloatArray]] | None = None
        self._row_bounds: RowBounds | None = None  # the same bounds as rows (mpc.steady)
        self._steady = SteadyBatch(
            self._g_rows, self._dims, self.settings.tolerance, (_OPTIMAL, _ITERATION_LIMIT)
        )

    def _terminal_cost(self) -> FloatArray:
        raise NotImplementedError

    def __getstate__(self) -> dict[str, object]:
        # Workspaces unpickle with fresh (zero) arrays: their bounds must be written again.
        state = self.__dict__.copy()
        state["_written_bounds"] = {}
        state["_pool"] = None  # threads do not pickle; the copy starts its own
        state["_workspaces"] = {}  # (rebuilt on first use, bound to the copy's pool)
        return state

    # ------------------------------------------------------------------ public API
    @property
    def horizon(self) -> int:
        """Number of prediction steps N."""
        return self.settings.horizon

    @property
    def warm_ids(self) -> frozenset[Hashable]:
        """Robot ids that currently have a warm start."""
        return self._warm.ids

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
        self._warm.clear(list(ids))

    def solve(
        self,
        state: ArrayLike,
        reference: Reference | ArrayLike,
        max_speed: float | None = None,
        max_angular_speed: float | None = None,
        robot_id: Hashable = 0,
    ) -> MPCSolution:
        """Plan for one robot.

        Parameters
        ----------
        state : array_like
            Measured state, shape (nx,): (x [m], y [m], theta [rad]) or (x [m], y [m]).
        reference : Reference or array_like
            What to track; a plain length-2 array is a fixed point [m].
        max_speed : float, optional
            Speed limit for this call, in [0, settings.max_speed]; None means
            settings.max_speed [m/s].
        max_angular_speed : float, optional
            Turn-rate limit for this call (unicycle), in [0, settings.max_angular_speed];
            None means settings.max_angular_speed [rad/s].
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
        x = as_numeric_array(state, "state")
        if x.shape != (nx,):
            raise ValueError(f"state must have shape ({nx},), got shape {x.shape}")
        check_hashable(robot_id, "robot_id")
        x0 = self._finite_states(x[:, None])
        refs = self._references([reference])
        v_lim, w_lim = self._call_limits(max_speed, max_angular_speed, 1)
        batch, work = self._solve_arrays(x0, refs, (robot_id,), v_lim, w_lim)
        iterations = None
        if work is not None:
            count = work.stats().get("iter_count")
            iterations = int(count) if isinstance(count, (int, float)) else None
        return self._solutions(batch, iterations)[0]

    def solve_many(
        self,
        states: ArrayLike,
        references: Sequence[Reference | ArrayLike],
        ids: Sequence[Hashable] | None = None,
        max_speed: float | ArrayLike | None = None,
        max_angular_speed: float | ArrayLike | None = None,
    ) -> list[MPCSolution]:
        """Plan for M robots in one batched solver call (``casadi.Function.map``).

        Each robot's problem is independent; the answers equal a loop of :meth:`solve`
        with the same ids.  Each robot is warm-started from its own previous plan.

        Parameters
        ----------
        states : array_like
            Measured states, shape (nx, M), one column per robot.
        references : sequence of Reference or array_like
            M references (plain length-2 arrays are fixed points [m]).
        ids : sequence of hashables, optional
            M distinct robot ids keying the warm starts; default 0..M-1.
        max_speed : float or array_like, optional
            Speed limit(s) for this call: None (settings.max_speed), one value, or M values,
            each in [0, settings.max_speed] [m/s].
        max_angular_speed : float or array_like, optional
            Turn-rate limit(s) for this call, like ``max_speed`` [rad/s].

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
        x = self._states(states)
        m = x.shape[1]
        if not isinstance(references, Sequence) or isinstance(references, str | bytes):
            raise ValueError(
                f"references must be a list or tuple of {m} references (one per column), got "
                f"{type(references).__name__} {references!r}"
            )
        if len(references) != m:
            raise ValueError(
                f"references must be a sequence of {m} references (one per column), got "
                f"{len(references)} references"
            )
        robot_ids = self._ids(ids, m)
        x0 = self._finite_states(x)
        v_lim, w_lim = self._call_limits(max_speed, max_angular_speed, m)
        refs = self._references(list(references))
        batch, _ = self._solve_arrays(x0, refs, robot_ids, v_lim, w_lim)
        return self._solutions(batch, None)

    def solve_batch(
        self,
        states: ArrayLike,
        positions: ArrayLike,
        velocities: ArrayLike | None = None,
        ids: Sequence[Hashable] | None = None,
        max_speed: float | ArrayLike | None = None,
        max_angular_speed: float | ArrayLike | None = None,
    ) -> BatchSolution:
        """Plan for M robots tracking points given as arrays; the plans as arrays.

        The same solve as :meth:`solve_many` with ``Reference.point`` (or, with
        ``velocities``, ``Reference.moving``) references, to the last bit, without one
        reference or solution object per robot: the closed loop's fast path.

        Parameters
        ----------
        states : array_like
            Measured states, shape (nx, M).
        positions : array_like
            Reference positions, shape (2, M) [m]: robot j tracks column j (fixed, or
            moving from it with ``velocities``), or shape (2, horizon + 1, M): explicit
            trajectories (as ``Reference.trajectory``).
        velocities : array_like, optional
            Shape (2, M): constant velocities of the reference points [m/s]; None: fixed
            points (not allowed with trajectories).
        ids, max_speed, max_angular_speed
            As for :meth:`solve_many`.

        Returns
        -------
        BatchSolution
            ``u0`` (nu, M), plans, predictions, status codes, costs.

        Raises
        ------
        ValueError
            On inputs of the wrong shape, non-finite values, duplicate ids or bad limits.
        """
        x = self._states(states)
        m = x.shape[1]
        n = self.settings.horizon
        p = as_numeric_array(positions, "positions")
        if p.shape == (2, n + 1, m):
            if velocities is not None:
                raise ValueError("velocities must be None with trajectory positions (2, N+1, M)")
            refs = finite = p
        elif p.shape == (2, m) and velocities is None:
            # p + 0 * t_k, the fixed point's values as ``Reference.moving`` would give them
            refs = p[:, None, :] + self._zero_steps
            finite = p  # (p + 0 is finite where p is)
        elif p.shape == (2, m):
            v = as_numeric_array(velocities, "velocities")
            if v.shape != (2, m):
                raise ValueError(f"velocities must have shape (2, {m}), got shape {v.shape}")
            refs = p[:, None, :] + v[:, None, :] * self._steps[None, :, None]
            finite = refs
        else:
            raise ValueError(
                f"positions must have shape (2, {m}) or (2, {n + 1}, {m}), got shape {p.shape}"
            )
        # (a Python pass over a few numbers costs less than numpy's isfinite and reduction)
        if not all(map(math.isfinite, finite.ravel().tolist())):
            raise ValueError(f"positions and velocities must be finite, got {p!r}, {velocities!r}")
        robot_ids = self._ids(ids, m)
        x0 = self._finite_states(x)
        v_lim, w_lim = self._call_limits(max_speed, max_angular_speed, m)
        return self._solve_arrays(x0, refs, robot_ids, v_lim, w_lim)[0]

    # ------------------------------------------------------------------ validation
    def _states(self, states: ArrayLike) -> FloatArray:
        nx = self.model.nx
        x = as_numeric_array(states, "states")
        if x.ndim != 2 or x.shape[0] != nx or x.shape[1] < 1:
            raise ValueError(f"states must have shape ({nx}, M) with M >= 1, got shape {x.shape}")
        return x

    @staticmethod
    def _finite_states(x0: FloatArray) -> FloatArray:
        # (a Python pass over a few states costs less than numpy's isfinite and reduction)
        if not all(map(math.isfinite, x0.ravel().tolist())):
            raise ValueError(f"state(s) must be finite, got {x0!r}")
        return x0

    def _ids(self, ids: Sequence[Hashable] | None, m: int) -> tuple[Hashable, ...]:
        if ids is None:
            ids = tuple(range(m))
        # A closed loop passes the same tuple every step: checked once.
        checked = self._checked_ids
        if len(checked) == m and (ids is checked or (type(ids) is tuple and ids == checked)):
            return checked
        if isinstance(ids, str | bytes) or not isinstance(ids, Sequence | np.ndarray):
            raise ValueError(
                f"ids must be a sequence of {m} distinct hashable robot ids, got {ids!r}"
            )
        robot_ids = tuple(ids)
        if len(robot_ids) != m:
            raise ValueError(
                f"ids must have {m} entries, got {len(robot_ids)}: {list(robot_ids)!r}"
            )
        for robot in robot_ids:
            check_hashable(robot, "ids entries")
        if len(set(robot_ids)) != m:
            raise ValueError(f"ids must be distinct, got {list(robot_ids)!r}")
        self._checked_ids = robot_ids
        return robot_ids

    def _call_limits(
        self,
        max_speed: float | ArrayLike | None,
        max_angular_speed: float | ArrayLike | None,
        m: int,
    ) -> tuple[FloatArray, FloatArray]:
        settings = self.settings
        return (
            self._limits(max_speed, settings.max_speed, m, "max_speed"),
            self._limits(max_angular_speed, settings.max_angular_speed, m, "max_angular_speed"),
        )

    def _limits(self, value: float | ArrayLike | None, cap: float, m: int, name: str) -> FloatArray:
        if value is None:  # the cap for every robot: one read-only array per (cap, M)
            full = self._full_limits.get((cap, m))
            if full is None:
                full = self._full_limits[(cap, m)] = np.full(m, cap)
                full.flags.writeable = False
            return full
        array = as_numeric_array(value, name)
        if array.ndim == 0:
            array = np.full(m, float(array))
        if array.shape != (m,):
            raise ValueError(
                f"{name} must be None, a scalar or {m} values, got shape {array.shape}"
            )
        # NaN fails both comparisons and +-inf one of them: one pass checks everything.
        if not all(0.0 <= value <= cap for value in array.tolist()):
            raise ValueError(f"{name} must be finite and in [0, {cap}], got {array!r}")
        return array

    # ------------------------------------------------------------------ internals
    def _fused_map(self, m: int) -> ca.Function:
        if m not in self._maps:
            threads = min(self.settings.threads, m)
            if threads > 1:
                self._maps[m] = self._fused.map(m, "thread", threads)
            else:
                self._maps[m] = self._fused.map(m)
        return self._maps[m]

    def _workspace(self, m: int) -> AnyWorkspace:
        """Return the fused solver for M robots (mapped for M > 1) bound to its arrays."""
        work = self._workspaces.get(m)
        if work is None:
            if self._instances and m > 1:
                if self._pool is None:  # one set of worker threads for every batch size
                    self._pool = worker_pool(len(self._instances))
                work = ThreadedWorkspace(self._instances, m, self._pool)
            else:
                work = Workspace(self._fused if m == 1 else self._fused_map(m))
            self._workspaces[m] = work
            self._written_bounds.pop(m, None)
        return work

    def _references(self, references: list[Reference | ArrayLike]) -> FloatArray:
        """Return the validated reference positions (2, N + 1, M) of a batch [m]."""
        m = len(references)
        start, velocity = np.empty((2, m)), np.zeros((2, m))
        trajectories = []
        for j, reference in enumerate(references):
            if not isinstance(reference, Reference):
                reference = as_reference(reference, f"references[{j}]")
            if reference.kind == "trajectory":
                trajectories.append(
                    (j, reference.positions(self.settings.horizon, self.settings.dt))
                )
            else:
                start[:, j] = reference.position
                velocity[:, j] = reference.velocity
        refs = moving_positions(start, velocity, self.settings.horizon, self.settings.dt)
        for j, positions in trajectories:
            refs[:, :, j] = positions
        return refs

    def _bounds(
        self, v_lim: FloatArray, w_lim: FloatArray
    ) -> tuple[_Bounds, tuple[FloatArray, FloatArray], bytes]:
        """Return the model's bounds and solver box for these limits (cached while equal)."""
        key = v_lim.tobytes() + w_lim.tobytes()
        if key != self._bounds_key or self._bounds_value is None:
            bounds = self.model.input_bounds(v_lim, w_lim)
            self._bounds_value = (bounds, self.model.solver_box(bounds[0], bounds[1]))
            self._bounds_key = key
            self._row_bounds = None
        bounds, box = self._bounds_value
        return bounds, box, key

    def _guess(
        self,
        x0: FloatArray,
        refs: FloatArray,
        previous: FloatArray | None,
        warm: NDArray[np.bool_] | None,
        v_lim: FloatArray,
        w_lim: FloatArray,
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """Return initial inputs (nu, N, M), multipliers and previous inputs of a batch.

        ``previous`` holds the stored rows of the warm robots, ``warm`` says which they are
        (None: all; see :meth:`mpc.warm.WarmStarts.lookup`).
        """
        n, nu, _ = self._dims
        m = x0.shape[1]
        size, rows = nu * n, self._n_rows_stage
        guess = np.empty((nu, n, m))
        lam_x = np.zeros((size, m))
        lam_g = np.zeros((self._problem.n_rows, m))
        u_prev = np.zeros((nu, m))
        hot: NDArray[np.intp] | slice = slice(None)  # all warm: a slice indexes fastest
        if warm is not None:
            hot = np.flatnonzero(warm)
            cold = np.flatnonzero(~warm)
            guess[:, :, cold] = self.model.initial_guess(
                x0[:, cold], refs[:, :, cold], v_lim[cold], w_lim[cold]
            )
        if previous is not None:  # shift by one step, repeat the last input
            stored = previous.T
            inputs = previous[:, :size].reshape(-1, n, nu).transpose(2, 1, 0)
            guess[:, :-1, hot] = inputs[:, 1:]
            guess[:, -1, hot] = inputs[:, -1]
            u_prev[:, hot] = inputs[:, 0]
            lam_x[:-nu, hot] = stored[size + nu : 2 * size]
            if rows:
                lam_g[:-rows, hot] = stored[2 * size + rows :]
        return guess, lam_x, lam_g, u_prev

    def _solve_arrays(
        self,
        x0: FloatArray,
        refs: FloatArray,
        ids: tuple[Hashable, ...],
        v_lim: FloatArray,
        w_lim: FloatArray,
    ) -> tuple[BatchSolution, AnyWorkspace | None]:
        """Solve a validated batch: guess, evaluate, check, fall back, store warm starts."""
        model = self.model
        bounds, solver_box, key = self._bounds(v_lim, w_lim)
        previous, warm = self._warm.lookup(ids)
        if warm is None and previous is not None:
            steady = self._solve_steady(x0, refs, ids, previous, bounds, solver_box, key)
            if steady is not None:
                return steady
        guess, lam_x, lam_g, u_prev = self._guess(x0, refs, previous, warm, v_lim, w_lim)
        guess = model.project(guess, *bounds)

        start = time.perf_counter()
        work = self._evaluate(x0, refs, guess, lam_x, lam_g, u_prev, bounds, solver_box, key)
        elapsed = time.perf_counter() - start
        m = x0.shape[1]
        was_warm = np.ones(m, dtype=bool) if warm is None else warm
        return self._results(x0, ids, work, guess, was_warm, bounds, solver_box, elapsed), work

    def _evaluate(
        self,
        x0: FloatArray,
        refs: FloatArray,
        guess: FloatArray,
        lam_x: FloatArray,
        lam_g: FloatArray,
        u_prev: FloatArray,
        bounds: _Bounds,
        solver_box: tuple[FloatArray, FloatArray],
        key: bytes,
    ) -> AnyWorkspace | None:
        """Run the solver for a batch of M; the workspace, or None if anything failed.

        Building the batch's solver (first use of a batch size) or evaluating it may raise
        (CasADi errors, ``MemoryError``, ...): that is a failed solve, answered by the
        documented fallback, never an exception on the command path.
        """
        n, nu, _ = self._dims
        m = x0.shape[1]
        try:
            # Solver layout (one row per robot): U = (u_0, u_1, ...), P = (x_0, r_0..r_N,
            # u_prev).
            work = self._workspace(m)
            work.inputs[0].reshape(m, n, nu)[:] = guess.T
            self._write_problem(work, x0, refs, u_prev.T, bounds, solver_box, key)
            if self._n_rows_stage:
                work.inputs[7][:] = lam_g.T
            work.inputs[6][:] = lam_x.T
            return work if work() else None
        except Exception:
            return None

    def _write_problem(
        self,
        work: AnyWorkspace,
        x0: FloatArray,
        refs: FloatArray,
        u_prev: FloatArray,
        bounds: _Bounds,
        solver_box: tuple[FloatArray, FloatArray],
        key: bytes,
    ) -> None:
        """Write a batch's parameters (and its bounds, when they changed) into ``work``.

        ``u_prev`` holds the previous inputs as rows ``(M, nu)``.  Solver layout, one row
        per robot: U = (u_0, u_1, ...), P = (x_0, r_0..r_N, u_prev).
        """
        n, nu, nx = self._dims
        m = x0.shape[1]
        _, params, lbx, ubx, lbg, ubg, _, _ = work.inputs
        params[:, :nx] = x0.T
        # (a view: the column block of each row split into (N + 1, 2); one strided copy)
        params[:, nx : nx + 2 * (n + 1)].reshape(m, n + 1, 2)[...] = refs.T
        params[:, nx + 2 * (n + 1) :] = u_prev
        if self._written_bounds.get(m) != key:
            self._written_bounds.pop(m, None)
            lbx.reshape(m, n, nu)[:] = solver_box[0].T[:, None, :]
            ubx.reshape(m, n, nu)[:] = solver_box[1].T[:, None, :]
            if self._n_rows_stage:
                lbg.reshape(m, n, -1)[:] = bounds[2].T[:, None, :]
                ubg.reshape(m, n, -1)[:] = bounds[3].T[:, None, :]
            self._written_bounds[m] = key

    def _solve_steady(
        self,
        x0: FloatArray,
        refs: FloatArray,
        ids: tuple[Hashable, ...],
        previous: FloatArray,
        bounds: _Bounds,
        solver_box: tuple[FloatArray, FloatArray],
        key: bytes,
    ) -> tuple[BatchSolution, AnyWorkspace | None] | None:
        """Solve a batch whose robots are all warm (:mod:`mpc.steady`); None: not done.

        None only when the solver could not be prepared (then the general path solves
        the batch from scratch); once evaluated, an answer the steady path does not take
        goes to the general checks with this guess and evaluation.
        """
        n, nu, nx = self._dims
        m = x0.shape[1]
        try:
            work = self._workspace(m)
            rows = self._row_bounds
            if rows is None:
                rows = self._row_bounds = RowBounds.of(bounds, solver_box, _BOUND_SLACK, n)
            u_prev = self._steady.write_guess(work, previous, rows)
            self._write_problem(work, x0, refs, u_prev, bounds, solver_box, key)
        except Exception:
            return None
        start = time.perf_counter()
        done = work()
        elapsed = time.perf_counter() - start
        accepted = None
        if done:
            try:
                accepted = self._steady.accept(work, rows)
            except Exception:  # never on the command path: the general checks decide
                accepted = None
        if accepted is None:
            guess = work.inputs[0].reshape(m, n, nu).T.copy()
            evaluated = work if done else None
            was_warm = np.ones(m, dtype=bool)
            batch = self._results(x0, ids, evaluated, guess, was_warm, bounds, solver_box, elapsed)
            return batch, evaluated
        plans, store, codes, cost, stationarity = accepted
        self._warm.store(ids, store)
        batch = BatchSolution._of(
            plans[:, 0, :].T.copy(),  # u0
            plans.T,  # inputs
            work.outputs[3].reshape(m, n + 1, nx).T.copy(),  # predicted_states
            codes,
            cost,
            stationarity,
            elapsed,  # solve_time
        )
        return batch, work

    def _results(
        self,
        x0: FloatArray,
        ids: tuple[Hashable, ...],
        work: AnyWorkspace | None,
        guess: FloatArray,
        was_warm: NDArray[np.bool_],
        bounds: _Bounds,
        solver_box: tuple[FloatArray, FloatArray],
        elapsed: float,
    ) -> BatchSolution:
        """Check each robot's answer, pick its plan or fallback, store warm starts."""
        m = x0.shape[1]
        out = (
            _BatchOutputs.failed(m, self._dims, self._problem.n_rows)
            if work is None
            else _BatchOutputs.read(work, m, self._dims)
        )
        good = self._acceptable(out, was_warm, bounds, solver_box)
        self._choose_plans(x0, out, good, was_warm, guess, bounds)
        codes = self._status_codes(out.stationarity, good, was_warm)
        self._store_warm_starts(ids, out, good)
        return BatchSolution(
            u0=out.inputs[:, 0, :].copy(),
            inputs=out.inputs,
            predicted_states=out.states,
            codes=codes,
            cost=out.cost,
            stationarity=out.stationarity,
            solve_time=elapsed,
        )

    @staticmethod
    def _solutions(batch: BatchSolution, iterations: int | None) -> list[MPCSolution]:
        """One :class:`MPCSolution` per robot of a batch (copies: nothing aliases the batch)."""
        m = batch.codes.size
        u0 = batch.u0.T.copy()
        inputs = batch.inputs.transpose(2, 0, 1).copy()
        predicted = batch.predicted_states.transpose(2, 0, 1).copy()
        per_robot_time = batch.solve_time / m
        statuses = batch.statuses
        cost, stationarity = batch.cost.tolist(), batch.stationarity.tolist()
        return [
            MPCSolution(
                u0=u0[j],
                inputs=inputs[j],
                predicted_states=predicted[j],
                status=statuses[j],
                iterations=iterations,
                solve_time=per_robot_time,
                cost=float(cost[j]),
                stationarity=float(stationarity[j]),
            )
            for j in range(m)
        ]

    def _acceptable(
        self,
        out: _BatchOutputs,
        was_warm: NDArray[np.bool_],
        bounds: _Bounds,
        solver_box: tuple[FloatArray, FloatArray],
    ) -> NDArray[np.bool_]:
        """Return per robot whether its answer may be used.

        That is a finite plan and prediction inside the bounds and, for a warm start, no
        costlier than the shifted previous plan it started from.
        """
        raw, cost, cost_guess = out.inputs, out.cost, out.cost_guess
        inside = self._inside(raw, solver_box[0], solver_box[1], bounds[2], bounds[3])
        if out.finite:  # the common case: no NaN or inf, so no floating-point warning either
            return inside & (
                ~was_warm | (cost <= cost_guess + 1e-9 * np.maximum(1.0, np.abs(cost_guess)))
            )
        with np.errstate(invalid="ignore"):
            good = (
                np.isfinite(raw).all(axis=(0, 1))
                & np.isfinite(out.states).all(axis=(0, 1))
                & np.isfinite(cost)
                & inside
            )
            good &= ~was_warm | (cost <= cost_guess + 1e-9 * np.maximum(1.0, np.abs(cost_guess)))
        return good

    def _choose_plans(
        self,
        x0: FloatArray,
        out: _BatchOutputs,
        good: NDArray[np.bool_],
        was_warm: NDArray[np.bool_],
        guess: FloatArray,
        bounds: _Bounds,
    ) -> None:
        """Project the plans into the bounds, put the fallbacks in place, re-predict.

        A failed robot gets its shifted previous plan (its guess; the cost of that guess)
        or, without one, zero input (NaN cost).  Fallbacks and plans the projection moved
        are rolled out again.
        """
        raw = out.inputs
        if not out.finite and not np.isfinite(raw).all():
            raw = np.where(np.isfinite(raw), raw, 0.0)
        plans = self.model.project(raw, *bounds)
        repredict = ~good | (np.abs(plans - raw).max(axis=(0, 1)) > 1e-12)
        all_good = False not in good.tolist()  # (good.all(), without a reduction's overhead)
        if not all_good:
            shifted = ~good & was_warm
            plans[:, :, shifted] = guess[:, :, shifted]
            plans[:, :, ~good & ~was_warm] = 0.0
            out.cost = np.where(good, out.cost, np.where(shifted, out.cost_guess, np.nan))
            out.stationarity = np.where(good, out.stationarity, np.nan)
        if True in repredict.tolist():  # fallbacks and plans nudged into the bounds
            out.states[:, :, repredict] = self.model.rollout(
                x0[:, repredict], plans[:, :, repredict]
            )
        out.inputs = plans

    def _status_codes(
        self,
        stationarity: FloatArray,
        good: NDArray[np.bool_],
        was_warm: NDArray[np.bool_],
    ) -> NDArray[np.int8]:
        """Return per robot: converged, feasible but not converged, or which fallback.

        Codes of :data:`mpc.solution.STATUS_ORDER`.
        """
        limit = 10.0 * self.settings.tolerance
        solved = np.where(stationarity <= limit, _OPTIMAL, _ITERATION_LIMIT)  # NaN: not optimal
        return np.where(good, solved, np.where(was_warm, _SHIFTED, _BRAKE)).astype(np.int8)

    def _store_warm_starts(
        self, ids: tuple[Hashable, ...], out: _BatchOutputs, good: NDArray[np.bool_]
    ) -> None:
        """Keep each robot's plan and multipliers (zero where failed or not finite).

        Stores one row per robot: (plan (N, nu) row-major, lam_x, lam_g).
        """
        m = len(ids)
        size = out.lam_x.shape[0]
        store = np.empty((m, 2 * size + out.lam_g.shape[0]))
        store[:, :size] = out.inputs.transpose(2, 1, 0).reshape(m, size)
        store[:, size : 2 * size] = out.lam_x.T
        store[:, 2 * size :] = out.lam_g.T
        multipliers = store[:, size:]
        if False in good.tolist() or not np.isfinite(multipliers).all():
            multipliers[...] = np.where(good[:, None] & np.isfinite(multipliers), multipliers, 0.0)
        self._warm.store(ids, store)

    def _inside(
        self, plans: FloatArray, lbu: FloatArray, ubu: FloatArray, lbg: FloatArray, ubg: FloatArray
    ) -> NDArray[np.bool_]:
        """Per robot: every input within the box and the rows up to a small slack.

        NaN fails every comparison (quietly), so a plan with a NaN is never inside.
        """
        box = (
            (plans >= lbu[:, None, :] - _BOUND_SLACK) & (plans <= ubu[:, None, :] + _BOUND_SLACK)
        ).all(axis=(0, 1))
        if self._g_rows.shape[0] == 0:
            return np.asarray(box)
        rows = self.model.rows(plans)
        row_ok = (
            (rows >= lbg[:, None, :] - _BOUND_SLACK) & (rows <= ubg[:, None, :] + _BOUND_SLACK)
        ).all(axis=(0, 1))
        return np.asarray(box & row_ok)


class UnicycleMPC(TrackingMPC):
    """Tracking MPC of a unicycle: state (x, y [m], theta [rad]), input (v [m/s], omega [rad/s]).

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
    """Tracking MPC of a single integrator: state (x, y) [m], input (vx, vy) [m/s]."""

    model_class = SingleIntegratorModel

    def _terminal_cost(self) -> FloatArray:
        return single_integrator_terminal_cost(self.settings)
