"""One writer per results directory, repairs instead of crashes, named errors, no orphans.

The concurrency and kill cases run the real command line in real processes.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest

from experiments import ResultStore, load_results
from experiments.cli import main
from experiments.store import LOCK_FILE, ResultsError, ResultsLockedError, results_lock
from tests.experiments._grid import TINY_ARGS, deterministic
from tests.experiments._lock import lock_held_elsewhere

REPO = Path(__file__).resolve().parents[2]
ENV = dict(os.environ, PYTHONPATH=str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", ""))

#: Episodes that run for many seconds: no capture (1 um capture distance), 20,000 steps each.
LONG_ARGS = [
    "paper",
    "--pursuers",
    "3",
    "--ratios",
    "0.8",
    "--methods",
    "pp",
    "--trials",
    "4",
    "--max-steps",
    "20000",
    "--tracking",
    "proportional",
    "--capture-distance",
    "1e-6",  # no capture (the barrier keeps the pursuers apart): every episode runs 20000 steps
    "--no-progress",
    "--no-figures",
]


def _start(args, out):
    return subprocess.Popen(
        [sys.executable, "-m", "experiments", *args, "--out", str(out)],
        cwd=REPO,
        env=ENV,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )


def _wait_for(condition, timeout=60.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(0.02)
    return False


def _gone(pid):
    try:
        return psutil.Process(pid).status() == psutil.STATUS_ZOMBIE
    except psutil.NoSuchProcess:
        return True


def _running_workers(process, count):
    """The command's descendants once ``count`` pool workers run (plus the resource tracker)."""
    parent = psutil.Process(process.pid)
    found = []

    def ready():
        found[:] = parent.children(recursive=True)
        workers = [p for p in found if "resource_tracker" not in " ".join(p.cmdline())]
        return len(workers) >= count

    assert _wait_for(ready), "the pool's workers did not start"
    time.sleep(1.0)  # let them import and start their first episode
    return [p.pid for p in parent.children(recursive=True)]


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM])
def test_killing_the_command_leaves_no_worker_or_resource_tracker(sig, tmp_path):
    process = _start([*LONG_ARGS, "--jobs", "2"], tmp_path / "out")
    descendants = _running_workers(process, 2)
    assert len(descendants) >= 3  # two workers and multiprocessing's resource tracker
    process.send_signal(sig)
    code = process.wait(timeout=30)
    assert _wait_for(lambda: all(_gone(pid) for pid in descendants), timeout=10.0), [
        pid for pid in descendants if not _gone(pid)
    ]
    if sig == signal.SIGTERM:
        assert code == 143, process.stderr.read()
        assert "terminated (SIGTERM)" in process.stderr.read()
    else:
        assert code == -signal.SIGKILL
    process.stderr.close()
    results = tmp_path / "out" / "results.csv"
    if results.exists():  # whatever was saved is intact
        ResultStore(results, writable=False)


def test_a_second_writer_is_refused_while_a_run_holds_the_directory(tmp_path):
    out = tmp_path / "out"
    first = _start([*LONG_ARGS, "--jobs", "1"], out)
    try:
        assert _wait_for(lambda: (out / LOCK_FILE).exists() and (out / "sweep.json").exists())
        for extra in ([], ["--resume"]):
            second = subprocess.run(
                [sys.executable, "-m", "experiments", *LONG_ARGS, "--out", str(out), *extra],
                cwd=REPO,
                env=ENV,
                capture_output=True,
                text=True,
                timeout=120,
            )
            assert second.returncode == 2, second.stderr
            assert f"is in use by process {first.pid}" in second.stderr
            assert "Traceback" not in second.stderr
    finally:
        first.kill()
        first.wait()
        first.stderr.close()
    # the kill released the lock: the directory is usable again at once
    with results_lock(out):
        pass


@pytest.mark.parametrize("content", ["", "not a pid\n"])
def test_a_lock_taken_before_its_pid_is_written_names_another_process(tmp_path, content):
    # The holder takes the OS lock, then writes its PID: a second run reading the file in
    # between found it empty and failed with an IndexError traceback (seen when two fresh
    # runs started together) instead of the "in use" refusal.
    out = tmp_path / "out"
    out.mkdir()
    (out / LOCK_FILE).write_text(content)
    with lock_held_elsewhere(out, pid_written=False):
        with pytest.raises(ResultsLockedError, match="is in use by another process"):
            with results_lock(out):
                pass


def test_two_fresh_runs_into_one_directory_lose_no_row(tmp_path, reference_rows):
    out = tmp_path / "out"
    args = [*TINY_ARGS, "--jobs", "1", "--no-figures"]
    runs = [_start(args, out) for _ in range(2)]
    codes = sorted(p.wait(timeout=300) for p in runs)
    errors = [p.stderr.read() for p in runs]
    for p in runs:
        p.stderr.close()
    # either one was refused (it found the lock, or the other's rows and no --resume) ...
    assert codes == [0, 2], errors
    assert any("is in use by" in e or "already holds" in e for e in errors)
    # ... and the directory holds every episode exactly once
    assert deterministic(load_results(out)) == reference_rows


def test_resume_repairs_duplicated_rows(tmp_path, reference_dir, reference_rows, capsys):
    target = tmp_path / "copy"
    shutil.copytree(reference_dir, target)
    results = target / "results.csv"
    lines = results.read_bytes().splitlines(keepends=True)
    results.write_bytes(b"".join([*lines[:5], lines[2], lines[3], *lines[5:], lines[9]]))
    argv = [*TINY_ARGS, "--out", str(target), "--no-figures"]
    assert main(argv) == 2  # without --resume: refused, with a message
    assert "duplicate episode_key" in capsys.readouterr().err
    assert main([*argv, "--resume"]) == 0
    assert "removed 3 duplicate rows" in capsys.readouterr().err
    assert results.read_bytes() == b"".join(lines)  # exactly the original file again
    assert deterministic(load_results(target)) == reference_rows


