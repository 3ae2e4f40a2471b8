"""``pipetrack fis``: show, evaluate, convert and plot fuzzy systems.

Sub-commands::

    pipetrack fis show SYSTEM
    pipetrack fis eval SYSTEM (--input CSV | --values "v1 v2 ...") [--output CSV]
    pipetrack fis convert SYSTEM OUT
    pipetrack fis plot SYSTEM --out DIR [--at name=value,...] [--surface a,b]

``SYSTEM`` is a ``.fis`` (MATLAB), ``.fcl`` (IEC 61131-7) or ``.fll``
(FuzzyLite) file, or the name of a shipped system (``paper``,
``paper_tuned``, ``direct``: :data:`pipetrack.steering.fis.SHIPPED_SYSTEMS`,
the names ``simulate --fis`` takes). NumPy, rich, matplotlib and
:mod:`pipetrack.fuzzy` are imported inside the commands so that
``pipetrack --help`` stays fast.
"""

from __future__ import annotations

import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any, TextIO

import click

if TYPE_CHECKING:  # pragma: no cover
    from pipetrack.fuzzy import FuzzySystem

__all__ = ["fis"]

_FILE = click.Path(dir_okay=False, path_type=Path)
_SYSTEM_HELP = (
    "SYSTEM is a .fis, .fcl or .fll file, or a shipped system: paper, paper_tuned, direct."
)


def _system_path(system: str) -> Path:
    """The file of SYSTEM: a fuzzy-system file, or a shipped system's (as ``simulate --fis``)."""
    from pipetrack.errors import ConfigError
    from pipetrack.fuzzy.io import FORMATS

    if Path(system).suffix.lower() in FORMATS:
        return Path(system)
    # no fuzzy-file suffix: a shipped name (the steering package is imported only then)
    from pipetrack.steering.fis import SHIPPED_SYSTEMS

    if system in SHIPPED_SYSTEMS:
        return SHIPPED_SYSTEMS[system]
    raise ConfigError(
        f"SYSTEM {system!r} is neither a .fis, .fcl or .fll file nor a shipped system; "
        f"expected a file or one of {', '.join(SHIPPED_SYSTEMS)}"
    )


def _load(system: str) -> FuzzySystem:
    from pipetrack.fuzzy import load

    return load(_system_path(system))


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
def fis() -> None:
    """Inspect, evaluate, convert and plot fuzzy systems (.fis, .fcl, .fll)."""


# ------------------------------------------------------------------- show


@fis.command("show", epilog=_SYSTEM_HELP)
@click.argument("system", metavar="SYSTEM")
def show(system: str) -> None:
    """Print SYSTEM's variables, terms, operators, policies and rules in words."""
    from rich.console import Console
    from rich.table import Table

    from pipetrack.fuzzy._text import fmt_nums

    s = _load(system)
    con = Console(highlight=False, soft_wrap=True)
    kinds = sorted(set(s.output_kinds))
    kind = " + ".join(kinds) if len(kinds) > 1 else s.kind
    con.print(f"[bold]{s.name}[/bold]  ({kind}, {len(s.inputs)} inputs, "
              f"{len(s.outputs)} outputs, {len(s.rules)} rules)")  # fmt: skip
    defuzz = ", ".join(
        f"{v.name} {m}{' (Tsukamoto)' if s.is_tsukamoto(o) else ''}"
        for o, (v, m) in enumerate(zip(s.outputs, s.output_defuzz, strict=True))
    )
    if s.defuzz_methods is None and not any(s.is_tsukamoto(o) for o in range(len(s.outputs))):
        defuzz = s.defuzz_method
    con.print(
        f"AND {s.and_method}  OR {s.or_method}  implication {s.imp_method}  "
        f"aggregation {s.agg_method}  defuzzification {defuzz}"
    )
    nf = ", ".join(f"{n}={v:g}" for n, v in zip(s.output_names, s.no_fire_values, strict=True))
    con.print(
        f"no rule fired -> {nf}{'' if s.no_fire_value is not None else ' (range midpoints)'}; "
        f"NaN input -> {s.nan_policy}; out of range -> {s.range_policy}; "
        f"resolution {s.resolution}"
    )
    sem = s.semantics()
    con.print(
        f"dialect {sem['dialect']}: out of range -> {sem['out_of_range']}; "
        f"sampling -> {sem['sampling']}"
    )
    table = Table(title="variables", show_lines=False)
    for col in ("role", "variable", "range", "term", "mf", "params"):
        table.add_column(col)
    for role, group in (("input", s.inputs), ("output", s.outputs)):
        for v in group:
            first = True
            for t in v.terms or ():
                table.add_row(
                    role if first else "",
                    v.name if first else "",
                    f"[{v.range[0]:g}, {v.range[1]:g}]" if first else "",
                    t.name,
                    t.mf,
                    t.formula if t.mf == "function" else f"[{fmt_nums(t.params)}]",
                )
                first = False
    con.print(table)
    con.print("[bold]rules[/bold]")
    for k, text in enumerate(s.rule_texts(), start=1):
        con.print(f"{k:3d}. {text}")


