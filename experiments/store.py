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
  the file never holds a duplicate. A file that holds some anyway (written by an older
  version, or by two runs before the directory lock existed) is refused with a message,
  except by a store opened with ``repair=True`` (a resumed run), which keeps the first row
  of each key, rewrites the file atomically and reports how many rows it dropped.
* A file that cannot be used (a directory, unreadable, not UTF-8, a byte-order mark, NUL
  bytes, a row with the wrong number of fields, no ``episode_key`` column) raises
  :class:`ResultsError`, whose message names the file and the problem; nothing is modified.
* :func:`results_lock` holds an OS lock on a results directory (``fcntl.flock``, or
  ``msvcrt.locking`` on Windows) for the duration of a run, so a second writer is refused
  with :class:`ResultsLockedError` instead of interleaving rows with the first.
"""

from __future__ import annotations

import codecs
import contextlib
import csv
import io
import os
import threading
from collections.abc import Iterator
from pathlib import Path

from experiments.worker import Row

__all__ = [
    "DISPLAY_ORDER",
    "LOCK_FILE",
    "RESULTS_FILE",
    "ResultStore",
    "ResultsError",
    "ResultsLockedError",
    "load_results",
    "results_lock",
    "sort_rows",
    "write_atomic",
]

#: File name of the per-episode rows inside a results directory.
RESULTS_FILE = "results.csv"

#: File a run locks inside its results directory (it holds the locking process's id).
LOCK_FILE = ".gutopt-experiments.lock"


class ResultsError(ValueError):
    """A results directory or file that cannot be used; the message names it and why."""


class ResultsLockedError(ResultsError):
    """Another process is writing to the results directory (it holds the lock)."""


def _reason(exc: OSError) -> str:
    return exc.strerror or type(exc).__name__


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


def write_atomic(path: Path, text: str | bytes) -> None:
    """Write ``text`` (str as UTF-8, or bytes) to ``path`` atomically.

    Through a temporary file beside it, fsynced, then ``os.replace``.

    Raises
    ------
    ResultsError
        If the file or its directory cannot be written (naming the path and the reason).
    """
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o666)
        data = text.encode("utf-8") if isinstance(text, str) else text
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except OSError as exc:
        with contextlib.suppress(OSError):
            tmp.unlink(missing_ok=True)
        raise ResultsError(f"cannot write {path}: {_reason(exc)}") from exc
    except BaseException:
        with contextlib.suppress(OSError):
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
    repair : bool
        With ``writable``: keep the first row of each duplicated ``episode_key`` and rewrite
        the file without the others (see :attr:`dropped_duplicates`) instead of refusing it.

    Raises
    ------
    ResultsError
        If the file cannot be used (see the module notes): the message names the file, the
        line where that applies, and the problem.
    """

    def __init__(
        self, path: str | os.PathLike[str], *, writable: bool = True, repair: bool = False
    ) -> None:
        self.path = Path(path)
        self.writable = writable
        self.columns: list[str] | None = None
        self._rows: list[dict[str, str]] = []
        self._keys: set[str] = set()
        self._fd: int | None = None
        self.discarded_bytes = 0
        self.dropped_duplicates = 0
        self._read(repair and writable)

    def _load(self) -> bytes | None:
        try:
            if not self.path.exists():
                return None
            return self.path.read_bytes()
        except IsADirectoryError:
            raise ResultsError(f"{self.path} is a directory, not a results file") from None
        except OSError as exc:
            raise ResultsError(f"cannot read {self.path}: {_reason(exc)}") from exc

    def _read(self, repair: bool) -> None:
        data = self._load()
        if data is None:
            return
        keep = data.rfind(b"\n") + 1
        if data.startswith(codecs.BOM_UTF8):
            raise ResultsError(
                f"{self.path} starts with a UTF-8 byte-order mark: it was saved by another "
                "program (a spreadsheet?), not by gutopt; restore the original file or use "
                "another --out directory"
            )
        try:
            text = data[:keep].decode("utf-8")
            lines = list(csv.reader(io.StringIO(text, newline="")))
        except UnicodeDecodeError as exc:
            raise ResultsError(
                f"{self.path} is not a UTF-8 CSV file (undecodable byte at offset {exc.start}); "
                "not a results file"
            ) from None
        except csv.Error as exc:
            raise ResultsError(f"{self.path} is not a valid CSV file: {exc}") from None
        if not lines:
            if keep < len(data) and self.writable:
                self._cut(keep)
            self.discarded_bytes = len(data) - keep
            return
        header = lines[0]
        if "episode_key" not in header:
            raise ResultsError(f"{self.path}: no 'episode_key' column; not a results file")
        key_index = header.index("episode_key")
        first_line: dict[str, int] = {}
        duplicates: list[int] = []
        for line, values in enumerate(lines[1:], start=2):
            if len(values) != len(header):
                raise ResultsError(
                    f"{self.path}:{line}: expected {len(header)} fields, got {len(values)}"
                )
            key = values[key_index]
            if key in self._keys:
                if not repair:
                    raise ResultsError(
                        f"{self.path}:{line}: duplicate episode_key {key} (first on line "
                        f"{first_line[key]}); resume the run (--resume) to repair the file"
                    )
                duplicates.append(line)
                continue
            first_line[key] = line
            self._keys.add(key)
            self._rows.append(dict(zip(header, values, strict=True)))
        self.columns = header
        self.discarded_bytes = len(data) - keep
        if duplicates:
            drop = set(duplicates)
            raw = data[:keep].split(b"\n")[:-1]  # one entry per line (no line breaks in cells)
            kept = [line for number, line in enumerate(raw, start=1) if number not in drop]
            write_atomic(self.path, b"".join(line + b"\n" for line in kept).decode("utf-8"))
            self.dropped_duplicates = len(duplicates)
        elif self.discarded_bytes and self.writable:
            self._cut(keep)

    def _cut(self, keep: int) -> None:
        """Drop a trailing partial line (a kill during a write): keep the first bytes."""
        try:
            if keep == 0:  # not even a complete header: start afresh
                self.path.unlink()
                return
            with open(self.path, "r+b") as handle:
                handle.truncate(keep)
                handle.flush()
                os.fsync(handle.fileno())
        except OSError as exc:
            raise ResultsError(f"cannot repair {self.path}: {_reason(exc)}") from exc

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
        ResultsError
            If the row's columns differ from the file's header (a ``ValueError``; the
            commands report it as a usage error, exit 2).
        ValueError
            If its key is already present, or a value contains a line break.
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
            raise ResultsError(
                f"row columns differ from the header of {self.path} "
                f"(missing {missing}, extra {extra}); write to a new results directory"
            )
        strings = ["" if v is None else str(v) for v in row.values()]
        if any("\n" in s or "\r" in s for s in strings):
            raise ValueError("result values must not contain line breaks")
        data = _format(strings).encode("utf-8")
        try:
            if self._fd is None:
                self._fd = os.open(self.path, os.O_WRONLY | os.O_APPEND)
            written = os.write(self._fd, data)
            while written < len(data):  # never for regular files; kept for completeness
                written += os.write(self._fd, data[written:])
            os.fsync(self._fd)
        except OSError as exc:
            raise ResultsError(f"cannot append to {self.path}: {_reason(exc)}") from exc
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

    Every row is checked first (:func:`experiments.rows.check_rows`).

    Raises
    ------
    FileNotFoundError
        If the directory holds no results file.
    ResultsError
        If the file cannot be used (the message names it, the line and the problem).
    """
    from experiments.rows import check_rows  # rows imports this module

    path = Path(directory) / RESULTS_FILE
    if not path.exists():
        raise FileNotFoundError(f"no {RESULTS_FILE} in {directory}")
    rows = ResultStore(path, writable=False).rows()
    check_rows(rows, path)
    return sort_rows(rows)


_LOCKS: dict[str, tuple[int, int]] = {}  # resolved directory -> (fd, depth), this process
_LOCKS_GUARD = threading.Lock()


def _lock_fd(fd: int) -> bool:
    """Try to take an exclusive lock on ``fd`` without waiting; False if someone holds it."""
    try:
        import fcntl
    except ImportError:  # Windows
        import msvcrt

        try:
            msvcrt.locking(fd, msvcrt.LK_NBLCK, 1)
        except OSError:
            return False
        return True
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return False
    return True


def _holder(path: Path) -> str:
    """Name the process holding the lock file ``path`` (its PID, once the holder wrote it).

    The holder truncates the file and writes its PID after taking the lock, so a file read
    in between is empty (or, never written, unreadable): "another process" then.
    """
    with contextlib.suppress(OSError, ValueError):
        words = path.read_text(encoding="utf-8").split()
        if words:
            return f"process {int(words[0])}"
    return "another process"


@contextlib.contextmanager
def results_lock(directory: str | os.PathLike[str]) -> Iterator[Path]:
    """Hold the exclusive lock of a results directory (created if needed) while in the block.

    The lock is an OS lock on ``DIR/.gutopt-experiments.lock``: it is released when the block
    ends and also when the process dies (even by SIGKILL), so a stale lock file never blocks
    a later run. Re-entrant within a process.

    Parameters
    ----------
    directory : str or path-like
        The results directory.

    Yields
    ------
    pathlib.Path
        The directory.

    Raises
    ------
    ResultsLockedError
        If another process holds the lock.
    ResultsError
        If the directory cannot be created or the lock file cannot be opened (a file in
        the way, permission denied, ...).
    """
    out = Path(directory)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        raise ResultsError(f"cannot use {out} as a results directory: it is a file") from None
    except NotADirectoryError:
        raise ResultsError(
            f"cannot use {out} as a results directory: a part of the path is a file"
        ) from None
    except OSError as exc:
        raise ResultsError(f"cannot create the results directory {out}: {_reason(exc)}") from exc
    if not out.is_dir():
        raise ResultsError(f"cannot use {out} as a results directory: it is not a directory")
    key = str(out.resolve())
    with _LOCKS_GUARD:
        held = _LOCKS.get(key)
        if held is not None:
            _LOCKS[key] = (held[0], held[1] + 1)
    if held is None:
        lock_path = out / LOCK_FILE
        try:
            fd = os.open(lock_path, os.O_RDWR | os.O_CREAT, 0o666)
        except OSError as exc:
            raise ResultsError(f"cannot lock {out}: {lock_path}: {_reason(exc)}") from exc
        if not _lock_fd(fd):
            os.close(fd)
            raise ResultsLockedError(
                f"{out} is in use by {_holder(lock_path)} (another gutopt-experiments run is "
                "writing to it); wait for it to finish, or choose another --out directory"
            )
        with contextlib.suppress(OSError):
            os.ftruncate(fd, 0)
            os.write(fd, f"{os.getpid()}\n".encode())
        with _LOCKS_GUARD:
            _LOCKS[key] = (fd, 1)
    try:
        yield out
    finally:
        with _LOCKS_GUARD:
            fd, depth = _LOCKS[key]
            if depth > 1:
                _LOCKS[key] = (fd, depth - 1)
            else:
                del _LOCKS[key]
                os.close(fd)  # releases the lock
