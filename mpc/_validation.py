"""Input checks of the MPC's settings and calls.

Every check raises :class:`ValueError` with one message style,
``f"{name} must be {expectation}, got {value!r}"``, and returns the validated value in its
normal form (a Python ``float``/``int``/``bool``, a float array).
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Hashable
from typing import TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "as_finite_array",
    "as_numeric_array",
    "check_bool",
    "check_choice",
    "check_hashable",
    "check_instance",
    "check_integer",
    "check_real",
]

_T = TypeVar("_T")


def check_real(value: float, name: str, *, minimum: float = 0.0, strict: bool = True) -> float:
    """Return ``value`` as a float if it is a finite real number above ``minimum``.

    Parameters
    ----------
    value : float
        The candidate: a real number (numpy scalars and 0-d numeric arrays accepted;
        booleans, strings and None are not).
    name : str
        Argument name used in the message.
    minimum : float, optional
        Lower bound (default 0).
    strict : bool, optional
        Require ``value > minimum`` (default); False allows ``value == minimum``.

    Returns
    -------
    float

    Raises
    ------
    ValueError
        If the value is not a real number, not finite, or not above ``minimum``.
    """
    bound = f"> {minimum:g}" if strict else f">= {minimum:g}"
    number = value
    if isinstance(value, np.ndarray) and value.ndim == 0 and value.dtype.kind in "iuf":
        number = value.item()
    if isinstance(number, bool) or not isinstance(number, numbers.Real):
        raise ValueError(f"{name} must be a finite number {bound}, got {value!r}")
    out = float(number)
    if not (math.isfinite(out) and (out > minimum if strict else out >= minimum)):
        raise ValueError(f"{name} must be a finite number {bound}, got {value!r}")
    return out


def check_integer(value: int, name: str, *, minimum: int) -> int:
    """Return ``value`` as an int if it is an integer ``>= minimum`` (numpy integers accepted).

    Raises
    ------
    ValueError
        If the value is not an integer (booleans, floats such as ``3.0``, strings and None
        are refused) or is below ``minimum``.
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def check_bool(value: bool, name: str) -> bool:
    """Return ``value`` if it is ``True`` or ``False``.

    Raises
    ------
    ValueError
        For anything else (``0``, ``"yes"``, None, ...).
    """
    if not isinstance(value, bool):
        raise ValueError(f"{name} must be True or False, got {value!r}")
    return value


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


def check_instance(value: _T, kind: type[_T], name: str) -> _T:
    """Return ``value`` if it is an instance of ``kind``.

    Raises
    ------
    ValueError
        Naming the expected type and the type got.
    """
    if not isinstance(value, kind):
        raise ValueError(f"{name} must be a {kind.__name__}, got {type(value).__name__} {value!r}")
    return value


def check_hashable(value: Hashable, name: str) -> Hashable:
    """Return ``value`` if it is hashable (usable as a warm-start key).

    Raises
    ------
    ValueError
        For lists, dicts, arrays, ...
    """
    try:
        hash(value)
    except TypeError:
        raise ValueError(
            f"{name} must be hashable (an int, a string, a tuple, ...), got {value!r}"
        ) from None
    return value


def as_numeric_array(value: ArrayLike, name: str) -> NDArray[np.float64]:
    """Return ``value`` as a float array (any shape; NaN and inf allowed).

    Raises
    ------
    ValueError
        If the value is a string or does not convert to numbers.
    """
    if isinstance(value, str | bytes):
        raise ValueError(f"{name} must be numeric, got {value!r}")
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be numeric, got {value!r}") from exc


def as_finite_array(value: ArrayLike, name: str) -> NDArray[np.float64]:
    """Return ``value`` as a new, finite float array (any shape).

    Raises
    ------
    ValueError
        If the value is not numeric or has a NaN or inf entry.
    """
    try:
        array = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be numeric, got {value!r}") from exc
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name} must be finite, got {array!r}")
    return array
