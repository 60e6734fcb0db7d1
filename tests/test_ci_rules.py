"""The suite's CI rule (tests/conftest.py): a skip fails the run when ``CI`` is set."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

CONFTEST = Path(__file__).with_name("conftest.py")

SAMPLE = """
import pytest

def test_passes():
    pass

def test_skips():
    pytest.skip("optional solver missing")

@pytest.mark.skipif(True, reason="marker says so")
def test_marked():
    pass

@pytest.mark.xfail(reason="known bug", strict=True)
def test_expected_failure():
    assert False
"""


def _run(folder: Path, ci: str | None) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if k != "CI"}
    if ci is not None:
        env["CI"] = ci
    return subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", str(folder)],
        capture_output=True,
        text=True,
        env=env,
        cwd=folder,
        check=False,
    )


@pytest.fixture
def sample(tmp_path: Path) -> Path:
    shutil.copy(CONFTEST, tmp_path / "conftest.py")
    (tmp_path / "test_sample.py").write_text(SAMPLE)
    return tmp_path


def test_outside_ci_a_skip_stays_a_skip(sample):
    run = _run(sample, None)
    assert run.returncode == 0, run.stdout
    assert "1 passed, 2 skipped, 1 xfailed" in run.stdout


def test_in_ci_every_skip_fails_the_run_with_its_reason(sample):
    run = _run(sample, "1")
    assert run.returncode == 1, run.stdout
    assert "FAILED test_sample.py::test_skips - skipped in CI" in run.stdout
    assert "optional solver missing" in run.stdout
    assert "ERROR test_sample.py::test_marked - skipped in CI" in run.stdout
    assert "1 xfailed" in run.stdout  # an expected failure is not a skip


def test_in_ci_a_module_level_skip_fails_its_collection(sample):
    (sample / "test_sample.py").write_text('import pytest\npytest.importorskip("no_such_mod")\n')
    run = _run(sample, "1")
    assert run.returncode != 0 and "skipped in CI" in run.stdout and "no_such_mod" in run.stdout
