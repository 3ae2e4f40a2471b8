"""``pipetrack analyze``: outputs, formats, exit codes, progress display."""

from __future__ import annotations

import json
import os
import pty
import select
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import cv2
import pytest

from pipetrack.analysis import CSV_COLUMNS, RECORD_KEYS, read_records
from pipetrack.cli import main


def run_main(*args: str) -> int:
    with pytest.raises(SystemExit) as info:
        main(["analyze", *args])
    code = info.value.code
    return code if isinstance(code, int) else 0


def test_video_to_jsonl_annotated_video_and_summary(
    media: dict[str, Path], tmp_path: Path
) -> None:
    out, video = tmp_path / "run.jsonl", tmp_path / "run.mp4"
    code = run_main(str(media["mp4"]), "-o", str(out), "--annotate", str(video), "-q")
    assert code == 0
    lines = out.read_text().splitlines()
    assert len(lines) == 40
    for line in lines:
        assert tuple(json.loads(line)) == RECORD_KEYS
    summary = json.loads((tmp_path / "run.summary.json").read_text())
    assert summary["frames_read"] == 40
    assert summary["frames_found"] == 40
    assert summary["frames_failed"] == 0
    assert summary["stopped_by"] == "end"
    for stage in ("decode", "perception", "decision"):
        assert summary["timings_ms"][stage]["median_ms"] is not None
        assert summary["timings_ms"][stage]["p95_ms"] >= summary["timings_ms"][stage]["median_ms"]
    cap = cv2.VideoCapture(str(video))
    assert int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == 40
    assert cap.get(cv2.CAP_PROP_FPS) == pytest.approx(25.0)  # the source's rate
    ok, frame = cap.read()
    assert ok
    assert frame.shape == (240, 320, 3)
    cap.release()


def test_csv_output_matches_jsonl(media: dict[str, Path], tmp_path: Path) -> None:
    jsonl, csv_path = tmp_path / "a.jsonl", tmp_path / "a.csv"
    assert run_main(str(media["avi"]), "-o", str(jsonl), "-q") == 0
    assert run_main(str(media["avi"]), "-o", str(csv_path), "-q") == 0
    header = csv_path.read_text().splitlines()[0].split(",")
    assert tuple(header) == CSV_COLUMNS
    a, b = read_records(jsonl), read_records(csv_path)
    assert len(a) == len(b) == 40
    for x, y in zip(a, b, strict=True):  # same frames, same answers; timings differ
        assert (x.index, x.status, x.features, x.set_points) == (
            y.index,
            y.status,
            y.features,
            y.set_points,
        )
    forced = tmp_path / "forced.txt"
    assert run_main(str(media["avi"]), "-o", str(forced), "--format", "csv", "-q") == 0
    assert forced.read_text().startswith("index,timestamp_s,")


def test_failed_frames_give_exit_code_1(media: dict[str, Path], tmp_path: Path) -> None:
    out = tmp_path / "frames.jsonl"
    assert run_main(str(media["bad_folder"]), "-o", str(out), "-q") == 1
    records = [json.loads(line) for line in out.read_text().splitlines()]
    assert len(records) == 8
    assert [r["status"] for r in records].count("error") == 1
    bad = records[4]
    assert bad["status"] == "error"
    assert "frame5.png" in bad["error"]
    assert bad["index"] == 4
    summary = json.loads((tmp_path / "frames.summary.json").read_text())
    assert summary["frames_failed"] == 1


