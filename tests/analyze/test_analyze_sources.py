"""Frame sources (pipetrack.io): images, folders, globs, videos, cameras, streams.

Reference values: the generated videos are written by cv2.VideoWriter at a
known frame rate and frame count (conftest.py), so the container timestamps
must be index / fps exactly and the frame count the number written.
"""

from __future__ import annotations

import itertools
import shutil
import time
from pathlib import Path
from types import SimpleNamespace

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipetrack.errors import ConfigError, SourceError
from pipetrack.io import (
    CameraSource,
    Frame,
    ImageFileSource,
    ImageSequenceSource,
    IterableSource,
    PacedSource,
    StreamSource,
    VideoFileSource,
    natural_key,
    natural_sorted,
    open_source,
)

# -- natural order -------------------------------------------------------------


def test_natural_order_puts_numbers_by_value() -> None:
    names = ["frame10.png", "frame2.png", "Frame1.png", "frame2b.png", "frame_03.png"]
    assert sorted(names, key=natural_key) == [
        "Frame1.png",
        "frame2.png",
        "frame2b.png",
        "frame10.png",
        "frame_03.png",
    ]


def test_natural_sorted_paths_compare_folders_first() -> None:
    paths = [Path("b/1.png"), Path("a10/2.png"), Path("a2/9.png")]
    assert natural_sorted(paths) == [Path("a2/9.png"), Path("a10/2.png"), Path("b/1.png")]


@settings(max_examples=60, deadline=None)
@given(st.lists(st.integers(min_value=0, max_value=10**6), min_size=1, max_size=20, unique=True))
def test_natural_order_of_numbered_names_is_numeric(numbers: list[int]) -> None:
    names = [f"img_{n}.jpg" for n in numbers]
    assert [natural_key(n) for n in sorted(names, key=natural_key)] == sorted(
        natural_key(n) for n in names
    )
    assert sorted(names, key=natural_key) == [f"img_{n}.jpg" for n in sorted(numbers)]


# -- images ------------------------------------------------------------------------


def test_single_image_gives_one_frame(tmp_path: Path, gen: SimpleNamespace) -> None:
    path = tmp_path / "one.png"
    image = gen.pipe_frame()
    cv2.imwrite(str(path), image)
    source = open_source(path)
    assert isinstance(source, ImageFileSource)
    with source:
        frames = list(source)
    assert len(frames) == 1
    assert frames[0].index == 0
    assert frames[0].timestamp_s == 0.0
    assert frames[0].name == "one.png"
    assert np.array_equal(frames[0].image, image)  # PNG is lossless


def test_gray_image_is_expanded_to_bgr(tmp_path: Path) -> None:
    path = tmp_path / "gray.png"
    cv2.imwrite(str(path), np.full((32, 48), 77, np.uint8))
    with open_source(path) as source:
        (frame,) = list(source)
    assert frame.image is not None
    assert frame.image.shape == (32, 48, 3)
    assert int(frame.image[0, 0, 0]) == 77


@pytest.mark.parametrize(
    ("content", "reason"),
    [(b"", "empty"), (b"this is not an image" * 10, "not a decodable image")],
)
def test_unreadable_single_image_is_a_source_error(
    tmp_path: Path, content: bytes, reason: str
) -> None:
    path = tmp_path / "bad.png"
    path.write_bytes(content)
    source = open_source(path)  # lazy: nothing decoded yet
    with pytest.raises(SourceError, match=reason) as info:
        source.open()
    assert str(path) in str(info.value)


def test_missing_path_names_the_path(tmp_path: Path) -> None:
    missing = tmp_path / "nowhere" / "clip.mp4"
    with pytest.raises(SourceError, match="no such file") as info:
        open_source(missing)
    assert str(missing) in str(info.value)


def test_constructors_are_lazy(tmp_path: Path) -> None:
    missing = tmp_path / "later.mp4"
    source = VideoFileSource(missing)  # no error until opened
    assert not source.is_open
    with pytest.raises(SourceError, match="no such file"):
        source.open()


def test_folder_in_natural_order_skips_non_images(media: dict[str, Path]) -> None:
    source = open_source(media["folder"], fps=4.0)
    assert isinstance(source, ImageSequenceSource)
    with source:
        frames = list(source)
        assert source.frame_count == 12
    assert [f.name for f in frames] == [f"frame{i}.png" for i in range(1, 13)]
    assert [f.index for f in frames] == list(range(12))
    assert [f.timestamp_s for f in frames] == [i / 4.0 for i in range(12)]
    assert all(f.ok and f.error is None for f in frames)


