"""What machine and libraries a run's rows came from, for the run's ``sweep.json``.

Same seed, same numbers holds on one machine and library build: the closed loop is chaotic
(a chase amplifies a last-bit difference into another path), and its last bits depend on
what the numerics run on. numpy's and scipy's OpenBLAS pick their kernels by processor
(``architecture`` below: a dot product summed in another order), numpy picks its SIMD loops
by processor (``numpy_simd``), and CasADi, OSQP, HiGHS and the C compiler bring their own
versions. So a run records them, and a results directory resumed on another machine lists
each machine it ran on (docs/experiments.md, "What is guaranteed").
"""

from __future__ import annotations

import json
import platform
import sys
from importlib import metadata
from pathlib import Path

__all__ = ["PACKAGES", "platform_record", "platforms_of"]

#: The distributions whose versions a record lists (those whose numerics a row depends on).
PACKAGES = ("numpy", "scipy", "casadi", "osqp", "highspy", "daqp", "control")


def _processor() -> str:
    """Return the processor's model name ("" where the system does not say)."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as info:
            for line in info:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor()


def _version(name: str) -> str | None:
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return None


def _numpy_simd() -> list[str]:
    """Return the SIMD extensions numpy's loops dispatch to on this processor."""
    import numpy as np

    try:
        simd = np.show_config(mode="dicts").get("SIMD Extensions", {})  # type: ignore[union-attr]
    except (TypeError, AttributeError):  # (numpy < 1.26 has no dicts mode)
        return []
    return [str(s) for s in simd.get("found", [])]


def _blas() -> list[dict[str, str | None]]:
    """Return the BLAS libraries loaded by numpy and scipy, with the kernels they picked."""
    import scipy.linalg  # noqa: F401  (loads scipy's own OpenBLAS, so it is listed too)

    try:
        from threadpoolctl import threadpool_info
    except ImportError:  # (a dependency; a record without it is still a record)
        return []

    keys = ("internal_api", "version", "architecture", "prefix")
    return [
        {key: (None if info.get(key) is None else str(info[key])) for key in keys}
        for info in threadpool_info()
        if info.get("user_api") == "blas"
    ]


def platform_record() -> dict[str, object]:
    """Describe this machine and the numerical libraries' builds.

    Returns
    -------
    dict
        ``python``, ``system``, ``machine``, ``processor`` (model name), ``packages``
        (distribution -> version, None if absent), ``numpy_simd`` (dispatched SIMD
        extensions) and ``blas`` (per loaded BLAS: ``internal_api``, ``version``,
        ``architecture`` = the kernel family it picked, ``prefix`` = the library).
    """
    return {
        "python": platform.python_version(),
        "system": platform.system(),
        "machine": platform.machine(),
        "processor": _processor(),
        "packages": {name: _version(name) for name in PACKAGES},
        "numpy_simd": _numpy_simd(),
        "blas": _blas(),
    }


def platforms_of(path: Path, record: dict[str, object] | None = None) -> list[dict[str, object]]:
    """Return an earlier ``sweep.json``'s platforms, with this one appended if new.

    A missing or unreadable file (or one written before platforms were recorded) has none.

    Parameters
    ----------
    path : pathlib.Path
        The results directory's ``sweep.json``.
    record : dict, optional
        This machine's record (:func:`platform_record` when omitted).
    """
    record = platform_record() if record is None else record
    try:
        earlier = json.loads(path.read_text(encoding="utf-8")).get("platforms", [])
    except (OSError, ValueError, AttributeError):
        earlier = []
    if not isinstance(earlier, list):
        earlier = []
    earlier = [p for p in earlier if isinstance(p, dict)]
    return earlier if record in earlier else [*earlier, record]


if __name__ == "__main__":  # pragma: no cover  (python -m experiments.platform_info)
    json.dump(platform_record(), sys.stdout, indent=2)
    sys.stdout.write("\n")
