"""Linear programs for the game solvers, solved by HiGHS through a selectable backend.

Every LP in :mod:`gutopt.games` is one :class:`LinearProgram`::

    minimise    c^T x
    subject to  A_ub x <= b_ub      (inequality rows, duals z >= 0)
                A_eq x  = b_eq      (equality rows, duals y)
                lower <= x <= upper (bounds; -inf / inf where unbounded)

with the Lagrangian ``c^T x + z^T (A_ub x - b_ub) + y^T (A_eq x - b_eq)``, so at an optimum
``z = -d(objective)/d b_ub >= 0`` and ``y = -d(objective)/d b_eq``.

Backends (one file each, ``solve(problem) -> LPSolution``): ``"highspy"``
(:mod:`gutopt.games._lp_highspy`, HiGHS called directly, about 5-10x less overhead on tiny
LPs) and ``"scipy"`` (:mod:`gutopt.games._lp_scipy`,
``scipy.optimize.linprog(method="highs-ds")``).  ``"auto"`` picks ``"highspy"`` when it is
importable, else ``"scipy"``.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, replace
from enum import Enum

import numpy as np
from numpy.typing import ArrayLike

from gutopt.games._validation import check_choice

__all__ = [
    "FEASIBILITY_TOL",
    "LPSolution",
    "LPStatus",
    "LinearProgram",
    "SolverError",
    "available_backends",
    "resolve_backend",
    "solve_lp",
]

#: Absolute primal and dual feasibility tolerance passed to HiGHS [LP units]. Tighter
#: than HiGHS' default 1e-7: the game LPs are tiny, dense and scaled to |payoff| <= 1.
FEASIBILITY_TOL = 1e-10


class SolverError(RuntimeError):
    """An LP solve failed, or a solver answer failed its equilibrium certificate."""


class LPStatus(str, Enum):
    """Outcome of one LP solve, normalised across backends."""

    OPTIMAL = "optimal"
    """HiGHS reported an optimal solution."""
    INFEASIBLE = "infeasible"
    """HiGHS proved the rows infeasible."""
    UNBOUNDED = "unbounded"
    """HiGHS proved the objective unbounded below."""
    ERROR = "error"
    """Anything else: a limit, a numerical failure, an exception (``LPSolution.message``)."""


def _vector(value: ArrayLike | None, size: int, fill: float) -> np.ndarray:
    return np.full(size, fill) if value is None else np.asarray(value, dtype=float)


@dataclass(frozen=True, eq=False, kw_only=True)
class LinearProgram:
    """One LP in the form of the module docstring (absent parts: no rows, no bounds).

    Attributes
    ----------
    c : numpy.ndarray
        Cost vector, shape ``(n,)``.
    A_ub, b_ub : numpy.ndarray
        Inequality rows ``A_ub x <= b_ub``, shapes ``(p, n)`` and ``(p,)`` (``p`` may be 0).
    A_eq, b_eq : numpy.ndarray
        Equality rows ``A_eq x = b_eq``, shapes ``(q, n)`` and ``(q,)``.
    lower, upper : numpy.ndarray
        Variable bounds, shape ``(n,)``; ``-inf`` / ``inf`` where unbounded.

    Raises
    ------
    ValueError
        If the shapes do not fit together.
    """

    c: np.ndarray
    A_ub: np.ndarray | None = None
    b_ub: np.ndarray | None = None
    A_eq: np.ndarray | None = None
    b_eq: np.ndarray | None = None
    lower: np.ndarray | None = None
    upper: np.ndarray | None = None

    def __post_init__(self) -> None:
        c = np.asarray(self.c, dtype=float)
        n = c.shape[0] if c.ndim == 1 else 0
        A_ub = np.zeros((0, n)) if self.A_ub is None else np.asarray(self.A_ub, dtype=float)
        A_eq = np.zeros((0, n)) if self.A_eq is None else np.asarray(self.A_eq, dtype=float)
        b_ub = _vector(self.b_ub, 0, 0.0)
        b_eq = _vector(self.b_eq, 0, 0.0)
        lower = _vector(self.lower, n, -np.inf)
        upper = _vector(self.upper, n, np.inf)
        if (
            c.ndim != 1
            or b_ub.ndim != 1
            or b_eq.ndim != 1
            or A_ub.shape != (b_ub.shape[0], n)
            or A_eq.shape != (b_eq.shape[0], n)
            or lower.shape != (n,)
            or upper.shape != (n,)
        ):
            got = {"c": c, "A_ub": A_ub, "b_ub": b_ub, "A_eq": A_eq, "b_eq": b_eq}
            got.update(lower=lower, upper=upper)
            shapes = ", ".join(f"{k} {v.shape}" for k, v in got.items())
            raise ValueError(
                "LinearProgram shapes must fit c (n,), A_ub (p, n), b_ub (p,), A_eq (q, n), "
                f"b_eq (q,), lower (n,), upper (n,); got {shapes}"
            )
        set_field = object.__setattr__
        set_field(self, "c", c)
        set_field(self, "A_ub", A_ub)
        set_field(self, "b_ub", b_ub)
        set_field(self, "A_eq", A_eq)
        set_field(self, "b_eq", b_eq)
        set_field(self, "lower", lower)
        set_field(self, "upper", upper)

    @property
    def num_variables(self) -> int:
        """``n``."""
        return int(self.c.shape[0])

    @property
    def num_inequalities(self) -> int:
        """``p``, the rows of ``A_ub``."""
        return int(self.A_ub.shape[0])  # type: ignore[union-attr]

    @property
    def num_equalities(self) -> int:
        """``q``, the rows of ``A_eq``."""
        return int(self.A_eq.shape[0])  # type: ignore[union-attr]


@dataclass(frozen=True, eq=False, kw_only=True)
class LPSolution:
    """Answer of :func:`solve_lp`.

    Attributes
    ----------
    x : numpy.ndarray
        Primal solution, shape ``(n,)`` (all NaN unless ``status`` is ``OPTIMAL``).
    z : numpy.ndarray
        Duals of ``A_ub x <= b_ub``, shape ``(p,)``, ``>= 0`` at an optimum.
    y : numpy.ndarray
        Duals of ``A_eq x = b_eq``, shape ``(q,)``.
    objective : float
        ``c^T x`` at the solution (NaN without one).
    status : LPStatus
        The outcome.
    message : str
        The backend's own words for a non-optimal outcome (``""`` when optimal).
    solve_time : float
        Wall-clock time of the backend call, including model set-up [s].
    backend : str
        Backend that produced the answer (``"highspy"`` or ``"scipy"``).
    """

    x: np.ndarray
    z: np.ndarray
    y: np.ndarray
    objective: float
    status: LPStatus
    message: str = ""
    solve_time: float
    backend: str

    @classmethod
    def failed(
        cls,
        problem: LinearProgram,
        status: LPStatus,
        message: str,
        *,
        backend: str,
        solve_time: float = 0.0,
    ) -> LPSolution:
        """Return the answer of a solve without a solution: NaN vectors, NaN objective."""
        return cls(
            x=np.full(problem.num_variables, np.nan),
            z=np.full(problem.num_inequalities, np.nan),
            y=np.full(problem.num_equalities, np.nan),
            objective=float("nan"),
            status=status,
            message=message,
            solve_time=solve_time,
            backend=backend,
        )

    @property
    def success(self) -> bool:
        """Whether HiGHS reported an optimal solution."""
        return self.status is LPStatus.OPTIMAL

    def describe(self) -> str:
        """``status`` and, for an error, the backend's message (for error messages)."""
        return self.status.value if not self.message else f"{self.status.value}: {self.message}"


