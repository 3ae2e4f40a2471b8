"""``pipetrack follow``: drive an ArduSub vehicle over MAVLink from the analysis of a source.

Heavy modules (NumPy, OpenCV, pymavlink, pipetrack.analysis, pipetrack.vehicle)
are imported inside the command so that ``pipetrack --help`` stays fast.
See docs/vehicle.md and docs/cli/follow.md.
"""

from __future__ import annotations

import sys
import time
from typing import TYPE_CHECKING

import click

from pipetrack.cli.analyze import (
    camera_options,
    method_option,
    video_codec_choice,
    video_codec_option,
    vision_option,
)

if TYPE_CHECKING:  # pragma: no cover
    from pipetrack.vehicle.follow import Follower, FollowStep

__all__ = ["follow"]


class _Status:
    """The live status line on stderr (a terminal only), redrawn at most 5 times a second."""

    def __init__(self, *, enabled: bool) -> None:
        self.enabled = enabled
        self._last_s = 0.0

    def show(self, step: FollowStep, follower: Follower) -> None:
        now = time.perf_counter()
        if not self.enabled or now - self._last_s < 0.2:
            return
        self._last_s = now
        sent = follower.streamer.last_sent
        cmd = sent.command if sent is not None else step.command
        stats = follower.streamer.stats
        vehicle = follower.vehicle
        line = (
            f"#{step.result.index} {step.result.status:<14} "
            f"set {_num(step.result.set_point):6.1f} "
            f"-> x {cmd.x:4d} r {cmd.r:+5d} z {cmd.z:3d} ({cmd.reason})  "
            f"{stats.rate_hz:4.1f} Hz  {'ARMED' if vehicle.armed else 'disarmed'} "
            f"{(vehicle.mode or '?').upper()}"
        )
        if follower.held:
            line += f"  HELD: {follower.held}"
        sys.stderr.write("\r\x1b[2K" + line[:160])
        sys.stderr.flush()

    def end(self) -> None:
        if self.enabled:
            sys.stderr.write("\n")
            sys.stderr.flush()


