"""The H.264 video writer (pipetrack.io.h264) and the codec choice (issue 24).

Tests that encode need imageio-ffmpeg (``pipetrack[video]``) and are skipped
without it; the fallback and the error without it are tested by hiding the
module (``sys.modules[name] = None`` makes ``import`` raise ImportError).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import cv2
import numpy as np
import pytest

from pipetrack.cli import main
from pipetrack.data import sample_clip
from pipetrack.errors import ConfigError, MissingDependencyError
from pipetrack.io import (
    H264VideoWriter,
    OutputError,
    VideoFileWriter,
    open_image_writer,
    open_video_writer,
)
from pipetrack.io.writers import video_codec_for

#: Typical PSNR of lossy 8-bit image and video compression is 30 to 50 dB
#: (Wikipedia, "Peak signal-to-noise ratio", Quality estimation with PSNR):
#: the lower end of that range is the bound for a natural picture.
LOSSY_PSNR_DB = 30.0


def _needs_ffmpeg() -> None:
    pytest.importorskip("imageio_ffmpeg", reason="needs pipetrack[video] (imageio-ffmpeg)")


def _clip_frames(n: int) -> list[np.ndarray]:
    """The first ``n`` frames of the shipped sample clip: simulated survey footage."""
    cap = cv2.VideoCapture(str(sample_clip()))
    frames = []
    while len(frames) < n:
        ok, frame = cap.read()
        assert ok
        frames.append(frame)
    cap.release()
    return frames


def _decode(path: Path) -> list[np.ndarray]:
    cap = cv2.VideoCapture(str(path))
    assert cap.isOpened()
    frames = []
    while True:
        ok, frame = cap.read()
        if not ok:
            break
        frames.append(frame)
    cap.release()
    return frames


def _playable_frames(path: Path) -> int:
    """Frames OpenCV decodes from ``path`` (0 while it is not a finished video)."""
    if not path.exists() or not cv2.VideoCapture(str(path)).isOpened():
        return 0
    return len(_decode(path))


def test_frames_decode_back_close_to_the_input(tmp_path: Path) -> None:
    _needs_ffmpeg()
    frames = _clip_frames(12)
    path = tmp_path / "out" / "clip.mp4"  # the folder is created
    writer = H264VideoWriter(path, fps=12.5)
    for frame in frames:
        writer.write(frame)
    assert not path.exists(), "the target appears only once the video is complete"
    writer.close()
    writer.close()  # idempotent
    assert not writer.partial_path.exists()
    decoded = _decode(path)
    assert len(decoded) == len(frames)
    assert cv2.VideoCapture(str(path)).get(cv2.CAP_PROP_FPS) == pytest.approx(12.5)
    for original, back in zip(frames, decoded, strict=True):
        assert back.shape == original.shape
        assert cv2.PSNR(original, back) > LOSSY_PSNR_DB


@pytest.mark.parametrize("bgr", [(0, 0, 0), (255, 255, 255), (40, 160, 220)])
def test_flat_colours_keep_their_levels(tmp_path: Path, bgr: tuple[int, int, int]) -> None:
    # BT.601 limited range in (OpenCV's BGR -> I420) and out (ffmpeg's decoder):
    # a range mismatch would move black to 16 or white to 235
    _needs_ffmpeg()
    path = tmp_path / "flat.mkv"
    with H264VideoWriter(path, fps=25.0) as writer:
        for _ in range(3):
            writer.write(np.full((64, 96, 3), bgr, np.uint8))
    for back in _decode(path):
        assert np.abs(back.astype(int) - np.array(bgr)).max() <= 4  # rounding of two conversions


def test_odd_sizes_are_padded_not_scaled_and_gray_is_taken(tmp_path: Path) -> None:
    _needs_ffmpeg()
    rng = np.random.default_rng(3)
    gray = cv2.GaussianBlur(rng.integers(0, 256, (47, 63), dtype=np.uint8), (7, 7), 0)
    path = tmp_path / "odd.mp4"
    with H264VideoWriter(path, fps=25.0) as writer:
        for _ in range(4):
            writer.write(gray)  # a gray frame is converted to BGR
    assert writer.frame_size == (47, 63)
    assert writer.video_size == (48, 64)
    for back in _decode(path):
        assert back.shape == (48, 64, 3)
        assert cv2.PSNR(cv2.cvtColor(gray, cv2.COLOR_GRAY2BGR), back[:47, :63]) > LOSSY_PSNR_DB


def _feed_and_close(writer: H264VideoWriter, frame: np.ndarray) -> None:
    """Write frames until ffmpeg's failure shows (the pipe's buffer takes a frame or so)."""
    for _ in range(100):
        writer.write(frame)
    writer.close()


def test_a_killed_ffmpeg_is_a_one_line_output_error(tmp_path: Path) -> None:
    _needs_ffmpeg()
    frame = _clip_frames(1)[0]
    writer = H264VideoWriter(tmp_path / "killed.mp4", fps=25.0)
    writer.write(frame)
    assert writer.process_id is not None
    os.kill(writer.process_id, signal.SIGKILL)
    with pytest.raises(OutputError, match=r"ffmpeg .*exit code -9") as info:
        _feed_and_close(writer, frame)
    assert "\n" not in str(info.value)
    writer.discard()
    assert list(tmp_path.iterdir()) == []


def test_a_failing_ffmpeg_gives_its_last_message(tmp_path: Path) -> None:
    _needs_ffmpeg()
    writer = H264VideoWriter(tmp_path / "bad.mp4", fps=25.0, preset="no-such-preset")
    frame = _clip_frames(1)[0]
    with pytest.raises(OutputError, match=r"ffmpeg .*exit code \d+\): .+") as info:
        _feed_and_close(writer, frame)
    assert "\n" not in str(info.value)
    writer.discard()
    assert list(tmp_path.iterdir()) == []


def test_ffmpeg_runs_in_its_own_process_group(tmp_path: Path) -> None:
    # a Ctrl-C at the terminal goes to the foreground process group: pipetrack's, which
    # stops the run and closes the video; ffmpeg must not end on its own before that
    _needs_ffmpeg()
    with H264VideoWriter(tmp_path / "g.mp4", fps=25.0) as writer:
        writer.write(_clip_frames(1)[0])
        assert writer.process_id is not None
        assert os.getpgid(writer.process_id) != os.getpgid(0)


def test_frames_written_survive_the_death_of_pipetrack(tmp_path: Path) -> None:
    # the writing process ends without close(): ffmpeg reads the end of its input and
    # finalises the temporary file, which holds every frame written
    _needs_ffmpeg()
    script = (
        "import os, sys, numpy as np\n"
        "from pipetrack.io import H264VideoWriter\n"
        "w = H264VideoWriter(sys.argv[1], fps=25.0)\n"
        "for k in range(10):\n"
        "    w.write(np.full((48, 64, 3), 20 * k, np.uint8))\n"
        "print(w.partial_path, flush=True)\n"
        "os._exit(3)\n"
    )
    target = tmp_path / "crash.mp4"
    done = subprocess.run(
        [sys.executable, "-c", script, str(target)],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert done.returncode == 3, done.stderr
    partial = Path(done.stdout.strip())
    assert not target.exists()
    for _ in range(600):  # ffmpeg, now an orphan, finishes the file on its own
        if _playable_frames(partial) == 10:
            break
        time.sleep(0.1)
    assert _playable_frames(partial) == 10


def test_the_constructor_checks_its_arguments(tmp_path: Path) -> None:
    _needs_ffmpeg()
    with pytest.raises(ConfigError, match=r"H\.264 video goes into one of"):
        H264VideoWriter(tmp_path / "a.avi", fps=25.0)
    with pytest.raises(ConfigError, match="fps"):
        H264VideoWriter(tmp_path / "a.mp4", fps=0.0)
    with pytest.raises(ConfigError, match="qp"):
        H264VideoWriter(tmp_path / "a.mp4", fps=25.0, qp=52)
    (tmp_path / "x.mp4").mkdir()
    with pytest.raises(OutputError, match="is a folder"):
        H264VideoWriter(tmp_path / "x.mp4", fps=25.0)
    assert [p.name for p in tmp_path.iterdir()] == ["x.mp4"]


def test_auto_is_h264_with_the_extra(tmp_path: Path) -> None:
    _needs_ffmpeg()
    assert video_codec_for("a.mp4") == "h264"
    assert video_codec_for("a.avi") == "MJPG"  # AVI: OpenCV's codec
    assert video_codec_for("a.mov", "mp4v") == "mp4v"
    writer = open_image_writer(tmp_path / "a.mp4", fps=25.0)
    assert isinstance(writer, H264VideoWriter)
    writer.close()


def test_auto_falls_back_to_mp4v_without_the_extra(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)
    assert video_codec_for("a.mp4") == "mp4v"
    writer = open_video_writer(tmp_path / "a.mp4", fps=25.0)
    assert isinstance(writer, VideoFileWriter)
    assert writer.fourcc == "mp4v"
    with pytest.raises(MissingDependencyError, match=r"pipetrack\[video\]"):
        open_video_writer(tmp_path / "b.mp4", fps=25.0, codec="h264")
    with pytest.raises(ConfigError, match="video_codec"):
        open_image_writer(tmp_path / "frames", fps=25.0, video_codec="x264")  # type: ignore[arg-type]


def test_cli_h264_without_the_extra_exits_2_naming_it(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)
    args = [str(sample_clip()), "--max-frames", "2", "-q"]
    with pytest.raises(SystemExit) as info:
        main(["analyze", *args, "--annotate", str(tmp_path / "a.mp4"), "--video-codec", "h264"])
    assert info.value.code == 2
    assert "pipetrack[video]" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("codec", ["h264", "mp4v"])
def test_cli_writes_the_codec_asked_for(tmp_path: Path, codec: str) -> None:
    if codec == "h264":
        _needs_ffmpeg()
    video = tmp_path / "a.mp4"
    args = [str(sample_clip()), "--max-frames", "5", "-q", "--annotate", str(video)]
    with pytest.raises(SystemExit) as info:
        main(["analyze", *args, "--video-codec", codec])
    assert info.value.code == 0
    cap = cv2.VideoCapture(str(video))
    fourcc = int(cap.get(cv2.CAP_PROP_FOURCC)).to_bytes(4, "little").decode()
    cap.release()
    # OpenCV names the decoder's codec: FFmpeg's H.264, or its MPEG-4 part 2 (FMP4)
    assert fourcc.lower() in {"h264": {"h264", "avc1"}, "mp4v": {"mp4v", "fmp4"}}[codec]
    assert len(_decode(video)) == 5


@pytest.mark.parametrize("extra", [[], ["--batch", "BATCH"]])
def test_cli_video_codec_without_annotate_exits_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], extra: list[str]
) -> None:
    # a codec for a video that is not written is a mistake, not something to ignore
    extra = [str(tmp_path / "batch") if a == "BATCH" else a for a in extra]
    args = [str(sample_clip()), "--max-frames", "2", "-q", "--video-codec", "mp4v", *extra]
    with pytest.raises(SystemExit) as info:
        main(["analyze", *args])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert "--video-codec" in err
    assert len(err.strip().splitlines()) == 1
    assert not (tmp_path / "batch").exists() or not any((tmp_path / "batch").iterdir())


def test_the_cli_offers_the_library_codecs_and_default() -> None:
    """The CLI spells the choices out (it must not import OpenCV to build its help)."""
    import click

    from pipetrack.cli.analyze import video_codec_choice, video_codec_option
    from pipetrack.io.writers import DEFAULT_VIDEO_CODEC, VIDEO_CODECS

    @video_codec_option
    def command(video_codec: str | None) -> None:  # pragma: no cover - never run
        del video_codec

    option = command.__click_params__[0]  # type: ignore[attr-defined]
    assert isinstance(option.type, click.Choice)
    assert tuple(option.type.choices) == VIDEO_CODECS
    assert video_codec_choice(None, "out.mp4") == DEFAULT_VIDEO_CODEC