@functools.cache
def available_backends() -> tuple[str, ...]:
    """Return the LP backends importable in this environment, fastest first."""
    names = []
    try:
        import highspy  # noqa: F401
    except ImportError:
        pass
    else:
        names.append("highspy")
    names.append("scipy")
    return tuple(names)


_BACKENDS = ("auto", "highspy", "scipy")


def resolve_backend(backend: str) -> str:
    """Map a backend name (``"auto"``, ``"highspy"``, ``"scipy"``) to an available backend.

    Raises
    ------
    ValueError
        If the name is unknown or the backend is not installed.
    """
    check_choice(backend, "backend", _BACKENDS)
    available = available_backends()
    if backend == "auto":
        return available[0]
    return check_choice(backend, "backend (an installed one)", ("auto", *available))


def solve_lp(problem: LinearProgram, *, backend: str = "auto") -> LPSolution:
    """Solve one LP with HiGHS (dual simplex).

    Parameters
    ----------
    problem : LinearProgram
        The LP.
    backend : str
        ``"auto"``, ``"highspy"`` or ``"scipy"``.

    Returns
    -------
    LPSolution
        The answer with HiGHS' status; a non-optimal status is reported, not raised, so the
        caller decides (support enumeration expects infeasible LPs). A solve that ends
        without a verdict (``LPStatus.ERROR``) is repeated once with presolve on; an
        exception inside the backend becomes ``LPStatus.ERROR`` with the message
        ``"<type>: <message>"``.

    Raises
    ------
    ValueError
        If ``problem`` is not a :class:`LinearProgram` or the backend is unknown.
    """
    name = resolve_backend(backend)
    if not isinstance(problem, LinearProgram):
        raise ValueError(f"problem must be a LinearProgram, got {type(problem).__name__}")
    if name == "highspy":
        from gutopt.games import _lp_highspy as impl
    else:
        from gutopt.games import _lp_scipy as impl
    try:
        solution = impl.solve(problem)
        if solution.status is LPStatus.ERROR:
            # The dual simplex without presolve can stop with an unknown status on rows
            # whose entries are 1e-6 apart (a degenerate support LP, tested); presolve
            # settles them.  Only such failures pay for the second solve.
            retry = impl.solve(problem, presolve=True)
            if retry.status is not LPStatus.ERROR:
                return replace(retry, solve_time=solution.solve_time + retry.solve_time)
        return solution
    except Exception as exc:  # a solver exception is a failed solve, reported as a status
        return LPSolution.failed(
            problem, LPStatus.ERROR, f"{type(exc).__name__}: {exc}", backend=name
        )
