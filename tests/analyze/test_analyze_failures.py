"""``pipetrack analyze`` on sources that cannot be used (issue 18): one line on stderr,
no OpenCV or FFmpeg chatter around it, and streams that give up within seconds.

The commands run in fresh interpreters: FFmpeg reads its log level once per
process. Streams are on the loopback interface only: a port nobody listens on
(refused at once) and a server that accepts connections and never answers
(the case that used to hang for OpenCV's 30 s default). The 30 s bounds are
there so a regression fails instead of hanging; nothing asserts a duration.
"""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import threading
from collections.abc import Iterator
from pathlib import Path

import cv2
import pytest

from pipetrack.cli import main
from pipetrack.errors import ConfigError, SourceError
from pipetrack.io import StreamSource

BOUND_S = 30


def pipetrack(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("OPENCV_")}
    return subprocess.run(
        [sys.executable, "-m", "pipetrack", *args],
        capture_output=True,
        text=True,
        timeout=BOUND_S,
        cwd=cwd,
        env=env,
        stdin=subprocess.DEVNULL,
    )


def one_error_line(done: subprocess.CompletedProcess[str]) -> str:
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    assert lines[0].startswith("pipetrack: error: ")
    assert done.stdout == ""
    return lines[0]


def free_loopback_port() -> int:
    """A loopback port nobody listens on (bound once by the OS, then released)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port: int = s.getsockname()[1]
    return port


@pytest.fixture
def silent_server() -> Iterator[int]:
    """A loopback TCP server that accepts connections and never sends a byte: its port."""
    server = socket.create_server(("127.0.0.1", 0))
    held: list[socket.socket] = []
    stop = threading.Event()

    def accept() -> None:
        server.settimeout(0.2)
        while not stop.is_set():
            try:
                held.append(server.accept()[0])
            except TimeoutError:
                continue
            except OSError:
                return

    thread = threading.Thread(target=accept, daemon=True)
    thread.start()
    try:
        yield server.getsockname()[1]
    finally:
        stop.set()
        thread.join(5)
        for conn in held:
            conn.close()
        server.close()


@pytest.fixture
def broken_videos(media: dict[str, Path], tmp_path: Path) -> Path:
    """A folder with an .mp4 cut before its index and a file of garbage named .mp4."""
    data = media["mp4"].read_bytes()
    (tmp_path / "cut.mp4").write_bytes(data[:3000])
    (tmp_path / "garbage.mp4").write_bytes(b"not a video at all " * 50)
    return tmp_path


# -- 4. OpenCV / FFmpeg stay quiet in the CLI ---------------------------------------


@pytest.mark.parametrize("name", ["cut.mp4", "garbage.mp4", "missing.mp4"])
def test_a_bad_video_gives_one_line_and_nothing_else(broken_videos: Path, name: str) -> None:
    line = one_error_line(pipetrack("analyze", name, "-q", cwd=broken_videos))
    assert name in line


def test_debug_keeps_opencvs_own_messages(broken_videos: Path) -> None:
    done = pipetrack("--debug", "analyze", "cut.mp4", "-q", cwd=broken_videos)
    assert done.returncode != 0
    assert "Traceback" in done.stderr
    assert "SourceError" in done.stderr
    assert "VIDEOIO" in done.stderr or "moov" in done.stderr  # OpenCV's or FFmpeg's words


def test_the_library_leaves_opencvs_log_alone(
    broken_videos: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.delenv("OPENCV_FFMPEG_LOGLEVEL", raising=False)
    monkeypatch.delenv("OPENCV_LOG_LEVEL", raising=False)
    level = cv2.utils.logging.getLogLevel()
    with pytest.raises(SystemExit):
        main(["analyze", str(broken_videos / "cut.mp4"), "-q"])
    assert "cut.mp4" in capsys.readouterr().err
    assert cv2.utils.logging.getLogLevel() == level  # restored when the command ends
    assert "OPENCV_FFMPEG_LOGLEVEL" not in os.environ


# -- 5. unreachable streams ------------------------------------------------------------


@pytest.mark.parametrize("url", ["rtsp://127.0.0.1:{port}/x", "http://127.0.0.1:{port}/x.mjpg"])
def test_a_refused_stream_says_so(tmp_path: Path, url: str) -> None:
    target = url.format(port=free_loopback_port())
    line = one_error_line(pipetrack("analyze", target, "-o", "r.jsonl", cwd=tmp_path))
    assert target in line
    assert "connection refused" in line
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("url", ["rtsp://127.0.0.1:{port}/x", "http://127.0.0.1:{port}/x.mjpg"])
def test_a_silent_stream_times_out_within_the_duration(
    tmp_path: Path, silent_server: int, url: str
) -> None:
    target = url.format(port=silent_server)
    done = pipetrack("analyze", target, "--duration", "1", "-o", "r.jsonl", cwd=tmp_path)
    line = one_error_line(done)
    assert "no answer within 1 s" in line
    assert list(tmp_path.iterdir()) == []


@pytest.mark.slow
def test_a_silent_stream_times_out_without_a_duration(tmp_path: Path, silent_server: int) -> None:
    # the default timeout (pipetrack.io.STREAM_TIMEOUT_S), well inside the 30 s bound
    line = one_error_line(
        pipetrack("analyze", f"rtsp://127.0.0.1:{silent_server}/x", cwd=tmp_path)
    )
    assert "no answer within" in line


def test_stream_source_timeout(silent_server: int) -> None:
    source = StreamSource(f"http://127.0.0.1:{silent_server}/x.mjpg", timeout_s=0.5)
    with pytest.raises(SourceError, match=r"no answer within 0\.5 s"):
        source.open()
    for bad in (0, -1.0, float("nan"), True):
        with pytest.raises(ConfigError, match="timeout_s"):
            StreamSource("rtsp://127.0.0.1:1/x", timeout_s=bad)
