"""``--mcap``: MCAP files read back with ``mcap``'s reader and ``mcap-ros2-support``'s decoder.

Conventions pinned: REP 103 (base_link x forward, y left, yaw counter-clockwise,
so a right turn is a negative yaw), docs/steering.md (set point 90 straight,
above 90 right), the paper's 22.5 cm steps, the MCAP ``ros2`` profile with
``cdr`` message encoding and ``ros2msg`` schemas.
"""

from __future__ import annotations

import json
import math
from collections import Counter, defaultdict
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipetrack.cli import main
from pipetrack.foxglove import TOPICS, McapWriter, planned_path
from pipetrack.foxglove.schemas import MESSAGE_TYPES, msgdef

ANALYZE_CHANNELS = {
    "/camera/image/compressed": "sensor_msgs/msg/CompressedImage",
    "/pipetrack/annotations": "foxglove_msgs/msg/ImageAnnotations",
    "/pipetrack/planned_path": "nav_msgs/msg/Path",
    "/pipetrack/status": "std_msgs/msg/String",
    "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray",
}


def read_mcap(path: Path) -> tuple[dict[str, str], dict[str, list[Any]], Any]:
    """Channels (topic -> schema name), decoded messages per topic, and the summary."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    with path.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        header = reader.get_header()
        summary = reader.get_summary()
        messages: dict[str, list[Any]] = defaultdict(list)
        channels = {}
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            assert channel.message_encoding == "cdr"
            assert schema is not None
            assert schema.encoding == "ros2msg"
            channels[channel.topic] = schema.name
            messages[channel.topic].append((message.log_time, decoded))
    assert header.profile == "ros2"
    return channels, messages, summary


def run_cli(*args: str) -> int:
    with pytest.raises(SystemExit) as info:
        main(list(args))
    code = info.value.code
    return code if isinstance(code, int) else 0


def _yaw(q: Any) -> float:
    return 2 * math.atan2(q.z, q.w)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(0, 180), min_size=1, max_size=8), st.floats(0.05, 1.0))
def test_planned_poses_are_a_step_apart_and_turn_right_with_negative_yaw(
    set_points: list[float], step_m: float
) -> None:
    poses = planned_path(set_points, step_m=step_m)
    assert poses.shape == (len(set_points), 3)
    steps = np.diff(np.vstack([[0.0, 0.0], poses[:, :2]]), axis=0)
    np.testing.assert_allclose(np.hypot(steps[:, 0], steps[:, 1]), step_m, rtol=1e-9)
    for s, (_, _, yaw) in zip(set_points, poses, strict=True):
        assert yaw == pytest.approx(-math.radians(s - 90.0))
        if s > 90:  # a right turn
            assert yaw < 0
    straight = planned_path([90.0] * 5)
    np.testing.assert_allclose(straight[:, 0], 0.225 * np.arange(1, 6))
    np.testing.assert_allclose(straight[:, 1:], 0.0, atol=1e-12)
    right = planned_path([135.0] * 5)
    assert np.all(right[:, 1] < 0)  # REP 103: y is to the left


def test_every_message_type_has_a_definition_the_ros2_encoder_reads() -> None:
    from mcap_ros2._dynamic import serialize_dynamic

    for name in MESSAGE_TYPES:
        encoders = serialize_dynamic(name, msgdef(name))
        assert name in encoders


def test_analyze_mcap_channels_and_counts(video: Path, tmp_path: Path) -> None:
    out, mcap = tmp_path / "run.jsonl", tmp_path / "run.mcap"
    assert run_cli("analyze", str(video), "-o", str(out), "--mcap", str(mcap), "-q") == 0
    records = [json.loads(line) for line in out.read_text().splitlines()]
    n = len(records)
    channels, messages, summary = read_mcap(mcap)
    assert channels == ANALYZE_CHANNELS
    assert {t: len(m) for t, m in messages.items()} == dict.fromkeys(ANALYZE_CHANNELS, n)
    counts = {
        summary.channels[cid].topic: c
        for cid, c in summary.statistics.channel_message_counts.items()
    }
    assert counts == dict.fromkeys(ANALYZE_CHANNELS, n)
    stamps = [round(r["timestamp_s"] * 1e9) for r in records]
    for topic in ANALYZE_CHANNELS:
        assert [t for t, _ in messages[topic]] == stamps
    for (_, img), rec in zip(messages["/camera/image/compressed"], records, strict=True):
        assert img.format == "jpeg"
        assert img.header.frame_id == "camera"
        assert img.header.stamp.sec * 10**9 + img.header.stamp.nanosec == round(
            rec["timestamp_s"] * 1e9
        )
        decoded = cv2.imdecode(np.frombuffer(bytes(img.data), np.uint8), cv2.IMREAD_COLOR)
        assert decoded.shape == (120, 160, 3)
    for (_, path), rec in zip(messages["/pipetrack/planned_path"], records, strict=True):
        assert path.header.frame_id == "base_link"
        assert len(path.poses) == 5
        xy = np.array([[p.pose.position.x, p.pose.position.y] for p in path.poses])
        gaps = np.hypot(*np.diff(np.vstack([[0, 0], xy]), axis=0).T)
        np.testing.assert_allclose(gaps, 0.225, rtol=1e-9)
        for pose, s in zip(path.poses, rec["set_points"], strict=True):
            # records round set points to 0.0001 deg
            assert _yaw(pose.pose.orientation) == pytest.approx(-math.radians(s - 90.0), abs=1e-5)
    for (_, ann), rec in zip(messages["/pipetrack/annotations"], records, strict=True):
        kinds = Counter(p.type for p in ann.points)
        assert kinds[4] >= 2  # grid line lists and the set-point arrows
        assert kinds[1] == 1  # the positions x5, x6
        assert len(next(p for p in ann.points if p.type == 1).points) == 10
        assert rec["status"] in ann.texts[0].text
    for (_, status), rec in zip(messages["/pipetrack/status"], records, strict=True):
        data = json.loads(status.data)
        assert data["index"] == rec["index"]
        assert data["set_points"] == rec["set_points"]
        assert set(data["timings_ms"]) == set(rec["timings_ms"])
    for (_, diag), rec in zip(messages["/diagnostics"], records, strict=True):
        (st0,) = diag.status
        assert st0.level == (
            0 if rec["status"] == "found" else 1 if rec["status"] == "low_confidence" else 2
        )
        keys = {kv.key for kv in st0.values}
        assert {"status", "set_point", "perception_ms", "decision_ms"} <= keys


def test_unreadable_frames_write_status_and_diagnostics_only(tmp_path: Path) -> None:
    from pipetrack.analysis import analyze
    from pipetrack.foxglove import ResultMcapWriter
    from pipetrack.io import IterableSource

    frames = [np.full((60, 80, 3), 90, np.uint8), None]
    path = tmp_path / "x.mcap"
    with ResultMcapWriter(path) as writer:
        for result in analyze(IterableSource(frames, fps=2)):
            writer.write(result)
    _, messages, _ = read_mcap(path)
    assert len(messages["/pipetrack/status"]) == 2
    assert len(messages["/diagnostics"]) == 2
    assert len(messages["/camera/image/compressed"]) == 1
    last = json.loads(messages["/pipetrack/status"][1][1].data)
    assert last["status"] == "error"
    assert messages["/diagnostics"][1][1].status[0].level == 2


def test_bad_arguments_leave_no_mcap(video: Path, tmp_path: Path) -> None:
    mcap = tmp_path / "sub" / "run.mcap"
    code = run_cli(
        "analyze",
        str(video),
        "--annotate",
        str(tmp_path / "one.png"),  # one image for a 6-frame video, "--mcap", str(mcap)
    )
    assert code == 2
    assert not mcap.exists()
    assert not mcap.parent.exists()


def test_writer_topics_and_errors(tmp_path: Path) -> None:
    from pipetrack.errors import ConfigError

    with pytest.raises(ConfigError, match="topics"):
        McapWriter(tmp_path / "a.mcap", topics={"camera": "/x"})
    with McapWriter(tmp_path / "b.mcap", topics={"image": "/down/compressed"}) as w:
        w.write_image(1.5, np.zeros((8, 8, 3), np.uint8))
        w.write_transform(1.5, 1.0, 2.0, 0.5)
    assert w.counts == {"/down/compressed": 1, TOPICS["tf"]: 1}
    _, messages, _ = read_mcap(tmp_path / "b.mcap")
    ((t, tf),) = messages["/tf"]
    assert t == 1_500_000_000
    (tr,) = tf.transforms
    assert (tr.header.frame_id, tr.child_frame_id) == ("map", "base_link")
    assert _yaw(tr.transform.rotation) == pytest.approx(0.5)


def test_simulate_mcap_has_the_vehicle_and_pipe_paths(tmp_path: Path) -> None:
    from pipetrack.sim.pipeline import make_path
    from pipetrack.sim.scenario import builtin_scenario

    mcap = tmp_path / "m.mcap"
    args = ["simulate", "--out", str(tmp_path / "o"), "--no-plot", "--json", "--mcap", str(mcap)]
    args += ["--set", "camera.width_px=160", "--set", "camera.height_px=120"]
    assert run_cli(*args) == 0
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    n_steps, n_images = summary["n_steps"], summary["n_images"]
    channels, messages, _ = read_mcap(mcap)
    assert channels == {
        **ANALYZE_CHANNELS,
        "/tf": "tf2_msgs/msg/TFMessage",
        "/sim/vehicle_path": "nav_msgs/msg/Path",
        "/sim/pipe_path": "nav_msgs/msg/Path",
    }
    counts = {t: len(m) for t, m in messages.items()}
    assert counts == {
        **dict.fromkeys(ANALYZE_CHANNELS, n_images),
        "/tf": n_steps + 1,
        "/sim/vehicle_path": n_steps + 1,
        "/sim/pipe_path": 1,
    }
    spec = builtin_scenario("paper").pipeline
    pipe = make_path(spec.points_m, shape=spec.shape, gaps_m=spec.gaps_m)
    ((_, pipe_msg),) = messages["/sim/pipe_path"]
    assert pipe_msg.header.frame_id == "map"
    assert len(pipe_msg.poses) == len(pipe.points_m)
    _, last_path = messages["/sim/vehicle_path"][-1]
    assert len(last_path.poses) == n_steps + 1
    steps = (tmp_path / "o" / "steps.csv").read_text().splitlines()
    header = steps[0].split(",")
    final = dict(zip(header, steps[-1].split(","), strict=True))
    end = last_path.poses[-1].pose
    assert end.position.x == pytest.approx(float(final["x_m"]), abs=1e-4)
    assert end.position.y == pytest.approx(float(final["y_m"]), abs=1e-4)
    # the simulator's heading is clockwise from north; ENU yaw is counter-clockwise from east
    assert math.degrees(_yaw(end.orientation)) == pytest.approx(
        90.0 - float(final["heading_deg"]), abs=1e-3
    )
