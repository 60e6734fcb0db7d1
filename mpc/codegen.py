"""Optional C code generation of the solver, compiled once and cached on disk.

Nothing here runs unless ``MPCSettings(codegen=True)``: the solver function is written
out by ``casadi.CodeGenerator``, compiled into a shared library with the system C
compiler (``$CC``, else ``gcc``/``cc``) and loaded with ``casadi.external``.  The library
is cached under a key hashing the generated source itself (with the compiler, its flags and
the CasADi version), in ``settings.codegen_dir``, ``$MPC_CODEGEN_DIR`` or
``~/.cache/mpc-codegen``: the source holds every constant of the problem, including those
computed when the controller is built (the DARE terminal cost, whose last bits depend on the
BLAS kernels and the scipy version), so a cached library always solves exactly the problem
the interpreted solver of the same process solves.  Generating the source takes ~20 ms;
compiling it, seconds, once.  Concurrent builds are safe (each compiles to a private file
and renames it into place).  Each
load is described by a :class:`BuildReport` (library path, first-use compile time [s],
the source patches applied), also logged at INFO level on the ``mpc.codegen`` logger.

Before compiling, the generated source is patched (:mod:`mpc._csource`, each patch
version-checked against the text CasADi writes): ``gram`` always (the Gauss-Newton
product J^T J on half the work, same bits), ``warm_qp`` with
``MPCSettings.qp_warm_start`` (DAQP starts from the incoming multipliers' active set).
A patch whose expected text is not found is skipped and logged at WARNING; the library
is then built without it (the source, and so the cache key, says which were applied).
"""

from __future__ import annotations

import dataclasses
import hashlib
import logging
import os
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import casadi as ca

from mpc._csource import apply_patches
from mpc.settings import MPCSettings

__all__ = [
    "BuildReport",
    "cache_key",
    "compiled_function",
    "find_compiler",
    "generate_source",
    "load_compiled",
    "load_instances",
    "wanted_patches",
]

_LOG = logging.getLogger("mpc.codegen")

# Libraries the generated code of a conic plugin calls into (shipped with casadi).
_QP_LIBRARIES = {"daqp": ["daqp"], "qrqp": [], "osqp": ["osqp"]}
# Version of the generated problem (bump when mpc.transcription, mpc._csource or the
# compiler flags change the code).
_CODE_VERSION = 4
_CFLAGS = ("-O2", "-fPIC", "-shared")
_SOURCE_NAME = "mpc_generated.c"


def cache_key(source: str, settings: MPCSettings) -> str:
    """Hex digest identifying a compiled solver: its source and how it is compiled.

    Parameters
    ----------
    source : str
        The (patched) C source the library is compiled from (:func:`generate_source`).
    settings : MPCSettings
        The settings (their QP solver names the libraries it links).
    """
    text = repr(
        (
            source,
            find_compiler(),  # (None: nothing can be built, a cached library still loads)
            _CFLAGS,
            _QP_LIBRARIES[settings.qp_solver],
            ca.__version__,
            _CODE_VERSION,
        )
    )
    return hashlib.sha256(text.encode()).hexdigest()[:20]


def generate_source(function: ca.Function, settings: MPCSettings) -> tuple[str, tuple[str, ...]]:
    """Return the C source of ``function`` as it is compiled, and the patches applied.

    The source of ``casadi.CodeGenerator`` with the :func:`wanted_patches` of ``settings``
    that apply to it (each one that does not is logged at WARNING and left out).
    """
    with tempfile.TemporaryDirectory() as work:
        source = Path(work) / _SOURCE_NAME
        generator = ca.CodeGenerator(source.name, {"with_header": False})
        generator.add(function)
        generator.generate(work + os.sep)
        text = source.read_text()
    wanted = wanted_patches(settings)
    text, applied = apply_patches(text, wanted)
    for name in wanted:
        if name not in applied:
            _LOG.warning(
                "C source patch %r does not apply to the code of CasADi %s; building without it",
                name,
                ca.__version__,
            )
    return text, applied


def _cache_dir(settings: MPCSettings) -> Path:
    if settings.codegen_dir is not None:
        return Path(settings.codegen_dir)
    env = os.environ.get("MPC_CODEGEN_DIR")
    return Path(env) if env else Path.home() / ".cache" / "mpc-codegen"


def find_compiler() -> str | None:
    """Return the C compiler :func:`load_compiled` would use (``$CC``, gcc, cc), or None."""
    for candidate in (os.environ.get("CC"), "gcc", "cc"):
        if candidate and shutil.which(candidate):
            return candidate
    return None


def _compiler() -> str:
    compiler = find_compiler()
    if compiler is None:
        raise RuntimeError(
            "MPCSettings(codegen=True) needs a C compiler ($CC, gcc or cc); none found"
        )
    return compiler


