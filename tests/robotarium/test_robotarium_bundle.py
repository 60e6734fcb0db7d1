"""The bundler: flat plain files generated from the package, allowed imports only."""

from __future__ import annotations

import ast
import sys

import pytest

from gutopt.robotarium import bundle as bd

SETTINGS = {"n_pursuers": 3, "speed_ratio": 1.05, "method": "gut", "seed": 0}


def _strip_imports(tree: ast.AST) -> str:
    class Drop(ast.NodeTransformer):
        def visit_Import(self, node):
            return ast.Pass()

        visit_ImportFrom = visit_Import

    return ast.dump(Drop().visit(tree))


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    out = tmp_path_factory.mktemp("export") / "gut3"
    bd.export(SETTINGS, out)
    return out


def test_folder_is_flat_with_main_and_readable_module_names(folder):
    files = sorted(p.name for p in folder.iterdir())
    assert all((folder / f).is_file() for f in files)  # no subfolders
    assert "main.py" in files and "gutopt_pursuit_formations.py" in files
    assert all(f.endswith(".py") for f in files)
    assert not any(f.startswith("gutopt_episode_loop") or "safety" in f for f in files)


def test_every_file_is_its_source_module_except_for_the_imports(folder):
    b = bd.bundle()
    for module, path in b.modules.items():
        name = "main" if module == bd.ENTRY else bd.flat_name(module)
        written = ast.parse((folder / f"{name}.py").read_text())
        source = ast.parse(path.read_text())
        if module == bd.ENTRY:  # main.py appends the settings and the call
            written.body = written.body[: len(source.body)]
        assert _strip_imports(written) == _strip_imports(source), module


def test_only_the_standard_library_numpy_scipy_rps_and_the_folder_are_imported(folder):
    local = {p.stem for p in folder.iterdir()}
    optional = {"highspy", "gutopt_games__lp_highspy"}  # lazy; ImportError on the hardware
    for path in folder.iterdir():
        tree = ast.parse(path.read_text())
        lazy = {
            id(n)
            for f in ast.walk(tree)
            if isinstance(f, ast.FunctionDef)
            for n in ast.walk(f)
            if isinstance(n, ast.Import | ast.ImportFrom)
        }
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                names = [node.module or ""]
            else:
                continue
            for name in names:
                top = name.split(".")[0]
                ok = top in local or top in {"numpy", "scipy", "rps", "__future__"}
                ok = ok or top in sys.stdlib_module_names
                if id(node) in lazy and top in optional:
                    continue
                assert ok, (path.name, name)


def test_module_level_import_outside_the_allow_list_is_refused():
    with pytest.raises(bd.BundleError, match="safety"):
        bd.bundle("gutopt.episode.loop")
    with pytest.raises(bd.BundleError, match="mpc"):
        bd.bundle("gutopt.control.tracking.mpc_tracker")


def test_export_validates_before_writing(tmp_path):
    with pytest.raises(ValueError, match="speed_ratio"):
        bd.export({**SETTINGS, "speed_ratio": 2.0}, tmp_path / "bad")
    assert not (tmp_path / "bad").exists()
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "x.txt").write_text("x")
    with pytest.raises(bd.BundleError, match="not an empty folder"):
        bd.export(SETTINGS, tmp_path / "full")


def test_settings_are_written_into_main(folder):
    text = (folder / "main.py").read_text()
    assert "SETTINGS = {'method': 'gut', 'n_pursuers': 3, 'seed': 0, 'speed_ratio': 1.05}" in text
    assert text.rstrip().endswith("main(SETTINGS)")
