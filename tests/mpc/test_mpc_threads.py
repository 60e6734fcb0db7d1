"""Batches split over threads, one compiled library instance each: the serial numbers."""

from __future__ import annotations

import pickle
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from mpc import MPCSettings, SolveStatus, UnicycleMPC
from mpc.threads import ThreadedWorkspace, split
from mpc.workspace import Workspace


@pytest.fixture(scope="module")
def compiled(tmp_path_factory) -> tuple[UnicycleMPC, UnicycleMPC]:
    """A serial and a 3-thread compiled MPC (horizon 5: one C build of about a second)."""
    directory = str(tmp_path_factory.mktemp("codegen"))
    serial = UnicycleMPC(MPCSettings(horizon=5, codegen=True, codegen_dir=directory))
    threaded = UnicycleMPC(MPCSettings(horizon=5, codegen=True, codegen_dir=directory, threads=3))
    return serial, threaded


def _fill(work, rng: np.random.Generator) -> None:
    work.inputs[0][:] = rng.uniform(-0.1, 0.1, work.inputs[0].shape)
    work.inputs[1][:] = rng.uniform(-1.0, 1.0, work.inputs[1].shape)
    for i, bound in ((2, -0.2), (3, 0.2), (4, -0.39), (5, 0.39), (6, 0.0), (7, 0.0)):
        work.inputs[i][:] = bound


def _assert_same_answers(reference, work, rng: np.random.Generator) -> None:
    """Fill both with the same random draws, evaluate both, compare the outputs' bytes."""
    state = rng.bit_generator.state
    _fill(reference, rng)
    rng.bit_generator.state = state
    _fill(work, rng)
    assert reference() and work()
    assert work.output_buffer.tobytes() == reference.output_buffer.tobytes()


def test_split_covers_the_rows_in_near_equal_blocks():
    assert split(5, 2) == [(0, 3), (3, 5)]
    assert split(7, 3) == [(0, 3), (3, 5), (5, 7)]
    assert split(2, 4) == [(0, 1), (1, 2)]
    assert split(1, 1) == [(0, 1)]
    with pytest.raises(ValueError, match="parts"):
        split(3, 0)


def test_library_instances_are_separate_files(compiled):
    _, threaded = compiled
    library = threaded.codegen_report.library
    copies = sorted(library.parent.glob(f"{library.stem}.instance*.so"))
    assert [c.name for c in copies] == [f"{library.stem}.instance{t}.so" for t in (1, 2)]
    assert len({c.stat().st_ino for c in [library, *copies]}) == 3  # three dlopen handles


@pytest.mark.parametrize("m", [2, 5, 7])
def test_threaded_workspace_equals_the_serial_map_bit_for_bit(compiled, m):
    serial, threaded = compiled
    reference = Workspace(serial._fused.map(m))
    work = ThreadedWorkspace(threaded._instances, m)
    rng = np.random.default_rng(m)
    for _ in range(30):  # the threads run at once: any shared memory would show here
        _assert_same_answers(reference, work, rng)
    work.close()


def test_threaded_closed_loop_equals_the_serial_one(compiled):
    serial, threaded = compiled
    rng = np.random.default_rng(4)
    x = np.vstack([rng.uniform(-1.2, 1.2, (2, 7)), rng.uniform(-np.pi, np.pi, (1, 7))])
    targets = rng.uniform(-1.2, 1.2, (2, 7))
    limits = np.array([0.096, 0.126, 0.18, 0.2, 0.2, 0.15, 0.1])
    for step in range(40):
        a = serial.solve_batch(x, targets, max_speed=limits)
        b = threaded.solve_batch(x, targets, max_speed=limits)
        for field in ("u0", "inputs", "predicted_states", "codes", "cost", "stationarity"):
            assert getattr(a, field).tobytes() == getattr(b, field).tobytes(), (step, field)
        x = serial.model.rollout(x, a.u0[:, None, :])[:, 1, :]
    assert isinstance(threaded._workspaces[7], ThreadedWorkspace)
    assert SolveStatus.OPTIMAL in b.statuses and b.failures == 0  # solved, not fallbacks


def test_a_failed_block_fails_the_call_and_the_robots_fall_back(compiled, monkeypatch):
    _, threaded = compiled
    threaded.reset()
    x = np.array([[0.0, 0.5, -0.5, 0.2], [0.0, -0.5, 0.5, 0.1], [0.0, 1.0, 2.0, -1.0]])
    targets = np.array([[0.8, -0.6, 0.1, 0.0], [0.3, 0.4, -0.7, 0.5]])
    threaded.solve_batch(x, targets)
    failing = threaded._workspaces[4]._parts[1]  # the block of robot 2 (blocks 0-1, 2, 3)
    call = Workspace.__call__
    monkeypatch.setattr(Workspace, "__call__", lambda self: call(self) and self is not failing)
    plans = threaded.solve_batch(x, targets)
    # as one failed serial call: every robot gets its documented fallback
    assert set(plans.statuses) == {SolveStatus.FALLBACK_SHIFTED}
    assert np.isfinite(plans.u0).all()


def test_threaded_mpc_pickles(compiled):
    _, threaded = compiled
    copy = pickle.loads(pickle.dumps(threaded))
    x = np.array([[0.0, 0.5], [0.0, -0.5], [0.0, 1.0]])
    a, b = (
        threaded.solve_batch(x, [[0.5, 0.0], [0.0, 0.5]]),
        copy.solve_batch(x, [[0.5, 0.0], [0.0, 0.5]]),
    )
    assert a.u0.tobytes() == b.u0.tobytes()


def test_batch_sizes_share_one_set_of_worker_threads(compiled):
    _, threaded = compiled
    rng = np.random.default_rng(6)
    for m in (6, 4, 6, 3):  # a batch shrinking and growing, as episodes end and start
        x = np.vstack([rng.uniform(-1.0, 1.0, (2, m)), rng.uniform(-np.pi, np.pi, (1, m))])
        threaded.solve_batch(x, rng.uniform(-1.0, 1.0, (2, m)))
    works = [threaded._workspaces[m] for m in (6, 4, 3)]
    assert all(w._pool is threaded._pool for w in works)
    assert threaded._pool._max_workers == 2  # three instances: two worker threads


def test_a_shut_down_pool_evaluates_every_block_here(compiled):
    serial, threaded = compiled
    reference = Workspace(serial._fused.map(5))
    pool = ThreadPoolExecutor(max_workers=2)
    work = ThreadedWorkspace(threaded._instances, 5, pool)
    pool.shutdown()
    _assert_same_answers(reference, work, np.random.default_rng(8))
