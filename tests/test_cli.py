"""The CLI skeleton: version, help, exit codes and one-line errors."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from pipetrack import __version__
from pipetrack.cli import EXIT_USAGE, main


def run_cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "pipetrack", *args],
        capture_output=True,
        text=True,
        timeout=120,
        stdin=subprocess.DEVNULL,
    )


def test_version() -> None:
    result = run_cli("--version")
    assert result.returncode == 0
    assert __version__ in result.stdout


def test_help_lists_every_command() -> None:
    result = run_cli("--help")
    assert result.returncode == 0
    for name in ("analyze", "demo", "fis", "simulate", "tune"):
        assert name in result.stdout


@pytest.mark.parametrize("args", [[], ["fis"]], ids=["pipetrack", "pipetrack-fis"])
def test_a_bare_group_prints_its_help_and_succeeds(args: list[str]) -> None:
    result = run_cli(*args)
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith(f"Usage: pipetrack {' '.join(args)}".rstrip())
    assert "Commands:" in result.stdout
    assert result.stderr == ""


def test_exit_1_says_why_on_stderr_without_a_terminal(tmp_path: Path) -> None:
    # `analyze` prints its report only to a terminal; stderr is a pipe here, so the one
    # line on stderr is all that says why it exits 1 (docs/cli/index.md)
    import cv2
    import numpy as np

    folder = tmp_path / "frames"
    folder.mkdir()
    image = np.full((60, 80, 3), 60, np.uint8)
    image[:, 35:45] = 200  # a bright vertical pipe
    assert cv2.imwrite(str(folder / "frame1.png"), image)
    (folder / "frame2.png").write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(range(256)))
    result = run_cli("analyze", str(folder), "-o", str(tmp_path / "run.jsonl"))
    assert result.returncode == 1
    # (OpenCV's decoder warns about the broken file on stderr too)
    ours = [line for line in result.stderr.splitlines() if line.startswith("pipetrack:")]
    assert len(ours) == 1, result.stderr
    assert ours[0].startswith("pipetrack: error: analyze: some frames could not be read")


def test_unknown_command_is_a_usage_error() -> None:
    result = run_cli("no-such-command")
    assert result.returncode == EXIT_USAGE
    assert "no-such-command" in result.stderr


def test_user_error_is_one_line_without_traceback() -> None:
    result = run_cli("fis", "show", "/nonexistent/system.fis")
    assert result.returncode == EXIT_USAGE
    assert "Traceback" not in result.stderr
    assert "/nonexistent/system.fis" in result.stderr


def test_debug_shows_the_traceback(tmp_path: Path) -> None:
    bad = tmp_path / "bad.fis"
    bad.write_text("[System]\nName='x'\nNumInputs=abc\n")
    plain = run_cli("fis", "show", str(bad))
    assert plain.returncode == EXIT_USAGE
    assert "Traceback" not in plain.stderr
    assert str(bad) in plain.stderr
    debug = run_cli("--debug", "fis", "show", str(bad))
    assert debug.returncode != 0
    assert "Traceback" in debug.stderr


def test_main_in_process_exit_code() -> None:
    with pytest.raises(SystemExit) as info:
        main(["--version"])
    assert info.value.code == 0
