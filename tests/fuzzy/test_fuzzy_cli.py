"""``pipetrack fis show|eval|convert|plot`` through ``pipetrack.cli.main``."""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np
import pytest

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
    code, _, err = run(["fis", "convert", TIPPER, str(tmp_path / "x.fll")], capsys)
    assert code == 2
    assert "read-only" in err
    broken = tmp_path / "broken.fis"
    broken.write_text(Path(TIPPER).read_text(encoding="utf-8").replace("NumMFs=3", "NumMFs=x", 1))
    code, _, err = run(["fis", "show", str(broken)], capsys)
    assert code == 2
    assert f"{broken}:17: NumMFs: 'x' is not a non-negative integer" in err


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
