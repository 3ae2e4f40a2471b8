"""Small ROS bags written with rosbags' own writers, for the bag-source tests."""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import cv2
import numpy as np

#: Header stamps of the written frames: 1.7e9 s plus a quarter second per frame.
STAMP0_S = 1_700_000_000
STAMP_STEP_NS = 250_000_000


def pipe_image(i: int, height: int = 120, width: int = 160) -> np.ndarray:
    """A light pipe on dark sand, its bottom moving 3 px right per frame (BGR uint8)."""
    rng = np.random.default_rng(i)
    image = np.clip(rng.normal(70.0, 10.0, (height, width, 3)), 0, 255).astype(np.uint8)
    b = round(width * 0.4) + 3 * i
    cv2.line(image, (b, height - 1), (b + 10, 0), (200, 205, 210), 14, cv2.LINE_AA)
    return image


def typestore(ros: int) -> Any:
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS1_NOETIC if ros == 1 else Stores.ROS2_HUMBLE)


def _header(ts: Any, i: int, frame_id: str = "camera") -> Any:
    Header = ts.types["std_msgs/msg/Header"]
    Time = ts.types["builtin_interfaces/msg/Time"]
    stamp = Time(sec=STAMP0_S + (i * STAMP_STEP_NS) // 10**9, nanosec=(i * STAMP_STEP_NS) % 10**9)
    if "seq" in Header.__dataclass_fields__:  # ROS 1
        return Header(seq=i, stamp=stamp, frame_id=frame_id)
    return Header(stamp=stamp, frame_id=frame_id)


def raw_msg(ts: Any, i: int, image: np.ndarray, encoding: str) -> Any:
    """A sensor_msgs/Image holding ``image`` (already in ``encoding``'s layout)."""
    Image = ts.types["sensor_msgs/msg/Image"]
    h, w = image.shape[:2]
    data = np.ascontiguousarray(image).view(np.uint8).reshape(-1)
    return Image(
        header=_header(ts, i),
        height=h,
        width=w,
        encoding=encoding,
        is_bigendian=0,
        step=data.size // h,
        data=data,
    )


def compressed_msg(ts: Any, i: int, image: np.ndarray, fmt: str = "png") -> Any:
    CompressedImage = ts.types["sensor_msgs/msg/CompressedImage"]
    ok, buf = cv2.imencode(f".{fmt}", image)
    assert ok
    return CompressedImage(header=_header(ts, i), format=fmt, data=buf.reshape(-1))


def write_bag(
    path: Path,
    topics: dict[str, Sequence[Any]],
    *,
    ros: int,
    storage: str = "sqlite3",
    extra_topics: dict[str, Sequence[Any]] | None = None,
) -> Path:
    """Write ``{topic: [messages]}`` as a ROS 1 bag or a ROS 2 bag (sqlite3 or mcap storage).

    Messages are written at their header stamps, interleaved topic by topic.
    """
    ts = typestore(ros)
    everything = dict(topics)
    everything.update(extra_topics or {})
    if ros == 1:
        from rosbags.rosbag1 import Writer as Writer1

        with Writer1(path) as writer:
            _write_all(writer, ts, everything, ts.serialize_ros1)
    else:
        from rosbags.rosbag2 import StoragePlugin
        from rosbags.rosbag2 import Writer as Writer2

        plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
        with Writer2(path, version=9, storage_plugin=plugin) as writer:
            _write_all(writer, ts, everything, ts.serialize_cdr)
    return path


def _write_all(writer: Any, ts: Any, topics: dict[str, Sequence[Any]], serialize: Any) -> None:
    conns = {}
    for topic, msgs in topics.items():
        msgtype = msgs[0].__msgtype__
        conns[topic] = writer.add_connection(topic, msgtype, typestore=ts)
    events = []
    for topic, msgs in topics.items():
        for k, msg in enumerate(msgs):
            stamp = getattr(getattr(msg, "header", None), "stamp", None)
            t_ns = (
                stamp.sec * 10**9 + stamp.nanosec
                if stamp is not None
                else STAMP0_S * 10**9 + k * STAMP_STEP_NS
            )
            events.append((t_ns, topic, msg))
    events.sort(key=lambda e: (e[0], e[1]))
    for t_ns, topic, msg in events:
        writer.write(conns[topic], t_ns, serialize(msg, msg.__msgtype__))


def write_video(path: Path, n: int, *, fps: float = 10.0) -> Path:
    """``n`` frames of :func:`pipe_image` (120 x 160) as an mp4v video."""
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter.fourcc(*"mp4v"), fps, (160, 120))
    assert writer.isOpened(), path
    for i in range(n):
        writer.write(pipe_image(i))
    writer.release()
    return path


def records_without_timings(path: Path) -> list[dict[str, Any]]:
    """The records of a JSONL file without their timings (which vary from run to run)."""
    out = []
    for line in path.read_text().splitlines():
        record = json.loads(line)
        record.pop("timings_ms")
        out.append(record)
    return out
