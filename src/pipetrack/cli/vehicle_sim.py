"""``pipetrack vehicle-sim``: the simulator as an ArduSub vehicle on MAVLink, camera on HTTP.

See docs/vehicle.md (*The simulator behind MAVLink*) and docs/cli/vehicle-sim.md.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import urllib.parse
from pathlib import Path

import click

__all__ = ["vehicle_sim"]


def _camera_address(url: str) -> tuple[str, int]:
    from pipetrack.errors import ConfigError

    parts = urllib.parse.urlsplit(url)
    if parts.scheme != "http" or not parts.hostname:
        raise ConfigError(f"--camera: expected http://HOST:PORT/, got {url!r}")
    return parts.hostname, 80 if parts.port is None else parts.port


@click.command("vehicle-sim", context_settings={"help_option_names": ["-h", "--help"]})
@click.option(
    "--mavlink",
    "url",
    default="udpin:127.0.0.1:14550",
    show_default=True,
    metavar="URL",
    help="Where the mock autopilot listens (udpin:HOST:PORT; port 0 picks a free one).",
)
@click.option(
    "--scenario",
    "scenario_name",
    default="straight",
    show_default=True,
    help="A built-in scenario name or a scenario .toml file.",
)
@click.option(
    "--camera",
    "camera_url",
    default="http://127.0.0.1:8090/",
    show_default=True,
    metavar="URL",
    help="Where the MJPEG camera is served (http://HOST:PORT/; port 0 picks a free one).",
)
@click.option(
    "--fps",
    type=click.FloatRange(1.0, 30.0),
    default=10.0,
    show_default=True,
    help="Camera frame rate.",
)
@click.option(
    "--follow",
    "run_follow",
    is_flag=True,
    help="Also run `pipetrack follow` on the camera against the autopilot: the whole closed "
    "loop in one command.",
)
@click.option(
    "--gain",
    type=click.FloatRange(min=0, min_open=True),
    default=1.5,
    show_default=True,
    help="With --follow: the yaw gain (1.5 and --lookahead 3 were chosen on the built-in "
    "scenarios in closed loop; follow's own defaults are 1 and 1).",
)
@click.option(
    "--lookahead",
    "lookahead_steps",
    type=click.IntRange(1, 5),
    default=3,
    show_default=True,
    help="With --follow: set points averaged for the yaw.",
)
@click.option(
    "--low-confidence-limit",
    "low_confidence_limit_s",
    type=click.FloatRange(min=0),
    default=1.0,
    show_default=True,
    metavar="S",
    help="With --follow: low confidence this long counts as lost (inf: never).",
)
@click.option(
    "--fis",
    default=None,
    metavar="FILE|paper|paper_tuned|direct",
    help="With --follow: the steering fuzzy system.",
)
@click.option(
    "--time-limit",
    "time_limit_s",
    type=click.FloatRange(min=0, min_open=True),
    default=None,
    metavar="S",
    help="Longest run from the first arming (default: three times the envelope at cruise).",
)
@click.option(
    "--out",
    "out_dir",
    type=click.Path(file_okay=False, path_type=Path),
    default=Path("pipetrack-out", "vehicle-sim"),
    show_default=True,
    help="Output folder: path and drift figure, summary JSON, the track (CSV), the "
    "follower's records.",
)
@click.option("--no-plot", is_flag=True, help="No figure.")
@click.option("-q", "--quiet", is_flag=True, help="Nothing on stderr but errors.")
def vehicle_sim(
    url: str,
    scenario_name: str,
    camera_url: str,
    fps: float,
    run_follow: bool,
    gain: float,
    lookahead_steps: int,
    low_confidence_limit_s: float,
    fis: str | None,
    time_limit_s: float | None,
    out_dir: Path,
    no_plot: bool,
    quiet: bool,
) -> int:
    """Run a scenario as a simulated ArduSub vehicle behind MAVLink, its camera on HTTP.

    The mock autopilot (system 1, MAV_GCS_SYSID 255) moves the simulator's
    vehicle with the MANUAL_CONTROL it receives; the rendered camera is an
    MJPEG stream at --camera. Drive it with `pipetrack follow CAMERA_URL
    --mavlink udpout:HOST:PORT --arm`, or give --follow to start that here.
    The run ends at the pipe's or the envelope's end, or on Ctrl-C; then the
    path and drift figure and a summary are written to --out.

    Exit codes: 0 the run ended (and the follower, with --follow, exited 0);
    1 the follower failed; 2 bad arguments.
    """
    from pipetrack.cli.simulate import resolve_scenario
    from pipetrack.vehicle.simulated import SimulatedVehicle

    def say(text: str) -> None:
        if not quiet:
            click.echo(text, err=True)

    scenario = resolve_scenario(scenario_name)
    host, port = _camera_address(camera_url)
    out_dir.mkdir(parents=True, exist_ok=True)
    sim = SimulatedVehicle(
        scenario,
        mavlink=url,
        camera_host=host,
        camera_port=port,
        fps=fps,
        time_limit_s=time_limit_s,
    )
    follower: subprocess.Popen[bytes] | None = None
    follower_rc: int | None = None
    with sim:
        sim.start()
        mav_host = url.split(":")[1] if url.count(":") >= 2 else "127.0.0.1"
        say(
            f"pipetrack vehicle-sim: {scenario.name}: autopilot on udp "
            f"{mav_host}:{sim.mavlink_port} "
            f"(pipetrack follow ... --mavlink udpout:{mav_host}:{sim.mavlink_port}), camera on "
            f"{sim.camera.url}"
        )
        try:
            if run_follow:
                cam = scenario.camera
                command = [
                    sys.executable,
                    "-m",
                    "pipetrack",
                    "follow",
                    sim.camera.url,
                    "--mavlink",
                    f"udpout:{mav_host}:{sim.mavlink_port}",
                    "--arm",
                    "--gain",
                    str(gain),
                    "--lookahead",
                    str(lookahead_steps),
                    "--low-confidence-limit",
                    str(low_confidence_limit_s),
                    "--camera",
                    str(cam.height_m),
                    str(cam.pitch_deg),
                    str(cam.vfov_deg),
                    "--step-m",
                    str(scenario.vehicle.step_m),
                    "--pipe-diameter-m",
                    str(scenario.pipeline.diameter_m),
                    "-o",
                    str(out_dir / "follow.jsonl"),
                    "-q",
                ]
                if not scenario.perception.memory:
                    command.append("--no-memory")
                if fis is not None:
                    command += ["--fis", fis]
                follower = subprocess.Popen(command, env=dict(os.environ))
            while not sim.wait(0.2):
                if follower is not None and follower.poll() is not None:
                    sim.stop()  # the follower gave up: nothing drives the vehicle any more
        finally:
            sim.stop()
            sim.wait(5.0)
            if follower is not None:
                try:
                    follower_rc = follower.wait(timeout=60)
                except subprocess.TimeoutExpired:
                    follower.terminate()
                    follower_rc = follower.wait(timeout=30)
    result = sim.result
    summary = result.summary()
    summary["follower_exit_code"] = follower_rc
    (out_dir / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    with open(out_dir / "track.csv", "w", encoding="utf-8") as fh:
        fh.write("t_s,x_m,y_m,heading_deg,drift_cm,armed\n")
        for p in result.track:
            fh.write(
                f"{p.t_s:.4f},{p.x_m:.5f},{p.y_m:.5f},{p.heading_deg:.3f},"
                f"{p.drift_cm:.3f},{int(p.armed)}\n"
            )
    if not no_plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        from pipetrack.plots.vehicle import plot_closed_loop

        fig = plot_closed_loop(result, pipe_xy_m=sim.world.path.points_m)
        fig.savefig(out_dir / "closed_loop.png", dpi=110)
        plt.close(fig)
    say(
        f"pipetrack vehicle-sim: {scenario.name}: {summary['stop_reason']}; max |drift| "
        f"{summary['max_abs_drift_cm']} cm (tolerance {summary['tolerance_cm']:g} cm, "
        f"{'within' if summary['within_tolerance'] else 'OUTSIDE'}), "
        f"{summary['distance_m']} m in {summary['mission_time_s']} s; outputs in {out_dir}"
    )
    if follower_rc not in (None, 0):
        from pipetrack.errors import PipetrackRuntimeError

        raise PipetrackRuntimeError(f"vehicle-sim: the follower exited with {follower_rc}")
    return 0
