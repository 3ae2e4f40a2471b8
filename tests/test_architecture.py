"""The layer table of docs/architecture.md, checked on every import in src/pipetrack.

An AST walk sees the imports inside functions too, which the run-time checks
of ``test_import_discipline.py`` cannot (a lazy ``import pipetrack.sim`` in
``vision`` would load nothing until called). The rules are read from the
table itself, so the doc and the test cannot drift apart; the last test
plants an upward import and shows that it is caught.
"""

from __future__ import annotations

import ast
import functools
import re
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src" / "pipetrack"
DOC = ROOT / "docs" / "architecture.md"

#: The names the table uses for third-party libraries, and their import names.
LIBRARIES = {
    "NumPy": "numpy",
    "OpenCV": "cv2",
    "matplotlib": "matplotlib",
    "rich": "rich",
    "click": "click",
    "pydantic": "pydantic",
    "cma": "cma",
    "PyTorch": "torch",
    "rosbags": "rosbags",
    "mcap_ros2": "mcap_ros2",
    "Dask": "distributed",
    "pymavlink": "pymavlink",
}


@dataclass(frozen=True)
class Rule:
    """One row of the table."""

    may: frozenset[str] | None  # pipetrack packages; None = every package
    lazy_only: frozenset[str]  # libraries allowed inside functions only
    never: frozenset[str]  # library import names


@dataclass(frozen=True)
class Import:
    """One import statement: who imports what, where."""

    path: str
    line: int
    source: str  # the importing package ("" for pipetrack/__init__.py)
    target: str  # a pipetrack package, or a top-level library name
    internal: bool
    in_function: bool


def _cells(line: str) -> list[str]:
    return [c.strip() for c in line.strip().strip("|").split("|")]


def read_rules(text: str) -> dict[str, Rule]:
    """The rules of the table under "Who may import whom"."""
    section = text.split("## Who may import whom", 1)[1].split("\n## ", 1)[0]
    rows = [ln for ln in section.splitlines() if ln.startswith("| ")]
    header, body = _cells(rows[0]), rows[1:]
    assert header[:4] == [
        "package",
        "may import (pipetrack)",
        "other libraries",
        "must never import",
    ]
    rules: dict[str, Rule] = {}
    for row in body:
        package, may, other, never = _cells(row)[:4]
        names = re.findall(r"`([a-z_.]+)`", package)
        allowed = None if "every package" in may else frozenset(re.findall(r"`([a-z_]+)`", may))
        lazy = frozenset(
            LIBRARIES[m]
            for m in re.findall(r"(\w+) \(inside functions\)", other)
            if m in LIBRARIES
        )
        banned = frozenset(
            LIBRARIES[n.strip()] for n in never.split(",") if n.strip() in LIBRARIES
        )
        for name in names:
            key = "" if name == "pipetrack" else name
            rules[key] = Rule(allowed, lazy, banned)
    return rules


def _package_of(module: str) -> str | None:
    parts = module.split(".")
    if parts[0] != "pipetrack":
        return None
    return parts[1] if len(parts) > 1 else ""


def _in_type_checking(node: ast.AST, parents: dict[ast.AST, ast.AST]) -> bool:
    while node in parents:
        node = parents[node]
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            return True
    return False


@functools.cache
def imports_of(rel: str, text: str) -> tuple[Import, ...]:
    """Every import in one module's source (``rel``: its path under src/pipetrack)."""
    parts = Path(rel).with_suffix("").parts
    module_parts = ["pipetrack", *parts]
    if module_parts[-1] == "__init__":
        module_parts = module_parts[:-1]
        package_parts = module_parts
    else:
        package_parts = module_parts[:-1]
    source = module_parts[1] if len(module_parts) > 1 else ""
    tree = ast.parse(text)
    parents = {child: node for node in ast.walk(tree) for child in ast.iter_child_nodes(node)}
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package_parts[: len(package_parts) - node.level + 1]
                names = [".".join([*base, *([node.module] if node.module else [])])]
            else:
                names = [node.module or ""]
        else:
            continue
        if _in_type_checking(node, parents):
            continue  # annotations only: nothing is imported at run time
        in_function = False
        up: ast.AST = node
        while up in parents:
            up = parents[up]
            if isinstance(up, ast.FunctionDef | ast.AsyncFunctionDef):
                in_function = True
                break
        for name in names:
            package = _package_of(name)
            internal = package is not None
            target = package if internal else name.split(".")[0]
            out.append(Import(rel, node.lineno, source, str(target), internal, in_function))
    return tuple(out)


