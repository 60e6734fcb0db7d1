"""Another process holding a results directory's lock, for the tests of the refusals."""

from __future__ import annotations

import contextlib
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

from experiments.store import LOCK_FILE


@contextlib.contextmanager
def lock_held_elsewhere(directory: Path, *, pid_written: bool = True) -> Iterator[int]:
    """Hold ``directory``'s results lock from another process while in the block.

    With ``pid_written`` the holder takes it as every command does
    (``experiments.store.results_lock``: the OS lock, then its PID into the file); without,
    it takes only the OS lock on an existing lock file, as a holder is between the two.
    Yields the holder's PID; the holder is killed when the block ends.
    """
    if pid_written:
        code = (
            "import time\nfrom experiments.store import results_lock\n"
            f"with results_lock({str(directory)!r}):\n"
            "    print('locked', flush=True)\n    time.sleep(60)\n"
        )
    else:
        code = (
            "import fcntl, os, time\n"
            f"fd = os.open({str(directory / LOCK_FILE)!r}, os.O_RDWR)\n"
            "fcntl.flock(fd, fcntl.LOCK_EX)\n"
            "print('locked', flush=True)\ntime.sleep(60)\n"
        )
    holder = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout is not None
        assert holder.stdout.readline().strip() == "locked"
        yield holder.pid
    finally:
        holder.kill()
        holder.wait(timeout=10)
        if holder.stdout is not None:
            holder.stdout.close()
