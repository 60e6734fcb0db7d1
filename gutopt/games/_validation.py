"""Input checks of the game solvers (payoff matrices, strategies, labels, numbers, names).

Every check raises :class:`ValueError` with one message style,
``f"{name} must be {expectation}, got {value!r}"``, and returns the validated value in its
normal form.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike


def as_payoff_matrix(value: ArrayLike, name: str) -> np.ndarray:
    """Return ``value`` as a finite, non-empty 2-D float array (a copy).

    Parameters
    ----------
    value : array_like
        Candidate payoff matrix (rows = row player's strategies) [payoff units].
    name : str
        Argument name used in error messages.

    Returns
    -------
    numpy.ndarray
        Float64 array of shape ``(m, n)`` with ``m, n >= 1``.

    Raises
    ------
    ValueError
        If the value is not numeric, not 2-D, empty, or contains NaN/inf.
    """
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a numeric 2-D array, got {value!r}") from exc
    if arr.ndim != 2:
        raise ValueError(f"{name} must be a 2-D array (m x n), got ndim={arr.ndim}")
    if arr.shape[0] == 0 or arr.shape[1] == 0:
        raise ValueError(f"{name} must be non-empty, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got NaN or inf entries")
    return arr


def as_payoff_pair(
    A: ArrayLike, B: ArrayLike, names: tuple[str, str] = ("A", "B")
) -> tuple[np.ndarray, np.ndarray]:
    """Validate a bimatrix game: two finite payoff matrices of one shape.

    Parameters
    ----------
    A, B : array_like
        Row and column player's payoff matrices, both ``m x n``.
    names : tuple of str
        Argument names used in error messages.

    Returns
    -------
    tuple of numpy.ndarray
        The validated float copies ``(A, B)``.

    Raises
    ------
    ValueError
        If either matrix is invalid or the shapes differ.
    """
    a = as_payoff_matrix(A, names[0])
    b = as_payoff_matrix(B, names[1])
    if a.shape != b.shape:
        raise ValueError(
            f"{names[0]} and {names[1]} must have the same shape, got {a.shape} and {b.shape}"
        )
    return a, b


def as_mixed_strategy(value: ArrayLike, size: int, name: str) -> np.ndarray:
    """Return ``value`` as a finite 1-D float array of length ``size`` (no simplex check).

    Parameters
    ----------
    value : array_like
        Candidate probability vector.
    size : int
        Expected length (number of pure strategies).
    name : str
        Argument name used in error messages.

    Returns
    -------
    numpy.ndarray
        Float64 vector of shape ``(size,)``.

    Raises
    ------
    ValueError
        If the value is not a finite vector of the expected length.
    """
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a numeric vector, got {value!r}") from exc
    if arr.shape != (size,):
        raise ValueError(f"{name} must have shape ({size},), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got NaN or inf entries")
    return arr


def as_tolerance(value: float, name: str) -> float:
    """Return ``value`` as a float if it is a finite real number ``>= 0``.

    Raises
    ------
    ValueError
        If the value is not a real number (a string, None, an array, a bool), not finite,
        or negative.
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
    out = float(value)
    if not (math.isfinite(out) and out >= 0.0):
        raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
    return out


def check_integer(value: int, name: str, *, minimum: int) -> int:
    """Return ``value`` as an int if it is an integer ``>= minimum`` (numpy integers accepted).

    Raises
    ------
    ValueError
        If the value is not an integer (None, a float such as ``3.0``, a string, a bool) or
        is below ``minimum``.
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def check_choice(value: str, name: str, choices: tuple[str, ...]) -> str:
    """Return ``value`` if it is one of ``choices``.

    Raises
    ------
    ValueError
        Naming the choices.
    """
    if not isinstance(value, str) or value not in choices:
        raise ValueError(f"{name} must be one of {choices}, got {value!r}")
    return value


def as_labels(
    labels: Sequence[str] | None, size: int, default_prefix: str, name: str
) -> tuple[str, ...]:
    """Validate strategy labels: ``size`` unique non-empty strings, or defaults.

    Parameters
    ----------
    labels : sequence of str or None
        Labels in strategy order; ``None`` gives ``default_labels(size, default_prefix)``.
    size : int
        Number of strategies.
    default_prefix : str
        Prefix of the default labels.
    name : str
        Argument name used in error messages.

    Returns
    -------
    tuple of str
        The labels.

    Raises
    ------
    ValueError
        On wrong count, non-string, empty or duplicate labels.
    """
    if labels is None:
        return default_labels(size, default_prefix)
    if isinstance(labels, str):
        raise ValueError(f"{name} must be a sequence of strings, got the string {labels!r}")
    try:
        out = tuple(labels)
    except TypeError:
        raise ValueError(
            f"{name} must be a sequence of {size} strings or None, got {labels!r}"
        ) from None
    if len(out) != size:
        raise ValueError(f"{name} must have {size} entries, got {len(out)}")
    for lab in out:
        if not isinstance(lab, str) or not lab:
            raise ValueError(f"{name} entries must be non-empty strings, got {lab!r}")
    if len(set(out)) != len(out):
        raise ValueError(f"{name} must be unique, got {out}")
    return out


def default_labels(size: int, prefix: str) -> tuple[str, ...]:
    """Return the default labels ``(prefix0, prefix1, ...)`` for ``size`` strategies."""
    return tuple(f"{prefix}{i}" for i in range(size))
