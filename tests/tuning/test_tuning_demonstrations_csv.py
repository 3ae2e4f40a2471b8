"""Reading a demonstrations CSV: byte-order marks, binary and non-UTF-8 files (issue 18).

:func:`pipetrack.tuning.demonstrations.load_demonstrations` reads through the same
text helper as the fuzzy readers and ``pipetrack fis eval --input``
(:mod:`pipetrack.fuzzy._text`): Excel's "CSV UTF-8" (a UTF-8 byte-order mark)
loads, anything else that is not UTF-8 text is a one-line
:class:`~pipetrack.tuning.demonstrations.DemonstrationError` naming the file, the
line and the byte, and ``pipetrack tune --expert`` exits 2 with that line.
"""

from __future__ import annotations

import codecs
from pathlib import Path

import click
import pytest
from click.testing import CliRunner

from pipetrack.cli import main
from pipetrack.tuning.demonstrations import DemonstrationError, load_demonstrations

CSV = "x1,x2,x3,x4,x5,x6,set_point\n0.1,0.2,0.3,0.4,0.5,0.6,95\n0.2,0.2,0.2,0.2,0.4,0.4,80\n"


def test_excels_csv_utf8_with_a_byte_order_mark_loads(tmp_path: Path) -> None:
    plain = tmp_path / "plain.csv"
    plain.write_text(CSV, encoding="utf-8")
    excel = tmp_path / "excel.csv"
    excel.write_bytes(codecs.BOM_UTF8 + CSV.replace("\n", "\r\n").encode("utf-8"))
    a, b = load_demonstrations(plain), load_demonstrations(excel)
    assert b.input_names == ("x1", "x2", "x3", "x4", "x5", "x6")
    assert b.features.tolist() == a.features.tolist()
    assert b.set_points.tolist() == [95.0, 80.0]


@pytest.mark.parametrize(
    ("data", "fragment"),
    [
        (
            CSV.replace("95", "9\u00b05").encode("latin-1"),
            ":2: byte 0xb0 at column 26 is not UTF-8",
        ),
        (b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR" + bytes(range(256)), ":3: contains a NUL byte"),
        (CSV.encode("utf-16"), ": is UTF-16 text"),
        (bytes(range(256)) * 1000, ":1: contains a NUL byte"),
    ],
)
def test_binary_and_non_utf8_files_are_one_line_errors(
    tmp_path: Path, data: bytes, fragment: str
) -> None:
    path = tmp_path / "demos.csv"
    path.write_bytes(data)
    with pytest.raises(DemonstrationError) as info:
        load_demonstrations(path)
    message = str(info.value)
    assert message.startswith(str(path))
    assert fragment in message
    assert "demonstrations file" in message
    assert "\n" not in message


def test_a_folder_and_a_missing_file_are_demonstration_errors(tmp_path: Path) -> None:
    with pytest.raises(DemonstrationError, match="is a folder"):
        load_demonstrations(tmp_path)
    with pytest.raises(DemonstrationError, match="no such demonstrations file"):
        load_demonstrations(tmp_path / "missing.csv")


@click.command(context_settings={"ignore_unknown_options": True, "help_option_names": []})
@click.argument("args", nargs=-1, type=click.UNPROCESSED)
def _pipetrack(args: tuple[str, ...]) -> None:
    main(list(args))


def test_tune_expert_with_a_binary_csv_exits_2_with_one_line(tmp_path: Path) -> None:
    bad = tmp_path / "demos.csv"
    bad.write_bytes(bytes(range(256)) * 4)
    out = tmp_path / "run"
    result = CliRunner().invoke(
        _pipetrack, ["tune", "--suite", "tiny", "--expert", str(bad), "--out", str(out)]
    )
    assert isinstance(result.exception, SystemExit), result.exception
    assert result.exit_code == 2
    assert (
        result.stderr == f"pipetrack: error: {bad}:1: contains a NUL byte; expected a UTF-8 "
        "text demonstrations file, not a binary file\n"
    )
    assert not out.exists()
