"""Demonstrations: the CSV format, reading, writing and joining sets (tuning/demonstrations.py)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pipetrack.tuning.demonstrations import (
    DemonstrationError,
    Demonstrations,
    load_demonstrations,
    parse_demonstrations,
    write_demonstrations,
)

HEADER = "x1,x2,x3,x4,x5,x6,set_point"


def test_csv_round_trip_keeps_every_column(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    demos = Demonstrations(
        features=rng.uniform(0.1, 1.0, (7, 6)),
        set_points=rng.uniform(0.0, 180.0, 7),
        weights=np.array([1.0, 2.0, 0.5, 1.0, 0.0, 1.0, 3.0]),
        extra={"scenario": tuple(f"s{i}" for i in range(7))},
    )
    path = write_demonstrations(tmp_path / "d.csv", demos, comments=["made in a test"])
    text = path.read_text(encoding="utf-8")
    assert text.startswith("# pipetrack demonstrations v1\n# made in a test\n")
    back = load_demonstrations(path)
    np.testing.assert_allclose(back.features, demos.features, rtol=1e-5)
    np.testing.assert_allclose(back.set_points, demos.set_points, atol=1e-4)
    np.testing.assert_array_equal(back.weights, demos.weights)
    assert back.extra == demos.extra
    assert back.source == str(path)


def test_columns_in_any_order_and_comments() -> None:
    text = (
        "# a comment\n\nset_point,x6,x5,x4,x3,x2,x1,note\n# skipped\n"
        "120,0.6,0.5,0.4,0.3,0.2,0.1,hi\n"
    )
    d = parse_demonstrations(text)
    np.testing.assert_allclose(d.features, [[0.1, 0.2, 0.3, 0.4, 0.5, 0.6]])
    assert d.set_points.tolist() == [120.0]
    assert d.weights.tolist() == [1.0]
    assert d.extra == {"note": ("hi",)}


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("", r"demo.csv: no header row"),
        ("x1,x2,x3,x4,x5,set_point\n", r"demo.csv:1: missing column\(s\) x6"),
        (HEADER + "\n", "no data rows"),
        (
            HEADER + "\n0.1,0.2,0.3,0.4,0.5,0.6,abc\n",
            r"demo.csv:2: column 'set_point': expected a number, got 'abc'",
        ),
        (
            HEADER + "\n0.1,0.2,0.3,0.4,0.5,0.6,200\n",
            r"demo.csv:2: column 'set_point': expected a number in \[0, 180\], got 200.0",
        ),
        (HEADER + "\n0.1,0.2,0.3\n", r"demo.csv:2: 3 cells, expected 7"),
        (
            HEADER + ",weight\n0.1,0.2,0.3,0.4,0.5,0.6,90,-1\n",
            r"demo.csv:2: column 'weight': expected a number >= 0, got -1.0",
        ),
        (HEADER + ",weight\n0.1,0.2,0.3,0.4,0.5,0.6,90,0\n", "every weight is 0"),
        (HEADER + ",x1\n", r"duplicate column\(s\) x1"),
        (
            HEADER + "\n0.1,0.2,0.3,0.4,0.5,nan,90\n",
            r"column 'x6': expected a finite number, got nan",
        ),
    ],
)
def test_bad_files_name_file_line_and_column(text: str, message: str) -> None:
    with pytest.raises(DemonstrationError, match=message):
        parse_demonstrations(text, source="demo.csv")


def test_missing_file() -> None:
    with pytest.raises(DemonstrationError, match="no such demonstrations file"):
        load_demonstrations("/nonexistent/demo.csv")


def test_concat_keeps_rows_in_order_and_fills_missing_columns() -> None:
    a = parse_demonstrations(f"{HEADER},scenario\n0.1,0.1,0.1,0.1,0.5,0.5,90,s1\n")
    b = parse_demonstrations(
        f"{HEADER},round\n0.2,0.1,0.1,0.1,0.6,0.6,100,1\n0.3,0.1,0.1,0.1,0.4,0.4,80,1\n"
    )
    both = Demonstrations.concat([a, b], source="a+b")
    assert len(both) == 3
    np.testing.assert_array_equal(both.set_points, [90.0, 100.0, 80.0])
    assert both.extra == {"scenario": ("s1", "", ""), "round": ("", "1", "1")}
    assert both.source == "a+b"
    with pytest.raises(DemonstrationError, match="at least one"):
        Demonstrations.concat([])
    other = Demonstrations(
        features=a.features, set_points=a.set_points, weights=a.weights, input_names=("a",) * 6
    )
    with pytest.raises(DemonstrationError, match="set 1 has inputs"):
        Demonstrations.concat([a, other])
