"""Backends: every item once, failures name their item, bad settings are refused."""

from __future__ import annotations

import pytest

from experiments.backends import LocalBackend, TaskFailed, make_backend


def square_or_fail(x: int) -> int:
    if x == 13:
        raise ArithmeticError(f"unlucky {x}")
    return x * x


def backends():
    yield LocalBackend(1)
    yield LocalBackend(2)
    try:
        import distributed  # noqa: F401
    except ImportError:
        return
    from experiments.backends import DaskBackend

    yield DaskBackend(n_workers=1, processes=False)


def test_every_item_once_and_failures_name_the_item():
    for backend in backends():
        with backend:
            pairs = list(backend.map_unordered(square_or_fail, range(10)))
            assert sorted(pairs) == [(x, x * x) for x in range(10)], backend.name
            assert list(backend.map_unordered(square_or_fail, [])) == []
            with pytest.raises(TaskFailed) as info:
                list(backend.map_unordered(square_or_fail, [1, 13, 2]))
            assert info.value.item == 13 and isinstance(info.value.__cause__, ArithmeticError)
            assert "unlucky 13" in str(info.value)


def test_bad_backend_settings_raise():
    with pytest.raises(ValueError, match="jobs must be an integer >= 1"):
        LocalBackend(0)
    with pytest.raises(ValueError, match="start_method"):
        LocalBackend(2, start_method="teleport")
    with pytest.raises(ValueError, match="backend must be one of"):
        make_backend("slurm")
    with pytest.raises(ValueError, match="--scheduler needs --backend dask"):
        make_backend("local", scheduler="tcp://127.0.0.1:8786")
