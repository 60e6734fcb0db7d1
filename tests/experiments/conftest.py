"""Fixtures of the experiments tests (the tiny grid run once per session)."""

from __future__ import annotations

from pathlib import Path

import pytest

from experiments import LocalBackend, load_results, run_sweep
from tests.experiments._grid import TINY, deterministic


@pytest.fixture(scope="session")
def reference_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The tiny grid run once in-process (jobs=1)."""
    out = tmp_path_factory.mktemp("reference")
    with LocalBackend(1) as backend:
        run_sweep(TINY, out, backend=backend, progress=False)
    return out


@pytest.fixture(scope="session")
def reference_rows(reference_dir: Path) -> list[dict[str, str]]:
    return deterministic(load_results(reference_dir))
