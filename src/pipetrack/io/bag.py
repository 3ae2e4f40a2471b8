"""ROS bags as a frame source: ``bag:PATH[:TOPIC]``.

Reads ROS 1 bags (``.bag``) and ROS 2 bags (a bag folder with
``metadata.yaml``, sqlite3 ``.db3`` or MCAP storage) through ``rosbags``'
:class:`~rosbags.highlevel.AnyReader`, which needs no ROS installation.
Frames come from one ``sensor_msgs/Image`` or ``sensor_msgs/CompressedImage``
topic; each frame's ``timestamp_s`` is the message's ``header.stamp`` (the
capture time, in seconds since the Unix epoch), or the time the bag recorded
the message when the stamp is zero.

``rosbags`` is an optional dependency (``pip install 'pipetrack[ros]'``),
imported when a bag is opened, never at import time.

Raw images: encodings ``mono8``, ``mono16``, ``bgr8``, ``rgb8``, ``bgra8``,
``rgba8`` and the 8-bit Bayer patterns (``bayer_rggb8``, ``bayer_bggr8``,
``bayer_gbrg8``, ``bayer_grbg8``, demosaiced with OpenCV), as the ROS
``sensor_msgs/image_encodings.hpp`` names them. A message in another encoding,
or one whose data does not fit its size, becomes an error frame and the
source goes on, like a damaged frame in a video.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any, ClassVar

import cv2
import numpy as np
import numpy.typing as npt

from pipetrack.errors import MissingDependencyError, SourceError
from pipetrack.io.frame import Frame
from pipetrack.io.sources import FrameSource

__all__ = [
    "BAG_PREFIX",
    "IMAGE_MSGTYPES",
    "BagSource",
    "decode_compressed_image",
    "decode_raw_image",
    "image_topics",
    "parse_bag_spec",
]

Image = npt.NDArray[np.uint8]

#: The source-string prefix that names a bag: ``bag:PATH[:TOPIC]``.
BAG_PREFIX = "bag:"

#: Message types read as images (rosbags' normalised names, ROS 1 and ROS 2 alike).
IMAGE_MSGTYPES = frozenset({"sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage"})

#: OpenCV demosaicing codes for ROS Bayer encodings. OpenCV names a pattern by
#: the second row's first two pixels, hence the apparent swap (as cv_bridge does).
_BAYER_CODES = {
    "bayer_rggb8": cv2.COLOR_BayerBG2BGR,
    "bayer_bggr8": cv2.COLOR_BayerRG2BGR,
    "bayer_gbrg8": cv2.COLOR_BayerGR2BGR,
    "bayer_grbg8": cv2.COLOR_BayerGB2BGR,
}
#: Raw encodings read: name -> (channels, bytes per channel).
_RAW_LAYOUT = {
    "mono8": (1, 1),
    "8uc1": (1, 1),
    "mono16": (1, 2),
    "16uc1": (1, 2),
    "bgr8": (3, 1),
    "rgb8": (3, 1),
    "8uc3": (3, 1),
    "bgra8": (4, 1),
    "rgba8": (4, 1),
    **{name: (1, 1) for name in _BAYER_CODES},
}

_ROS_EXTRA = "pip install 'pipetrack[ros]'"


def _require_rosbags() -> Any:
    try:
        import rosbags.highlevel as highlevel
    except ImportError as exc:
        raise MissingDependencyError(
            f"reading ROS bags needs the optional package rosbags ({_ROS_EXTRA}): {exc}"
        ) from None
    return highlevel


def parse_bag_spec(spec: str) -> tuple[Path, str | None]:
    """Split ``bag:PATH[:TOPIC]`` into the bag's path and the topic (``None``: pick one).

    Parameters
    ----------
    spec
        The source string. The prefix ``bag:`` is optional here. When the
        whole rest names an existing file or folder it is the path; otherwise
        the text after the last ``:`` is the topic.

    Returns
    -------
    tuple
        ``(path, topic)``; a topic is given a leading ``/`` if it has none.

    Raises
    ------
    SourceError
        If no path is given.
    """
    rest = spec[len(BAG_PREFIX) :] if spec.startswith(BAG_PREFIX) else spec
    topic: str | None = None
    if not Path(rest).exists() and ":" in rest:
        rest, _, topic = rest.rpartition(":")
        topic = topic.strip() or None
    if not rest:
        raise SourceError(f"{spec}: expected bag:PATH[:TOPIC], e.g. bag:dive3.bag:/camera/image")
    if topic is not None and not topic.startswith("/"):
        topic = "/" + topic
    return Path(rest), topic


def _bag_paths(path: Path) -> Path:
    """The path AnyReader wants: a ROS 2 storage file inside a bag folder means the folder."""
    if not path.exists():
        raise SourceError(f"{path}: no such bag (file or folder)")
    in_folder = (path.parent / "metadata.yaml").is_file()
    if path.is_file() and path.suffix.lower() in (".db3", ".mcap") and in_folder:
        return path.parent
    return path


def _open_reader(path: Path) -> Any:
    """An open AnyReader on ``path`` (SourceError naming the path if it is no bag)."""
    highlevel = _require_rosbags()
    from rosbags.typesys import Stores, get_typestore

    reader = highlevel.AnyReader([path], default_typestore=get_typestore(Stores.ROS2_HUMBLE))
    try:
        reader.open()
    except Exception as exc:  # rosbags raises its own errors (ReaderError, ...) and OSErrors
        raise SourceError(f"{path}: not a readable ROS 1 or ROS 2 bag ({exc})") from None
    return reader


def image_topics(path: str | os.PathLike[str]) -> dict[str, str]:
    """The image topics of a bag and their message types.

    Parameters
    ----------
    path
        A ROS 1 bag file or a ROS 2 bag folder (or its ``.db3`` / ``.mcap`` file).

    Returns
    -------
    dict
        Topic -> message type (``sensor_msgs/msg/Image`` or
        ``sensor_msgs/msg/CompressedImage``), sorted by topic.

    Raises
    ------
    SourceError
        If the path is missing or not a bag.
    MissingDependencyError
        If ``rosbags`` is not installed.
    """
    reader = _open_reader(_bag_paths(Path(path)))
    try:
        return _image_topics_of(reader)
    finally:
        reader.close()


def _image_topics_of(reader: Any) -> dict[str, str]:
    return {
        c.topic: c.msgtype
        for c in sorted(reader.connections, key=lambda c: c.topic)
        if c.msgtype in IMAGE_MSGTYPES
    }


def decode_raw_image(msg: Any) -> Image:
    """A ``sensor_msgs/Image`` message as a BGR ``uint8`` array.

    Parameters
    ----------
    msg
        A deserialised message with ``height``, ``width``, ``step``,
        ``encoding``, ``is_bigendian`` and ``data``.

    Returns
    -------
    numpy.ndarray
        ``(H, W, 3)`` BGR ``uint8``: gray is expanded to 3 channels, 16-bit
        gray keeps its high byte, Bayer mosaics are demosaiced.

    Raises
    ------
    ValueError
        If the encoding is not read or the data does not fit the size.
    """
    encoding = str(msg.encoding).lower()
    if encoding not in _RAW_LAYOUT:
        raise ValueError(
            f"encoding {msg.encoding!r} is not read (expected one of "
            f"{', '.join(sorted(_RAW_LAYOUT))})"
        )
    channels, depth = _RAW_LAYOUT[encoding]
    h, w, step = int(msg.height), int(msg.width), int(msg.step)
    data = np.frombuffer(
        bytes(msg.data) if not isinstance(msg.data, np.ndarray) else msg.data, dtype=np.uint8
    )
    row_bytes = w * channels * depth
    if h <= 0 or w <= 0 or step < row_bytes or data.size < step * (h - 1) + row_bytes:
        raise ValueError(
            f"{h}x{w} {encoding} image with step {step} needs {step * h} bytes, got {data.size}"
        )
    rows = np.lib.stride_tricks.as_strided(data, shape=(h, row_bytes), strides=(step, 1))
    if depth == 2:
        dtype = ">u2" if msg.is_bigendian else "<u2"
        wide = np.ascontiguousarray(rows).view(dtype).reshape(h, w)
        gray = (wide >> 8).astype(np.uint8)
        return np.asarray(cv2.cvtColor(gray, cv2.COLOR_GRAY2BGR), dtype=np.uint8)
    pixels = np.ascontiguousarray(rows).reshape(h, w, channels)
    if encoding in _BAYER_CODES:
        return np.asarray(cv2.cvtColor(pixels[:, :, 0], _BAYER_CODES[encoding]), dtype=np.uint8)
    if channels == 1:
        return np.asarray(cv2.cvtColor(pixels[:, :, 0], cv2.COLOR_GRAY2BGR), dtype=np.uint8)
    code = {
        "rgb8": cv2.COLOR_RGB2BGR,
        "bgra8": cv2.COLOR_BGRA2BGR,
        "rgba8": cv2.COLOR_RGBA2BGR,
    }.get(encoding)
    return pixels if code is None else np.asarray(cv2.cvtColor(pixels, code), dtype=np.uint8)


def decode_compressed_image(msg: Any) -> Image:
    """A ``sensor_msgs/CompressedImage`` message (JPEG, PNG, ...) as a BGR ``uint8`` array.

    Parameters
    ----------
    msg
        A deserialised message with ``format`` and ``data``.

    Returns
    -------
    numpy.ndarray
        ``(H, W, 3)`` BGR ``uint8``.

    Raises
    ------
    ValueError
        If the data does not decode.
    """
    data = np.frombuffer(
        bytes(msg.data) if not isinstance(msg.data, np.ndarray) else msg.data, dtype=np.uint8
    )
    image = cv2.imdecode(data, cv2.IMREAD_COLOR) if data.size else None
    if image is None or image.size == 0:
        raise ValueError(f"compressed image (format {msg.format!r}) does not decode")
    return np.asarray(image, dtype=np.uint8)


def _stamp_s(msg: Any, bag_time_ns: int) -> float:
    """The header stamp in seconds, or the bag's record time when the stamp is zero."""
    header = getattr(msg, "header", None)
    stamp = getattr(header, "stamp", None)
    if stamp is not None:
        sec = int(getattr(stamp, "sec", 0))
        nsec = int(getattr(stamp, "nanosec", 0))
        if sec or nsec:
            return sec + nsec * 1e-9
    return bag_time_ns * 1e-9


