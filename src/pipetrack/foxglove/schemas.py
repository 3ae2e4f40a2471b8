"""ROS 2 message definitions of the messages pipetrack writes to MCAP.

An MCAP file of the ``ros2`` profile carries, for every channel, the full
definition of its message type in the ``ros2msg`` format: the type's own
``.msg`` text, then each type it uses, after a line of 80 ``=`` and a line
``MSG: package/Type``. Readers (Foxglove, ``ros2 bag``, ``mcap-ros2-support``'s
decoder) decode the messages from these texts alone, so no ROS installation
is needed on either side.

The texts are those of ROS 2 Humble's ``std_msgs``, ``sensor_msgs``,
``geometry_msgs``, ``nav_msgs``, ``diagnostic_msgs`` and ``tf2_msgs`` and of
``foxglove_msgs`` (``ros-foxglove-msgs``) without comments and default values.
"""

from __future__ import annotations

__all__ = ["MESSAGE_TYPES", "msgdef"]

#: package/Type -> the type's fields (``.msg`` text without comments).
_FIELDS: dict[str, str] = {
    "builtin_interfaces/Time": "int32 sec\nuint32 nanosec\n",
    "std_msgs/Header": "builtin_interfaces/Time stamp\nstring frame_id\n",
    "std_msgs/String": "string data\n",
    "sensor_msgs/CompressedImage": "std_msgs/Header header\nstring format\nuint8[] data\n",
    "geometry_msgs/Point": "float64 x\nfloat64 y\nfloat64 z\n",
    "geometry_msgs/Vector3": "float64 x\nfloat64 y\nfloat64 z\n",
    "geometry_msgs/Quaternion": "float64 x\nfloat64 y\nfloat64 z\nfloat64 w\n",
    "geometry_msgs/Pose": "geometry_msgs/Point position\ngeometry_msgs/Quaternion orientation\n",
    "geometry_msgs/PoseStamped": "std_msgs/Header header\ngeometry_msgs/Pose pose\n",
    "geometry_msgs/Transform": (
        "geometry_msgs/Vector3 translation\ngeometry_msgs/Quaternion rotation\n"
    ),
    "geometry_msgs/TransformStamped": (
        "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/Transform transform\n"
    ),
    "tf2_msgs/TFMessage": "geometry_msgs/TransformStamped[] transforms\n",
    "nav_msgs/Path": "std_msgs/Header header\ngeometry_msgs/PoseStamped[] poses\n",
    "diagnostic_msgs/KeyValue": "string key\nstring value\n",
    "diagnostic_msgs/DiagnosticStatus": (
        "byte OK=0\nbyte WARN=1\nbyte ERROR=2\nbyte STALE=3\n"
        "byte level\nstring name\nstring message\nstring hardware_id\n"
        "diagnostic_msgs/KeyValue[] values\n"
    ),
    "diagnostic_msgs/DiagnosticArray": (
        "std_msgs/Header header\ndiagnostic_msgs/DiagnosticStatus[] status\n"
    ),
    "foxglove_msgs/Point2": "float64 x\nfloat64 y\n",
    "foxglove_msgs/Color": "float64 r\nfloat64 g\nfloat64 b\nfloat64 a\n",
    "foxglove_msgs/CircleAnnotation": (
        "builtin_interfaces/Time timestamp\nfoxglove_msgs/Point2 position\n"
        "float64 diameter\nfloat64 thickness\nfoxglove_msgs/Color fill_color\n"
        "foxglove_msgs/Color outline_color\n"
    ),
    "foxglove_msgs/PointsAnnotation": (
        "builtin_interfaces/Time timestamp\n"
        "uint8 UNKNOWN=0\nuint8 POINTS=1\nuint8 LINE_LOOP=2\nuint8 LINE_STRIP=3\n"
        "uint8 LINE_LIST=4\nuint8 type\nfoxglove_msgs/Point2[] points\n"
        "foxglove_msgs/Color outline_color\nfoxglove_msgs/Color[] outline_colors\n"
        "foxglove_msgs/Color fill_color\nfloat64 thickness\n"
    ),
    "foxglove_msgs/TextAnnotation": (
        "builtin_interfaces/Time timestamp\nfoxglove_msgs/Point2 position\nstring text\n"
        "float64 font_size\nfoxglove_msgs/Color text_color\n"
        "foxglove_msgs/Color background_color\n"
    ),
    "foxglove_msgs/ImageAnnotations": (
        "foxglove_msgs/CircleAnnotation[] circles\nfoxglove_msgs/PointsAnnotation[] points\n"
        "foxglove_msgs/TextAnnotation[] texts\n"
    ),
}

_PRIMITIVES = frozenset(
    [
        "bool",
        "byte",
        "char",
        "float32",
        "float64",
        "int8",
        "uint8",
        "int16",
        "uint16",
        "int32",
        "uint32",
        "int64",
        "uint64",
        "string",
        "wstring",
    ]
)

#: The message types :func:`msgdef` knows (package/Type).
MESSAGE_TYPES: tuple[str, ...] = tuple(sorted(_FIELDS))


def _field_types(name: str) -> list[str]:
    """The non-primitive types the fields of ``name`` use, in order."""
    out = []
    for line in _FIELDS[name].splitlines():
        words = line.split()
        if len(words) < 2 or "=" in line:
            continue
        base = words[0].split("[", 1)[0]
        if base not in _PRIMITIVES and base not in out:
            out.append(base)
    return out


def msgdef(name: str) -> str:
    """The ``ros2msg`` definition of a message type with every type it uses.

    Parameters
    ----------
    name
        ``package/Type`` (``package/msg/Type`` is accepted), one of
        :data:`MESSAGE_TYPES`.

    Returns
    -------
    str
        The type's fields, then each dependency (depth first) after the
        ``====`` separator and its ``MSG:`` line.

    Raises
    ------
    KeyError
        If the type is not one pipetrack writes.
    """
    short = name.replace("/msg/", "/")
    if short not in _FIELDS:
        raise KeyError(f"{name}: not a message type pipetrack writes ({', '.join(MESSAGE_TYPES)})")
    seen: list[str] = []

    def visit(t: str) -> None:
        for dep in _field_types(t):
            if dep not in seen:
                seen.append(dep)
                visit(dep)

    visit(short)
    parts = [_FIELDS[short]]
    for dep in seen:
        parts.append(f"{'=' * 80}\nMSG: {dep}\n{_FIELDS[dep]}")
    return "".join(parts)
