"""The exported main.py on the real rps (V2.0.0 copy and PyPI v1), as on the hardware.

Each case exports a folder, then ``gutopt-robotarium run`` executes its main.py in a fresh
interpreter, headless, with casadi, osqp, highspy, qpsolvers, daqp, control and this
project's own packages blocked.  The experiment must capture with no rps error.
"""

from __future__ import annotations

import json

import pytest

from gutopt.robotarium import cli
from tests._rps import v1_root, v2_copy


@pytest.fixture(scope="module")
def rps_v2(tmp_path_factory):
    return v2_copy(tmp_path_factory.mktemp("rps"))


def _run(capsys, folder, rps_root):
    assert cli.main(["run", str(folder), "--rps", str(rps_root)]) == 0
    return json.loads(capsys.readouterr().out)


@pytest.mark.parametrize(
    "method, pursuers, ratio, api",
    [
        ("gut", 3, 1.05, "V2.0.0"),
        ("cb", 1, 1.5, "V2.0.0"),
        ("pp", 3, 1.5, "V2.0.0"),
        ("voronoi", 5, 1.05, "V2.0.0"),
        ("gut", 3, 1.05, "v1"),
    ],
)
def test_exported_script_captures_without_rps_errors(
    tmp_path, capsys, rps_v2, method, pursuers, ratio, api
):
    folder = tmp_path / "exp"
    args = ["export", "--method", method, "--pursuers", str(pursuers), "--ratio", str(ratio)]
    assert cli.main([*args, "--seed", "0", "--max-steps", "1500", "--out", str(folder)]) == 0
    capsys.readouterr()
    result = _run(capsys, folder, rps_v2 if api == "V2.0.0" else v1_root())
    assert result["rps"].startswith(api)
    assert result["captured"] and result["errors"] == {}
    assert 0 < result["steps"] <= 1500
    assert result["capture_time"] == pytest.approx(result["steps"] * 0.033)
    assert len(result["path_length"]) == pursuers + 1 and min(result["path_length"]) > 0
    assert result["config"]["method"] == method and result["compute_ms_mean"] > 0
    # the slowest controller share and the slowest rps barrier call are parts of iterations
    assert 0 < result["decision_ms_max"] <= result["compute_ms_max"]
    assert 0 < result["barrier_ms_max"] <= result["compute_ms_max"]
    if method == "gut":
        assert sum(result["decisions"].values()) >= 1
