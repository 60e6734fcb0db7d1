"""Run the ```python blocks of README.md and docs/*.md and check what they print.

The convention (README "Development"):

* Every ```python block is one program. It runs in a fresh namespace in a temporary working
  directory; a block with ``if __name__ == "__main__":`` (worker processes) runs as a script
  in a fresh interpreter.
* A block that continues an rps script names the setup it needs in an HTML comment on the
  line before its fence, ``<!-- snippet: rps -->``: the names ``np``, ``N``, ``r`` (an rps
  V2.0.0 ``Robotarium``, headless and unpaced), ``controller`` and ``goals`` are defined.
* What a ``print(...)`` statement prints is written after it as ``# -> expected``: on the
  line where the statement ends, continued by the comment lines right below it that start
  with ``# ->`` (one per printed line; a print in a loop prints one line per pass). Every
  print has one. In the expected text ``...`` stands for anything, runs of white space for
  any white space, and a number matches the printed number to the decimals written
  (``0.002`` matches ``0.0019``; ``12`` matches ``12`` only).
"""

from __future__ import annotations

import ast
import json
import math
import os
import re
import subprocess
import sys
import textwrap
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

_FENCE = re.compile(r"^```python\s*$")
_SETUP = re.compile(r"^<!--\s*snippet:\s*(?P<setup>[\w-]+)\s*-->\s*$")
_EXPECT = re.compile(r"#\s*->\s?(?P<text>.*)$")
_NUMBER = r"[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?"
_TOKENS = re.compile(rf"(\.\.\.|{_NUMBER})")


@dataclass
class Snippet:
    """One ```python block: where it is, its code, its setup and its print statements."""

    path: Path
    line: int  # line of the first code line in the file
    code: str
    setup: str | None = None
    prints: dict[tuple[int, int], list[str]] = field(default_factory=dict)

    @property
    def name(self) -> str:
        return f"{self.path.relative_to(ROOT)}:{self.line}"


def snippets(path: Path) -> list[Snippet]:
    """Every ```python block of a Markdown file, with its print statements' expectations."""
    lines = path.read_text(encoding="utf-8").splitlines()
    out: list[Snippet] = []
    i = 0
    while i < len(lines):
        if _FENCE.match(lines[i]):
            before = lines[i - 1] if i else ""
            setup = m.group("setup") if (m := _SETUP.match(before.strip())) else None
            j = i + 1
            while lines[j].strip() != "```":
                j += 1
            snippet = Snippet(path, i + 2, "\n".join(lines[i + 1 : j]) + "\n", setup)
            snippet.prints = _expectations(snippet)
            out.append(snippet)
            i = j
        i += 1
    return out


def _expectations(snippet: Snippet) -> dict[tuple[int, int], list[str]]:
    """Each print statement's (first line, last line) in the block -> its expected lines.

    A print without an expectation gets an empty list (:func:`check` reports it).
    """
    lines = snippet.code.splitlines()
    found: dict[tuple[int, int], list[str]] = {}
    for node in ast.walk(ast.parse(snippet.code)):
        if not (
            isinstance(node, ast.Expr)
            and isinstance(node.value, ast.Call)
            and isinstance(node.value.func, ast.Name)
            and node.value.func.id == "print"
        ):
            continue
        first, last = node.lineno, node.end_lineno or node.lineno
        expected = []
        trailing = _EXPECT.search(lines[last - 1][node.end_col_offset or 0 :])
        k = last
        if trailing:
            expected.append(trailing.group("text"))
        while k < len(lines) and (more := re.match(r"^\s*#\s*->\s?(.*)$", lines[k])):
            expected.append(more.group(1))
            k += 1
        found[(first, last)] = expected
    return found


def _normal(text: str) -> str:
    return " ".join(text.split())


