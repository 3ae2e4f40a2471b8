"""Octave-readable twins of MATLAB ``.fis`` files, for reference outputs.

Octave's fuzzy-logic-toolkit 0.4.6 (the MATLAB-compatible engine installable
here; MATLAB itself is not) reads a stricter text than MATLAB writes: a
``Version`` line, no ``%`` comment lines, numbers only (no ``-pi/4``), and
exactly the parameters each MF takes (MATLAB's toolbox files carry the old FIS
matrix's zero padding, ``trimf [-10 0 10 0]``), MF labels numbered in order
(MATLAB does not check them: ``slcp1.fis`` has ``MF2`` twice). Where the two
engines read a file differently, the twin states MATLAB's reading: a Sugeno
system's ``AggMethod`` becomes ``'sum'`` (MATLAB always sums; the toolkit
would combine rules whose outputs meet at one value by ``AggMethod``).
This script rewrites a file's *text* only, the way MATLAB's ``readfis``
reads it (fuzzy-formats.md, MATLAB .fis: comments skipped, padding zeros
dropped, numbers evaluated), without pipetrack: every twin is the same
system, and Octave's ``evalfis`` on the twin gives the reference outputs
(``make_refs_octave.m``; ``FLT_PATH`` there names the toolkit copy)::

    python tests/fuzzy/corpus/make_octave_twins.py --out /tmp/mlfis/twins /tmp/mlfis/matlab/*.fis
    FLT_PATH=/tmp/flt-patched octave --no-gui -q tests/fuzzy/corpus/make_refs_octave.m \
        /tmp/mlfis/refs /tmp/mlfis/twins/*/*.fis

A twin keeps its file's stem and parent folder name, so the reference CSVs are
named for the original (``<parent>__<stem>.ref.csv``). A file the rewrite cannot
hold (non-zero padding, a custom MF) is reported and skipped.
"""

from __future__ import annotations

import argparse
import ast
import math
import operator
import re
import sys
from pathlib import Path

# parameters per MF in MATLAB (fis.c); linear: one per input and a constant
N_PARAMS = {
    "trimf": 3,
    "trapmf": 4,
    "gaussmf": 2,
    "gauss2mf": 4,
    "gbellmf": 3,
    "sigmf": 2,
    "dsigmf": 4,
    "psigmf": 4,
    "smf": 2,
    "zmf": 2,
    "pimf": 4,
    "linsmf": 2,
    "linzmf": 2,
    "constant": 1,
}
_MF_LINE = re.compile(r"^(MF\d+)\s*=\s*'([^']*)'\s*:\s*'([^']*)'\s*,\s*\[([^\]]*)\]\s*$")
_KEY = re.compile(r"^(\w+)\s*=\s*(.*?)\s*$")
_OPS = {
    ast.Add: operator.add,
    ast.Sub: operator.sub,
    ast.Mult: operator.mul,
    ast.Div: operator.truediv,
}


def number(text: str) -> float:
    """A MATLAB number: digits, ``pi``, ``+ - * /`` and parentheses (no evaluator)."""

    def value(node: ast.expr) -> float:
        if isinstance(node, ast.Constant) and isinstance(node.value, int | float):
            return float(node.value)
        if isinstance(node, ast.Name) and node.id == "pi":
            return math.pi
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub | ast.UAdd):
            v = value(node.operand)
            return -v if isinstance(node.op, ast.USub) else v
        if isinstance(node, ast.BinOp) and type(node.op) in _OPS:
            return _OPS[type(node.op)](value(node.left), value(node.right))
        raise ValueError(f"not a number: {text!r}")

    return value(ast.parse(text.strip(), mode="eval").body)


def twin(text: str) -> str:
    """The Octave-readable text of one MATLAB ``.fis`` file (ValueError if none)."""
    out: list[str] = []
    n_inputs = 0
    k_mf = 0  # MATLAB reads MF lines by position: the twin numbers them 1, 2, ...
    sugeno = re.search(r"^\s*Type\s*=\s*'sugeno'", text, re.MULTILINE) is not None
    for raw in text.splitlines():
        line = raw.split("%", 1)[0].rstrip()
        if line.lstrip().startswith("#"):
            continue
        m = _MF_LINE.match(line.strip())
        if m:
            _, name, mf, params = m.groups()
            values = [number(v) for v in params.replace(",", " ").split()]
            want = n_inputs + 1 if mf == "linear" else N_PARAMS.get(mf)
            if want is None:
                raise ValueError(f"MF {mf!r} has no known parameter count")
            if any(values[want:]):
                raise ValueError(f"{mf} {values}: non-zero padding")
            body = " ".join(repr(v) for v in values[:want])
            k_mf += 1
            out.append(f"MF{k_mf}='{name.strip()}':'{mf}',[{body}]")
            continue
        k = _KEY.match(line.strip())
        if k:
            key, val = k.groups()
            k_mf = 0
            if key == "Range":
                lo, hi = val.strip("[]").split()
                val = f"[{number(lo)!r} {number(hi)!r}]"
            elif key == "NumInputs":
                n_inputs = int(val)
            elif key == "AggMethod" and sugeno:
                # MATLAB sums a Sugeno system's rules whatever AggMethod says; Octave's
                # toolkit combines outputs at one value by AggMethod: the twin states
                # MATLAB's reading
                val = "'sum'"
            out.append(f"{key}={val}")
            if key == "Type" and "Version=" not in text.replace(" ", ""):
                out.append("Version=2.0")
            continue
        out.append(line.strip())
    return "\n".join(out) + "\n"


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("files", nargs="+", type=Path)
    ap.add_argument("--out", type=Path, required=True, help="folder for the twins")
    args = ap.parse_args(argv)
    for path in args.files:
        try:
            text = twin(path.read_text(encoding="utf-8"))
        except ValueError as exc:
            print(f"skipped {path}: {exc}", file=sys.stderr)
            continue
        target = args.out / path.parent.name / path.name
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_text(text, encoding="utf-8")
        print(f"wrote {target}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
