"""The README and docs/*.md: every ```python block runs and prints what it says it prints.

The convention is in tests/_snippets.py (and the README's "Development"). Links stay inside
the repository: users have no ``../shared``.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from tests._rps import load_rps, rps_on_path, v2_copy
from tests._snippets import ROOT, Snippet, check, matches, run, snippets

DOCUMENTS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
SNIPPETS = [s for path in DOCUMENTS for s in snippets(path)]


def _rps_script(tmp_path: Path) -> tuple[dict[str, object], object]:
    """An rps V2.0.0 script's names: N robots, the Robotarium r, a controller and goals."""
    root = v2_copy(tmp_path)
    controllers = load_rps(root, "utilities.controllers")["utilities.controllers"]
    n = 4
    with rps_on_path(root):
        import rps.robotarium

        start = np.array([[-1.0, -0.3, 0.3, 1.0], [0.0, 0.2, -0.2, 0.0], [0.0, 1.0, 2.0, 3.0]])
        r = rps.robotarium.Robotarium(
            number_of_robots=n,
            show_figure=False,
            sim_in_real_time=False,
            initial_conditions=start,
            skip_initialization=True,
        )
    goals = -start[:2]  # everyone crosses to the other side, through the middle
    names = {
        "np": np,
        "N": n,
        "r": r,
        "goals": goals,
        "controller": controllers.create_uni_position_controller(),
    }
    return names, r


@pytest.mark.parametrize("snippet", SNIPPETS, ids=[s.name for s in SNIPPETS])
def test_snippet_runs_and_prints_what_it_says(snippet: Snippet, tmp_path):
    namespace: dict[str, object] = {}
    robotarium = None
    if snippet.setup == "rps":
        namespace, robotarium = _rps_script(tmp_path)
    elif snippet.setup is not None:
        raise AssertionError(f"{snippet.name}: unknown setup {snippet.setup!r}")
    printed = run(snippet, tmp_path, namespace)
    problems = check(snippet, printed)
    assert not problems, "\n".join(problems)
    if robotarium is not None:  # the filtered crossing ran without an rps error
        errors = getattr(robotarium, "_errors", {})
        assert not errors.get("robots_too_close") and not errors.get("robots_outside_boundaries")


def test_every_document_with_code_has_checked_prints():
    assert {s.path.name for s in SNIPPETS} >= {
        "README.md",
        "games.md",
        "mpc.md",
        "pursuit.md",
        "safety.md",
        "experiments.md",
    }
    assert sum(len(s.prints) for s in SNIPPETS) >= 20


@pytest.mark.parametrize(
    ("expected", "actual", "ok"),
    [
        ("True 11.946 s", "True 11.946000000000002 s", True),
        ("True 11.946 s", "True 11.947 s", False),
        ("optimal 1 0.002 m", "optimal 1 0.0019 m", True),
        ("optimal 1 0.002 m", "optimal 1 0.0026 m", False),
        ("{'semicircle/cb': 11, 'circle/cb': 1}", "{'semicircle/cb': 11, 'circle/cb': 1}", True),
        ("{'semicircle/cb': 11}", "{'semicircle/cb': 12}", False),
        ("['iteration_limit', ...]", "['iteration_limit', 'optimal', 'optimal']", True),
        ("[[ 0.0025 0.0025]\n [-0. -0. ]] none 1", "[[ 0.0025  0.0025]\n [-0.  -0. ]] none 1", 1),
        ("[-0. -0.] none 1", "[-0.     -0.    ] none 1", False),
        ("12", "1 2", False),
        ("1 2", "12", False),
        ("none 1", "none 1 extra", False),
        ("6e-16", "5.6e-16", True),
    ],
)
def test_the_expectation_matcher(expected, actual, ok):
    assert matches(expected, actual) is bool(ok)


_OUT = re.compile(r"\.\./shared|REFERENCE\.md|/work/")


def test_nothing_points_out_of_the_repository():
    # Users have only the repository: the facts the code relies on live in docs/.
    packages = ("gutopt", "mpc", "safety", "experiments")
    sources = [p for pkg in packages for p in (ROOT / pkg).rglob("*.py")]
    pointing = {
        str(p.relative_to(ROOT))
        for p in [*DOCUMENTS, *sources]
        if _OUT.search(p.read_text("utf-8"))
    }
    assert not pointing, sorted(pointing)


@pytest.mark.parametrize("document", DOCUMENTS, ids=[d.name for d in DOCUMENTS])
def test_relative_links_resolve_inside_the_repository(document):
    text = document.read_text("utf-8")
    for target in re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", text):
        if re.match(r"[a-z]+://", target):
            continue
        resolved = (document.parent / target).resolve()
        assert resolved.is_relative_to(ROOT) and resolved.exists(), (document.name, target)
