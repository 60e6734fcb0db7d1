"""Linear programs for the game solvers, solved by HiGHS through a selectable backend.

Every LP in :mod:`gutopt.games` is written once in this form::

    minimise    c^T x
    subject to  G x <= h        (inequality rows, duals z >= 0)
                A x  = b        (equality rows, duals y)
                lb <= x <= ub   (bounds; None = unbounded)

with the Lagrangian ``c^T x + z^T (G x - h) + y^T (A x - b)``, so at an optimum
``z = -d(objective)/dh >= 0`` and ``y = -d(objective)/db``.

Backends (one file each): ``"highspy"`` (:mod:`gutopt.games._lp_highspy`, HiGHS
called directly, about 5-10x less overhead on tiny LPs) and ``"scipy"``
(:mod:`gutopt.games._lp_scipy`, ``scipy.optimize.linprog(method="highs")``).
``"auto"`` picks ``"highspy"`` when it is importable, else ``"scipy"``.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from gutopt.games._validation import check_choice

#: Status strings of :class:`LPSolution`.
OPTIMAL = "optimal"
INFEASIBLE = "infeasible"
UNBOUNDED = "unbounded"

#: Absolute primal and dual feasibility tolerance passed to HiGHS (LP units). Tighter
#: than HiGHS' default 1e-7: the game LPs are tiny, dense and scaled to |payoff| <= 1.
FEASIBILITY_TOL = 1e-10


class SolverError(RuntimeError):
    """An LP solve failed, or a solver answer failed its equilibrium certificate."""


@dataclass(frozen=True, eq=False)
class LPSolution:
    """Answer of :func:`solve_lp`.

    Attributes
    ----------
    x : numpy.ndarray
        Primal solution, shape ``(n_var,)`` (NaN-free only when ``status == "optimal"``).
    z : numpy.ndarray
        Duals of ``G x <= h``, shape ``(n_ineq,)``, ``>= 0`` at an optimum.
    y : numpy.ndarray
        Duals of ``A x = b``, shape ``(n_eq,)``.
    objective : float
        ``c^T x`` at the solution.
    status : str
        ``"optimal"``, ``"infeasible"``, ``"unbounded"`` or ``"error: <solver message>"``.
    solve_time : float
        Wall-clock time of the backend call, including model set-up (s).
    backend : str
        Backend that produced the answer (``"highspy"`` or ``"scipy"``).
    """

    x: np.ndarray
    z: np.ndarray
    y: np.ndarray
    objective: float
    status: str
    solve_time: float
    backend: str

    @property
    def success(self) -> bool:
        """Whether HiGHS reported an optimal solution."""
        return self.status == OPTIMAL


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


def solve_lp(
    c: np.ndarray,
    G: np.ndarray | None = None,
    h: np.ndarray | None = None,
    A: np.ndarray | None = None,
    b: np.ndarray | None = None,
    lb: np.ndarray | None = None,
    ub: np.ndarray | None = None,
    *,
    backend: str = "auto",
) -> LPSolution:
    """Solve one LP in the form of this module's docstring with HiGHS (dual simplex).

    Parameters
    ----------
    c : numpy.ndarray
        Cost vector, shape ``(n,)``.
    G, h : numpy.ndarray, optional
        Inequality rows ``G x <= h``, shapes ``(p, n)`` and ``(p,)``.
    A, b : numpy.ndarray, optional
        Equality rows ``A x = b``, shapes ``(q, n)`` and ``(q,)``.
    lb, ub : numpy.ndarray, optional
        Variable bounds, shape ``(n,)``; entries may be ``-inf``/``inf``. ``None`` means
        unbounded on that side.
    backend : str
        ``"auto"``, ``"highspy"`` or ``"scipy"``.

    Returns
    -------
    LPSolution
        The answer with HiGHS' status; a non-optimal status is reported, not raised, so the
        caller decides (support enumeration expects infeasible LPs). An exception inside the
        backend becomes the status ``"error: <type>: <message>"``.
    """
    name = resolve_backend(backend)
    c = np.asarray(c, dtype=float)
    n = c.shape[0]
    G = np.zeros((0, n)) if G is None else np.asarray(G, dtype=float)
    h = np.zeros(0) if h is None else np.asarray(h, dtype=float)
    A = np.zeros((0, n)) if A is None else np.asarray(A, dtype=float)
    b = np.zeros(0) if b is None else np.asarray(b, dtype=float)
    lb = np.full(n, -np.inf) if lb is None else np.asarray(lb, dtype=float)
    ub = np.full(n, np.inf) if ub is None else np.asarray(ub, dtype=float)
    if (
        G.shape != (h.shape[0], n)
        or A.shape != (b.shape[0], n)
        or lb.shape != (n,)
        or ub.shape != (n,)
    ):
        raise ValueError(
            f"inconsistent LP shapes: c {c.shape}, G {G.shape}, h {h.shape}, A {A.shape}, "
            f"b {b.shape}, lb {lb.shape}, ub {ub.shape}"
        )
    if name == "highspy":
        from gutopt.games import _lp_highspy as impl
    else:
        from gutopt.games import _lp_scipy as impl
    try:
        return impl.solve(c, G, h, A, b, lb, ub)
    except Exception as exc:  # a solver exception is a failed solve, reported as a status
        nan = np.full(n, np.nan)
        return LPSolution(
            nan,
            np.full(G.shape[0], np.nan),
            np.full(A.shape[0], np.nan),
            float("nan"),
            f"error: {type(exc).__name__}: {exc}",
            0.0,
            name,
        )
