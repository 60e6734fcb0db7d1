"""Append-only CSV of result rows that survives a kill at any moment.

Guarantees
----------
* The header is written once, by writing a temporary file and ``os.replace``-ing it into
  place, so ``results.csv`` never exists without its complete header.
* Each row is formatted in memory and written with one ``write`` on a file opened with
  ``O_APPEND``, then ``fsync``-ed. Only the calling process writes (workers return rows).
  A kill can therefore leave at most one incomplete last line (e.g. on power loss); opening
  the store discards such a trailing partial line (it has no newline yet), so a resumed run
  simply runs that episode again.
* Every row carries an ``episode_key``; appending a key that is already present raises, so
  the file never holds a duplicate.
"""

from __future__ import annotations

import csv
import io
import os
from pathlib import Path

from experiments.worker import Row

__all__ = [
    "DISPLAY_ORDER",
    "RESULTS_FILE",
    "ResultStore",
    "load_results",
    "sort_rows",
    "write_atomic",
]

#: File name of the per-episode rows inside a results directory.
RESULTS_FILE = "results.csv"

#: Order of methods in tables and figures (the paper's bar order).
DISPLAY_ORDER: tuple[str, ...] = ("cb", "pp", "gut", "voronoi", "gut-greedy", "gut-maximin-pure")


def _format(values: list[object]) -> str:
    buffer = io.StringIO()
    csv.writer(buffer, lineterminator="\n").writerow(values)
    return buffer.getvalue()


def _fsync_directory(directory: Path) -> None:
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:  # not supported on this platform
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def write_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file and ``os.replace`` (atomic)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o666)
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as handle:
            handle.write(text)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    _fsync_directory(path.parent)


class ResultStore:
    """The rows of one results file, with atomic appends (see the module notes).

    Parameters
    ----------
    path : str or pathlib.Path
        The CSV file (created with its parent directory on the first append).
    writable : bool
        Open for appending: a trailing partial line is then cut from the file. Read-only
        stores (``writable=False``, for reports while a run may still be writing) ignore
        such a line and never modify the file.

    Raises
    ------
    ValueError
        If the existing file is damaged other than by a partial last line (a row with the
        wrong number of fields, a missing ``episode_key`` column, a duplicated key).
    """

    def __init__(self, path: str | os.PathLike[str], *, writable: bool = True) -> None:
        self.path = Path(path)
        self.writable = writable
        self.columns: list[str] | None = None
        self._rows: list[dict[str, str]] = []
        self._keys: set[str] = set()
        self._fd: int | None = None
        self.discarded_bytes = 0
        self._read()

    def _read(self) -> None:
        if not self.path.exists():
            return
        data = self.path.read_bytes()
        keep = data.rfind(b"\n") + 1
        self.discarded_bytes = len(data) - keep
        if self.discarded_bytes and self.writable:
            self._cut(keep)
        reader = csv.reader(io.StringIO(data[:keep].decode("utf-8"), newline=""))
        header = next(reader, None)
        if header is None:
            return
        if "episode_key" not in header:
            raise ValueError(f"{self.path}: no 'episode_key' column; not a results file")
        key_index = header.index("episode_key")
        for line, values in enumerate(reader, start=2):
            if len(values) != len(header):
                raise ValueError(
                    f"{self.path}:{line}: expected {len(header)} fields, got {len(values)}"
                )
            key = values[key_index]
            if key in self._keys:
                raise ValueError(f"{self.path}:{line}: duplicate episode_key {key}")
            self._keys.add(key)
            self._rows.append(dict(zip(header, values, strict=True)))
        self.columns = header

    def _cut(self, keep: int) -> None:
        """Drop a trailing partial line (a kill during a write): keep the first bytes."""
        if keep == 0:  # not even a complete header: start afresh
            self.path.unlink()
            return
        with open(self.path, "r+b") as handle:
            handle.truncate(keep)
            handle.flush()
            os.fsync(handle.fileno())

    def __len__(self) -> int:
        return len(self._rows)

    def __contains__(self, key: object) -> bool:
        return key in self._keys

    @property
    def keys(self) -> frozenset[str]:
        """Episode keys present."""
        return frozenset(self._keys)

    def rows(self) -> list[dict[str, str]]:
        """All rows as strings, in file order (use :func:`sort_rows` for grid order)."""
        return [dict(r) for r in self._rows]

    def append(self, row: Row) -> None:
        """Append one complete row atomically and durably.

        Raises
        ------
        ValueError
            If the row's columns differ from the file's header, its key is already present,
            or a value contains a line break.
        """
        if not self.writable:
            raise ValueError(f"{self.path} was opened read-only")
        key = str(row["episode_key"])
        if key in self._keys:
            raise ValueError(f"episode {key} is already in {self.path}; refusing a duplicate row")
        if self.columns is None:
            self.columns = list(row)
            write_atomic(self.path, _format(self.columns))
        if list(row) != self.columns:
            missing = sorted(set(self.columns) - set(row))
            extra = sorted(set(row) - set(self.columns))
            raise ValueError(
                f"row columns differ from the header of {self.path} "
                f"(missing {missing}, extra {extra}); write to a new results directory"
            )
        strings = ["" if v is None else str(v) for v in row.values()]
        if any("\n" in s or "\r" in s for s in strings):
            raise ValueError("result values must not contain line breaks")
        data = _format(strings).encode("utf-8")
        if self._fd is None:
            self._fd = os.open(self.path, os.O_WRONLY | os.O_APPEND)
        written = os.write(self._fd, data)
        while written < len(data):  # never for regular files; kept for completeness
            written += os.write(self._fd, data[written:])
        os.fsync(self._fd)
        self._keys.add(key)
        self._rows.append(dict(zip(self.columns, strings, strict=True)))

    def close(self) -> None:
        """Close the file descriptor (appending again reopens it)."""
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None

    def __enter__(self) -> ResultStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _rank(method: str) -> tuple[int, str]:
    return (DISPLAY_ORDER.index(method), "") if method in DISPLAY_ORDER else (99, method)


def sort_rows(rows: list[dict[str, str]]) -> list[dict[str, str]]:
    """Rows in grid order: team size, speed ratio, method (:data:`DISPLAY_ORDER`), trial."""
    return sorted(
        rows,
        key=lambda r: (
            int(r["n_pursuers"]),
            float(r["speed_ratio"]),
            _rank(r["method"]),
            int(r["trial"]),
            r["episode_key"],
        ),
    )


def load_results(directory: str | os.PathLike[str]) -> list[dict[str, str]]:
    """Read the rows of ``DIR/results.csv`` in grid order (a partial last line is ignored).

    Raises
    ------
    FileNotFoundError
        If the directory holds no results file.
    """
    path = Path(directory) / RESULTS_FILE
    if not path.exists():
        raise FileNotFoundError(f"no {RESULTS_FILE} in {directory}")
    return sort_rows(ResultStore(path, writable=False).rows())
