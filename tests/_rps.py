"""The real rps, both APIs, side by side in one interpreter (they share the import name).

* rps V2.0.0: ``../shared/robotarium-rps-v2`` (read-only; or ``$GUTOPT_RPS_V2``), copied to
  a temporary folder and imported from there (:func:`v2_copy`, :func:`load_rps`).
* rps v1: PyPI's ``robotarium-python-simulator==0.0.0``, installed by the ``dev`` extra
  (nothing else installs a package named ``rps``).

:func:`load_rps` purges every ``rps`` module, imports the requested ones from the given
root and purges again, so the module objects returned keep working while a later load of
the other version does not see them.  The v1 ``barrier_certificates2`` needs quadprog, which
is not installed: a stand-in is injected (tests replace its solver by a capturing one).
"""

from __future__ import annotations

import contextlib
import importlib
import os
import shutil
import sys
import types
from importlib import metadata
from pathlib import Path

import numpy as np
import pytest
import qpsolvers
import scipy.sparse as sp

SHARED_RPS_V2 = Path(__file__).resolve().parents[1].parent / "shared" / "robotarium-rps-v2"


def v2_source() -> Path:
    """The read-only V2.0.0 folder (``$GUTOPT_RPS_V2``, else ``../shared/robotarium-rps-v2``).

    Missing: a failure in CI (``CI`` set), a skip naming the variable elsewhere (a clone
    without the reference copy beside it).
    """
    root = Path(os.environ.get("GUTOPT_RPS_V2", SHARED_RPS_V2))
    if not (root / "rps" / "robotarium.py").is_file():
        message = (
            f"rps V2.0.0 not found at {root}: set GUTOPT_RPS_V2 to a checkout of the "
            "Robotarium's Python simulator (the folder holding rps/)"
        )
        if os.environ.get("CI"):
            pytest.fail(message)
        pytest.skip(message)
    return root


def v2_copy(target: Path) -> Path:
    """Copy V2.0.0 (its ``rps`` package only) into ``target``; return the new root."""
    root = Path(target) / "rps-v2"
    if not (root / "rps").is_dir():
        shutil.copytree(v2_source() / "rps", root / "rps")
    return root


def v1_root() -> Path:
    """Folder holding the installed v1 ``rps`` package."""
    dist = metadata.distribution("robotarium-python-simulator")
    return Path(str(dist.locate_file("rps"))).parent


def _purge() -> None:
    for name in [m for m in sys.modules if m == "rps" or m.startswith("rps.")]:
        del sys.modules[name]


class _QuadprogStandIn(types.ModuleType):
    """Minimal ``quadprog`` (``solve_qp``) for v1's robust barriers: replaced by the tests."""

    def __init__(self) -> None:
        super().__init__("quadprog")
        self.solve_qp = self._unset

    @staticmethod
    def _unset(*args, **kwargs):  # pragma: no cover - a test forgot to capture
        raise RuntimeError("install a capturing solve_qp first")


def load_rps(root: Path, *names: str) -> dict[str, types.ModuleType]:
    """Import ``rps.<name>`` for each name from ``root``; return them by name."""
    _purge()
    added = str(root) not in sys.path
    sys.path.insert(0, str(root))
    had_quadprog = "quadprog" in sys.modules
    if not had_quadprog:
        sys.modules["quadprog"] = _QuadprogStandIn()
    try:
        modules = {name: importlib.import_module(f"rps.{name}") for name in names}
        for mod in modules.values():
            assert Path(mod.__file__).is_relative_to(root), (mod.__file__, root)
        return modules
    finally:
        _purge()
        if added:
            sys.path.remove(str(root))
        if not had_quadprog:
            del sys.modules["quadprog"]


@contextlib.contextmanager
def rps_on_path(root: Path):
    """Make ``import rps`` resolve to ``root`` inside the block (for Robotarium objects)."""
    _purge()
    sys.path.insert(0, str(root))
    try:
        yield
    finally:
        sys.path.remove(str(root))
        _purge()


def tight_qp(P, q, G, h):
    """argmin 1/2 x'Px + q'x s.t. Gx <= h, or None if infeasible.

    daqp (dual active set: exact to rounding) first, clarabel at 1e-10 if daqp finds
    nothing; None when neither does.
    """
    P = np.asarray(P, dtype=float)
    q = np.asarray(q, dtype=float).ravel()
    G = np.asarray(G, dtype=float)
    h = np.asarray(h, dtype=float).ravel()
    x = qpsolvers.solve_qp(P, q, G, h, solver="daqp")
    if x is not None:
        return np.asarray(x)
    problem = qpsolvers.Problem(sp.csc_matrix(P), q, sp.csc_matrix(G), h)
    sol = qpsolvers.solve_problem(
        problem,
        solver="clarabel",
        tol_gap_abs=1e-10,
        tol_gap_rel=1e-10,
        tol_feas=1e-10,
        max_iter=500,
    )
    if not sol.found or sol.x is None:
        return None
    return np.asarray(sol.x)


def cvx(a) -> np.ndarray:
    """A cvxopt matrix (or anything array-like) as a float numpy array."""
    return np.array(a, dtype=float)
