"""The simulator behind MAVLink: sticks move the simulated vehicle, the camera is MJPEG."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import cv2
import numpy as np
from conftest import wait_for

from pipetrack.sim import builtin_scenario
from pipetrack.vehicle import ManualControl, Vehicle
from pipetrack.vehicle.mjpeg import MjpegServer
from pipetrack.vehicle.simulated import ClosedLoopResult, Dynamics, SimulatedVehicle, TrackPoint


def test_opencv_reads_the_mjpeg_camera() -> None:
    image = np.zeros((48, 64, 3), dtype=np.uint8)
    image[:, 20:30] = (255, 255, 255)
    with MjpegServer() as server:
        server.start()
        server.publish(image)
        cap = cv2.VideoCapture(server.url, cv2.CAP_FFMPEG)
        try:
            assert cap.isOpened()
            ok, got = cap.read()
        finally:
            cap.release()
    assert ok
    assert got.shape == image.shape
    assert float(np.abs(got.astype(int) - image.astype(int)).mean()) < 10  # JPEG, not exact


def test_sticks_move_the_simulated_vehicle_with_the_right_signs() -> None:
    scenario = builtin_scenario("straight")
    sim = SimulatedVehicle(
        scenario,
        mavlink="udpin:127.0.0.1:0",
        fps=5,
        dynamics=Dynamics(lag_s=0.0),
        noise=False,
        time_limit_s=60,
    )
    with sim:
        sim.start()
        vehicle = Vehicle(f"udpout:127.0.0.1:{sim.mavlink_port}")
        with vehicle:
            vehicle.start(timeout_s=20)
            start = sim.result.track[-1] if sim.result.track else None
            vehicle.send_manual_control(ManualControl(x=500, r=300, reason="track"))
            time.sleep(1.0)
            # disarmed: the sticks are taken but nothing moves
            assert all(p.x_m == scenario.vehicle.start_m[0] for p in sim.result.track)
            vehicle.arm(timeout_s=20)
            for _ in range(10):
                vehicle.send_manual_control(ManualControl(x=500, r=300, reason="track"))
                time.sleep(0.1)
            wait_for(lambda: sim.result.track[-1].heading_deg > 1.0, what="a right turn")
            vehicle.disarm(timeout_s=20)
    last = sim.result.track[-1]
    assert start is not None
    assert last.y_m > start.y_m  # forward is +y at heading 0
    assert last.x_m > start.x_m  # a right yaw (r > 0) turns towards +x
    assert sim.result.manual_controls >= 10


def test_vehicle_sim_runs_the_closed_loop_in_one_command(tmp_path: Path) -> None:
    src = str(Path(__file__).resolve().parents[2] / "src")
    env = dict(os.environ, PYTHONPATH=src + os.pathsep + os.environ.get("PYTHONPATH", ""))
    out = tmp_path / "out"
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "pipetrack",
            "vehicle-sim",
            "--mavlink",
            "udpin:127.0.0.1:0",
            "--camera",
            "http://127.0.0.1:0/",
            "--scenario",
            "straight",
            "--follow",
            "--time-limit",
            "4",
            "--out",
            str(out),
        ],
        env=env,
        capture_output=True,
        text=True,
        timeout=240,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["follower_exit_code"] == 0
    assert summary["stop_reason"] == "time_limit"
    assert summary["distance_m"] > 0.3
    assert summary["manual_controls"] > 10
    assert summary["max_abs_drift_cm"] is not None
    assert (out / "closed_loop.png").stat().st_size > 0
    assert (out / "track.csv").read_text().startswith("t_s,x_m,y_m")
    records = (out / "follow.jsonl").read_text().splitlines()
    assert len(records) > 5
    assert "command" in json.loads(records[-1])


def test_closed_loop_result_to_dict_is_its_json_summary() -> None:
    # a straight run 3 cm off the pipe after a 1 s wait at the start (not moving, not counted)
    track = [TrackPoint(t_s=0.0, x_m=0.0, y_m=0.0, heading_deg=0.0, drift_cm=9.0, armed=False)]
    track += [
        TrackPoint(
            t_s=1.0 + k, x_m=0.5 * (k + 1), y_m=0.0, heading_deg=0.0, drift_cm=3.0, armed=True
        )
        for k in range(4)
    ]
    result = ClosedLoopResult("straight", track=track, stop_reason="end_of_pipe", tolerance_cm=8.0)
    d = result.to_dict()
    assert d == result.summary()
    assert json.loads(json.dumps(d)) == d
    assert d["max_abs_drift_cm"] == 3.0
    assert d["within_tolerance"] is True
    assert d["distance_m"] == 1.5  # from the first motion on: 0.5 -> 2.0 m
