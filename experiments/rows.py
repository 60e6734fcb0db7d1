"""What a saved result row must hold before a resume, a report or the figures use it.

:func:`check_rows` parses every row the way the runner, the statistics and the figures
will (the configuration fields, the trial index, the capture flag and time, the metric
columns), so a damaged file is refused with one message naming the file, the line, the
column and the value, before any episode runs or any summary is written.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

from experiments.store import ResultsError
from experiments.sweep import config_from_row

__all__ = ["NUMERIC_COLUMNS", "check_rows"]

#: Columns the statistics read as floating-point numbers (finite, or empty for none).
NUMERIC_COLUMNS: tuple[str, ...] = ("mean_path_length", "mean_actuation_energy", "wall_time")


def _number(value: str, column: str, where: str, *, integer: bool = False) -> float:
    try:
        number = int(value) if integer else float(value)
    except ValueError:
        kind = "an integer" if integer else "a number"
        raise ResultsError(f"{where}: column {column!r} is {value!r}, not {kind}") from None
    if not math.isfinite(number) or number < 0:
        raise ResultsError(f"{where}: column {column!r} is {value!r}, not a finite value >= 0")
    return number


def check_rows(rows: Sequence[dict[str, str]], path: str | Path) -> None:
    """Raise :class:`~experiments.store.ResultsError` at the first row a reader would choke on.

    Parameters
    ----------
    rows : sequence of dict
        The rows in file order (as :meth:`experiments.store.ResultStore.rows` returns
        them; row ``k`` is line ``k + 2`` of the file).
    path : str or path-like
        The file, for the message.
    """
    for index, row in enumerate(rows):
        where = f"{path}:{index + 2}"
        try:
            config_from_row(row)
        except ValueError as exc:
            raise ResultsError(f"{where}: {exc}") from None
        for column in ("trial", "steps"):
            if column not in row:
                raise ResultsError(f"{where}: no {column!r} column; not a results file")
            _number(row[column], column, where, integer=True)
        captured = row.get("captured")
        if captured not in ("True", "False"):
            raise ResultsError(f"{where}: column 'captured' is {captured!r}, not True or False")
        capture_time = row.get("capture_time", "")
        if (captured == "True") != (capture_time != ""):
            raise ResultsError(
                f"{where}: column 'capture_time' is {capture_time!r} but captured is {captured}"
            )
        if capture_time:
            _number(capture_time, "capture_time", where)
        for column in NUMERIC_COLUMNS:
            if column not in row:
                raise ResultsError(f"{where}: no {column!r} column; not a results file")
            _number(row[column], column, where)