def test_resume_with_another_seed_is_refused(tmp_path, reference_dir, capsys):
    target = tmp_path / "copy"
    shutil.copytree(reference_dir, target)
    before = (target / "results.csv").read_bytes()
    argv = [*TINY_ARGS, "--out", str(target), "--resume", "--no-figures", "--seed", "8"]
    assert main(argv) == 2  # the later --seed wins over TINY_ARGS' 7
    err = capsys.readouterr().err
    assert "another base seed" in err and "--seed 8" in err
    assert (target / "results.csv").read_bytes() == before


def _damage(kind, results):
    text = results.read_text()
    lines = text.splitlines(keepends=True)
    if kind == "wrong field count":
        results.write_text(text + "abc,1,2\n")
    elif kind == "no episode_key":
        results.write_text(text.replace("episode_key", "key", 1))
    elif kind == "non-numeric cell":
        header = lines[0].rstrip("\n").split(",")
        row = lines[3].rstrip("\n").split(",")
        row[header.index("mean_path_length")] = "abc"
        results.write_text("".join([*lines[:3], ",".join(row) + "\n", *lines[4:]]))
    elif kind == "non-numeric config cell":
        header = lines[0].rstrip("\n").split(",")
        row = lines[2].rstrip("\n").split(",")
        row[header.index("seed")] = "x7"
        results.write_text("".join([*lines[:2], ",".join(row) + "\n", *lines[3:]]))
    elif kind == "binary garbage":
        results.write_bytes(os.urandom(64).replace(b"\n", b"") + b"\x00\xff\xfe\n")
    elif kind == "UTF-8 BOM":
        results.write_bytes(b"\xef\xbb\xbf" + results.read_bytes())
    elif kind == "a directory":
        results.unlink()
        results.mkdir()
        (results / "x").write_text("x")
    else:
        raise AssertionError(kind)


DAMAGE = [
    ("wrong field count", "expected"),
    ("no episode_key", "no 'episode_key' column"),
    ("non-numeric cell", "'mean_path_length' is 'abc'"),
    ("non-numeric config cell", "column 'seed'"),
    ("binary garbage", "not a UTF-8 CSV file"),
    ("UTF-8 BOM", "byte-order mark"),
    ("a directory", "is a directory"),
]


@pytest.mark.parametrize("command", ["paper", "run"])
@pytest.mark.parametrize(("kind", "message"), DAMAGE)
def test_a_damaged_results_file_is_named_with_exit_2(
    command, kind, message, tmp_path, reference_dir, capsys
):
    target = tmp_path / "copy"
    shutil.copytree(reference_dir, target)
    results = target / "results.csv"
    _damage(kind, results)
    snapshot = sorted(p.name for p in results.iterdir()) if results.is_dir() else None
    before = None if results.is_dir() else results.read_bytes()
    if command == "paper":
        argv = [*TINY_ARGS, "--resume", "--no-figures", "--out", str(target)]
    else:
        argv = ["run", "--pursuers", "3", "--tracking", "proportional", "--max-steps", "50"]
        argv += ["--seed", "7", "--resume", "--no-figures", "--no-progress", "--out", str(target)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert str(results) in err and message in err, err
    assert "Traceback" not in err and err.count("error:") == 1
    if before is not None:
        assert results.read_bytes() == before  # nothing was touched
    else:
        assert sorted(p.name for p in results.iterdir()) == snapshot
    assert main(["report", str(target)]) == 2  # and report says the same
    assert message in capsys.readouterr().err


def test_unusable_output_directories_give_one_message_and_exit_2(tmp_path, capsys, monkeypatch):
    blocker = tmp_path / "a-file"
    blocker.write_text("not a directory")
    cases = [
        (blocker, "it is a file"),
        (blocker / "below", "a part of the path is a file"),
    ]
    for out, message in cases:
        for command in (["paper", *TINY_ARGS[1:]], ["run", "--tracking", "proportional"]):
            assert main([*command, "--no-figures", "--no-progress", "--out", str(out)]) == 2
            err = capsys.readouterr().err
            assert str(out) in err and message in err, err
    # Permission denied (injected: the tests may run as root, who is never denied).
    denied = tmp_path / "denied"
    real_open = os.open

    def no_permission(path, *args, **kwargs):
        if str(path).startswith(str(denied)):
            raise PermissionError(13, "Permission denied", str(path))
        return real_open(path, *args, **kwargs)

    monkeypatch.setattr(os, "open", no_permission)
    assert main([*TINY_ARGS, "--no-figures", "--out", str(denied)]) == 2
    err = capsys.readouterr().err
    assert str(denied) in err and "Permission denied" in err and "Traceback" not in err


def test_a_read_only_results_file_is_named(tmp_path, reference_dir, monkeypatch):
    target = tmp_path / "copy"
    shutil.copytree(reference_dir, target)
    real_open = os.open

    def read_only(path, flags, *args, **kwargs):
        if str(path).endswith("results.csv") and flags & os.O_WRONLY:
            raise PermissionError(13, "Permission denied", str(path))
        return real_open(path, flags, *args, **kwargs)

    monkeypatch.setattr(os, "open", read_only)
    store = ResultStore(target / "results.csv")
    row = dict(store.rows()[0], episode_key="new")
    with pytest.raises(ResultsError, match=r"cannot append to .*results\.csv: Permission denied"):
        store.append(row)
