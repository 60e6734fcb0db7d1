"""A run's sweep.json says which machine and library builds its rows came from."""

from __future__ import annotations

import json

import numpy as np
import scipy

from experiments import LocalBackend, run_sweep
from experiments.platform_info import PACKAGES, platform_record, platforms_of
from tests.experiments._grid import TINY


def test_the_record_names_the_processor_packages_and_blas_kernels():
    record = platform_record()
    assert set(record) == {
        "python",
        "system",
        "machine",
        "processor",
        "packages",
        "numpy_simd",
        "blas",
    }
    assert record["packages"]["numpy"] == np.__version__
    assert record["packages"]["scipy"] == scipy.__version__
    assert set(record["packages"]) == set(PACKAGES)
    assert all(v is not None for v in record["packages"].values())  # all installed here
    # every loaded BLAS is named; an OpenBLAS (PyPI's numpy and scipy wheels each bring one)
    # also says which kernels it picked for this processor
    assert record["blas"] and all(b["internal_api"] and b["version"] for b in record["blas"])
    numpy_blas = np.show_config(mode="dicts")["Build Dependencies"]["blas"]["name"]
    if "openblas" in numpy_blas:
        openblas = [b for b in record["blas"] if b["internal_api"] == "openblas"]
        assert openblas and all(b["architecture"] for b in openblas)
    assert json.loads(json.dumps(record)) == record  # plain JSON


def test_platforms_accumulate_per_machine(tmp_path):
    here = {"processor": "this one"}
    other = {"processor": "another one"}
    path = tmp_path / "sweep.json"
    assert platforms_of(path, here) == [here]  # no file yet
    path.write_text("not json")
    assert platforms_of(path, here) == [here]  # unreadable: none earlier
    path.write_text(json.dumps({"gutopt_version": "0.1.0", "sweep": {}}))
    assert platforms_of(path, here) == [here]  # written before platforms were recorded
    path.write_text(json.dumps({"platforms": [other]}))
    assert platforms_of(path, here) == [other, here]  # resumed on another machine
    path.write_text(json.dumps({"platforms": [other, here]}))
    assert platforms_of(path, here) == [other, here]  # the same machine again: once


def test_a_sweep_and_its_resume_record_the_machine_once(tmp_path):
    sweep = TINY.with_changes(trials=1, team_sizes=(1,), speed_ratios=(1.5,), max_steps=20)
    with LocalBackend(1) as backend:
        run_sweep(sweep, tmp_path, backend=backend, progress=False)
        meta = json.loads((tmp_path / "sweep.json").read_text())
        assert meta["platforms"] == [platform_record()]
        run_sweep(sweep, tmp_path, backend=backend, progress=False, resume=True)
    assert json.loads((tmp_path / "sweep.json").read_text())["platforms"] == [platform_record()]
