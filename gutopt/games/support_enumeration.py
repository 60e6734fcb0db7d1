"""All Nash equilibria of a bimatrix game by support enumeration, one LP per support pair."""

from __future__ import annotations

import bisect
import math
import time
import warnings
from itertools import combinations

import numpy as np
from numpy.typing import ArrayLike

from gutopt.games._strategies import clean_distribution
from gutopt.games._validation import as_payoff_pair, check_integer
from gutopt.games.certificates import certificate_tol, nash_regrets
from gutopt.games.equilibrium import Equilibrium
from gutopt.games.lp import LinearProgram, LPStatus, SolverError, resolve_backend, solve_lp

#: Default cap on the number of support pairs, ``C(m + n, m) - 1`` (one LP each).
MAX_SUPPORT_PAIRS = 100_000
#: Default cap on the support LPs solved once a game is known to be degenerate.
MAX_DEGENERATE_PAIRS = 1_000
#: Minimum probability on a support (of the LP's max-min objective) for the support to count
#: as exact; below it the LP's point is an equilibrium on a smaller support (degenerate game).
SUPPORT_TOL = 1e-9
#: Condition number above which a support pair's indifference equations count as singular.
SINGULAR_COND = 1e10


def _support_lp(
    Ma: np.ndarray, Mb: np.ndarray, rows: tuple[int, ...], cols: tuple[int, ...], backend: str
) -> tuple[np.ndarray, np.ndarray, float] | None:
    """Solve the support-pair LP for row set ``I`` and column set ``J`` (``|I| = |J| = k``).

    Variables ``(x_I, y_J, u, v, t)``; ``x`` and ``y`` vanish off ``I`` and ``J``::

        maximise t
        s.t. (M_a y)_i = u (i in I),   (M_a y)_i <= u (i not in I),   sum y = 1, y_J >= t
             (x^T M_b)_j = v (j in J), (x^T M_b)_j <= v (j not in J), sum x = 1, x_I >= t
             0 <= t <= 1

    Returns ``(x, y, t)`` in full length, or ``None`` if infeasible.
    """
    m, n = Ma.shape
    k = len(rows)
    rows_out = [i for i in range(m) if i not in rows]
    cols_out = [j for j in range(n) if j not in cols]
    nv = 2 * k + 3
    ix, iy, iu, iv, it = slice(0, k), slice(k, 2 * k), 2 * k, 2 * k + 1, 2 * k + 2
    cols_l = list(cols)
    rows_l = list(rows)
    # equalities: k row-indifference, k column-indifference, two simplex rows
    A_eq = np.zeros((2 * k + 2, nv))
    A_eq[:k, iy] = Ma[np.ix_(rows_l, cols_l)]
    A_eq[:k, iu] = -1.0
    A_eq[k : 2 * k, ix] = Mb[np.ix_(rows_l, cols_l)].T
    A_eq[k : 2 * k, iv] = -1.0
    A_eq[2 * k, ix] = 1.0
    A_eq[2 * k + 1, iy] = 1.0
    b_eq = np.zeros(2 * k + 2)
    b_eq[2 * k :] = 1.0
    # inequalities: off-support rows/columns are no better, and x_I, y_J >= t
    G = np.zeros((len(rows_out) + len(cols_out) + 2 * k, nv))
    r = len(rows_out)
    G[:r, iy] = Ma[np.ix_(rows_out, cols_l)]
    G[:r, iu] = -1.0
    G[r : r + len(cols_out), ix] = Mb[np.ix_(rows_l, cols_out)].T
    G[r : r + len(cols_out), iv] = -1.0
    r += len(cols_out)
    G[r : r + 2 * k, : 2 * k] = -np.eye(2 * k)
    G[r : r + 2 * k, it] = 1.0
    c = np.zeros(nv)
    c[it] = -1.0
    lb = np.zeros(nv)
    lb[iu] = lb[iv] = -np.inf
    ub = np.ones(nv)
    ub[iu] = ub[iv] = np.inf
    problem = LinearProgram(
        c=c, A_ub=G, b_ub=np.zeros(G.shape[0]), A_eq=A_eq, b_eq=b_eq, lower=lb, upper=ub
    )
    sol = solve_lp(problem, backend=backend)
    if sol.status is LPStatus.INFEASIBLE:
        return None
    if not sol.success:
        raise SolverError(
            f"support LP for rows {rows}, columns {cols} failed: status {sol.describe()!r}"
        )
    x = np.zeros(m)
    y = np.zeros(n)
    x[list(rows)] = sol.x[ix]
    y[cols_l] = sol.x[iy]
    return x, y, float(sol.x[it])


def _indifference_singular(M: np.ndarray) -> bool:
    """Whether ``[[M, -1], [1^T, 0]] (p, w) = (0, 1)`` fails to have a unique solution."""
    k = M.shape[0]
    K = np.zeros((k + 1, k + 1))
    K[:k, :k] = M
    K[:k, k] = -1.0
    K[k, :k] = 1.0
    return bool(np.linalg.cond(K) > SINGULAR_COND)


