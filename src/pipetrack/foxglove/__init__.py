"""MCAP files for Foxglove and ROS 2 tools: camera, overlay, planned path, status, paths.

:class:`McapWriter` writes ROS 2 messages (``sensor_msgs/CompressedImage``,
``foxglove_msgs/ImageAnnotations``, ``nav_msgs/Path``, ``std_msgs/String``,
``diagnostic_msgs/DiagnosticArray``, ``tf2_msgs/TFMessage``) with ``mcap``
and ``mcap-ros2-support`` (the optional extra ``[ros]``, imported only when
a writer is made). :class:`ResultMcapWriter` writes the results of
:func:`pipetrack.analyze` frame by frame (``pipetrack analyze --mcap``, and
``pipetrack follow``); :func:`write_mission_mcap` a simulated mission
(``pipetrack simulate --mcap``) with the vehicle's and the pipe's paths.
See ``docs/foxglove.md``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from pipetrack.foxglove.overlay import overlay_annotations
from pipetrack.foxglove.results import ResultMcapWriter, diagnostic_level
from pipetrack.foxglove.writer import (
    DEFAULT_STEP_M,
    TOPICS,
    Label,
    McapWriter,
    Shape,
    planned_path,
)

if TYPE_CHECKING:  # pragma: no cover
    from pipetrack.foxglove.mission import write_mission_mcap

__all__ = [
    "DEFAULT_STEP_M",
    "TOPICS",
    "Label",
    "McapWriter",
    "ResultMcapWriter",
    "Shape",
    "diagnostic_level",
    "overlay_annotations",
    "planned_path",
    "write_mission_mcap",
]


def __getattr__(name: str) -> Any:
    if name == "write_mission_mcap":  # the simulator is heavy: load it when asked
        from pipetrack.foxglove.mission import write_mission_mcap

        return write_mission_mcap
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