class BagSource(FrameSource):
    """The images of one topic of a ROS 1 or ROS 2 bag.

    Parameters
    ----------
    path
        A ROS 1 ``.bag`` file, or a ROS 2 bag folder (sqlite3 or MCAP storage;
        its ``.db3`` or ``.mcap`` file is accepted too).
    topic
        The ``sensor_msgs/Image`` or ``sensor_msgs/CompressedImage`` topic;
        ``None`` picks the bag's only image topic (a bag with several raises
        :class:`~pipetrack.errors.SourceError` listing them).

    Notes
    -----
    ``frame_count`` is the topic's message count; ``fps`` is the mean rate
    of the topic over the bag's duration. Timestamps are the messages'
    ``header.stamp`` (module docstring).
    """

    kind: ClassVar[str] = "bag"

    def __init__(self, path: str | os.PathLike[str], *, topic: str | None = None) -> None:
        super().__init__()
        self.path = Path(path)
        self.topic = topic
        self._reader: Any = None
        self._connection: Any = None

    @classmethod
    def from_spec(cls, spec: str) -> BagSource:
        """A source for ``bag:PATH[:TOPIC]`` (see :func:`parse_bag_spec`).

        Parameters
        ----------
        spec
            The source string.

        Returns
        -------
        BagSource

        Raises
        ------
        SourceError
            If the bag does not exist.
        """
        path, topic = parse_bag_spec(spec)
        if not path.exists():
            raise SourceError(f"{path}: no such bag (file or folder)")
        return cls(path, topic=topic)

    @property
    def description(self) -> str:
        return f"{BAG_PREFIX}{self.path}" + (f":{self.topic}" if self.topic else "")

    def _open(self) -> None:
        reader = _open_reader(_bag_paths(self.path))
        try:
            topics = _image_topics_of(reader)
            listed = ", ".join(f"{t} ({m.rsplit('/', 1)[-1]})" for t, m in topics.items())
            if self.topic is None:
                if not topics:
                    others = sorted({c.topic for c in reader.connections})
                    raise SourceError(
                        f"{self.path}: the bag holds no sensor_msgs/Image or CompressedImage "
                        f"topic (topics: {', '.join(others) or 'none'})"
                    )
                if len(topics) > 1:
                    raise SourceError(
                        f"{self.path}: the bag holds {len(topics)} image topics ({listed}); "
                        f"name one as bag:{self.path}:TOPIC"
                    )
                self.topic = next(iter(topics))
            elif self.topic not in topics:
                raise SourceError(
                    f"{self.path}: no image topic {self.topic!r} in the bag (image topics: "
                    f"{listed or 'none'})"
                )
            connections = [c for c in reader.connections if c.topic == self.topic]
        except BaseException:
            reader.close()
            raise
        self._reader = reader
        self._connection = connections
        count = sum(int(c.msgcount) for c in connections)
        self._frame_count = count
        span_s = (int(reader.end_time) - int(reader.start_time)) * 1e-9
        if count > 1 and span_s > 0 and math.isfinite(span_s):
            self._fps = (count - 1) / span_s

    def _close(self) -> None:
        if self._reader is not None:
            self._reader.close()
            self._reader = None

    def _frames(self) -> Iterator[Frame]:
        reader = self._reader
        if reader is None:  # pragma: no cover - _open ran
            return
        for index, (conn, bag_time_ns, raw) in enumerate(
            reader.messages(connections=self._connection)
        ):
            start = time.perf_counter()
            timestamp = bag_time_ns * 1e-9
            try:
                msg = reader.deserialize(raw, conn.msgtype)
                timestamp = _stamp_s(msg, bag_time_ns)
                if conn.msgtype == "sensor_msgs/msg/CompressedImage":
                    image = decode_compressed_image(msg)
                else:
                    image = decode_raw_image(msg)
            except Exception as exc:  # a bad message is one bad frame, not the end
                end = time.perf_counter()
                yield Frame(
                    index,
                    timestamp,
                    None,
                    error=f"{self.description}: message {index}: {exc}",
                    capture_s=end,
                    decode_ms=(end - start) * 1e3,
                )
                continue
            end = time.perf_counter()
            if self._frame_size is None:
                self._frame_size = (int(image.shape[0]), int(image.shape[1]))
            yield Frame(index, timestamp, image, capture_s=end, decode_ms=(end - start) * 1e3)
