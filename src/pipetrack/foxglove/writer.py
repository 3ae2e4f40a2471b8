"""An MCAP file of ROS 2 messages that Foxglove (and ROS 2 tools) open: :class:`McapWriter`.

Written with ``mcap`` and ``mcap-ros2-support`` (the optional extra
``[ros]``, imported when a writer is made): the file has the ``ros2``
profile, every channel carries its message definition
(:mod:`pipetrack.foxglove.schemas`) and CDR-encoded messages, so Foxglove,
``ros2 bag play`` (with the MCAP storage plugin) and ``mcap``'s own readers
decode it without a ROS installation.

Frames follow REP 103 and REP 105: ``base_link`` is the vehicle (x forward,
y left, z up, so a right turn is a negative yaw), ``map`` the world (x east,
y north), ``camera`` the image. Log times are the frames' own times, in
nanoseconds.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import cv2
import numpy as np
import numpy.typing as npt

from pipetrack.errors import ConfigError, MissingDependencyError, PipetrackRuntimeError
from pipetrack.foxglove.schemas import msgdef
from pipetrack.io.closing import Closing

__all__ = [
    "DEFAULT_STEP_M",
    "TOPICS",
    "Label",
    "McapWriter",
    "Shape",
    "planned_path",
]

#: The paper's step between set points (m): one segment's row ahead of the last.
DEFAULT_STEP_M = 0.225

#: Where each kind of message goes (topic names as ROS conventions have them).
TOPICS: dict[str, str] = {
    "image": "/camera/image/compressed",
    "annotations": "/pipetrack/annotations",
    "plan": "/pipetrack/planned_path",
    "status": "/pipetrack/status",
    "diagnostics": "/diagnostics",
    "tf": "/tf",
}

#: ImageAnnotations' PointsAnnotation types.
_POINTS_TYPES = {"points": 1, "line_loop": 2, "line_strip": 3, "line_list": 4}

_ROS_EXTRA = "pip install 'pipetrack[ros]'"

RGBA = tuple[float, float, float, float]


@dataclass(frozen=True)
class Shape:
    """Points or lines drawn on the image (a ``foxglove_msgs/PointsAnnotation``).

    Attributes
    ----------
    kind
        ``"points"``, ``"line_list"`` (pairs), ``"line_strip"`` or ``"line_loop"``.
    points_px
        ``(n, 2)`` image coordinates (x = column, y = row; origin at the
        top-left corner of the top-left pixel).
    rgba
        Colour, each channel in [0, 1].
    thickness_px
        Stroke thickness (points: diameter).
    """

    kind: Literal["points", "line_list", "line_strip", "line_loop"]
    points_px: npt.ArrayLike
    rgba: RGBA = (1.0, 1.0, 1.0, 1.0)
    thickness_px: float = 2.0


@dataclass(frozen=True)
class Label:
    """Text drawn on the image (a ``foxglove_msgs/TextAnnotation``).

    Attributes
    ----------
    x_px, y_px
        Where the text starts (image coordinates).
    text
        The text.
    rgba
        Text colour; the background is translucent black.
    font_px
        Font size.
    """

    x_px: float
    y_px: float
    text: str
    rgba: RGBA = (1.0, 1.0, 1.0, 1.0)
    font_px: float = 12.0


def planned_path(
    set_points_deg: npt.ArrayLike, *, step_m: float = DEFAULT_STEP_M
) -> npt.NDArray[np.float64]:
    """The poses the set points plan, in the vehicle's frame (REP 103).

    Set point ``k`` (bottom segment first, 90 = straight on, below 90 left,
    above 90 right; docs/steering.md) is the direction of step ``k``
    relative to the heading at capture. Step ``k`` advances ``step_m`` in
    that direction from pose ``k - 1`` (pose 0 is the vehicle), so
    consecutive poses are ``step_m`` apart.

    Parameters
    ----------
    set_points_deg
        ``n`` set points in [0, 180].
    step_m
        Distance between consecutive poses (the paper's 22.5 cm).

    Returns
    -------
    numpy.ndarray
        ``(n, 3)``: ``x`` forward and ``y`` left (m), and the yaw (rad,
        counter-clockwise seen from above: a right turn is negative).
    """
    points = np.asarray(set_points_deg, dtype=np.float64).ravel()
    if not (math.isfinite(step_m) and step_m > 0):
        raise ConfigError(f"step_m: expected a positive number of metres, got {step_m!r}")
    yaw = -np.radians(np.nan_to_num(points, nan=90.0) - 90.0)
    x = np.cumsum(step_m * np.cos(yaw))
    y = np.cumsum(step_m * np.sin(yaw))
    return np.column_stack([x, y, yaw])


def _time(t_s: float) -> dict[str, int]:
    ns = _ns(t_s)
    return {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}


def _ns(t_s: float) -> int:
    if not math.isfinite(t_s):
        raise ConfigError(f"t_s: expected a finite time in seconds, got {t_s!r}")
    return max(0, round(t_s * 1e9))


def _quaternion(yaw_rad: float) -> dict[str, float]:
    return {"x": 0.0, "y": 0.0, "z": math.sin(yaw_rad / 2), "w": math.cos(yaw_rad / 2)}


def _color(rgba: Sequence[float]) -> dict[str, float]:
    r, g, b, a = (float(v) for v in rgba)
    return {"r": r, "g": g, "b": b, "a": a}


def _json_value(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, Mapping):
        return {str(k): _json_value(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_json_value(v) for v in value]
    if isinstance(value, np.generic):
        return _json_value(value.item())
    if isinstance(value, np.ndarray):
        return _json_value(value.tolist())
    return value


class McapWriter(Closing):
    """Write camera images, overlays, planned paths, status and poses to an MCAP file.

    Parameters
    ----------
    path
        The ``.mcap`` file (its folder is created; an existing file is replaced).
    camera_frame
        ``frame_id`` of the images and their annotations.
    vehicle_frame, world_frame
        ``frame_id`` of the planned path (the vehicle) and of world paths.
    jpeg_quality
        JPEG quality of the compressed camera images (1-100).
    topics
        Topic names to change from :data:`TOPICS` (same keys).

    Notes
    -----
    A writer is a context manager; :meth:`close` writes the MCAP footer
    (summary, index), without which readers must scan the whole file.
    :attr:`counts` holds the messages written per topic.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        camera_frame: str = "camera",
        vehicle_frame: str = "base_link",
        world_frame: str = "map",
        jpeg_quality: int = 90,
        topics: Mapping[str, str] | None = None,
    ) -> None:
        if not (isinstance(jpeg_quality, int) and 1 <= jpeg_quality <= 100):
            raise ConfigError(f"jpeg_quality: expected an integer 1-100, got {jpeg_quality!r}")
        unknown = set(topics or {}) - set(TOPICS)
        if unknown:
            raise ConfigError(
                f"topics: unknown key(s) {sorted(unknown)}, expected some of {sorted(TOPICS)}"
            )
        try:
            from mcap_ros2.writer import Writer
        except ImportError as exc:
            raise MissingDependencyError(
                f"writing MCAP needs the optional packages mcap and mcap-ros2-support "
                f"({_ROS_EXTRA}): {exc}"
            ) from None
        self.path = Path(path)
        self.camera_frame = camera_frame
        self.vehicle_frame = vehicle_frame
        self.world_frame = world_frame
        self.jpeg_quality = jpeg_quality
        self.topics = {**TOPICS, **(topics or {})}
        self.counts: dict[str, int] = {}
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file = self.path.open("wb")
        try:
            self._writer: Any = Writer(self._file)
        except BaseException:
            self._file.close()
            raise
        self._schemas: dict[str, Any] = {}
        self._closed = False

    # -- the low level ---------------------------------------------------------
    def write_message(
        self, topic: str, msgtype: str, message: Mapping[str, Any], t_s: float
    ) -> None:
        """Write one message (a dict of its fields) of a type :mod:`.schemas` knows.

        Parameters
        ----------
        topic
            The channel.
        msgtype
            ``package/msg/Type``, e.g. ``"std_msgs/msg/String"``.
        message
            The fields, nested dicts for nested messages.
        t_s
            Log and publish time (seconds).
        """
        if self._closed:
            raise PipetrackRuntimeError(f"{self.path}: the MCAP writer is closed")
        schema = self._schemas.get(msgtype)
        if schema is None:
            schema = self._writer.register_msgdef(msgtype, msgdef(msgtype))
            self._schemas[msgtype] = schema
        self._writer.write_message(topic, schema, dict(message), log_time=_ns(t_s))
        self.counts[topic] = self.counts.get(topic, 0) + 1

    def _header(self, t_s: float, frame_id: str) -> dict[str, Any]:
        return {"stamp": _time(t_s), "frame_id": frame_id}

    # -- what pipetrack writes -------------------------------------------------
    def write_image(self, t_s: float, image: npt.NDArray[np.uint8]) -> None:
        """The camera image as JPEG (``sensor_msgs/CompressedImage``).

        Parameters
        ----------
        t_s
            The frame's time.
        image
            BGR (or gray) ``uint8``.
        """
        ok, buf = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, self.jpeg_quality])
        if not ok:
            raise PipetrackRuntimeError(f"{self.path}: the image could not be JPEG-encoded")
        msg = {
            "header": self._header(t_s, self.camera_frame),
            "format": "jpeg",
            "data": buf.reshape(-1).tobytes(),
        }
        self.write_message(self.topics["image"], "sensor_msgs/msg/CompressedImage", msg, t_s)

    def write_annotations(
        self, t_s: float, *, shapes: Sequence[Shape] = (), labels: Sequence[Label] = ()
    ) -> None:
        """An overlay for the image of the same time (``foxglove_msgs/ImageAnnotations``).

        Parameters
        ----------
        t_s
            The image's time (Foxglove matches annotations to images by it).
        shapes, labels
            What to draw.
        """
        stamp = _time(t_s)
        points = []
        for shape in shapes:
            if shape.kind not in _POINTS_TYPES:
                raise ConfigError(
                    f"shape kind: expected one of {sorted(_POINTS_TYPES)}, got {shape.kind!r}"
                )
            xy = np.asarray(shape.points_px, dtype=np.float64).reshape(-1, 2)
            points.append(
                {
                    "timestamp": stamp,
                    "type": _POINTS_TYPES[shape.kind],
                    "points": [{"x": float(x), "y": float(y)} for x, y in xy],
                    "outline_color": _color(shape.rgba),
                    "outline_colors": [],
                    "fill_color": _color((0.0, 0.0, 0.0, 0.0)),
                    "thickness": float(shape.thickness_px),
                }
            )
        texts = [
            {
                "timestamp": stamp,
                "position": {"x": float(label.x_px), "y": float(label.y_px)},
                "text": label.text,
                "font_size": float(label.font_px),
                "text_color": _color(label.rgba),
                "background_color": _color((0.0, 0.0, 0.0, 0.6)),
            }
            for label in labels
        ]
        msg = {"circles": [], "points": points, "texts": texts}
        self.write_message(
            self.topics["annotations"], "foxglove_msgs/msg/ImageAnnotations", msg, t_s
        )

    def write_path(
        self,
        topic: str,
        t_s: float,
        poses_xy_yaw: npt.ArrayLike,
        *,
        frame_id: str | None = None,
    ) -> None:
        """A path (``nav_msgs/Path``) of ``(x, y, yaw)`` poses on the plane ``z = 0``.

        Parameters
        ----------
        topic
            The channel.
        t_s
            The path's time.
        poses_xy_yaw
            ``(n, 3)``: metres, metres, radians (REP 103).
        frame_id
            The poses' frame (default: the world frame).
        """
        frame = self.world_frame if frame_id is None else frame_id
        poses = np.asarray(poses_xy_yaw, dtype=np.float64).reshape(-1, 3)
        header = self._header(t_s, frame)
        msg = {
            "header": header,
            "poses": [
                {
                    "header": header,
                    "pose": {
                        "position": {"x": float(x), "y": float(y), "z": 0.0},
                        "orientation": _quaternion(float(yaw)),
                    },
                }
                for x, y, yaw in poses
            ],
        }
        self.write_message(topic, "nav_msgs/msg/Path", msg, t_s)

    def write_planned_path(
        self, t_s: float, set_points_deg: npt.ArrayLike, *, step_m: float = DEFAULT_STEP_M
    ) -> None:
        """The set points as a path in the vehicle frame (:func:`planned_path`)."""
        self.write_path(
            self.topics["plan"],
            t_s,
            planned_path(set_points_deg, step_m=step_m),
            frame_id=self.vehicle_frame,
        )

    def write_status(self, t_s: float, status: Mapping[str, Any]) -> None:
        """A status as JSON (``std_msgs/String``; NaN and infinities become ``null``)."""
        text = json.dumps(_json_value(status), allow_nan=False, separators=(",", ":"))
        self.write_message(self.topics["status"], "std_msgs/msg/String", {"data": text}, t_s)

    def write_diagnostics(
        self,
        t_s: float,
        *,
        level: Literal["ok", "warn", "error"],
        message: str,
        values: Mapping[str, Any],
        name: str = "pipetrack",
    ) -> None:
        """One ``diagnostic_msgs/DiagnosticArray`` status (Foxglove's Diagnostics panel).

        Parameters
        ----------
        t_s
            Its time.
        level
            ``"ok"``, ``"warn"`` or ``"error"``.
        message
            A short description.
        values
            Key -> value (floats written with 6 significant digits).
        name
            The status's name.
        """
        levels = {"ok": 0, "warn": 1, "error": 2}
        if level not in levels:
            raise ConfigError(f"level: expected 'ok', 'warn' or 'error', got {level!r}")
        pairs = [
            {"key": str(k), "value": f"{v:.6g}" if isinstance(v, float) else str(v)}
            for k, v in values.items()
        ]
        msg = {
            "header": self._header(t_s, ""),
            "status": [
                {
                    "level": levels[level],
                    "name": name,
                    "message": message,
                    "hardware_id": "",
                    "values": pairs,
                }
            ],
        }
        self.write_message(
            self.topics["diagnostics"], "diagnostic_msgs/msg/DiagnosticArray", msg, t_s
        )

    def write_transform(
        self,
        t_s: float,
        x_m: float,
        y_m: float,
        yaw_rad: float,
        *,
        parent: str | None = None,
        child: str | None = None,
    ) -> None:
        """Where the vehicle is (``tf2_msgs/TFMessage``, default ``map`` -> ``base_link``)."""
        msg = {
            "transforms": [
                {
                    "header": self._header(t_s, self.world_frame if parent is None else parent),
                    "child_frame_id": self.vehicle_frame if child is None else child,
                    "transform": {
                        "translation": {"x": float(x_m), "y": float(y_m), "z": 0.0},
                        "rotation": _quaternion(float(yaw_rad)),
                    },
                }
            ]
        }
        self.write_message(self.topics["tf"], "tf2_msgs/msg/TFMessage", msg, t_s)

    # -- life cycle --------------------------------------------------------------
    def close(self) -> None:
        """Write the footer and close the file (idempotent)."""
        if self._closed:
            return
        self._closed = True
        try:
            self._writer.finish()
        finally:
            self._file.close()