def test_unreadable_source_gives_exit_code_2_and_no_output(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    missing = tmp_path / "missing.mp4"
    out = tmp_path / "never.jsonl"
    assert run_main(str(missing), "-o", str(out)) == 2
    err = capsys.readouterr().err
    assert str(missing) in err
    assert "Traceback" not in err
    assert len(err.strip().splitlines()) == 1
    assert not out.exists()
    assert not (tmp_path / "never.summary.json").exists()


@pytest.mark.parametrize(
    "args",
    [
        ["--band", "300", "10"],
        ["--band", "200", "100"],
        ["--max-frames", "0"],
        ["--fps", "-2"],
        ["--camera", "0.7", "10", "49"],  # the top ray above the horizon
        ["--camera", "0.7", "49.5", "49", "--pipe-diameter-m", "2.0"],
        ["--camera", "0.7", "49.5", "49", "--step-m", "0"],
    ],
)
def test_bad_arguments_give_exit_code_2(media: dict[str, Path], args: list[str]) -> None:
    assert run_main(str(media["mp4"]), *args, "-q") == 2


def test_records_on_stdout_summary_on_stderr(
    media: dict[str, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    assert run_main(str(media["mkv"]), "-o", "-", "--max-frames", "5") == 0
    captured = capsys.readouterr()
    lines = captured.out.splitlines()
    assert [json.loads(line)["index"] for line in lines] == [0, 1, 2, 3, 4]
    summary = json.loads(captured.err)
    assert summary["records"] == 5
    assert summary["stopped_by"] == "max_frames"


def test_without_output_the_summary_goes_to_stdout(
    media: dict[str, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    assert run_main(str(media["mkv"]), "--realtime", "--duration", "0.2") == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["realtime"] is True
    assert summary["stopped_by"] in ("duration", "end")


def test_annotate_into_a_folder(media: dict[str, Path], tmp_path: Path) -> None:
    folder = tmp_path / "annotated"
    summary = tmp_path / "s.json"
    code = run_main(
        str(media["folder"]), "--annotate", str(folder), "--summary", str(summary), "-q"
    )
    assert code == 0
    names = sorted(p.name for p in folder.iterdir())  # the source names (issue 18)
    assert names == sorted(f"frame{i + 1}.png" for i in range(12))
    assert cv2.imread(str(folder / names[0])).shape == (240, 320, 3)
    assert json.loads(summary.read_text())["records"] == 12


def test_annotated_video_frames_into_a_folder_are_numbered(
    media: dict[str, Path], tmp_path: Path
) -> None:
    folder = tmp_path / "annotated"
    assert run_main(str(media["mkv"]), "--annotate", str(folder), "--max-frames", "3", "-q") == 0
    assert sorted(p.name for p in folder.iterdir()) == [f"frame_{i:06d}.png" for i in range(3)]


def test_several_image_files(media: dict[str, Path], tmp_path: Path) -> None:
    out = tmp_path / "two.jsonl"
    files = [str(media["folder"] / "frame2.png"), str(media["folder"] / "frame1.png")]
    assert run_main(*files, "-o", str(out), "-q") == 0
    names = [json.loads(line)["name"] for line in out.read_text().splitlines()]
    assert names == ["frame2.png", "frame1.png"]


def _run_in_terminal(args: list[str], cwd: Path) -> tuple[int, str]:
    """Run the CLI with stdout and stderr on a pseudo-terminal; return (code, output)."""
    leader, follower = pty.openpty()
    proc = subprocess.Popen(
        [sys.executable, "-m", "pipetrack", *args],
        stdin=subprocess.DEVNULL,
        stdout=follower,
        stderr=follower,
        cwd=cwd,
        env={**os.environ, "COLUMNS": "120", "TERM": "xterm"},
    )
    os.close(follower)
    chunks = []
    while True:
        ready, _, _ = select.select([leader], [], [], 60)
        if not ready:
            proc.kill()
            break
        try:
            data = os.read(leader, 65536)
        except OSError:  # the follower side closed: the process ended
            break
        if not data:
            break
        chunks.append(data)
    os.close(leader)
    return proc.wait(timeout=60), b"".join(chunks).decode("utf-8", "replace")


def test_progress_bar_only_on_a_terminal_and_not_when_quiet(
    media: dict[str, Path], tmp_path: Path
) -> None:
    out = str(tmp_path / "p.jsonl")
    code, shown = _run_in_terminal(["analyze", str(media["mp4"]), "-o", out], tmp_path)
    assert code == 0
    assert "40/40" in shown  # the bar's frame counter
    assert "records" in shown
    assert "found" in shown
    code, shown = _run_in_terminal(["analyze", str(media["mp4"]), "-o", out, "-q"], tmp_path)
    assert code == 0
    assert shown.strip() == ""
    piped = subprocess.run(
        [sys.executable, "-m", "pipetrack", "analyze", str(media["mp4"]), "-o", out],
        capture_output=True,
        text=True,
        timeout=60,
        stdin=subprocess.DEVNULL,
    )
    assert piped.returncode == 0
    assert piped.stdout == ""
    assert "40/40" not in piped.stderr


def test_help_lists_the_options(capsys: pytest.CaptureFixture[str]) -> None:
    assert run_main("--help") == 0
    text = capsys.readouterr().out
    for option in ("--output", "--format", "--annotate", "--realtime", "--max-frames"):
        assert option in text


def test_reader_closing_the_pipe_ends_the_run_quietly(
    video_factory: Callable[..., Path],
) -> None:
    # 200 records of ~700 bytes: more than a pipe buffer (64 KiB) holds
    video = video_factory("long.avi", 200, height=96, width=128)
    proc = subprocess.Popen(
        [sys.executable, "-m", "pipetrack", "analyze", str(video), "-o", "-"],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    assert proc.stdout is not None
    assert proc.stderr is not None
    first = proc.stdout.readline()  # like `| head -1`
    proc.stdout.close()
    err = proc.stderr.read().decode()
    proc.stderr.close()
    assert proc.wait(timeout=60) == 0
    assert json.loads(first)["index"] == 0
    assert "Traceback" not in err
    assert "BrokenPipe" not in err
    summary = json.loads(err[err.index("{") : err.rindex("}") + 1])
    assert summary["stopped_by"] == "output closed"
    assert summary["records"] < 200


def test_camera_cuts_the_segments_on_the_step_rows(media: dict[str, Path], tmp_path: Path) -> None:
    # docs/cli/analyze.md: --camera gives the cut paper_tuned.fis was tuned with
    # (pipetrack.vision.step_segments); the same frames give other features.
    plain, stepped = tmp_path / "plain.jsonl", tmp_path / "steps.jsonl"
    assert run_main(str(media["avi"]), "-o", str(plain), "--max-frames", "3", "-q") == 0
    args = ["--camera", "0.7", "49.5", "49", "--pipe-diameter-m", "0.08"]
    assert run_main(str(media["avi"]), "-o", str(stepped), "--max-frames", "3", *args, "-q") == 0
    a, b = read_records(plain), read_records(stepped)
    assert [r.status for r in a] == [r.status for r in b]
    assert any(x.features != y.features for x, y in zip(a, b, strict=True))