@click.command("follow", context_settings={"help_option_names": ["-h", "--help"]})
@click.argument("source", nargs=-1, required=True)
@click.option(
    "--mavlink",
    "url",
    required=True,
    metavar="URL",
    help="pymavlink connection: udpout:127.0.0.1:14550, tcp:127.0.0.1:5777 (BlueOS), "
    "a serial device, ...",
)
@click.option("--arm", is_flag=True, help="Arm the vehicle at the start (and disarm at the end).")
@click.option(
    "--mode",
    type=click.Choice(["alt_hold", "manual", "surftrak"]),
    default="alt_hold",
    show_default=True,
    help="Flight mode to set (ALT_HOLD holds depth).",
)
@click.option(
    "--rate-hz",
    type=click.FloatRange(1.0, 50.0),
    default=10.0,
    show_default=True,
    help="MANUAL_CONTROL rate.",
)
@click.option(
    "--forward",
    type=click.IntRange(0, 1000),
    default=500,
    show_default=True,
    help="Forward stick x while the pipe is tracked (0..1000).",
)
@click.option(
    "--gain",
    type=click.FloatRange(min=0, min_open=True),
    default=1.0,
    show_default=True,
    help="Yaw gain: r = gain x (set point - 90) / 90 x 1000.",
)
@click.option(
    "--lookahead",
    "lookahead_steps",
    type=click.IntRange(1, 5),
    default=1,
    show_default=True,
    help="Set points averaged for the yaw (1: the current step's).",
)
@click.option(
    "--low-confidence-limit",
    "low_confidence_limit_s",
    type=click.FloatRange(min=0),
    default=1.0,
    show_default=True,
    metavar="S",
    help="Perception's low_confidence for longer than S seconds counts as a lost pipe "
    "(neutral); inf for no limit.",
)
@click.option(
    "-o",
    "--output",
    type=click.Path(dir_okay=False, allow_dash=True),
    help="JSON Lines records: analyze's, plus the command sent ('-' for stdout).",
)
@click.option(
    "--annotate",
    type=click.Path(allow_dash=False),
    help="Annotated frames: a folder or a video (as for analyze).",
)
@video_codec_option
@click.option(
    "--duration",
    "duration_s",
    type=click.FloatRange(min=0, min_open=True),
    default=None,
    metavar="S",
    help="Stop after S seconds (wall clock).",
)
@click.option(
    "--require-gcs",
    is_flag=True,
    help="Drive only while a topside heartbeat (another GCS) is seen; neutral otherwise.",
)
@click.option(
    "--vehicle-timeout",
    "vehicle_timeout_s",
    type=click.FloatRange(min=0, min_open=True),
    default=3.0,
    show_default=True,
    metavar="S",
    help="Stop (exit 1) when the vehicle's heartbeat is missing this long.",
)
@click.option(
    "--stale",
    "stale_s",
    type=click.FloatRange(min=0, min_open=True),
    default=1.0,
    show_default=True,
    metavar="S",
    help="A command older than S seconds (from its frame's capture) becomes neutral.",
)
@click.option(
    "--system-id",
    "target_system",
    type=click.IntRange(1, 255),
    default=1,
    show_default=True,
    help="The vehicle's MAVLink system id (MAV_SYSID).",
)
@click.option(
    "--fis",
    default=None,
    metavar="FILE|paper|paper_tuned|direct",
    help="Steering fuzzy system; default: the shipped paper_tuned.fis.",
)
@camera_options
@method_option
@vision_option
@click.option(
    "--no-memory",
    is_flag=True,
    help="Treat every frame on its own (no tracking region or band smoothing).",
)
@click.option(
    "--fps",
    type=click.FloatRange(min=0, min_open=True),
    default=None,
    help="Frame rate of image sequences (default 1) or of a video stating none.",
)
@click.option("-q", "--quiet", is_flag=True, help="No status line and no report on stderr.")
def follow(
    source: tuple[str, ...],
    url: str,
    arm: bool,
    mode: str,
    rate_hz: float,
    forward: int,
    gain: float,
    lookahead_steps: int,
    low_confidence_limit_s: float,
    output: str | None,
    annotate: str | None,
    video_codec: str | None,
    duration_s: float | None,
    require_gcs: bool,
    vehicle_timeout_s: float,
    stale_s: float,
    target_system: int,
    fis: str | None,
    camera: tuple[float, float, float] | None,
    step_m: float,
    pipe_diameter_m: float,
    method: str | None,
    vision_file: str | None,
    vision_set: tuple[str, ...],
    no_memory: bool,
    fps: float | None,
    quiet: bool,
) -> int:
    """Follow the pipe in SOURCE with an ArduSub vehicle: MANUAL_CONTROL over MAVLink.

    SOURCE is anything `pipetrack analyze` reads (a video file is paced at
    its own frame rate, as a camera would be). The start-up sends a
    heartbeat as system 255 / component 191, waits for the vehicle's,
    checks its system id and MAV_GCS_SYSID, reads its failsafe parameters
    and sets the mode; --arm arms it.

    Exit codes: 0 the run ended (end of the source, --duration, Ctrl-C or
    SIGTERM: neutral sent, disarmed if it armed); 1 the vehicle went silent
    or never answered; 2 bad arguments, an unreadable source, or a vehicle
    that cannot be driven as asked (wrong system id, MAV_GCS_SYSID not 255,
    mode or arming refused).
    """
    from pipetrack.cli.analyze import (
        _check_distinct_outputs,
        _check_not_overwriting,
        _debug_requested,
        _quiet_opencv,
        _segments,
        _vision_options,
    )

    with _quiet_opencv(enabled=not _debug_requested()):
        from pipetrack.analysis import ResultWriter, stop_on_signals
        from pipetrack.analysis import analyze as run_analysis
        from pipetrack.io.writers import JsonlWriter
        from pipetrack.vehicle import CommandMapping, Vehicle
        from pipetrack.vehicle.follow import Follower, FollowOptions

        options = FollowOptions(
            mode=mode,
            arm=arm,
            rate_hz=rate_hz,
            mapping=CommandMapping(
                gain=gain,
                forward=forward,
                lookahead_steps=lookahead_steps,
                low_confidence_limit_s=low_confidence_limit_s,
            ),
            stale_s=stale_s,
            vehicle_timeout_s=vehicle_timeout_s,
            require_gcs=require_gcs,
        )
        _check_distinct_outputs({"--output": output, "--annotate": annotate})
        codec = video_codec_choice(video_codec, annotate)
        spec: str | list[str] = source[0] if len(source) == 1 else list(source)
        segments = _segments(camera, step_m=step_m, pipe_diameter_m=pipe_diameter_m)
        run = run_analysis(
            spec,
            fis=fis,
            segments=segments,
            vision=_vision_options(vision_file, method, vision_set),
            memory=not no_memory,
            realtime=True,
            duration_s=duration_s,
            fps=fps,
            decode="color" if annotate is not None else "auto",
        )
        try:
            _check_not_overwriting(run.source, {"--output": output, "--annotate": annotate})
            vehicle = Vehicle(url, target_system=target_system)
        except BaseException:
            run.close()
            raise
        follower = Follower(run, vehicle, options=options)

        def say(text: str) -> None:
            if not quiet:
                click.echo(text, err=True)

        records: JsonlWriter | None = None
        images: ResultWriter | None = None
        status = _Status(enabled=not quiet and sys.stderr.isatty() and output != "-")
        with follower:
            info = follower.start()
            p = info.params
            say(
                f"pipetrack follow: vehicle {info.system}/{info.component} (ArduSub) on {url}; "
                f"mode {mode.upper()}{', armed' if arm else ', not armed (--arm to arm)'}; "
                f"failsafes: pilot input {_fs(p, 'FS_PILOT_INPUT')} after "
                f"{p.get('FS_PILOT_TIMEOUT', float('nan')):g} s, GCS {_fs(p, 'FS_GCS_ENABLE')} "
                f"after {p.get('FS_GCS_TIMEOUT', float('nan')):g} s; MAV_GCS_SYSID "
                f"{int(p['MAV_GCS_SYSID'])}"
            )
            if output is not None:
                records = JsonlWriter(output)
            if annotate is not None:
                images = ResultWriter(
                    annotate=annotate,
                    video_codec=codec,  # type: ignore[arg-type]  # click.Choice checked it
                    fps=run.source.fps or fps or 25.0,
                    frame_size_hw=run.source.frame_size,
                )
            with stop_on_signals(run, ignore_after_stop=True):
                try:
                    for step in follower.steps():
                        if records is not None:
                            records.write(step.to_dict())
                        if images is not None:
                            images.write(step.result)
                        status.show(step, follower)
                finally:
                    status.end()
                    follower.stop_safely()
                    if records is not None:
                        records.close()
                    if images is not None:
                        images.close()
        stats = follower.streamer.stats
        lat = sorted(stats.latencies_s)
        median_ms = 1e3 * lat[len(lat) // 2] if lat else float("nan")
        say(
            f"pipetrack follow: stopped by {run.summary.stopped_by}; {run.records} frames, "
            f"{stats.sent} commands at {stats.rate_hz:.1f} Hz (longest gap "
            f"{1e3 * stats.max_gap_s:.0f} ms), capture to command median {median_ms:.0f} ms"
            + ("; disarmed" if follower.armed_by_us else "")
        )
    return 0


def _num(value: float | None) -> float:
    return float("nan") if value is None else value


_FS_ACTIONS = {0: "disabled", 1: "warns", 2: "disarms", 3: "holds depth", 4: "surfaces"}


def _fs(params: dict[str, float], name: str) -> str:
    value = params.get(name)
    return "?" if value is None else _FS_ACTIONS.get(int(value), f"action {int(value)}")