def test_corrupt_image_in_folder_is_an_error_frame_and_the_rest_goes_on(
    media: dict[str, Path],
) -> None:
    with open_source(media["bad_folder"]) as source:
        frames = list(source)
    assert len(frames) == 8
    bad = [f for f in frames if not f.ok]
    assert [f.index for f in bad] == [4]
    assert bad[0].error is not None
    assert "frame5.png" in bad[0].error
    assert "not a decodable image" in bad[0].error
    assert all(f.ok for f in frames if f.index != 4)


def test_glob_and_file_list(media: dict[str, Path]) -> None:
    pattern = str(media["folder"] / "frame1*.png")
    with open_source(pattern) as source:
        names = [f.name for f in source]
    assert names == ["frame1.png", "frame10.png", "frame11.png", "frame12.png"]
    files = [media["folder"] / "frame3.png", media["folder"] / "frame1.png"]
    with open_source(files) as source:
        assert [f.name for f in source] == ["frame3.png", "frame1.png"]  # order as given


def test_empty_folder_and_empty_glob_are_source_errors(tmp_path: Path) -> None:
    (tmp_path / "readme.txt").write_text("no images here")
    with pytest.raises(SourceError, match="no image file"):
        open_source(tmp_path)
    with pytest.raises(SourceError, match="matches no image"):
        open_source(str(tmp_path / "*.png"))


def test_file_list_rejects_videos_and_missing_files(
    media: dict[str, Path], tmp_path: Path
) -> None:
    image = media["folder"] / "frame1.png"
    with pytest.raises(SourceError, match="only be image files"):
        open_source([image, media["mp4"]])
    with pytest.raises(SourceError, match="no such file"):
        open_source([image, tmp_path / "gone.png"])


# -- video files ---------------------------------------------------------------


@pytest.mark.parametrize("kind", ["mp4", "avi", "mkv"])
def test_video_frames_carry_container_timestamps(media: dict[str, Path], kind: str) -> None:
    source = open_source(media[kind])
    assert isinstance(source, VideoFileSource)
    with source:
        frames = list(source)
        n = 20 if kind == "mkv" else 40  # what conftest wrote
        assert source.frame_count == n
        assert source.fps == pytest.approx(25.0)
        assert source.frame_size == (240, 320)
    assert len(frames) == n
    assert [f.index for f in frames] == list(range(n))
    # written at 25 fps: frame i is at i * 40 ms in the container
    assert [f.timestamp_s for f in frames] == pytest.approx([i / 25.0 for i in range(n)])
    assert all(f.ok and f.image is not None and f.image.shape == (240, 320, 3) for f in frames)
    assert all(f.decode_ms >= 0.0 and f.capture_s > 0.0 for f in frames)


def test_truncated_avi_ends_with_one_error_frame(media: dict[str, Path]) -> None:
    with open_source(media["truncated_avi"]) as source:
        frames = list(source)
    good = [f for f in frames if f.ok]
    bad = [f for f in frames if not f.ok]
    assert 5 < len(good) < 40
    assert len(bad) == 1
    assert frames[-1] is bad[0]
    assert bad[0].index == len(good)  # indices stay contiguous
    assert bad[0].error is not None
    assert "truncated" in bad[0].error
    assert "40 frames" in bad[0].error  # what the container declares


def test_truncated_mp4_without_index_is_a_source_error(media: dict[str, Path]) -> None:
    with pytest.raises(SourceError, match="cannot open it as a video") as info:
        open_source(media["truncated_mp4"]).open()
    assert str(media["truncated_mp4"]) in str(info.value)


def test_damaged_packet_is_an_error_frame_and_the_video_goes_on(media: dict[str, Path]) -> None:
    with open_source(media["damaged_mp4"]) as source:
        frames = list(source)
    # conftest overwrote the packet of frame 20 of 40
    assert [f.index for f in frames] == list(range(40))
    assert [f.index for f in frames if not f.ok] == [20]
    assert frames[20].error is not None
    assert "frame 20 could not be decoded" in frames[20].error
    assert frames[20].timestamp_s == pytest.approx(20 / 25.0)  # estimated from the rate
    assert frames[21].timestamp_s == pytest.approx(21 / 25.0)


@pytest.mark.parametrize(
    ("name", "reason"),
    [("notes.txt", "a text file"), ("notes.dat", "cannot open it as a video")],
)
def test_non_video_file_is_a_source_error(tmp_path: Path, name: str, reason: str) -> None:
    # FFmpeg's tty demuxer would play a .txt file as a video: refused by extension
    path = tmp_path / name
    path.write_text("hello\n" * 100)
    with pytest.raises(SourceError, match=reason) as info:
        open_source(path).open()
    assert str(path) in str(info.value)


