"""Ctrl-C and SIGTERM mid-run: complete lines, a playable video, a summary.

``python -m pipetrack analyze`` runs as a subprocess on a long generated
video; once it has written some records it gets the signal(s). Everything it
wrote must be usable: every JSONL line parses, the annotated video opens
with OpenCV and has exactly one frame per record, the summary exists and
says what stopped the run, and no temporary file is left behind.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import cv2
import numpy as np
import pytest

N_FRAMES = 600


@pytest.fixture(scope="module")
def long_video(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """600 frames (24 s at 25 fps) of a pipe sweeping across 8 recycled noisy backgrounds."""
    path = tmp_path_factory.mktemp("long") / "long.avi"
    h, w = 240, 320
    rng = np.random.default_rng(7)
    backgrounds = [
        np.clip(rng.normal(70, 12, (h, w, 3)), 0, 255).astype(np.uint8) for _ in range(8)
    ]
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter.fourcc(*"MJPG"), 25.0, (w, h))
    for i in range(N_FRAMES):
        image = backgrounds[i % 8].copy()
        col = 100 + (i % 120)
        cv2.line(image, (col, h - 1), (col + 30, 0), (200, 205, 210), 28, cv2.LINE_AA)
        writer.write(image)
    writer.release()
    return path


def _count_lines(path: Path) -> int:
    try:
        return path.read_bytes().count(b"\n")
    except FileNotFoundError:
        return 0


@pytest.mark.parametrize(
    "signals",
    [[signal.SIGINT], [signal.SIGTERM], [signal.SIGINT, signal.SIGTERM]],
    ids=["SIGINT", "SIGTERM", "SIGINT+SIGTERM"],
)
def test_signal_mid_run_leaves_complete_outputs(
    long_video: Path, tmp_path: Path, signals: list[signal.Signals]
) -> None:
    records, video = tmp_path / "run.jsonl", tmp_path / "run.mp4"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "pipetrack",
            "analyze",
            str(long_video),
            "-o",
            str(records),
            "--annotate",
            str(video),
            "-q",
        ],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    deadline = time.monotonic() + 60
    while _count_lines(records) < 20 and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)
    assert proc.poll() is None, "the run ended before it could be interrupted"
    for sig in signals:
        proc.send_signal(sig)
        time.sleep(0.005)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 0, err.decode()  # no frame failed: a clean, shorter run
    lines = records.read_bytes().decode().splitlines(keepends=True)
    assert 20 <= len(lines) < N_FRAMES, "interrupted mid-way"
    assert all(line.endswith("\n") for line in lines)
    parsed = [json.loads(line) for line in lines]
    assert [p["index"] for p in parsed] == list(range(len(parsed)))
    cap = cv2.VideoCapture(str(video))
    assert cap.isOpened()
    assert int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == len(parsed)
    decoded = 0
    while cap.read()[0]:
        decoded += 1
    cap.release()
    assert decoded == len(parsed)
    summary = json.loads((tmp_path / "run.summary.json").read_text())
    assert summary["stopped_by"] == signals[0].name
    assert summary["interrupted"] is True
    assert summary["records"] == len(parsed)
    assert summary["frames_expected"] == N_FRAMES
    leftovers = sorted(p.name for p in tmp_path.iterdir())
    assert leftovers == ["run.jsonl", "run.mp4", "run.summary.json"]


class _Recorder:
    def __init__(self) -> None:
        self.reasons: list[str] = []

    def stop(self, reason: str = "stop") -> None:
        self.reasons.append(reason)


def test_stop_on_signals_asks_to_stop_then_aborts_and_restores() -> None:
    from pipetrack.analysis import stop_on_signals

    before = signal.getsignal(signal.SIGINT)
    run = _Recorder()
    aborted = False
    with stop_on_signals(run) as received:
        signal.raise_signal(signal.SIGINT)  # handled: no exception
        signal.raise_signal(signal.SIGTERM)
        assert received == ["SIGINT", "SIGTERM"]
        assert run.reasons == ["SIGINT", "SIGTERM"]
        try:
            signal.raise_signal(signal.SIGINT)  # the third one aborts
        except KeyboardInterrupt as exc:
            aborted = "3 signals" in str(exc)
    assert aborted
    assert signal.getsignal(signal.SIGINT) is before


def test_after_a_stop_signal_the_command_ignores_more_of_them() -> None:
    # `pipetrack analyze` has written every output once a signal stopped it; a second
    # Ctrl-C or SIGTERM while it exits must not kill it with a signal status
    from pipetrack.analysis import stop_on_signals

    before = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        with stop_on_signals(_Recorder(), ignore_after_stop=True):
            pass  # no signal: the previous handlers come back
        assert signal.getsignal(signal.SIGINT) is before[signal.SIGINT]
        with stop_on_signals(_Recorder(), ignore_after_stop=True):
            signal.raise_signal(signal.SIGTERM)
        assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
        assert signal.getsignal(signal.SIGTERM) is signal.SIG_IGN
        signal.raise_signal(signal.SIGTERM)  # ignored: the test process lives on
    finally:
        for sig, old in before.items():
            signal.signal(sig, old)