# ------------------------------------------------------------------- eval


def _parse_values(text: str, n: int) -> list[float]:
    from pipetrack.errors import ConfigError

    parts = [p for p in text.replace(",", " ").split() if p]
    if len(parts) != n:
        raise ConfigError(f"--values {text!r} has {len(parts)} numbers; expected {n}")
    try:
        return [float(p) for p in parts]
    except ValueError as exc:
        raise ConfigError(f"--values {text!r}: {exc}; expected numbers") from exc


def _input_text(path: str) -> str:
    """The text of ``--input`` (a file or ``-``): UTF-8, a byte-order mark dropped."""
    from pipetrack.errors import SourceError
    from pipetrack.fuzzy._text import decode_text, read_text

    def error(message: str) -> SourceError:
        return SourceError(f"--input {message}")

    if path != "-":
        return read_text(path, what="CSV file", error=error)
    stdin: TextIO = sys.stdin
    buffer = getattr(stdin, "buffer", None)
    if buffer is None:  # a text stream without bytes underneath (tests, embedding)
        return stdin.read().removeprefix("\ufeff")
    return decode_text(buffer.read(), source="<stdin>", what="CSV file", error=error)


def _read_csv(path: str, s: FuzzySystem) -> tuple[list[str], list[list[str]], Any]:
    import csv
    import io

    import numpy as np

    from pipetrack.errors import ConfigError

    reader = csv.reader(io.StringIO(_input_text(path), newline=""))
    try:
        header = [h.strip() for h in next(reader)]
    except StopIteration as exc:
        raise ConfigError(f"--input {path}: empty file; expected a header line") from exc
    except csv.Error as exc:
        raise ConfigError(f"--input {path}: line {reader.line_num}: {exc}") from exc
    try:
        rows = [r for r in reader if any(c.strip() for c in r)]
    except csv.Error as exc:
        raise ConfigError(f"--input {path}: line {reader.line_num}: {exc}") from exc
    missing = [n for n in s.input_names if n not in header]
    if missing:
        raise ConfigError(
            f"--input {path}: header {header} lacks {missing}; expected a column per input "
            f"({', '.join(s.input_names)}, any order)"
        )
    dup = sorted({h for h in header if header.count(h) > 1})
    if dup:
        raise ConfigError(f"--input {path}: columns {dup} appear twice")
    clash = [n for n in s.output_names if n in header]
    if clash:
        raise ConfigError(f"--input {path}: columns {clash} have output names; rename them")
    cols = [header.index(n) for n in s.input_names]
    X = np.empty((len(rows), len(cols)))
    for r, row in enumerate(rows):
        if len(row) != len(header):
            raise ConfigError(
                f"--input {path}: line {r + 2} has {len(row)} fields; expected {len(header)}"
            )
        for j, c in enumerate(cols):
            cell = row[c].strip()
            try:
                X[r, j] = float(cell) if cell else np.nan
            except ValueError as exc:
                raise ConfigError(
                    f"--input {path}: line {r + 2}, column {header[c]!r}: {cell!r} is not a number"
                ) from exc
    return header, rows, X


@fis.command("eval", epilog=_SYSTEM_HELP)
@click.argument("system", metavar="SYSTEM")
@click.option(
    "-i", "--input", "input_csv", metavar="CSV|-",
    help="CSV with a header naming the inputs (any order); '-' reads stdin.",
)  # fmt: skip
@click.option("--values", metavar='"V1 V2 ..."', help="One sample, in the system's input order.")
@click.option(
    "-o", "--output", "output_csv", default="-", show_default=True, metavar="CSV|-",
    help="Where to write: the input columns plus one column per output.",
)  # fmt: skip
@click.option("--flags", is_flag=True, help="Add a <output>_fired column (0/1) per output.")
def eval_cmd(
    system: str, input_csv: str | None, values: str | None, output_csv: str, flags: bool
) -> None:
    """Evaluate SYSTEM on a CSV of inputs or on one sample."""
    import csv

    import numpy as np

    from pipetrack.errors import ConfigError

    s = _load(system)
    if (input_csv is None) == (values is None):
        raise ConfigError("fis eval: give exactly one of --input CSV and --values")
    if values is not None:
        header = list(s.input_names)
        X = np.array([_parse_values(values, len(header))])
        rows = [[repr(float(v)) for v in X[0]]]
    else:
        assert input_csv is not None
        header, rows, X = _read_csv(input_csv, s)
    ev = s.evaluate_full(X)
    out_header = header + list(s.output_names)
    if flags:
        out_header += [f"{n}_fired" for n in s.output_names]
    with _open_out(output_csv) as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(out_header)
        for r, row in enumerate(rows):
            line = row + [repr(float(v)) for v in ev.outputs[r]]
            if flags:
                line += [str(int(f)) for f in ev.fired[r]]
            w.writerow(line)