def test_video_fps_option_only_fills_a_missing_rate(media: dict[str, Path]) -> None:
    with VideoFileSource(media["mp4"], fps=10.0) as source:
        assert source.fps == pytest.approx(25.0)  # the container's rate wins
    with pytest.raises(ConfigError, match="fps"):
        VideoFileSource(media["mp4"], fps=-1.0)


# -- cameras and streams ---------------------------------------------------------


def test_dispatch_by_spec_without_opening(media: dict[str, Path]) -> None:
    assert isinstance(open_source(3), CameraSource)
    assert isinstance(open_source("7"), CameraSource)
    assert isinstance(open_source("rtsp://192.0.2.1:8554/cam"), StreamSource)
    assert isinstance(open_source("udp://@:5600"), StreamSource)
    assert isinstance(open_source(media["folder"]), ImageSequenceSource)
    src = IterableSource([])
    assert open_source(src) is src
    with pytest.raises(ConfigError):
        open_source(True)  # type: ignore[arg-type]


def test_missing_camera_is_a_source_error() -> None:
    with pytest.raises(SourceError, match="camera 97"):
        CameraSource(97).open()


def test_unreachable_stream_is_a_source_error() -> None:
    url = "rtsp://127.0.0.1:1/none"  # port 1: connection refused at once
    with pytest.raises(SourceError, match="could not be opened") as info:
        StreamSource(url).open()
    assert url in str(info.value)


def test_http_stream_reads_every_frame(
    http_server: tuple[str, Path], gen: SimpleNamespace
) -> None:
    base, folder = http_server
    # MJPG in AVI plays from a non-seekable HTTP response (mp4v's index is at the end)
    gen.write_video(folder / "live.avi", 15)
    source = open_source(f"{base}/live.avi")
    assert isinstance(source, StreamSource)
    with source:
        frames = list(source)
        assert source.clock == "container"  # a finite stream declares its length
    assert len(frames) == 15
    assert all(f.ok for f in frames)
    assert [f.timestamp_s for f in frames] == pytest.approx([i / 25.0 for i in range(15)])


def test_stream_wall_clock_is_monotonic(
    http_server: tuple[str, Path], gen: SimpleNamespace
) -> None:
    base, folder = http_server
    gen.write_video(folder / "live.avi", 6)
    with StreamSource(f"{base}/live.avi", clock="wall") as source:
        stamps = [f.timestamp_s for f in source]
    assert len(stamps) == 6
    assert all(b >= a for a, b in itertools.pairwise(stamps))
    assert stamps[0] >= 0.0


# -- Python iterables and paced sources ------------------------------------------


def test_iterable_source_flags_bad_items() -> None:
    good = np.zeros((20, 30, 3), np.uint8)
    items = [good, None, np.zeros((20, 30), np.float32), good[..., 0]]
    with IterableSource(items, fps=10.0) as source:
        frames = list(source)
        assert source.frame_count == 4
    assert [f.ok for f in frames] == [True, False, False, True]
    assert [f.timestamp_s for f in frames] == pytest.approx([0.0, 0.1, 0.2, 0.3])
    assert "None" in (frames[1].error or "")
    assert "float32" in (frames[2].error or "")
    assert frames[3].image is not None
    assert frames[3].image.shape == (20, 30, 3)


def test_iterable_source_passes_frames_through() -> None:
    frame = Frame(index=41, timestamp_s=1.5, image=np.zeros((16, 16, 3), np.uint8))
    with IterableSource([frame]) as source:
        assert list(source) == [frame]


def test_paced_source_releases_frames_at_its_rate() -> None:
    images = [np.zeros((16, 16, 3), np.uint8)] * 6
    paced = PacedSource(IterableSource(images, fps=1000.0), fps=50.0)
    start = time.perf_counter()
    with paced:
        frames = list(paced)
    elapsed = time.perf_counter() - start
    assert paced.live
    # frame k is released no earlier than k periods after pacing started (a fixed
    # camera clock: a late frame does not delay the later ones' schedule)
    for k, frame in enumerate(frames):
        assert frame.capture_s - start >= k * 0.02 - 0.001
    assert elapsed >= 5 * 0.02 - 0.001
    assert [f.timestamp_s for f in frames] == pytest.approx([i / 1000.0 for i in range(6)])


def test_paced_source_needs_a_rate() -> None:
    with pytest.raises(ConfigError, match="frame rate"):
        PacedSource(IterableSource([np.zeros((16, 16, 3), np.uint8)])).open()


def test_closed_source_cannot_reopen(media: dict[str, Path], tmp_path: Path) -> None:
    copy = tmp_path / "clip.mp4"
    shutil.copy(media["mp4"], copy)
    source = open_source(copy)
    with source:
        next(iter(source))
    assert not source.is_open
    with pytest.raises(SourceError, match="closed"):
        source.open()
