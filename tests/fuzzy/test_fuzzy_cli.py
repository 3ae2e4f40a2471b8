"""``pipetrack fis show|eval|convert|plot`` through ``pipetrack.cli.main``."""

from __future__ import annotations

import codecs
import csv
import io
from pathlib import Path

import click
import numpy as np
import pytest
from click.testing import CliRunner

from pipetrack.cli import main
from pipetrack.fuzzy import dumps, load

DATA = Path(__file__).parent / "data"
TIPPER = str(DATA / "tipper.fis")


def run(args: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as info:
        main(args)
    out, err = capsys.readouterr()
    return int(info.value.code or 0), out, err


def test_show_lists_variables_and_rules_in_words(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(["fis", "show", TIPPER], capsys)
    assert code == 0
    assert "tipper" in out
    assert "gaussmf" in out
    assert "[-2 0 1 3]" in out
    assert "IF service IS poor OR food IS rancid THEN tip IS cheap" in out
    assert "no rule fired -> tip=15 (range midpoints)" in out


def test_eval_csv_any_column_order(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    src = tmp_path / "in.csv"
    src.write_text("food,id,service\n1,a,2\n8,b,7\n", encoding="utf-8")
    dst = tmp_path / "out.csv"
    code, _, _ = run(["fis", "eval", TIPPER, "--input", str(src), "--output", str(dst)], capsys)
    assert code == 0
    rows = list(csv.DictReader(io.StringIO(dst.read_text(encoding="utf-8"))))
    assert list(rows[0]) == ["food", "id", "service", "tip"]
    expected = load(TIPPER).evaluate(np.array([[2.0, 1.0], [7.0, 8.0]]))[:, 0]
    assert [float(r["tip"]) for r in rows] == pytest.approx(expected.tolist(), abs=1e-12)
    assert rows[1]["id"] == "b"


def test_eval_stdin_stdout_and_flags(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setattr("sys.stdin", io.StringIO("service,food\n5,5\n"))
    code, out, _ = run(["fis", "eval", TIPPER, "--input", "-", "--flags"], capsys)
    assert code == 0
    lines = out.strip().splitlines()
    assert lines[0] == "service,food,tip,tip_fired"
    assert lines[1].split(",")[2:] == ["15.0", "1"]


def test_eval_values(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(["fis", "eval", TIPPER, "--values", "2 1"], capsys)
    assert code == 0
    header, row = out.strip().splitlines()
    assert header == "service,food,tip"
    assert float(row.split(",")[2]) == pytest.approx(load(TIPPER).evaluate([2.0, 1.0])[0, 0])


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        (["--values", "1"], "has 1 numbers; expected 2"),
        (["--values", "1 x"], "expected numbers"),
        ([], "exactly one of --input CSV and --values"),
    ],
)
def test_eval_bad_usage(
    args: list[str], fragment: str, capsys: pytest.CaptureFixture[str]
) -> None:
    code, _, err = run(["fis", "eval", TIPPER, *args], capsys)
    assert code == 2
    assert fragment in err
    assert err.startswith("pipetrack: error: ")


def test_eval_csv_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.csv"
    bad.write_text("service,meal\n1,2\n", encoding="utf-8")
    code, _, err = run(["fis", "eval", TIPPER, "--input", str(bad)], capsys)
    assert code == 2
    assert "lacks ['food']" in err
    bad.write_text("service,food\n1,two\n", encoding="utf-8")
    code, _, err = run(["fis", "eval", TIPPER, "--input", str(bad)], capsys)
    assert code == 2
    assert "line 2, column 'food': 'two' is not a number" in err


def test_convert_round_trip(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    fcl = tmp_path / "t.fcl"
    code, _, err = run(["fis", "convert", TIPPER, str(fcl)], capsys)
    assert code == 0
    assert f"wrote {fcl}" in err
    back = tmp_path / "t.fis"
    code, _, _ = run(["fis", "convert", str(fcl), str(back)], capsys)
    assert code == 0
    assert back.read_text(encoding="utf-8") == Path(TIPPER).read_text(encoding="utf-8")
    code, _, err = run(
        ["fis", "convert", str(DATA / "obstacle.fll"), str(tmp_path / "o.fis")], capsys
    )
    assert code == 0
    assert dumps(load(tmp_path / "o.fis")) == (DATA / "obstacle_fll.fis").read_text(
        encoding="utf-8"
    )


def test_convert_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # .fll is written too; a construct it cannot express is a one-line error
    code, _, err = run(["fis", "convert", TIPPER, str(tmp_path / "x.fll")], capsys)
    assert code == 0
    strict = tmp_path / "strict.fis"
    strict.write_text(
        Path(TIPPER)
        .read_text(encoding="utf-8")
        .replace("RangePolicy='clip'", "RangePolicy='error'")
    )
    code, _, err = run(["fis", "convert", str(strict), str(tmp_path / "y.fll")], capsys)
    assert code == 2
    assert "range_policy='error' has no FLL form" in err
    assert not (tmp_path / "y.fll").exists()
    broken = tmp_path / "broken.fis"
    broken.write_text(Path(TIPPER).read_text(encoding="utf-8").replace("NumMFs=3", "NumMFs=x", 1))
    code, _, err = run(["fis", "show", str(broken)], capsys)
    assert code == 2
    assert f"{broken}:18: NumMFs: 'x' is not a non-negative integer" in err


def test_plot_writes_every_figure(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out_dir = tmp_path / "plots"
    code, out, _ = run(
        [
            "fis", "plot", TIPPER, "--out", str(out_dir), "--at", "service=3,food=8",
            "--surface", "service,food", "--dpi", "40",
        ],
        capsys,
    )  # fmt: skip
    assert code == 0
    names = sorted(p.name for p in out_dir.iterdir())
    assert names == [
        "mf_food.png", "mf_service.png", "mf_tip.png", "rules.png",
        "surface_tip_service_food.png",
    ]  # fmt: skip
    assert all((out_dir / n).stat().st_size > 1000 for n in names)
    assert len(out.strip().splitlines()) == 5


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        (["--at", "waiter=3"], "is not name=value with an input name"),
        (["--at", "food=abc"], "'abc' is not a number"),
        (["--surface", "food"], "expected two different input names"),
    ],
)
def test_plot_bad_options(
    args: list[str], fragment: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, _, err = run(["fis", "plot", TIPPER, "--out", str(tmp_path), *args], capsys)
    assert code == 2
    assert fragment in err


# ------------------------------------------------ bad input (issue 18), CliRunner


@click.command(context_settings={"ignore_unknown_options": True, "help_option_names": []})
@click.argument("args", nargs=-1, type=click.UNPROCESSED)
def _pipetrack(args: tuple[str, ...]) -> None:
    """``pipetrack`` as installed: :func:`pipetrack.cli.main` maps errors to exit codes."""
    main(list(args))


def invoke(args: list[str], stdin: bytes | None = None) -> tuple[int, str, str]:
    result = CliRunner().invoke(_pipetrack, args, input=stdin)
    assert isinstance(result.exception, SystemExit | None), result.exception
    return result.exit_code, result.stdout, result.stderr


def assert_one_line_error(code: int, err: str, *fragments: str) -> None:
    assert code == 2
    assert err.startswith("pipetrack: error: ")
    assert err.count("\n") == 1
    assert "Traceback" not in err
    for fragment in fragments:
        assert fragment in err


TIPPER_TEXT = Path(TIPPER).read_text(encoding="utf-8")
NO_RULES = TIPPER_TEXT.replace("NumRules=3", "NumRules=0\nImpMethod='prod'", 1)
NO_RULES = NO_RULES.replace("ImpMethod='min'\n", "").split("[Rules]")[0] + "[Rules]\n"


@pytest.mark.parametrize(
    ("old", "new", "line", "fragment"),
    [
        ("NumInputs=2", "NumInputs=1000000000", 5, "NumInputs=1000000000 but the file has 2"),
        ("NumMFs=3", "NumMFs=100000000", 18, "NumMFs=100000000 but [Input1] has 3"),
        ("[Input2]", "[Input" + "9" * 400 + "]", 23, "[InputN] index: 99999999..."),
        ("NumRules=3", "NumRules=3\nResolution=1000000000", 8, "Resolution: 1000000000"),
        ("Range=[0 30]", "Range=[0 1e308]", 32, "cannot be computed in float64"),
        ("Range=[0 30]", "Range=[-1e308 1e308]", 32, "expected both ends within +-1e+150"),
    ],
)
def test_bad_fis_files_exit_2_with_one_line_and_write_nothing(
    tmp_path: Path, old: str, new: str, line: int, fragment: str
) -> None:
    bad = tmp_path / "bad.fis"
    bad.write_text(TIPPER_TEXT.replace(old, new, 1), encoding="utf-8")
    out = tmp_path / "out.csv"
    code, _, err = invoke(["fis", "eval", str(bad), "--values", "2 1", "--output", str(out)])
    assert_one_line_error(code, err, f"{bad}:{line}: ", fragment)
    assert not out.exists()
    plots = tmp_path / "plots"
    code, _, err = invoke(["fis", "plot", str(bad), "--out", str(plots)])
    assert_one_line_error(code, err, f"{bad}:{line}: ")
    assert not plots.exists()


def test_a_system_without_rules_evaluates_to_the_no_fire_value(tmp_path: Path) -> None:
    path = tmp_path / "norule.fis"
    path.write_text(NO_RULES, encoding="utf-8")
    assert load(path).imp_method == "prod"
    rows = "service,food\n" + "2,1\n" * 20
    code, out, err = invoke(["fis", "eval", str(path), "--input", "-", "--flags"], rows.encode())
    assert (code, err) == (0, "")
    lines = out.splitlines()
    assert lines[0] == "service,food,tip,tip_fired"
    assert lines[1:] == ["2,1,15.0,0"] * 20  # the midpoint of [0 30], flagged as not fired


@pytest.mark.parametrize(
    ("data", "fragment"),
    [
        (b"service,food\n2,\xe91\n", ":2: byte 0xe9 at column 3 is not UTF-8"),
        (b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR\x00\x00", ":3: contains a NUL byte"),
        ("service,food\n2,1\n".encode("utf-16"), ": is UTF-16 text"),
    ],
)
def test_eval_refuses_binary_and_non_utf8_csv(tmp_path: Path, data: bytes, fragment: str) -> None:
    src = tmp_path / "in.csv"
    src.write_bytes(data)
    out = tmp_path / "out.csv"
    code, _, err = invoke(["fis", "eval", TIPPER, "--input", str(src), "--output", str(out)])
    assert_one_line_error(code, err, f"--input {src}", fragment)
    assert not out.exists()
    code, _, err = invoke(["fis", "eval", TIPPER, "--input", "-"], data)
    assert_one_line_error(code, err, "--input <stdin>", fragment)


def test_eval_accepts_excels_csv_utf8_with_its_byte_order_mark(tmp_path: Path) -> None:
    src = tmp_path / "excel.csv"
    src.write_bytes(codecs.BOM_UTF8 + b"service,food\r\n2,1\r\n")
    code, out, _ = invoke(["fis", "eval", TIPPER, "--input", str(src)])
    assert code == 0
    assert out.splitlines()[0] == "service,food,tip"
    code, out_stdin, _ = invoke(["fis", "eval", TIPPER, "--input", "-"], src.read_bytes())
    assert code == 0
    assert out_stdin == out
    assert float(out.splitlines()[1].split(",")[2]) == pytest.approx(
        load(TIPPER).evaluate([2.0, 1.0])[0, 0], abs=1e-12
    )


def test_show_refuses_a_binary_fis_file(tmp_path: Path) -> None:
    bad = tmp_path / "image.fis"
    bad.write_bytes(bytes(range(256)) * 10)
    code, _, err = invoke(["fis", "show", str(bad)])
    assert_one_line_error(code, err, f"{bad}:1: contains a NUL byte")


# ------------------------------------------------------- shipped systems by name


@pytest.mark.parametrize("name", ["paper", "paper_tuned", "direct"])
def test_commands_take_the_shipped_names(name: str, tmp_path: Path) -> None:
    from pipetrack.steering.fis import SHIPPED_SYSTEMS

    shipped = load(SHIPPED_SYSTEMS[name])
    code, out, _ = invoke(["fis", "show", name])
    assert code == 0
    assert out.startswith(f"{shipped.name}  ({shipped.kind}, 6 inputs, 1 outputs")
    x = [0.5, 0.5, 0.5, 0.5, 0.3, 0.5]
    code, out, _ = invoke(["fis", "eval", name, "--values", " ".join(map(str, x))])
    assert code == 0
    assert float(out.splitlines()[1].split(",")[-1]) == shipped.evaluate(x)[0, 0]
    target = tmp_path / f"{name}.fis"
    assert invoke(["fis", "convert", name, str(target)])[0] == 0
    assert dumps(load(target)) == dumps(shipped)


def test_plot_takes_a_shipped_name(tmp_path: Path) -> None:
    code, _, _ = invoke(["fis", "plot", "direct", "--out", str(tmp_path), "--dpi", "30"])
    assert code == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        [f"mf_x{i}.png" for i in range(1, 7)] + ["mf_y1.png", "rules.png"]
    )


def test_an_unknown_name_is_a_one_line_error() -> None:
    code, _, err = invoke(["fis", "show", "papr"])
    assert_one_line_error(code, err, "'papr'", "paper, paper_tuned, direct")
