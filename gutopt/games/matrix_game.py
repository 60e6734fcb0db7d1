"""The :class:`MatrixGame` facade: a labelled bimatrix game over the pure solver functions."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np
from numpy.typing import ArrayLike

from gutopt.games._validation import as_labels, as_payoff_matrix, as_payoff_pair, check_choice
from gutopt.games.certificates import is_nash
from gutopt.games.correlated import correlated_equilibrium
from gutopt.games.equilibrium import CorrelatedEquilibrium, Equilibrium
from gutopt.games.support_enumeration import nash_equilibria
from gutopt.games.zero_sum import solve_zero_sum

#: Default label prefixes: rows ``r0, r1, ...`` and columns ``c0, c1, ...``.
ROW_PREFIX = "r"
COL_PREFIX = "c"
#: Selection rules of :meth:`MatrixGame.solve` for general-sum games.
SELECTIONS = ("row", "welfare", "first")


class MatrixGame:
    """A two-player matrix game with labelled strategies; both players maximise.

    Parameters
    ----------
    row_payoff : array_like
        Row player's payoff ``A``, shape ``(m, n)`` [payoff units].
    col_payoff : array_like, optional
        Column player's payoff ``B``, shape ``(m, n)``; ``None`` means zero-sum (``B = -A``).
    row_labels, col_labels : sequence of str, optional
        Unique strategy names; default ``("r0", ...)`` and ``("c0", ...)``.

    Raises
    ------
    ValueError
        On empty, non-finite or mismatched payoffs, or bad labels.
    """

    __slots__ = ("_A", "_B", "_col_labels", "_constant", "_row_labels", "_zero_sum")

    def __init__(
        self,
        row_payoff: ArrayLike,
        col_payoff: ArrayLike | None = None,
        row_labels: Sequence[str] | None = None,
        col_labels: Sequence[str] | None = None,
    ) -> None:
        if col_payoff is None:
            A = as_payoff_matrix(row_payoff, "row_payoff")
            B = -A
        else:
            A, B = as_payoff_pair(row_payoff, col_payoff, ("row_payoff", "col_payoff"))
        A.setflags(write=False)
        B.setflags(write=False)
        self._A, self._B = A, B
        total = A + B
        self._zero_sum = bool(np.all(total == 0.0))
        scale = max(1.0, float(np.max(np.abs(A))), float(np.max(np.abs(B))))
        spread = float(total.max() - total.min())
        self._constant = float(total.flat[0]) if spread <= 1e-12 * scale else None
        self._row_labels = as_labels(row_labels, A.shape[0], ROW_PREFIX, "row_labels")
        self._col_labels = as_labels(col_labels, A.shape[1], COL_PREFIX, "col_labels")

    @property
    def row_payoff(self) -> np.ndarray:
        """Row player's payoff ``A``, shape ``(m, n)`` (read-only) [payoff units]."""
        return self._A

    @property
    def col_payoff(self) -> np.ndarray:
        """Column player's payoff ``B``, shape ``(m, n)`` (read-only; ``-A`` if zero-sum)."""
        return self._B

    @property
    def shape(self) -> tuple[int, int]:
        """``(m, n)``: numbers of row and column strategies."""
        return self._A.shape  # type: ignore[return-value]

    @property
    def row_labels(self) -> tuple[str, ...]:
        """Row strategy names, in row order."""
        return self._row_labels

    @property
    def col_labels(self) -> tuple[str, ...]:
        """Column strategy names, in column order."""
        return self._col_labels

    @property
    def is_zero_sum(self) -> bool:
        """Whether ``A + B == 0`` exactly."""
        return self._zero_sum

    @property
    def is_constant_sum(self) -> bool:
        """Whether ``A + B`` is constant (to ``1e-12`` relative): strategically zero-sum."""
        return self._constant is not None

    def solve(
        self, selection: str = "row", *, backend: str = "auto", closed_form: bool = True
    ) -> Equilibrium:
        """One equilibrium of the game.

        Constant-sum games (including zero-sum) are solved by the zero-sum LP on ``A``
        (:func:`~gutopt.games.solve_zero_sum`), with ``col_value = constant - row_value``.
        General-sum games pick one of :func:`~gutopt.games.nash_equilibria` by ``selection``:

        - ``"row"``: highest ``row_value``, then highest ``col_value``;
        - ``"welfare"``: highest ``row_value + col_value``, then highest ``row_value``;
        - ``"first"``: the first in enumeration order.

        Values within ``1e-9`` of the player's largest absolute payoff count as tied;
        remaining ties go to the first in enumeration order.

        Parameters
        ----------
        selection : str
            ``"row"``, ``"welfare"`` or ``"first"`` (ignored for constant-sum games).
        backend : str
            LP backend: ``"auto"``, ``"highspy"`` or ``"scipy"``.
        closed_form : bool
            Solve constant-sum 2x2 games with a unique equilibrium by formula (see
            :func:`~gutopt.games.solve_zero_sum`).

        Returns
        -------
        Equilibrium
            A verified equilibrium.
        """
        check_choice(selection, "selection", SELECTIONS)
        if self._constant is not None:
            eq = solve_zero_sum(self._A, backend=backend, closed_form=closed_form)
            if self._zero_sum:
                return eq
            return replace(eq, col_value=float(eq.row_strategy @ self._B @ eq.col_strategy))
        candidates = nash_equilibria(self._A, self._B, backend=backend)
        if selection == "first":
            return candidates[0]
        # Values within 1e-9 of their own payoff scale count as tied (per player).
        row_tol = 1e-9 * float(np.max(np.abs(self._A)))
        col_tol = 1e-9 * float(np.max(np.abs(self._B)))
        if selection == "row":
            keys = [(e.row_value, e.col_value) for e in candidates]
            tols = (row_tol, col_tol)
        else:
            keys = [(e.row_value + e.col_value, e.row_value) for e in candidates]
            tols = (row_tol + col_tol, row_tol)
        best = 0
        for k in range(1, len(candidates)):
            if _lexicographically_greater(keys[k], keys[best], tols):
                best = k
        return candidates[best]

    def nash_equilibria(self, *, backend: str = "auto") -> list[Equilibrium]:
        """All equilibria by support enumeration (see :func:`~gutopt.games.nash_equilibria`)."""
        return nash_equilibria(self._A, self._B, backend=backend)

    def correlated_equilibrium(
        self, objective: str | ArrayLike = "welfare", *, backend: str = "auto"
    ) -> CorrelatedEquilibrium:
        """Solve for a correlated equilibrium (see :func:`~gutopt.games.correlated_equilibrium`)."""
        return correlated_equilibrium(self._A, self._B, objective, backend=backend)

    def is_nash(self, x: ArrayLike, y: ArrayLike, tol: float = 1e-9) -> bool:
        """Certify ``(x, y)`` as a Nash equilibrium (see :func:`~gutopt.games.is_nash`)."""
        return is_nash(self._A, self._B, x, y, tol)

    def row_index(self, label: str) -> int:
        """Index of the row strategy ``label``; ``ValueError`` if unknown."""
        return self._row_labels.index(check_choice(label, "label", self._row_labels))

    def col_index(self, label: str) -> int:
        """Index of the column strategy ``label``; ``ValueError`` if unknown."""
        return self._col_labels.index(check_choice(label, "label", self._col_labels))

    def __repr__(self) -> str:
        kind = "zero-sum" if self._zero_sum else "general-sum"
        return (
            f"MatrixGame({kind}, {self.shape[0]}x{self.shape[1]}, rows={self._row_labels}, "
            f"cols={self._col_labels})"
        )


def _lexicographically_greater(
    a: tuple[float, float], b: tuple[float, float], tols: tuple[float, float]
) -> bool:
    """Return ``a > b`` lexicographically, treating components within ``tols`` as equal."""
    for u, v, tol in zip(a, b, tols, strict=True):
        if u > v + tol:
            return True
        if u < v - tol:
            return False
    return False