@dataclasses.dataclass(frozen=True, kw_only=True)
class BuildReport:
    """How a compiled solver was obtained.

    Attributes
    ----------
    library : pathlib.Path
        The shared library loaded.
    build_time : float
        Wall time spent generating and compiling it in this call (0.0 when it was already
        in the cache) [s].
    cached : bool
        True when the library was found in the cache (nothing was compiled).
    patches : tuple of str
        The source patches of :mod:`mpc._csource` the library was built with (``"gram"``,
        ``"warm_qp"``); a wanted patch missing here was not applicable to this CasADi
        version's source.
    """

    library: Path
    build_time: float
    cached: bool
    patches: tuple[str, ...] = ()


def compiled_function(function: ca.Function, settings: MPCSettings, model_name: str) -> ca.Function:
    """Return ``function`` compiled to C and loaded; see :func:`load_compiled`."""
    return load_compiled(function, settings, model_name)[0]


def load_compiled(
    function: ca.Function, settings: MPCSettings, model_name: str
) -> tuple[ca.Function, BuildReport]:
    """Return ``function`` compiled to C and loaded (building and caching it if needed).

    Parameters
    ----------
    function : casadi.Function
        The function to compile (it keeps its name, inputs and outputs).
    settings : MPCSettings
        Settings the function was built from (part of the cache key).
    model_name : str
        Name of the model (part of the cache key).

    Returns
    -------
    casadi.Function
        The loaded library's function.
    BuildReport
        Where it came from and how long the first-use build took [s].

    Raises
    ------
    ValueError
        If the settings' solvers cannot be code-generated.
    RuntimeError
        If no compiler is found or compilation fails (the compiler output is included).
    """
    if settings.solver != "sqpmethod" or settings.qp_solver not in _QP_LIBRARIES:
        raise ValueError(
            "settings with codegen=True must have solver='sqpmethod' and qp_solver in "
            f"{sorted(_QP_LIBRARIES)}, got solver={settings.solver!r}, "
            f"qp_solver={settings.qp_solver!r}"
        )
    directory = _cache_dir(settings)
    directory.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    source, patches = generate_source(function, settings)
    library = directory / f"mpc_{model_name.lower()}_{cache_key(source, settings)}.so"
    cached = library.exists()  # (renamed into place whole: it exists complete or not at all)
    build_time = 0.0
    if not cached:
        _build(source, settings, library)
        build_time = time.perf_counter() - start
        _LOG.info("compiled %s in %.1f s into %s", function.name(), build_time, library)
    else:
        _LOG.info("loaded compiled %s from %s", function.name(), library)
    report = BuildReport(library=library, build_time=build_time, cached=cached, patches=patches)
    return ca.external(function.name(), str(library)), report


def load_instances(report: BuildReport, name: str, count: int) -> list[ca.Function]:
    """Load ``count`` further instances of a compiled library, each with its own memory.

    The generated solver keeps working memory in static variables, so threads must not
    share one loaded library (:mod:`mpc.threads`).  Instance ``t`` is loaded from its own
    copy of the library file (``<library stem>.instance<t>.so`` beside it, made once; a
    distinct file is a distinct ``dlopen`` handle with its own static memory).

    Parameters
    ----------
    report : BuildReport
        The library, as :func:`load_compiled` reported it.
    name : str
        The function's name in the library.
    count : int
        Instances to load (>= 0).

    Returns
    -------
    list of casadi.Function
        ``count`` functions, one per copy.
    """
    library = report.library
    instances = []
    for t in range(1, count + 1):
        copy = library.with_name(f"{library.stem}.instance{t}{library.suffix}")
        if not copy.exists():  # a private copy renamed into place: safe under races
            with tempfile.NamedTemporaryFile(dir=library.parent, delete=False) as handle:
                private = Path(handle.name)
            shutil.copyfile(library, private)
            private.chmod(0o755)
            os.replace(private, copy)
        instances.append(ca.external(name, str(copy)))
    return instances


def wanted_patches(settings: MPCSettings) -> tuple[str, ...]:
    """Return the :mod:`mpc._csource` patches a build for ``settings`` applies if it can."""
    warm = settings.qp_warm_start and settings.qp_solver == "daqp"
    return ("gram", "warm_qp") if warm else ("gram",)


def _build(text: str, settings: MPCSettings, library: Path) -> None:
    casadi_dir = Path(ca.__file__).parent
    with tempfile.TemporaryDirectory(dir=library.parent) as work:
        source = Path(work) / _SOURCE_NAME
        source.write_text(text)
        target = Path(work) / library.name
        command = (
            [
                _compiler(),
                *_CFLAGS,
                str(source),
                "-o",
                str(target),
                f"-I{casadi_dir / 'include'}",
                f"-L{casadi_dir}",
                f"-Wl,-rpath,{casadi_dir}",
            ]
            + [f"-l{name}" for name in _QP_LIBRARIES[settings.qp_solver]]
            + ["-lm"]
        )
        result = subprocess.run(command, capture_output=True, text=True, check=False)
        if result.returncode != 0:
            raise RuntimeError(
                f"compiling the MPC solver failed ({' '.join(command)}):\n{result.stderr[-4000:]}"
            )
        os.replace(target, library)