def matches(expected: str, actual: str) -> bool:
    """Whether ``actual`` is what ``expected`` describes (see the module notes)."""
    parts = _TOKENS.split(_normal(expected))
    pattern, numbers = [], []
    for k, part in enumerate(parts):
        if k % 2 == 0:
            pattern.append(r"\s+".join(re.escape(w) for w in part.split(" ")))
        elif part == "...":
            pattern.append(".*?")
        else:
            pattern.append(f"({_NUMBER})")
            numbers.append(part)
    found = re.fullmatch("".join(pattern), _normal(actual), re.DOTALL)
    if found is None:
        return False
    for want, got in zip(numbers, found.groups(), strict=True):
        mantissa = re.split("[eE]", want)[0]
        decimals = len(mantissa.split(".")[1]) if "." in mantissa else 0
        exponent = int(re.split("[eE]", want)[1]) if re.search("[eE]", want) else 0
        tolerance = 0.5 * 10.0 ** (exponent - decimals)
        if not math.isclose(float(got), float(want), rel_tol=0.0, abs_tol=tolerance * (1 + 1e-9)):
            return False
    return True


class _Recorder:
    """A ``print`` that keeps what the snippet's own lines print, by line."""

    def __init__(self, filename: str) -> None:
        self.filename = filename
        self.lines: dict[int, list[str]] = defaultdict(list)

    def __call__(self, *args: object, sep: str = " ", end: str = "\n", **_: object) -> None:
        frame = sys._getframe(1)
        while frame is not None and frame.f_code.co_filename != self.filename:
            frame = frame.f_back
        line = frame.f_lineno if frame is not None else 0
        self.lines[line].append(sep.join(str(a) for a in args))


_PRELUDE = """\
import atexit as _atexit, builtins as _builtins, json as _json, os as _os, sys as _sys
_records, _pid, _print = {}, _os.getpid(), _builtins.print
def _recording_print(*args, sep=" ", end="\\n", file=None, flush=False):
    frame = _sys._getframe(1)
    if file is None and frame.f_code.co_filename == __file__:
        _records.setdefault(frame.f_lineno - PRELUDE_LINES, []).append(sep.join(map(str, args)))
    else:
        _print(*args, sep=sep, end=end, file=file, flush=flush)
def _dump():
    if _os.getpid() == _pid and __name__ == "__main__":
        with open(RECORD_FILE, "w") as handle:
            _json.dump(_records, handle)
if __name__ == "__main__":
    _builtins.print = _recording_print
    _atexit.register(_dump)
"""


def run(snippet: Snippet, workdir: Path, namespace: dict[str, object]) -> dict[int, list[str]]:
    """Run the snippet in ``workdir``; return what it printed, by line of the block."""
    if 'if __name__ == "__main__":' in snippet.code:
        return _run_as_script(snippet, workdir)
    filename = f"<{snippet.name}>"
    recorder = _Recorder(filename)
    namespace.update(print=recorder, __name__="__snippet__")
    cwd = Path.cwd()
    os.chdir(workdir)
    try:
        exec(compile(snippet.code, filename, "exec"), namespace)
    finally:
        os.chdir(cwd)
    return recorder.lines


def _run_as_script(snippet: Snippet, workdir: Path) -> dict[int, list[str]]:
    records = workdir / "printed.json"
    prelude = _PRELUDE.replace("RECORD_FILE", repr(str(records)))
    prelude = prelude.replace("PRELUDE_LINES", str(prelude.count("\n")))
    script = workdir / "snippet.py"
    script.write_text(prelude + snippet.code, encoding="utf-8")
    done = subprocess.run(
        [sys.executable, str(script)], cwd=workdir, capture_output=True, text=True, check=False
    )
    if done.returncode != 0:
        raise AssertionError(f"{snippet.name} failed:\n{textwrap.indent(done.stderr, '  ')}")
    return {int(k): v for k, v in json.loads(records.read_text()).items()}


def check(snippet: Snippet, printed: dict[int, list[str]]) -> list[str]:
    """Return one message per print statement whose output is not its expectation."""
    problems = []
    for (first, last), expected in snippet.prints.items():
        got = [text for line, texts in printed.items() if first <= line <= last for text in texts]
        actual, want = "\n".join(got), "\n".join(expected)
        where = snippet.line + first - 1
        if not expected:
            problems.append(f"{snippet.path.relative_to(ROOT)}:{where}: no '# -> expected'")
        elif not matches(want, actual):
            problems.append(
                f"{snippet.path.relative_to(ROOT)}:{where}: printed\n"
                f"{textwrap.indent(actual or '(nothing)', '    ')}\n  expected\n"
                f"{textwrap.indent(want, '    ')}"
            )
    return problems
