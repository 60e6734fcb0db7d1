"""Write ``main.py`` and the modules it needs as one flat folder of plain files.

The Robotarium takes uploaded files, not packages.  :func:`export` starts from
:mod:`gutopt.robotarium.entry`, follows every import of this package (``ast``, module-level
and inside functions) and writes each module it reaches as ``<dotted_name_with_underscores>.py``
(``gutopt.pursuit.formations`` -> ``gutopt_pursuit_formations.py``; a package's
``__init__`` -> ``gutopt_pursuit.py``), its source verbatim except for the import statements,
which are rewritten (by their ``ast`` positions) to the flat names.  The entry module
becomes ``main.py`` with the experiment's settings appended.  Nothing is kept by hand, so the
files cannot drift from the package the tests cover.

Rules (a violation raises :class:`BundleError`, nothing is written):

* a module-level import must be the standard library, numpy, scipy, rps or a module of this
  package that obeys the same rule;
* an import inside a function (a lazy, optional path such as HiGHS when it is installed,
  the CasADi tracker, the matplotlib view) may name anything; a module of this package that
  breaks the first rule is then left out, and the import stays, rewritten, so that reaching
  it raises ``ImportError``.  :attr:`Bundle.optional` lists these; the exported script is
  tested with casadi, osqp, highspy, qpsolvers, daqp and control blocked;
* imports under ``if TYPE_CHECKING:`` are ignored; ``import gutopt.x`` without ``as``
  (binding the package name) is refused.
"""

from __future__ import annotations

import ast
import pprint
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = ["ALLOWED", "ENTRY", "Bundle", "BundleError", "bundle", "export"]

PACKAGE = "gutopt"
ENTRY = "gutopt.robotarium.entry"
#: Top-level packages the Robotarium has besides the standard library (and this bundle).
ALLOWED = frozenset({"numpy", "scipy", "rps"})
_ROOT = Path(__file__).resolve().parents[2]


class BundleError(ValueError):
    """The modules cannot be bundled under the rules of :mod:`gutopt.robotarium.bundle`."""


def flat_name(module: str) -> str:
    """File stem of a module in the flat folder: dots become underscores."""
    return module.replace(".", "_")


def _module_path(module: str) -> Path | None:
    base = _ROOT.joinpath(*module.split("."))
    if base.with_suffix(".py").is_file():
        return base.with_suffix(".py")
    if (base / "__init__.py").is_file():
        return base / "__init__.py"
    return None


def _allowed_third_party(top: str) -> bool:
    return top in ALLOWED or top in sys.stdlib_module_names or top == "__future__"


@dataclass
class _Site:
    """One import statement of a module and what it needs."""

    node: ast.Import | ast.ImportFrom
    lazy: bool
    targets: list[str] = field(default_factory=list)  # modules of this package
    foreign: list[str] = field(default_factory=list)  # other top-level packages


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _sites(tree: ast.Module, module: str, is_package: bool) -> list[_Site]:
    sites: list[_Site] = []

    def visit(node: ast.AST, lazy: bool) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.If) and _is_type_checking(child.test):
                for sub in child.orelse:
                    visit_stmt(sub, lazy)
                continue
            visit_stmt(child, lazy)

    def visit_stmt(child: ast.AST, lazy: bool) -> None:
        if isinstance(child, ast.Import | ast.ImportFrom):
            sites.append(_resolve(child, module, is_package, lazy))
        inner = lazy or isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef | ast.Lambda)
        visit(child, inner)

    visit(tree, False)
    return sites


