"""Issue 20: no function outside the CLI over 80 lines without a reason beside it.

A function's length is ``end_lineno - lineno + 1`` of its AST node (decorators
excluded, docstring included). A function over :data:`LIMIT_LINES` must carry a
``# over 80 lines: <reason>`` comment on its ``def`` line or the line after it.
There are no exceptions: the last pending functions of ``fuzzy/`` and ``tuning/``
were split into named stages (issue 20).
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pipetrack

LIMIT_LINES = 80
PACKAGE = Path(pipetrack.__file__).resolve().parent
MARK = re.compile(r"#\s*over 80 lines:\s*\S")


def long_functions(
    source: str, *, limit_lines: int = LIMIT_LINES
) -> list[tuple[str, int, int, bool]]:
    """``(name, def line, length, has reason)`` of every function over ``limit_lines``."""
    lines = source.splitlines()
    found = []
    for node in ast.walk(ast.parse(source)):
        if not isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            continue
        length = (node.end_lineno or node.lineno) - node.lineno + 1
        if length <= limit_lines:
            continue
        near = lines[node.lineno - 1 : node.lineno + 1]
        found.append((node.name, node.lineno, length, any(MARK.search(s) for s in near)))
    return found


def _modules() -> list[Path]:
    return sorted(p for p in PACKAGE.rglob("*.py") if "cli" not in p.relative_to(PACKAGE).parts)


def test_checker_flags_a_long_function_without_reason() -> None:
    body = "".join(f"    x{i} = {i}\n" for i in range(LIMIT_LINES))
    bare = f"def f():\n{body}"
    marked = f"def f():  # over 80 lines: a flat table\n{body}"
    after = f"def f(\n    a,  # over 80 lines: a flat table\n):\n{body}"
    short = "def f():\n" + "".join(f"    x{i} = {i}\n" for i in range(LIMIT_LINES - 1))
    assert long_functions(bare) == [("f", 1, LIMIT_LINES + 1, False)]
    assert long_functions(marked) == [("f", 1, LIMIT_LINES + 1, True)]
    assert long_functions(after)[0][3] is True
    assert long_functions(short) == []


def test_no_long_function_without_reason() -> None:
    bad = []
    for path in _modules():
        rel = path.relative_to(PACKAGE).as_posix()
        for name, line, length, has_reason in long_functions(path.read_text(encoding="utf-8")):
            if has_reason:
                continue
            bad.append(f"{rel}:{line} {name} ({length} lines)")
    assert not bad, (
        "functions over 80 lines need '# over 80 lines: <reason>' on the def line "
        "(or the line after) or a split into named stages:\n" + "\n".join(bad)
    )
