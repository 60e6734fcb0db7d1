"""Suite-wide rule: in CI (``CI`` set, as ``.ci/run`` does) a skipped test fails the run.

CI installs every optional solver and the rps V2.0.0 copy is beside the checkout, so a skip
there means a test silently did nothing. Outside CI a skip stays a skip (a clone without
the reference rps, say) and ``-ra`` lists it with its reason. Expected failures (``xfail``)
are not skips and are left alone.
"""

from __future__ import annotations

import os

import pytest


def _in_ci() -> bool:
    return bool(os.environ.get("CI"))


def _reason(longrepr: object) -> str:
    if isinstance(longrepr, tuple) and len(longrepr) == 3:  # (path, line, "Skipped: ...")
        return str(longrepr[2])
    return str(longrepr)


def _fail_skip(report: pytest.TestReport | pytest.CollectReport) -> None:
    report.outcome = "failed"
    report.longrepr = (
        f"skipped in CI, where every optional dependency is installed: {_reason(report.longrepr)}"
    )


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo[None]):
    outcome = yield
    report = outcome.get_result()
    if _in_ci() and report.skipped and not hasattr(report, "wasxfail"):
        _fail_skip(report)


@pytest.hookimpl(hookwrapper=True)
def pytest_make_collect_report(collector: pytest.Collector):
    outcome = yield
    report = outcome.get_result()
    if _in_ci() and report.skipped:  # a module-level importorskip or skip
        _fail_skip(report)
