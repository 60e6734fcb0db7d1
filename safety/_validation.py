"""Input checks shared by the public entry points (ValueError naming the problem)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray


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
        If the array is not 2-D, has a row count not in ``rows``, or contains NaN/inf.
    """
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a numeric array, got {type(value).__name__}") from exc
    allowed = (rows,) if isinstance(rows, int) else rows
    if arr.ndim != 2 or arr.shape[0] not in allowed:
        expected = " or ".join(f"{r}xN" for r in allowed)
        raise ValueError(f"{name} must be a {expected} array, got shape {arr.shape}")
    # One reduction instead of an elementwise test: a NaN or inf makes the sum non-finite
    # (an overflowing sum of finite values is re-checked elementwise).
    if not math.isfinite(arr.sum()) and not np.isfinite(arr).all():
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise ValueError(
            f"{name} contains a non-finite value ({arr[tuple(bad)]}) at row {bad[0]}, "
            f"column (robot) {bad[1]}"
        )
    return arr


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
            f"{a_name} has {a.shape[1]} columns (robots) but {b_name} has {b.shape[1]}; "
            "both need one column per robot"
        )
    return int(a.shape[1])


def positive_float(value: float, name: str, *, allow_zero: bool = False) -> float:
    """Return ``value`` as a float after checking it is finite and positive.

    Parameters
    ----------
    value : float
        The candidate number.
    name : str
        Argument name used in error messages.
    allow_zero : bool, optional
        Accept zero as well.

    Returns
    -------
    float
        The validated number.

    Raises
    ------
    ValueError
        If the value is not a finite positive (or non-negative) real number.
    """
    try:
        out = float(value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a real number, got {value!r}") from exc
    if not np.isfinite(out) or out < 0.0 or (out == 0.0 and not allow_zero):
        kind = "non-negative" if allow_zero else "positive"
        raise ValueError(f"{name} must be a finite {kind} number, got {value!r}")
    return out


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
    wanted = f"{name} must be 4 finite numbers (xmin, xmax, ymin, ymax) [m]"
    if isinstance(value, str | bytes):
        raise ValueError(f"{wanted}, got the string {value!r}")
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{wanted}, got {value!r}") from exc
    if arr.dtype.kind not in "iuf":
        raise ValueError(f"{wanted}, got {value!r}")
    box = arr.astype(np.float64).ravel()
    if box.size != 4 or not np.isfinite(box).all():
        raise ValueError(f"{wanted}, got {value!r}")
    return (float(box[0]), float(box[1]), float(box[2]), float(box[3]))


def check_instance(value: object, kind: type, name: str) -> None:
    """Raise ``ValueError`` unless ``value`` is None or an instance of ``kind``.

    Parameters
    ----------
    value : object
        The argument.
    kind : type
        Its expected type.
    name : str
        Argument name used in the message.
    """
    if value is not None and not isinstance(value, kind):
        raise ValueError(
            f"{name} must be a {kind.__name__} or None, got {type(value).__name__} {value!r}"
        )