def violations(files: dict[str, str], rules: dict[str, Rule]) -> list[str]:
    """Every import the table forbids, as ``path:line: what``."""
    found = []
    for rel, text in sorted(files.items()):
        for imp in imports_of(rel, text):
            where = f"src/pipetrack/{imp.path}:{imp.line}"
            if imp.source not in rules:
                found.append(f"{where}: package {imp.source!r} has no row in the table")
                continue
            rule = rules[imp.source]
            if imp.internal:
                if imp.target in ("", imp.source) or rule.may is None:
                    continue
                if imp.target == "plots" and imp.in_function:
                    continue  # the one allowed upward edge: plot() methods
                if imp.target not in rule.may:
                    found.append(f"{where}: {imp.source} imports pipetrack.{imp.target}")
            elif imp.target in rule.never:
                found.append(f"{where}: {imp.source} imports {imp.target}")
            elif imp.target in rule.lazy_only and not imp.in_function:
                found.append(f"{where}: {imp.source} imports {imp.target} at module level")
    return found


@functools.lru_cache(maxsize=1)
def _source_files() -> tuple[tuple[str, str], ...]:
    return tuple(
        (str(p.relative_to(SRC)), p.read_text(encoding="utf-8")) for p in sorted(SRC.rglob("*.py"))
    )


def _tree() -> dict[str, str]:
    return dict(_source_files())


RULES = read_rules(DOC.read_text(encoding="utf-8"))


def test_every_package_has_a_row() -> None:
    packages = {p.name for p in SRC.iterdir() if p.is_dir() and (p / "__init__.py").exists()}
    modules = {p.stem for p in SRC.glob("*.py") if p.stem not in ("__init__", "__main__")}
    assert (packages | modules) - set(RULES) == set()


def test_the_source_follows_the_layer_table() -> None:
    assert violations(_tree(), RULES) == []


@pytest.mark.parametrize(
    ("planted", "expected"),
    [
        # a lazy upward import inside a function: run-time checks cannot see it
        (
            "def f():\n    from pipetrack.sim import World\n    return World\n",
            "src/pipetrack/vision/planted.py:2: vision imports pipetrack.sim",
        ),
        (
            "import pipetrack.tuning\n",
            "src/pipetrack/vision/planted.py:1: vision imports pipetrack.tuning",
        ),
        (
            "from ..steering import decide\n",
            "src/pipetrack/vision/planted.py:1: vision imports pipetrack.steering",
        ),
        (
            "import matplotlib.pyplot as plt\n",
            "src/pipetrack/vision/planted.py:1: vision imports matplotlib",
        ),
    ],
)
def test_a_planted_upward_import_fails(planted: str, expected: str) -> None:
    files = _tree()
    files["vision/planted.py"] = planted
    assert violations(files, RULES) == [expected]


def test_lazy_plots_and_type_only_imports_are_allowed() -> None:
    files = _tree()
    files["fuzzy/planted.py"] = (
        "from typing import TYPE_CHECKING\n"
        "if TYPE_CHECKING:\n    from pipetrack.sim import World\n"
        "def plot(self):\n    from pipetrack.plots import plot_system\n"
    )
    assert violations(files, RULES) == []
    files["fuzzy/planted.py"] = "from pipetrack.plots import plot_system\n"
    assert violations(files, RULES) == [
        "src/pipetrack/fuzzy/planted.py:1: fuzzy imports pipetrack.plots"
    ]


def test_module_level_use_of_a_lazy_only_library_fails() -> None:
    files = _tree()
    files["learn/planted.py"] = "import torch\n"
    assert violations(files, RULES) == [
        "src/pipetrack/learn/planted.py:1: learn imports torch at module level"
    ]