def _best_response_count(payoffs: np.ndarray, tol: float) -> int:
    return int(np.count_nonzero(payoffs >= payoffs.max() - tol))


class DegenerateGameWarning(UserWarning):
    """:func:`nash_equilibria` stopped early on a degenerate game; its list is incomplete."""


class _Found:
    """Equilibria in enumeration order, deduplicated in ``O(log n)`` per insertion.

    Two answers are the same equilibrium when both strategies agree within ``atol`` in every
    entry.  Candidates are looked up by a weighted sum of the entries (a point within
    ``atol`` of another has a weighted sum within ``atol * sum(weights)`` of it), kept sorted,
    so each new answer is compared only with the few whose sums are that close, not with
    every equilibrium found so far.
    """

    def __init__(self, m: int, n: int, atol: float = 1e-9) -> None:
        # Irrational, distinct weights: distinct equilibria almost never share a sum.
        self._wx = np.sqrt(np.arange(2, m + 2, dtype=float))
        self._wy = np.sqrt(np.arange(m + 2, m + n + 2, dtype=float))
        self._atol = atol
        self._reach = atol * (self._wx.sum() + self._wy.sum())
        self._keys: list[float] = []
        self._index: list[int] = []
        self.items: list[tuple[np.ndarray, np.ndarray, bool]] = []

    def add(self, x: np.ndarray, y: np.ndarray, degenerate: bool) -> None:
        key = float(self._wx @ x + self._wy @ y)
        lo = bisect.bisect_left(self._keys, key - self._reach)
        hi = bisect.bisect_right(self._keys, key + self._reach)
        for pos in range(lo, hi):
            k = self._index[pos]
            x0, y0, d0 = self.items[k]
            if np.abs(x - x0).max() <= self._atol and np.abs(y - y0).max() <= self._atol:
                self.items[k] = (x0, y0, d0 or degenerate)
                return
        at = bisect.bisect_right(self._keys, key)
        self._keys.insert(at, key)
        self._index.insert(at, len(self.items))
        self.items.append((x, y, degenerate))

    def __len__(self) -> int:
        return len(self.items)


def _pure_degenerate(a: np.ndarray, b: np.ndarray, row_tol: float, col_tol: float) -> bool:
    """Whether some pure strategy has more than one pure best response (a degenerate game)."""
    col_best = b >= b.max(axis=1, keepdims=True) - col_tol  # column replies to each row
    row_best = a >= a.max(axis=0, keepdims=True) - row_tol  # row replies to each column
    return bool((col_best.sum(axis=1) > 1).any() or (row_best.sum(axis=0) > 1).any())


