"""Small helpers on mixed strategies shared by the solvers."""

from __future__ import annotations

import numpy as np

from gutopt.games.lp import SolverError

#: Probabilities at or below this are solver round-off and are set to exactly 0.
PROBABILITY_FLOOR = 1e-12


def clean_distribution(p: np.ndarray) -> np.ndarray:
    """Zero solver round-off (entries ``<= PROBABILITY_FLOOR``) and renormalise to sum 1.

    Raises
    ------
    SolverError
        If ``p`` has a NaN/inf entry or no positive mass (not a solver's distribution).
    """
    total = float(np.sum(np.where(p > PROBABILITY_FLOOR, p, 0.0)))
    if not (np.all(np.isfinite(p)) and total > 0.0):
        raise SolverError(f"solver answer {p} is not a probability vector (failed certificate)")
    return np.where(p > PROBABILITY_FLOOR, p, 0.0) / total


def first_occurrences(M: np.ndarray) -> np.ndarray:
    """Return the indices of the rows of ``M`` equal to no earlier row (exact), ascending."""
    seen: set[bytes] = set()
    keep = []
    for i, row in enumerate(M + 0.0):  # + 0.0 maps -0.0 to 0.0
        key = row.tobytes()
        if key not in seen:
            seen.add(key)
            keep.append(i)
    return np.asarray(keep, dtype=int)
