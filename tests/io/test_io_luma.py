"""Decoding video straight to luma (pipetrack.io.luma, VideoFileSource(decode="luma"); issue 24).

References: ITU-R BT.601 puts 8-bit limited-range luma at 16 (black) to 235
(white), so the colour path stretches it by 255 / 219 = 1.164 to full-range
gray; full-range (JPEG) and gray video store gray as it is (slope 1).
OpenCV's ``COLOR_YUV2BGR_I420`` is BT.601 limited range (OpenCV docs,
"Color conversions", RGB <-> YCrCb JPEG / YUV), so it makes a known limited
range frame here. Videos with other pixel formats are made with the static
ffmpeg of ``pipetrack[video]`` and skipped without it.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipetrack.errors import ConfigError
from pipetrack.io import VideoFileSource, measure_levels, open_source
from pipetrack.io.luma import LumaLevels, apply_levels

#: BT.601 limited range: 255 / 219.
LIMITED_SLOPE = 255 / 219


def _limited_range_pair(seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """A textured I420 frame in BT.601 limited range and its BGR conversion by OpenCV."""
    rng = np.random.default_rng(seed)
    h, w = 120, 160
    ramp = np.linspace(20, 230, w)[None, :] + rng.normal(0, 6, (h, w))
    y = np.clip(ramp, 16, 235).astype(np.uint8)
    chroma = np.full((h // 2, w), 128, np.uint8)  # U and V planes, neutral
    i420 = np.vstack([y, chroma])
    return y, cv2.cvtColor(i420, cv2.COLOR_YUV2BGR_I420)


def test_limited_range_luma_is_stretched_by_255_over_219() -> None:
    y, bgr = _limited_range_pair()
    levels = measure_levels(y, bgr)
    assert levels is not None
    assert levels.slope == pytest.approx(LIMITED_SLOPE, abs=0.01)
    assert levels.offset == pytest.approx(-16 * LIMITED_SLOPE, abs=1.5)
    assert not levels.identity
    gray = cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY)
    assert np.abs(apply_levels(y, levels).astype(int) - gray).max() <= 1


def test_full_range_luma_is_the_gray_itself() -> None:
    rng = np.random.default_rng(1)
    gray = rng.integers(0, 256, (90, 120), dtype=np.uint8)
    levels = measure_levels(gray, cv2.cvtColor(gray, cv2.COLOR_GRAY2BGR))
    assert levels is not None
    assert levels.identity
    assert apply_levels(gray, levels) is gray


@pytest.mark.parametrize(
    ("case", "make"),
    [
        ("a flat frame", lambda y: (np.full_like(y, 16), None)),
        ("an inverted picture", lambda y: (y, cv2.cvtColor(255 - y, cv2.COLOR_GRAY2BGR))),
        ("another size", lambda y: (y[:, :-2], None)),
        ("an unrelated picture", lambda y: (y, None)),
    ],
)
def test_luma_that_cannot_stand_in_for_gray_is_refused(case: str, make: object) -> None:
    y, bgr = _limited_range_pair()
    luma, other = make(y)  # type: ignore[operator]
    if other is None:
        other = bgr if case != "an unrelated picture" else np.roll(bgr, 40, axis=1)
    assert measure_levels(luma, other) is None, case


@settings(max_examples=30, deadline=None)
@given(
    slope=st.floats(min_value=0.95, max_value=1.25),
    offset=st.floats(min_value=-25.0, max_value=5.0),
)
def test_the_line_is_rounded_and_saturated_like_a_lookup_table(
    slope: float, offset: float
) -> None:
    luma = np.arange(256, dtype=np.uint8).reshape(16, 16)
    expected = np.clip(np.round(slope * luma.astype(float) + offset), 0, 255)
    got = apply_levels(luma.copy(), LumaLevels(slope, offset, 0.0))
    # cv2.addWeighted rounds half to even, np.round too: exact up to float ties
    assert np.abs(got.astype(int) - expected).max() <= 1
    in_place = luma.copy()
    assert apply_levels(in_place, LumaLevels(slope, offset, 0.0), in_place=True) is in_place


def _write_mp4v(path: Path, n: int = 12) -> Path:
    rng = np.random.default_rng(3)
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter.fourcc(*"mp4v"), 25.0, (320, 240))
    for i in range(n):
        image = rng.normal(80, 20, (240, 320, 3)).clip(0, 255).astype(np.uint8)
        cv2.line(image, (100 + 2 * i, 239), (140 + 2 * i, 0), (200, 205, 210), 30)
        writer.write(image)
    writer.release()
    return path


def test_a_video_decoded_to_luma_matches_the_gray_of_its_bgr_frames(tmp_path: Path) -> None:
    video = _write_mp4v(tmp_path / "clip.mp4")
    with VideoFileSource(video, decode="luma") as luma, VideoFileSource(video) as color:
        y_frames, c_frames = list(luma), list(color)
        assert luma.decoded == "luma"
        assert color.decoded == "color"
        assert luma.levels is not None
        assert color.levels is None
    assert len(y_frames) == len(c_frames) == 12
    for y, c in zip(y_frames, c_frames, strict=True):
        assert y.image is not None
        assert c.image is not None
        assert y.image.shape == c.image.shape[:2]
        assert y.timestamp_s == pytest.approx(c.timestamp_s)
        gray = cv2.cvtColor(c.image, cv2.COLOR_BGR2GRAY)
        assert np.abs(y.image.astype(int) - gray).max() <= 2


def test_decode_is_checked(tmp_path: Path) -> None:
    video = _write_mp4v(tmp_path / "clip.mp4", n=2)
    with pytest.raises(ConfigError, match="decode"):
        VideoFileSource(video, decode="gray")  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="decode"):
        open_source(str(video), decode="yuv")  # type: ignore[arg-type]


def _ffmpeg_video(tmp_path: Path, name: str, pix_fmt: str) -> Path:
    imageio_ffmpeg = pytest.importorskip(
        "imageio_ffmpeg", reason="needs pipetrack[video] (imageio-ffmpeg)"
    )
    source = _write_mp4v(tmp_path / "source.mp4", n=4)
    out = tmp_path / name
    subprocess.run(
        [
            imageio_ffmpeg.get_ffmpeg_exe(),
            "-y",
            "-loglevel",
            "error",
            "-i",
            str(source),
            "-c:v",
            "libx264",
            "-preset",
            "ultrafast",
            "-pix_fmt",
            pix_fmt,
            str(out),
        ],
        check=True,
    )
    return out


def test_ten_bit_video_keeps_the_bgr_decoding(tmp_path: Path) -> None:
    video = _ffmpeg_video(tmp_path, "ten.mkv", "yuv420p10le")
    with VideoFileSource(video, decode="luma") as source:
        frames = list(source)
        assert source.decoded == "color"
    assert frames
    assert all(f.image is not None and f.image.ndim == 3 for f in frames)


def test_full_range_video_is_read_as_it_is(tmp_path: Path) -> None:
    video = _ffmpeg_video(tmp_path, "full.mkv", "yuvj420p")
    with VideoFileSource(video, decode="luma") as source:
        list(source)
        assert source.levels is not None
        assert source.levels.slope == pytest.approx(1.0, abs=0.01)
