"""Input checks of the public entry points.

Every check raises :class:`ValueError` with one message style,
``f"{name} must be {expectation}, got {value!r}"`` (for arrays the shape or the offending
entry stands for the value), and returns the validated value in its normal form.
"""

from __future__ import annotations

import math
import numbers
import reprlib
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "as_box",
    "as_finite_array",
    "check_choice",
    "check_instance",
    "check_integer",
    "check_real",
    "check_same_count",
]


def as_finite_array(
    value: ArrayLike, name: str, rows: int | tuple[int, ...]
) -> NDArray[np.float64]:
    """Return ``value`` as a float64 array with ``rows`` rows, N columns, all finite.

    Parameters
    ----------
    value : array_like
        The candidate array.
    name : str
        Argument name used in error messages.
    rows : int or tuple of int
        Accepted number(s) of rows.

    Returns
    -------
    numpy.ndarray
        A 2-D float64 array (a view when no conversion was needed).

    Raises
    ------
    ValueError
        If the array is not numeric, not 2-D, has a row count not in ``rows``, or contains
        NaN/inf.
    """
    allowed = (rows,) if isinstance(rows, int) else rows
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(
            f"{name} must be a numeric {_shapes(allowed)} array, got {reprlib.repr(value)}"
        ) from exc
    if arr.ndim != 2 or arr.shape[0] not in allowed:
        raise ValueError(f"{name} must be a {_shapes(allowed)} array, got shape {arr.shape}")
    # One dot product instead of an elementwise test: a NaN or inf makes the sum of squares
    # non-finite (an overflowing sum of finite values is re-checked elementwise).
    flat = arr.reshape(-1)
    if not math.isfinite(np.dot(flat, flat)) and not np.isfinite(arr).all():
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise ValueError(
            f"{name} must be finite, got {arr[tuple(bad)]} at row {bad[0]}, column (robot) {bad[1]}"
        )
    return arr


def _shapes(rows: tuple[int, ...]) -> str:
    return " or ".join(f"{r}xN" for r in rows)


def check_same_count(
    a: NDArray[np.float64], a_name: str, b: NDArray[np.float64], b_name: str
) -> int:
    """Check that two 2-D arrays have the same number of columns (robots) and return it.

    Parameters
    ----------
    a, b : numpy.ndarray
        Arrays with one column per robot.
    a_name, b_name : str
        Argument names used in the error message.

    Returns
    -------
    int
        The common number of columns.

    Raises
    ------
    ValueError
        If the column counts differ.
    """
    if a.shape[1] != b.shape[1]:
        raise ValueError(
            f"{a_name} and {b_name} must have one column per robot each, got "
            f"{a.shape[1]} and {b.shape[1]} columns"
        )
    return int(a.shape[1])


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


def as_box(value: ArrayLike, name: str) -> tuple[float, float, float, float]:
    """Return a box ``(xmin, xmax, ymin, ymax)`` [m] as 4 finite floats.

    Parameters
    ----------
    value : array_like
        Four numbers (any array shape with 4 entries, as rps passes ``np.array([...])``).
    name : str
        Argument name used in error messages (``boundary``, ``boundary_points``).

    Returns
    -------
    tuple of 4 floats

    Raises
    ------
    ValueError
        If the value is a string, holds non-numbers, is a scalar, has another number of
        entries, or a NaN/inf.
    """
    wanted = f"{name} must be 4 finite numbers (xmin, xmax, ymin, ymax) [m], got {value!r}"
    if isinstance(value, str | bytes):
        raise ValueError(wanted)
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError) as exc:
        raise ValueError(wanted) from exc
    if arr.dtype.kind not in "iuf":
        raise ValueError(wanted)
    box = arr.astype(np.float64).ravel()
    if box.size != 4 or not np.isfinite(box).all():
        raise ValueError(wanted)
    return (float(box[0]), float(box[1]), float(box[2]), float(box[3]))


def check_instance(value: Any, kind: type, name: str, *, optional: bool = True) -> None:
    """Raise ``ValueError`` unless ``value`` is an instance of ``kind`` (or None if optional).

    Parameters
    ----------
    value : object
        The argument.
    kind : type
        Its expected type.
    name : str
        Argument name used in the message.
    optional : bool, optional
        Whether None is accepted (default True).
    """
    if (value is None and optional) or isinstance(value, kind):
        return
    expectation = f"a {kind.__name__} or None" if optional else f"a {kind.__name__}"
    raise ValueError(f"{name} must be {expectation}, got {type(value).__name__} {value!r}")
