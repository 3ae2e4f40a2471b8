"""``pipetrack follow`` end to end against the mock ArduSub over loopback UDP.

Each run is a real ``pipetrack`` process; the mock runs in the test process.
Bounds are generous (a loaded 2-core machine); the checks are on order,
exit codes, signs and transitions, not on timings.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import cv2
import pytest
from conftest import wait_for

from pipetrack.data import sample_clip
from pipetrack.io.luma import fourcc_text
from pipetrack.vehicle import yaw_from_set_point
from pipetrack.vehicle.mock import MockArduSub

MakeMock = Callable[..., MockArduSub]
RUN_TIMEOUT_S = 180


@pytest.fixture(scope="module")
def frames(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """40 frames of the sample clip as images: 8 s at --fps 5."""
    folder = tmp_path_factory.mktemp("frames")
    cap = cv2.VideoCapture(str(sample_clip()))
    k = 0
    while k < 40:
        ok, image = cap.read()
        if not ok:
            break
        cv2.imwrite(str(folder / f"f{k:03d}.png"), image)
        k += 1
    cap.release()
    assert k == 40
    return folder


def _cmd(mock: MockArduSub, source: str | Path, *extra: str) -> list[str]:
    return [
        sys.executable,
        "-m",
        "pipetrack",
        "follow",
        str(source),
        "--mavlink",
        f"udpout:127.0.0.1:{mock.port}",
        *extra,
    ]


def _env() -> dict[str, str]:
    src = str(Path(__file__).resolve().parents[2] / "src")
    return dict(os.environ, PYTHONPATH=src + os.pathsep + os.environ.get("PYTHONPATH", ""))


def _run(mock: MockArduSub, source: str | Path, *extra: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        _cmd(mock, source, *extra),
        env=_env(),
        capture_output=True,
        text=True,
        timeout=RUN_TIMEOUT_S,
        check=False,
    )


def _records(path: Path) -> list[dict[str, object]]:
    return [json.loads(line) for line in path.read_text().splitlines()]


def test_follows_to_the_end_of_the_source_then_neutral_and_disarm(
    make_mock: MakeMock, tmp_path: Path
) -> None:
    mock = make_mock()
    out = tmp_path / "run.jsonl"
    proc = _run(mock, sample_clip(), "--arm", "-o", str(out))
    assert proc.returncode == 0, proc.stderr
    assert "stopped by end" in proc.stderr
    events = mock.event_names()
    assert events.index("mode alt_hold") < events.index("armed") < events.index("disarmed")
    assert events[-1] == "disarmed"
    assert not mock.armed
    records = _records(out)
    assert len(records) > 50
    for rec in records:
        cmd = rec["command"]
        assert isinstance(cmd, dict)
        assert cmd["z"] == 500
        if cmd["reason"] == "track":
            s = rec["set_point"]
            assert isinstance(s, float)
            assert cmd["r"] == yaw_from_set_point(s, gain=1.0)
            assert (cmd["r"] > 0) <= (s > 90)  # the yaw's sign is the pipe's side
            assert (cmd["r"] < 0) <= (s < 90)
            assert cmd["x"] == 500
        else:
            assert (cmd["x"], cmd["r"]) == (0, 0) or cmd["reason"] == "search"
    # every analyze key is kept
    from pipetrack.analysis import RECORD_KEYS

    assert set(RECORD_KEYS) <= set(records[0])
    # the stream ran at the set rate (10 Hz) while perception ran: a loose lower bound
    assert mock.manual_controls >= 20
    assert mock.sticks.x == 0  # the last commands were neutral
    assert mock.sticks.r == 0


def test_does_not_arm_unless_asked(make_mock: MakeMock) -> None:
    mock = make_mock()
    proc = _run(mock, sample_clip(), "--duration", "1", "--mode", "manual")
    assert proc.returncode == 0, proc.stderr
    assert "armed" not in mock.event_names()
    assert mock.mode == "manual"
    assert mock.manual_controls > 0


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"system": 2}, "expected 1/1"),
        ({"params": {"MAV_GCS_SYSID": 254}}, "MAV_GCS_SYSID is 254"),
    ],
)
def test_refuses_a_vehicle_it_cannot_drive(
    make_mock: MakeMock, kwargs: dict[str, object], message: str, tmp_path: Path
) -> None:
    mock = make_mock(**kwargs)
    out = tmp_path / "run.jsonl"
    proc = _run(mock, sample_clip(), "--arm", "-o", str(out))
    assert proc.returncode == 2, proc.stderr
    assert message in proc.stderr
    assert not out.exists()
    assert mock.manual_controls == 0
    assert "armed" not in mock.event_names()


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_signal_stops_safely(make_mock: MakeMock, frames: Path, sig: signal.Signals) -> None:
    mock = make_mock()
    proc = subprocess.Popen(
        _cmd(mock, frames, "--fps", "5", "--arm"),
        env=_env(),
        stderr=subprocess.PIPE,
        stdout=subprocess.DEVNULL,
        text=True,
    )
    try:
        wait_for(lambda: mock.armed, timeout_s=RUN_TIMEOUT_S, what="arming")
        wait_for(lambda: mock.moving_manual_controls > 0, what="driving")
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=RUN_TIMEOUT_S)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, err
    assert f"stopped by {sig.name}" in err
    assert mock.event_names()[-1] == "disarmed"
    assert (mock.sticks.x, mock.sticks.r) == (0, 0)


def test_vehicle_silence_stops_with_exit_1(make_mock: MakeMock, frames: Path) -> None:
    mock = make_mock()
    proc = subprocess.Popen(
        _cmd(mock, frames, "--fps", "5"),
        env=_env(),
        stderr=subprocess.PIPE,
        stdout=subprocess.DEVNULL,
        text=True,
    )
    try:
        wait_for(lambda: mock.manual_controls > 0, timeout_s=RUN_TIMEOUT_S, what="commands")
        mock.go_silent()
        silent_at = time.monotonic()
        _, err = proc.communicate(timeout=RUN_TIMEOUT_S)
        ended_at = time.monotonic()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 1, err
    assert "no heartbeat from the vehicle" in err
    assert ended_at - silent_at < 8 * 5  # well before the 8 s source would have ended at 5x


def test_require_gcs_holds_neutral_without_a_topside(make_mock: MakeMock, tmp_path: Path) -> None:
    mock = make_mock()
    out = tmp_path / "run.jsonl"
    proc = _run(mock, sample_clip(), "--require-gcs", "-o", str(out))
    assert proc.returncode == 0, proc.stderr
    assert mock.moving_manual_controls == 0
    reasons = {r["command"]["reason"] for r in _records(out)}  # type: ignore[index]
    assert reasons == {"no topside"}


def test_require_gcs_drives_while_the_topside_is_heard_then_holds(
    make_mock: MakeMock, frames: Path, tmp_path: Path
) -> None:
    mock = make_mock()
    mock.relay_topside(True)
    out = tmp_path / "run.jsonl"
    proc = subprocess.Popen(
        _cmd(mock, frames, "--fps", "5", "--require-gcs", "-o", str(out)),
        env=_env(),
        stderr=subprocess.PIPE,
        stdout=subprocess.DEVNULL,
        text=True,
    )
    try:
        wait_for(lambda: mock.moving_manual_controls > 0, timeout_s=RUN_TIMEOUT_S, what="driving")
        mock.relay_topside(False)
        _, err = proc.communicate(timeout=RUN_TIMEOUT_S)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, err
    reasons = [r["command"]["reason"] for r in _records(out)]  # type: ignore[index]
    assert "track" in reasons
    assert reasons[-1] == "no topside"
    first_hold = reasons.index("no topside", reasons.index("track"))
    assert "track" not in reasons[first_hold:]


def test_annotated_follow_writes_a_colour_h264_video(make_mock: MakeMock, tmp_path: Path) -> None:
    """``--annotate`` with ``--video-codec h264``: a real encode, of colour frames.

    Without ``--annotate`` the clip would be decoded straight to luma (gray);
    an annotated run must decode colour, and every record has its frame.
    """
    pytest.importorskip("imageio_ffmpeg", reason="needs pipetrack[video] (imageio-ffmpeg)")
    mock = make_mock()
    out, video = tmp_path / "run.jsonl", tmp_path / "run.mp4"
    proc = _run(
        mock,
        sample_clip(),
        "--duration",
        "2",
        "-o",
        str(out),
        "--annotate",
        str(video),
        "--video-codec",
        "h264",
    )
    assert proc.returncode == 0, proc.stderr
    records = _records(out)
    cap = cv2.VideoCapture(str(video))
    assert fourcc_text(cap.get(cv2.CAP_PROP_FOURCC)).lower() in ("h264", "avc1")
    frames = 0
    spread = 0.0
    while True:
        ok, image = cap.read()
        if not ok:
            break
        frames += 1
        b, g, r = (image[..., i].astype(float) for i in range(3))
        spread = max(spread, float(abs(b - r).mean() + abs(g - r).mean()))
    cap.release()
    assert frames == len(records) > 0
    assert spread > 2.0  # colour: a gray frame has B = G = R up to the codec's rounding
