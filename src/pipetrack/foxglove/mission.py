"""A simulated mission (``pipetrack simulate --mcap``) to MCAP: :func:`write_mission_mcap`."""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from pipetrack.foxglove.overlay import overlay_annotations
from pipetrack.foxglove.results import diagnostic_level
from pipetrack.foxglove.writer import McapWriter

if TYPE_CHECKING:  # pragma: no cover
    from pipetrack.sim import MissionResult

__all__ = ["MISSION_TOPICS", "enu_yaw_rad", "write_mission_mcap"]

#: The simulator's own channels (besides :data:`pipetrack.foxglove.TOPICS`).
MISSION_TOPICS = {"vehicle_path": "/sim/vehicle_path", "pipe_path": "/sim/pipe_path"}


def enu_yaw_rad(heading_deg: float) -> float:
    """The simulator's heading (clockwise from the envelope's +y, north) as a REP 103 yaw.

    The world frame ``map`` is ENU (x east = the simulator's x, y north =
    its y), so the yaw is counter-clockwise from x: ``90 deg - heading``.
    """
    return math.radians(90.0 - heading_deg)


def write_mission_mcap(
    result: MissionResult, path: str | os.PathLike[str], **writer_options: Any
) -> Path:
    """Write a mission: camera, overlay, planned paths, status, vehicle and pipe paths.

    Parameters
    ----------
    result
        The mission (:func:`pipetrack.sim.run_mission`); camera images and
        overlays are written when it was run with ``record_images=True``.
    path
        The ``.mcap`` file.
    **writer_options
        Passed to :class:`~pipetrack.foxglove.McapWriter`.

    Returns
    -------
    pathlib.Path
        The file written.

    Notes
    -----
    Times are the mission clock (seconds from the start). The pipe's path
    is written once at time 0 (``/sim/pipe_path``, frame ``map``); the
    vehicle's path so far after every step (``/sim/vehicle_path``) with a
    ``map`` -> ``base_link`` transform (``/tf``); every image its camera
    frame, overlay, planned path (``base_link``), status JSON and a
    diagnostics status with the render, perceive and decide times.
    """
    from pipetrack.sim.pipeline import make_path

    spec = result.spec
    pipe = make_path(
        spec.pipeline.points_m, shape=spec.pipeline.shape, gaps_m=spec.pipeline.gaps_m
    )
    pts = np.asarray(pipe.points_m, dtype=np.float64)
    tangent = np.gradient(pts, axis=0)
    pipe_poses = np.column_stack([pts, np.arctan2(tangent[:, 1], tangent[:, 0])])
    start_x, start_y = (float(v) for v in spec.vehicle.start_m)
    start_yaw = enu_yaw_rad(float(spec.vehicle.heading_deg))
    step_m = float(spec.vehicle.step_m)
    events: list[tuple[float, int, Any]] = [(float(im.timestamp_s), 0, im) for im in result.images]
    events += [(float(s.t_s), 1, s) for s in result.steps]
    events.sort(key=lambda e: (e[0], e[1]))
    trail = [(start_x, start_y, start_yaw)]
    with McapWriter(path, **writer_options) as w:
        w.write_path(MISSION_TOPICS["pipe_path"], 0.0, pipe_poses)
        w.write_transform(0.0, start_x, start_y, start_yaw)
        w.write_path(MISSION_TOPICS["vehicle_path"], 0.0, trail)
        for t_s, kind, item in events:
            if kind == 1:
                yaw = enu_yaw_rad(item.heading_deg)
                trail.append((item.x_m, item.y_m, yaw))
                w.write_transform(t_s, item.x_m, item.y_m, yaw)
                w.write_path(MISSION_TOPICS["vehicle_path"], t_s, trail)
                continue
            _write_image(w, item, t_s, step_m=step_m)
        out = w.path
    return out


def _write_image(w: McapWriter, im: Any, t_s: float, *, step_m: float) -> None:
    """One captured image's messages."""
    if im.image is not None:
        w.write_image(t_s, im.image)
    perception = im.perception_result
    if im.image is not None and perception is not None and hasattr(perception, "segment_edges"):
        shapes, labels = overlay_annotations(
            perception,
            set_points=list(im.set_points),
            caption=f"image {im.index} set {im.set_points[0]:.1f} {im.mode}",
        )
        w.write_annotations(t_s, shapes=shapes, labels=labels)
    w.write_planned_path(t_s, im.set_points, step_m=step_m)
    w.write_status(
        t_s,
        {
            "image": im.index,
            "steps_before": im.steps_before,
            "x_m": im.x_m,
            "y_m": im.y_m,
            "heading_deg": im.heading_deg,
            "status": im.status,
            "reason": im.decision_reason,
            "mode": im.mode,
            "lost": im.lost,
            "set_points": list(im.set_points),
            "timings_ms": {
                "render": im.timings_ms["decode"],
                "perceive": im.timings_ms["perception"],
                "decide": im.timings_ms["decision"],
            },
        },
    )
    w.write_diagnostics(
        t_s,
        level=diagnostic_level(im.status),
        message=im.decision_reason or im.status,
        values={
            "status": im.status,
            "mode": im.mode,
            "set_point": float(im.set_points[0]),
            "render_ms": float(im.timings_ms["decode"]),
            "perceive_ms": float(im.timings_ms["perception"]),
            "decide_ms": float(im.timings_ms["decision"]),
        },
    )