@contextmanager
def _open_out(path: str) -> Iterator[TextIO]:
    from pipetrack.errors import SourceError

    if path == "-":
        yield sys.stdout
        return
    try:
        fh = Path(path).open("w", newline="", encoding="utf-8")  # noqa: SIM115 - closed below
    except OSError as exc:
        raise SourceError(f"--output {path}: cannot write: {exc}") from exc
    with fh:
        yield fh


# ---------------------------------------------------------------- convert


@fis.command("convert", epilog=_SYSTEM_HELP)
@click.argument("source", metavar="SYSTEM")
@click.argument("target", type=_FILE)
def convert(source: str, target: Path) -> None:
    """Convert SYSTEM to TARGET; the suffixes (.fis, .fcl, .fll) pick the formats."""
    from pipetrack.errors import ConfigError
    from pipetrack.fuzzy import save
    from pipetrack.fuzzy.io import format_of

    format_of(target)
    source_path = _system_path(source)
    if target.exists() and target.resolve() == source_path.resolve():
        raise ConfigError(f"convert: {target} is the input file; refusing to overwrite it")
    from pipetrack.fuzzy import load

    s = load(source_path)
    save(s, target)
    click.echo(f"wrote {target}", err=True)


# ------------------------------------------------------------------- plot


def _parse_at(text: str | None, s: FuzzySystem) -> dict[str, float]:
    from pipetrack.errors import ConfigError

    out: dict[str, float] = {}
    if not text:
        return out
    for item in text.split(","):
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep or name not in s.input_names:
            raise ConfigError(
                f"--at {text!r}: {item!r} is not name=value with an input name "
                f"({', '.join(s.input_names)})"
            )
        try:
            out[name] = float(value)
        except ValueError as exc:
            raise ConfigError(f"--at {text!r}: {value!r} is not a number") from exc
    return out


@fis.command("plot", epilog=_SYSTEM_HELP)
@click.argument("system", metavar="SYSTEM")
@click.option(
    "--out", "out_dir", required=True, type=click.Path(file_okay=False, path_type=Path),
    help="Folder for the PNG files (created if needed).",
)  # fmt: skip
@click.option("--at", "at", metavar="NAME=V,...", help="Input values for the rule viewer "
              "and the surface (others: range midpoints).")  # fmt: skip
@click.option("--surface", metavar="A,B", help="Also plot each output over inputs A and B.")
@click.option("--dpi", default=120, show_default=True, type=click.IntRange(30, 600))
def plot(system: str, out_dir: Path, at: str | None, surface: str | None, dpi: int) -> None:
    """Plot SYSTEM: membership functions, a rule viewer and (optionally) surfaces."""
    import numpy as np

    from pipetrack.errors import ConfigError, SourceError
    from pipetrack.plots.fuzzy import plot_memberships, plot_rules, plot_surface

    s = _load(system)
    values = _parse_at(at, s)
    pair: tuple[str, str] | None = None
    if surface is not None:
        names = [n.strip() for n in surface.split(",")]
        if len(names) != 2 or any(n not in s.input_names for n in names) or names[0] == names[1]:
            raise ConfigError(
                f"--surface {surface!r}: expected two different input names A,B from "
                f"{', '.join(s.input_names)}"
            )
        pair = (names[0], names[1])
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise SourceError(f"--out {out_dir}: cannot create folder: {exc}") from exc
    import matplotlib.pyplot as plt

    written: list[Path] = []

    def save(fig: Any, name: str) -> None:
        path = out_dir / name
        fig.savefig(path, dpi=dpi, bbox_inches="tight")
        plt.close(fig)
        written.append(path)

    for name in s.input_names + s.output_names:
        save(plot_memberships(s, name), f"mf_{name}.png")
    x = np.array(
        [values.get(v.name, 0.5 * (v.range[0] + v.range[1])) for v in s.inputs], dtype=float
    )
    save(plot_rules(s, x), "rules.png")
    if pair is not None:
        for o in s.output_names:
            save(
                plot_surface(s, pair, at=values, output=o), f"surface_{o}_{pair[0]}_{pair[1]}.png"
            )
    for p in written:
        click.echo(str(p))
