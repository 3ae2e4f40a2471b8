"""Pass counts of pipetrack over jFuzzyLogic's own test tables and example files.

jFuzzyLogic (pcingola/jFuzzyLogic; its files are not committed here: the
project's rules keep third-party files out) ships JUnit tables next to its
``.fcl`` test files. ``TestCaseJfuzzy.java`` and ``TestCaseTipper.java``
say what they hold:

* ``junit_<mf>.txt`` (``checkMembershipFunction``): a header ``inVar poor good
  excellent`` and rows of integers, the input and the three terms' membership
  degrees, all times 100; jFuzzyLogic's test asserts
  ``round(100 * mu) == table``.
* ``junit_functions.txt`` (``testFunctions``): the same plus ``outVar``, the
  defuzzified output times 100.
* ``junit_tipper.txt`` (``testTipper``): ``service food tip`` times 100.
* ``tipper.txt`` (``TestCaseTipper.test``): no header, ``service food tip`` as
  floats, asserted within 1e-3.
* ``on_line_variable_<k>.txt``: memberships of ``on_line_variable.fcl`` with
  its points at the inputs ``inputZeroMin/Med/Max = k - 1, k, k + 1``
  (jFuzzyLogic's dynamic parameters: read with ``loads_fcl_variables(...,
  parameters=...)``, the values the test sets).

A table agrees when every value is within the table's rounding (half its
quantum: 0.005 for the tables times 100, 0 for ``tipper.txt``) plus 2e-3 of
the span (1 for membership degrees, the output's range for outputs); the line
also says whether jFuzzyLogic's own JUnit criterion holds exactly. Usage, with
the files saved in one folder (e.g. with the search tool's ``read_file``)::

    PYTHONPATH=src python tests/fuzzy/corpus/measure_jfl.py tables /tmp/jfl/tables
    PYTHONPATH=src python tests/fuzzy/corpus/measure_jfl.py examples /tmp/jfl/examples/*.fcl

``tables`` also checks the single values the JUnit tests assert (``CHECKS``,
``UNIVERSES``).
``examples`` loads every file and counts loads (``ok``) and errors (the
one-line message). Both print one line per file and the totals.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pipetrack.errors import PipetrackError
from pipetrack.fuzzy import load
from pipetrack.fuzzy.io_fcl import loads_fcl_variables

TOLERANCE = 2e-3
"""Largest disagreement allowed beyond the table's rounding, as a fraction of the span."""


@dataclass(frozen=True)
class Table:
    """How one table file is read: its FCL file, columns, scale and JUnit tolerance."""

    fcl: str
    columns: tuple[str, ...] | None  # None: the header row names them
    scale: float  # table value = scale * true value
    junit_tol: float  # jFuzzyLogic's own assertion: |round(ours * scale) - table| <= junit_tol
    bindings: tuple[tuple[str, float], ...] = ()


def table_spec(name: str) -> Table | None:
    """The reading of table ``name`` (a ``.txt`` file name), None when unknown."""
    if name == "tipper.txt":
        return Table("tipper.fcl", ("service", "food", "tip"), 1.0, 1e-3)
    if name.startswith("on_line_variable_"):
        k = float(name.removeprefix("on_line_variable_").removesuffix(".txt"))
        params = (("inputZeroMin", k - 1.0), ("inputZeroMed", k), ("inputZeroMax", k + 1.0))
        return Table("on_line_variable.fcl", None, 100.0, 0.0, params)
    if name.startswith("junit_"):
        return Table(name.removesuffix(".txt") + ".fcl", None, 100.0, 0.0)
    return None


def _rows(path: Path, spec: Table) -> tuple[list[str], np.ndarray]:
    lines = [ln.split("\t") for ln in path.read_text(encoding="utf-8").splitlines() if ln.strip()]
    header = list(spec.columns) if spec.columns is not None else [c.strip() for c in lines[0]]
    body = lines if spec.columns is not None else lines[1:]
    return header, np.array([[float(v) for v in row] for row in body])


