"""``bag:PATH[:TOPIC]``: ROS 1 and ROS 2 bags (sqlite3 and MCAP storage) as frame sources.

The bags are written by rosbags' own writers (``rosbags.rosbag1.Writer``,
``rosbags.rosbag2.Writer`` with both storage plugins); the encodings follow
ROS ``sensor_msgs/image_encodings.hpp``: ``mono8``/``mono16`` one channel,
``rgb8``/``bgr8`` three in that order, ``bayer_rggb8`` a mosaic whose even
rows are R G R G and odd rows G B G B.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from robotics_helpers import (
    STAMP0_S,
    STAMP_STEP_NS,
    compressed_msg,
    pipe_image,
    raw_msg,
    typestore,
    write_bag,
)

from pipetrack.cli import main
from pipetrack.errors import SourceError
from pipetrack.io import BagSource, open_source
from pipetrack.io.bag import parse_bag_spec

BAG_KINDS = [(1, "bag"), (2, "sqlite3"), (2, "mcap")]
N = 4


def _bag_path(tmp_path: Path, ros: int, storage: str) -> Path:
    return tmp_path / (f"ros{ros}.bag" if ros == 1 else f"ros2_{storage}")


def _stamp(i: int) -> float:
    return STAMP0_S + i * STAMP_STEP_NS * 1e-9


@pytest.mark.parametrize(("ros", "storage"), BAG_KINDS)
def test_raw_and_compressed_topics_give_the_written_images_and_stamps(
    tmp_path: Path, ros: int, storage: str
) -> None:
    ts = typestore(ros)
    images = [pipe_image(i) for i in range(N)]
    path = write_bag(
        _bag_path(tmp_path, ros, storage),
        {
            "/cam/raw": [raw_msg(ts, i, im, "bgr8") for i, im in enumerate(images)],
            "/cam/png": [compressed_msg(ts, i, im, "png") for i, im in enumerate(images)],
        },
        ros=ros,
        storage=storage,
    )
    for topic in ("/cam/raw", "/cam/png"):
        source = open_source(f"bag:{path}:{topic}")
        assert isinstance(source, BagSource)
        with source:
            frames = list(source)
            assert source.frame_count == N
        assert [f.index for f in frames] == list(range(N))
        assert [f.timestamp_s for f in frames] == pytest.approx([_stamp(i) for i in range(N)])
        for frame, image in zip(frames, images, strict=True):
            assert frame.error is None
            np.testing.assert_array_equal(frame.image, image)  # bgr8 and PNG are lossless


@pytest.mark.parametrize(("ros", "storage"), BAG_KINDS)
def test_the_only_image_topic_is_picked(tmp_path: Path, ros: int, storage: str) -> None:
    ts = typestore(ros)
    String = ts.types["std_msgs/msg/String"]
    path = write_bag(
        _bag_path(tmp_path, ros, storage),
        {"/down/image": [compressed_msg(ts, i, pipe_image(i), "jpg") for i in range(N)]},
        extra_topics={"/notes": [String(data="hello")]},
        ros=ros,
        storage=storage,
    )
    with open_source(f"bag:{path}") as source:
        frames = list(source)
    assert source.description.endswith(":/down/image")
    assert len(frames) == N
    assert all(f.ok and f.image is not None and f.image.shape == (120, 160, 3) for f in frames)


def test_several_image_topics_without_one_named_is_an_error_listing_them(tmp_path: Path) -> None:
    ts = typestore(2)
    path = write_bag(
        tmp_path / "two",
        {
            "/a/image": [raw_msg(ts, 0, pipe_image(0), "bgr8")],
            "/b/compressed": [compressed_msg(ts, 0, pipe_image(0))],
        },
        ros=2,
    )
    with pytest.raises(SourceError, match=r"2 image topics \(/a/image \(Image\), /b/compressed"):
        open_source(f"bag:{path}").open()
    with pytest.raises(SourceError, match=r"no image topic '/c' .*/a/image"):
        open_source(f"bag:{path}:/c").open()


def test_a_bag_without_image_topics_names_its_topics(tmp_path: Path) -> None:
    ts = typestore(1)
    path = write_bag(
        tmp_path / "x.bag", {"/notes": [ts.types["std_msgs/msg/String"](data="x")]}, ros=1
    )
    with pytest.raises(SourceError, match=r"no sensor_msgs/Image .*topics: /notes"):
        open_source(f"bag:{path}").open()


def test_missing_and_non_bag_paths_are_source_errors(tmp_path: Path) -> None:
    with pytest.raises(SourceError, match="no such bag"):
        open_source(f"bag:{tmp_path / 'nope.bag'}")
    junk = tmp_path / "junk.bag"
    junk.write_bytes(b"not a bag at all")
    with pytest.raises(SourceError, match="not a readable ROS 1 or ROS 2 bag"):
        open_source(f"bag:{junk}").open()


def test_spec_parsing(tmp_path: Path) -> None:
    bag = tmp_path / "d.bag"
    bag.write_bytes(b"")
    assert parse_bag_spec(f"bag:{bag}") == (bag, None)
    assert parse_bag_spec(f"bag:{bag}:/cam/image") == (bag, "/cam/image")
    assert parse_bag_spec(f"bag:{bag}:cam/image") == (bag, "/cam/image")


def test_raw_encodings(tmp_path: Path) -> None:
    ts = typestore(2)
    bgr = pipe_image(0)
    gray = bgr[:, :, 1].copy()
    gray16 = gray.astype(np.uint16) * 257  # 8-bit value v is 16-bit v * 257 (high byte v)
    # a flat colour as an RGGB mosaic: demosaicing must give that colour back
    b, g, r = 40, 120, 220
    mosaic = np.empty((32, 32), np.uint8)
    mosaic[0::2, 0::2], mosaic[0::2, 1::2] = r, g
    mosaic[1::2, 0::2], mosaic[1::2, 1::2] = g, b
    msgs = [
        raw_msg(ts, 0, gray, "mono8"),
        raw_msg(ts, 1, bgr[:, :, ::-1].copy(), "rgb8"),
        raw_msg(ts, 2, gray16, "mono16"),
        raw_msg(ts, 3, mosaic, "bayer_rggb8"),
        raw_msg(ts, 4, gray, "yuv422"),  # not read: an error frame, the bag goes on
        raw_msg(ts, 5, bgr, "bgr8"),
    ]
    big = raw_msg(ts, 6, gray16.byteswap(), "mono16")
    big.is_bigendian = 1
    msgs.append(big)
    path = write_bag(tmp_path / "enc", {"/img": msgs}, ros=2)
    with open_source(f"bag:{path}") as source:
        frames = list(source)
    assert len(frames) == 7
    expect_gray = np.repeat(gray[:, :, None], 3, axis=2)
    np.testing.assert_array_equal(frames[0].image, expect_gray)
    np.testing.assert_array_equal(frames[1].image, bgr)
    np.testing.assert_array_equal(frames[2].image, expect_gray)
    assert frames[3].image is not None
    inner = frames[3].image[4:-4, 4:-4].reshape(-1, 3)
    assert np.all(np.abs(inner.astype(int) - [b, g, r]) <= 2)
    assert frames[4].image is None
    assert frames[4].error is not None
    assert "yuv422" in frames[4].error
    np.testing.assert_array_equal(frames[5].image, bgr)
    np.testing.assert_array_equal(frames[6].image, expect_gray)


@pytest.mark.parametrize(("ros", "storage"), [(1, "bag"), (2, "mcap")])
def test_analyze_cli_reads_a_bag(tmp_path: Path, ros: int, storage: str) -> None:
    ts = typestore(ros)
    path = write_bag(
        _bag_path(tmp_path, ros, storage),
        {"/cam": [compressed_msg(ts, i, pipe_image(i)) for i in range(N)]},
        ros=ros,
        storage=storage,
    )
    out = tmp_path / "run.jsonl"
    with pytest.raises(SystemExit) as info:
        main(["analyze", f"bag:{path}", "-o", str(out), "-q"])
    assert info.value.code in (0, None)
    records = [json.loads(line) for line in out.read_text().splitlines()]
    assert [r["timestamp_s"] for r in records] == pytest.approx([_stamp(i) for i in range(N)])
    summary = json.loads((tmp_path / "run.summary.json").read_text())
    assert summary["frames_read"] == N
    assert summary["source_kind"] == "bag"