def nash_equilibria(
    A: ArrayLike,
    B: ArrayLike,
    *,
    backend: str = "auto",
    max_support_pairs: int = MAX_SUPPORT_PAIRS,
    max_degenerate_pairs: int = MAX_DEGENERATE_PAIRS,
) -> list[Equilibrium]:
    """Nash equilibria of the bimatrix game ``(A, B)`` by support enumeration.

    For every support size ``k`` and every pair of row set ``I`` and column set ``J`` with
    ``|I| = |J| = k``, one LP (see :func:`_support_lp`) asks for ``x`` on ``I`` and ``y`` on
    ``J`` that make every strategy of ``I`` (``J``) a best response to ``y`` (``x``) while
    maximising the smallest support probability ``t``. Pure pairs (``k = 1``) are checked
    directly. Payoffs are scaled to ``max|.| = 1`` per player first, and each player's
    regret is certified against that player's own payoff scale.

    - **Nondegenerate game**: every equilibrium has equal-size exact supports, the LP of
      its support pair has ``t > 0`` and a unique point, so the list is complete.
    - **Degenerate game** (a mixed strategy with more pure best responses than its support
      size): an LP may be feasible only with ``t = 0`` (the point lives on a smaller,
      unequal support) or the indifference equations may be singular (a continuum). Such
      points are still verified equilibria and are returned with ``degenerate=True``. The
      list then holds at least one equilibrium (every game has an extreme equilibrium whose
      supports fit an equal-size pair), deduplicated, but continua are represented only by
      some of their points and other equilibria may be missing.
    - **Bounded work on degenerate games.** Such games can have an equilibrium on almost
      every support pair (all-zero payoffs: every pair of strategies is one). Once the game
      is known to be degenerate -- a pure strategy has several pure best responses (checked
      up front) or a degenerate equilibrium was found -- at most ``max_degenerate_pairs``
      further support LPs are solved, in enumeration order. If pairs remain, the
      enumeration stops there with a :class:`DegenerateGameWarning`: the list then holds the
      equilibria with the smallest supports (all pure equilibria always), verified but
      incomplete. A game that is degenerate from the start is not refused by
      ``max_support_pairs`` (its work is bounded by this cap instead); a 10 x 10 all-zero
      game returns its 100 pure and 1,000 more equilibria in about 0.3 s.

    Parameters
    ----------
    A, B : array_like
        Row and column payoff matrices, shape ``(m, n)`` [payoff units]; both maximise.
    backend : str
        LP backend: ``"auto"``, ``"highspy"`` or ``"scipy"``.
    max_support_pairs : int
        Refuse (``ValueError``) a game not known to be degenerate with more support pairs
        than this (there are ``C(m+n, m) - 1``).
    max_degenerate_pairs : int
        Support LPs solved after the game is known to be degenerate (see above).

    Returns
    -------
    list of Equilibrium
        In enumeration order: support size, then row support, then column support
        (lexicographic). Each passed the regret check of both players at its ``row_tol``
        and ``col_tol``.

    Raises
    ------
    ValueError
        On invalid or mismatched payoffs, a bad cap, or a game larger than
        ``max_support_pairs``.
    SolverError
        If an LP fails (other than infeasible) or an answer fails its certificate.

    Warns
    -----
    DegenerateGameWarning
        When the degenerate-game cap stopped the enumeration.
    """
    start = time.perf_counter()
    a, b = as_payoff_pair(A, B)
    backend = resolve_backend(backend)
    max_support_pairs = check_integer(max_support_pairs, "max_support_pairs", minimum=1)
    max_degenerate_pairs = check_integer(max_degenerate_pairs, "max_degenerate_pairs", minimum=1)
    m, n = a.shape
    row_tol, col_tol = certificate_tol(a), certificate_tol(b)
    degenerate_game = _pure_degenerate(a, b, row_tol, col_tol)
    n_pairs = math.comb(m + n, m) - 1
    if n_pairs > max_support_pairs and not degenerate_game:
        raise ValueError(
            f"max_support_pairs must be at least the {n_pairs} support pairs of a {m}x{n} "
            f"game, got {max_support_pairs} (raise the cap, or use solve_zero_sum or "
            "correlated_equilibrium)"
        )
    sa = float(np.max(np.abs(a))) or 1.0
    sb = float(np.max(np.abs(b))) or 1.0
    Ma, Mb = a / sa, b / sb
    found = _Found(m, n)

    def add(x: np.ndarray, y: np.ndarray, degenerate: bool) -> bool:
        x, y = clean_distribution(x), clean_distribution(y)
        row_regret, col_regret = nash_regrets(a, b, x, y)
        if not (row_regret <= row_tol and col_regret <= col_tol):  # NaN fails too
            raise SolverError(
                f"support enumeration answer failed its certificate: x={x}, y={y}, regrets "
                f"({row_regret:.3g}, {col_regret:.3g}) > tolerances ({row_tol:.3g}, "
                f"{col_tol:.3g})"
            )
        supp_x, supp_y = np.count_nonzero(x), np.count_nonzero(y)
        degenerate = (
            degenerate
            or _best_response_count(a @ y, row_tol) > supp_y
            or _best_response_count(x @ b, col_tol) > supp_x
        )
        found.add(x, y, degenerate)
        return degenerate

    for i in range(m):
        for j in range(n):
            if a[i, j] >= a[:, j].max() - row_tol and b[i, j] >= b[i, :].max() - col_tol:
                degenerate_game = add(np.eye(m)[i], np.eye(n)[j], False) or degenerate_game
    budget = max_degenerate_pairs
    for k in range(2, min(m, n) + 1):
        for rows in combinations(range(m), k):
            for cols in combinations(range(n), k):
                if degenerate_game:
                    if budget == 0:
                        _warn_stopped(m, n, k, len(found), max_degenerate_pairs)
                        return _equilibria(found, a, b, row_tol, col_tol, backend, start)
                    budget -= 1
                res = _support_lp(Ma, Mb, rows, cols, backend)
                if res is None:
                    continue
                x, y, t = res
                singular = t > SUPPORT_TOL and (
                    _indifference_singular(Ma[np.ix_(rows, cols)])
                    or _indifference_singular(Mb[np.ix_(rows, cols)].T)
                )
                degenerate_game = add(x, y, t <= SUPPORT_TOL or singular) or degenerate_game
    if not len(found):
        raise SolverError(f"support enumeration found no equilibrium of the {m}x{n} game")
    return _equilibria(found, a, b, row_tol, col_tol, backend, start)


def _warn_stopped(m: int, n: int, k: int, count: int, cap: int) -> None:
    warnings.warn(
        f"degenerate {m}x{n} game: support enumeration stopped at support size {k} after "
        f"max_degenerate_pairs={cap} support LPs, with {count} equilibria (the smallest "
        "supports first); the list is incomplete. Raise max_degenerate_pairs for more.",
        DegenerateGameWarning,
        stacklevel=3,
    )


def _equilibria(
    found: _Found,
    a: np.ndarray,
    b: np.ndarray,
    row_tol: float,
    col_tol: float,
    backend: str,
    start: float,
) -> list[Equilibrium]:
    elapsed = time.perf_counter() - start
    return [
        Equilibrium(
            row_strategy=x,
            col_strategy=y,
            row_value=float(x @ a @ y),
            col_value=float(x @ b @ y),
            status=LPStatus.OPTIMAL,
            solve_time=elapsed,
            method="support-enumeration",
            degenerate=bool(deg),
            row_tol=row_tol,
            col_tol=col_tol,
            backend=backend,
        )
        for x, y, deg in found.items
    ]