def _absolute(node: ast.ImportFrom, module: str, is_package: bool) -> str:
    if node.level == 0:
        return node.module or ""
    parts = module.split(".")
    base = parts if is_package else parts[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join([*base, *([node.module] if node.module else [])])


def _resolve(node: ast.Import | ast.ImportFrom, module: str, is_package: bool, lazy: bool) -> _Site:
    site = _Site(node=node, lazy=lazy)
    if isinstance(node, ast.Import):
        for alias in node.names:
            top = alias.name.split(".")[0]
            if top == PACKAGE:
                if alias.asname is None:
                    raise BundleError(f"{module}: 'import {alias.name}' binds the package name")
                site.targets.append(alias.name)
            else:
                site.foreign.append(top)
        return site
    source = _absolute(node, module, is_package)
    top = source.split(".")[0]
    if top != PACKAGE:
        site.foreign.append(top)
        return site
    for alias in node.names:
        sub = f"{source}.{alias.name}"
        site.targets.append(sub if _module_path(sub) is not None else source)
    return site


@dataclass
class Bundle:
    """The modules of one export and how they were resolved.

    Attributes
    ----------
    modules : dict
        Module name -> source path, for every bundled module.
    optional : dict
        Module name -> lazy imports left unresolvable on the hardware (with the reason).
    """

    modules: dict[str, Path]
    optional: dict[str, list[str]]
    _sites: dict[str, list[_Site]] = field(repr=False, default_factory=dict)
    _sources: dict[str, str] = field(repr=False, default_factory=dict)


def bundle(entry: str = ENTRY) -> Bundle:
    """Resolve the transitive import closure of ``entry`` under the rules above.

    Parameters
    ----------
    entry : str
        Dotted name of the main module.

    Returns
    -------
    Bundle

    Raises
    ------
    BundleError
        If a module-level import (directly or through this package) is not allowed.
    """
    verdict: dict[str, str | None] = {}  # module -> None (bundled) or why it cannot be
    sites: dict[str, list[_Site]] = {}
    sources: dict[str, str] = {}
    optional: dict[str, list[str]] = {}

    def visit(module: str) -> str | None:
        if module in verdict:
            return verdict[module]
        path = _module_path(module)
        if path is None:
            verdict[module] = f"no module {module}"
            return verdict[module]
        verdict[module] = None  # provisional (import cycles)
        source = path.read_text(encoding="utf-8")
        tree = ast.parse(source, filename=str(path))
        module_sites = _sites(tree, module, path.name == "__init__.py")
        problem = None
        for site in module_sites:
            reasons = [f"imports {top}" for top in site.foreign if not _allowed_third_party(top)]
            for target in site.targets:
                why = visit(target)
                if why is not None:
                    reasons.append(f"imports {target}, which {why}")
            if not reasons:
                continue
            if site.lazy:
                optional.setdefault(module, []).extend(reasons)
            elif problem is None:
                problem = reasons[0]
        verdict[module] = problem
        if problem is None:
            sites[module], sources[module] = module_sites, source
        return problem

    why = visit(entry)
    if why is not None:
        raise BundleError(f"{entry} cannot run on the Robotarium: it {why}")
    modules = {m: p for m in sites if (p := _module_path(m)) is not None}
    names = {flat_name(m) for m in modules}
    if len(names) != len(modules):
        raise BundleError("two modules map to the same flat file name")
    return Bundle(modules=modules, optional=optional, _sites=sites, _sources=sources)


def _rewrite(site: _Site) -> str | None:
    """Return the new text of one import statement, or None to keep it as it is."""
    node = site.node
    if not site.targets:
        return None
    if isinstance(node, ast.Import):
        return "; ".join(f"import {flat_name(a.name)} as {a.asname}" for a in node.names)
    lines = []
    plain = []
    for alias, target in zip(node.names, site.targets, strict=True):
        bound = alias.asname or alias.name
        if target.endswith(f".{alias.name}") and _module_path(target) is not None:
            lines.append(f"import {flat_name(target)} as {bound}")
        else:
            plain.append(alias.name if alias.asname is None else f"{alias.name} as {alias.asname}")
    if plain:
        source = site.targets[[a.name for a in node.names].index(plain[0].split(" as ")[0])]
        text = f"from {flat_name(source)} import {', '.join(plain)}"
        if len(text) > 90:
            body = "".join(f"    {p},\n" for p in plain)
            text = f"from {flat_name(source)} import (\n{body})"
        lines.insert(0, text)
    return "\n".join(lines)


def _flatten(source: str, module_sites: list[_Site]) -> str:
    lines = source.splitlines(keepends=True)
    offsets = [0]
    for line in lines:
        offsets.append(offsets[-1] + len(line))
    edits = []
    for site in module_sites:
        new = _rewrite(site)
        if new is None:
            continue
        node = site.node
        start = offsets[node.lineno - 1] + node.col_offset
        assert node.end_lineno is not None and node.end_col_offset is not None
        end = offsets[node.end_lineno - 1] + node.end_col_offset
        indent = " " * node.col_offset
        edits.append((start, end, new.replace("\n", "\n" + indent)))
    out = source
    for start, end, text in sorted(edits, reverse=True):
        out = out[:start] + text + out[end:]
    return out


def _header(module: str, path: Path) -> str:
    from gutopt import __version__

    rel = path.relative_to(_ROOT)
    return (
        f"# Generated by `gutopt-robotarium export` from {rel.as_posix()} (gutopt "
        f"{__version__}, module {module}).\n# Do not edit: re-export instead.\n"
    )


def export(settings: dict[str, Any], out: Path, entry: str = ENTRY) -> list[Path]:
    """Write the flat folder for one experiment; return the files written.

    Parameters
    ----------
    settings : dict
        Keyword arguments of :class:`~gutopt.episode.EpisodeConfig` (validated here).
    out : pathlib.Path
        Folder to write (created; must not contain files already).
    entry : str
        Dotted name of the main module.

    Returns
    -------
    list of pathlib.Path
        ``main.py`` first, then the modules.

    Raises
    ------
    BundleError
        If the modules break the rules, or ``out`` is not an empty folder.
    ValueError
        If ``settings`` is not a valid configuration.
    """
    from gutopt.episode.config import EpisodeConfig

    EpisodeConfig(**settings)  # fail before writing anything
    result = bundle(entry)
    out = Path(out)
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise BundleError(f"--out {out} exists and is not an empty folder")
    texts: dict[str, str] = {}
    for module, path in result.modules.items():
        name = "main" if module == entry else flat_name(module)
        texts[name] = _header(module, path) + _flatten(
            result._sources[module], result._sites[module]
        )
    missing = sorted({r for rs in result.optional.values() for r in rs})
    texts["main"] = (
        texts["main"]
        + "\n\n# --- The experiment (written by `gutopt-robotarium export`) ---\n"
        + "# Files (upload all of them, main.py as the main file):\n"
        + "".join(f"#   {n}.py\n" for n in ["main", *sorted(n for n in texts if n != "main")])
        + "# Lazy imports of packages the Robotarium lacks (an ImportError there, handled:\n"
        + "# e.g. HiGHS through scipy instead of highspy):\n"
        + "".join(f"#   {m}\n" for m in missing)
        + f"SETTINGS = {pprint.pformat(settings, sort_dicts=True)}\n\n"
        + 'if __name__ == "__main__":\n    main(SETTINGS)\n'
    )
    for name, text in texts.items():
        compile(text, f"{name}.py", "exec")  # a rewrite error fails here, before writing
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name in ["main", *sorted(n for n in texts if n != "main")]:
        target = out / f"{name}.py"
        target.write_text(texts[name], encoding="utf-8")
        written.append(target)
    return written