def compare_table(path: Path) -> tuple[str, str]:
    """``(status, detail)`` of one table against pipetrack's reading of its FCL file."""
    spec = table_spec(path.name)
    if spec is None:
        return "skipped", "not a known jFuzzyLogic table"
    fcl = path.with_name(spec.fcl)
    if not fcl.exists():
        return "skipped", f"{spec.fcl} is missing"
    header, data = _rows(path, spec)
    values = data / spec.scale
    text = fcl.read_text(encoding="utf-8")
    bound = dict(spec.bindings)  # the values TestCaseJfuzzy sets before it reads the table
    try:
        variables = {v.name: v for v in loads_fcl_variables(text, path=fcl, parameters=bound)}
    except PipetrackError as exc:
        return "load-error", str(exc)
    system = None
    outputs = [c for c in header if c in variables and c not in header[:1]]
    outputs = [c for c in outputs if _is_output(text, c)]
    if outputs:
        try:
            system = load(fcl)
        except PipetrackError as exc:
            return "load-error", str(exc)
    ins = [c for c in header if c in variables and c not in outputs]
    terms = {t.name: (ins[0], t) for v in ins[:1] for t in variables[v].terms}
    worst, junit_ok, n = 0.0, True, 0
    for c, col in enumerate(header):
        if col in ins:
            continue
        if col in outputs:
            assert system is not None
            X = values[:, [header.index(v) for v in system.input_names]]
            ours = system.evaluate(X)[:, system.output_names.index(col)]
            lo, hi = system.outputs[system.output_names.index(col)].range
            span = hi - lo
        elif col in terms:
            x = values[:, header.index(terms[col][0])]
            ours = np.array([float(terms[col][1].evaluate(v)) for v in x])
            span = 1.0
        else:
            return "load-error", f"column {col!r} is neither a variable nor a term of {ins[:1]}"
        ref = values[:, c]
        err = np.abs(ours - ref)
        allow = 0.5 / spec.scale if spec.scale != 1.0 else 0.0
        if np.any(~np.isfinite(ours)):
            return "disagree", f"column {col}: non-finite output"
        worst = max(worst, float(np.max(np.maximum(err - allow, 0.0))) / span)
        if spec.scale != 1.0:
            junit_ok &= bool(np.all(np.abs(np.round(ours * spec.scale) - data[:, c]) <= 0))
        else:
            junit_ok &= bool(np.all(err <= spec.junit_tol))
        n += len(ref)
    junit = "JUnit criterion holds" if junit_ok else "JUnit's exact rounding differs"
    if worst > TOLERANCE:
        return "disagree", f"worst {worst:.3g} of the span beyond rounding ({n} values; {junit})"
    return "ok", f"{n} values, worst {worst:.2g} of the span beyond rounding; {junit}"


# single values jFuzzyLogic's JUnit tests assert (TestCaseJfuzzy.java):
# file, inputs, output, value, tolerance
CHECKS: tuple[tuple[str, dict[str, float], str, float, float], ...] = (
    # testNAmembership: "Right output should be 0.5" (EPSILON 1e-6)
    ("junit_shashankrao.fcl", {"ra": 0.5, "ad": 0.0}, "ta", 0.5, 1e-6),
)


# universes jFuzzyLogic's testMembershipWithVariables asserts (EPSILON 1e-6):
# file, bound parameters, output, (min, max)
UNIVERSES: tuple[tuple[str, dict[str, float], str, tuple[float, float]], ...] = (
    ("membershipWithVariables.fcl", {"low": 1.0, "mid": 2.0, "high": 3.0}, "out", (0.0, 3.0)),
    ("membershipWithVariables.fcl", {"low": 2.0, "mid": 4.0, "high": 6.0}, "out", (0.0, 6.0)),
)


def compare_universe(
    folder: Path, check: tuple[str, dict[str, float], str, tuple[float, float]]
) -> tuple[str, str]:
    """``(status, detail)`` of one asserted universe (``UNIVERSES``)."""
    name, bound, var, want = check
    path = folder / name
    try:
        variables = loads_fcl_variables(
            path.read_text(encoding="utf-8"), path=path, parameters=bound
        )
    except PipetrackError as exc:
        return "load-error", str(exc)
    got = next(v.range for v in variables if v.name == var)
    ok = all(abs(g - w) <= 1e-6 for g, w in zip(got, want, strict=True))
    return ("ok" if ok else "disagree"), f"{var} universe {got} with {bound}, asserted {want}"


def compare_check(
    folder: Path, check: tuple[str, dict[str, float], str, float, float]
) -> tuple[str, str]:
    """``(status, detail)`` of one asserted value (``CHECKS``)."""
    name, inputs, output, want, tol = check
    try:
        system = load(folder / name)
    except PipetrackError as exc:
        return "load-error", str(exc)
    X = np.array([[inputs[v] for v in system.input_names]])
    got = float(system.evaluate(X)[0, system.output_names.index(output)])
    status = "ok" if abs(got - want) <= tol else "disagree"
    return status, f"{output}({inputs}) = {got:.6g}, jFuzzyLogic's test asserts {want} +- {tol}"


def _is_output(text: str, name: str) -> bool:
    upper = text.upper()
    start = upper.find("VAR_OUTPUT")
    if start < 0:
        return False
    end = upper.find("END_VAR", start)
    return any(w.strip(" \t:;").upper() == name.upper() for w in text[start:end].split())


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser()
    sub = ap.add_subparsers(dest="mode", required=True)
    t = sub.add_parser("tables", help="compare the JUnit tables in a folder")
    t.add_argument("folder", type=Path)
    e = sub.add_parser("examples", help="load example files")
    e.add_argument("files", nargs="+", type=Path)
    args = ap.parse_args(argv)
    counts: dict[str, int] = {}
    if args.mode == "tables":
        items = [(p, *compare_table(p)) for p in sorted(args.folder.glob("*.txt"))]
        items += [
            (args.folder / c[0], *compare_check(args.folder, c))
            for c in CHECKS
            if (args.folder / c[0]).exists()
        ]
        items += [
            (args.folder / u[0], *compare_universe(args.folder, u))
            for u in UNIVERSES
            if (args.folder / u[0]).exists()
        ]
    else:
        items = []
        for p in args.files:
            try:
                s = load(p)
                items.append((p, "ok", f"{s.dialect}, {len(s.rules)} rules"))
            except PipetrackError as exc:
                items.append((p, "load-error", str(exc)))
    for path, status, detail in items:
        if status == "skipped":
            continue
        counts[status] = counts.get(status, 0) + 1
        print(f"{status:10s} {path.name}: {detail}")
    total = sum(counts.values())
    print(f"total {total}: " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
