"""Mission videos: the camera view with the perception overlay beside a top-down map.

One video frame per step: on the left the image that drove the step with
the perception overlay (segment grid, pipeline mask, set points); on the
right a map of the envelope with the pipeline, the +-tolerance band, the
path so far, the vehicle and the patch of seabed its camera sees. Drawn
with OpenCV only; written as mp4 (``mp4v``) with ``cv2.VideoWriter``.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
from numpy.typing import NDArray

from pipetrack import _checks
from pipetrack.errors import ConfigError, PipetrackRuntimeError
from pipetrack.sim.camera import CameraModel, ground_point_of_pixel
from pipetrack.sim.pipeline import make_path
from pipetrack.sim.records import ImageRecord, step_caption
from pipetrack.sim.result import STOP_REASONS, MissionResult

__all__ = ["draw_map", "frame_caption", "mission_frames", "write_video"]

_BG = (40, 34, 30)
_PIPE = (90, 200, 90)
_BAND = (60, 110, 60)
_PATH = (235, 160, 60)
_BAD = (60, 60, 230)
_CAM = (80, 200, 230)


def _footprint(camera: CameraModel) -> NDArray[np.float64]:
    """Corners of the seabed patch the camera sees, vehicle frame (right, forward)."""
    w, h = camera.width_px - 1, camera.height_px - 1
    pts = []
    for u, v in ((0, h), (w, h), (w, 0), (0, 0)):
        g = ground_point_of_pixel(camera, u, v)
        if g is None:  # above the horizon: clip at 3 m ahead
            g = ground_point_of_pixel(camera, u, camera.cy + 0.05 * camera.fy)
            g = np.array([0.0, 3.0]) if g is None else g
        pts.append(g)
    return np.array(pts)


def draw_map(
    result: MissionResult, *, upto_step: int, height_px: int, margin_px: int = 14
) -> NDArray[np.uint8]:
    """Top-down map of a mission after ``upto_step`` steps (BGR uint8).

    Parameters
    ----------
    result
        The mission.
    upto_step
        Steps drawn (0 = only the start).
    height_px
        Map height; the width follows the envelope's aspect.
    margin_px
        Border around the envelope.

    Returns
    -------
    ndarray
    """
    spec = result.spec
    env = spec.envelope
    scale = (height_px - 2 * margin_px) / env.length_m
    width_px = round(env.width_m * scale) + 2 * margin_px
    img = np.full((height_px, width_px, 3), _BG, np.uint8)

    def to_px(xy: NDArray[np.float64]) -> NDArray[np.int32]:
        p = np.empty_like(xy)
        p[..., 0] = margin_px + xy[..., 0] * scale
        p[..., 1] = height_px - margin_px - xy[..., 1] * scale
        out: NDArray[np.int32] = np.round(p * 16).astype(np.int32)
        return out

    corners = np.array([[0, 0], [env.width_m, 0], [env.width_m, env.length_m], [0, env.length_m]])
    cv2.polylines(img, [to_px(corners)], True, (150, 150, 150), 1, cv2.LINE_AA, 4)
    path = make_path(
        spec.pipeline.points_m, shape=spec.pipeline.shape, gaps_m=spec.pipeline.gaps_m
    )
    band = max(1, round(2 * env.tolerance_cm / 100 * scale))
    pts = to_px(path.points_m)
    cv2.polylines(img, [pts], False, _BAND, band, cv2.LINE_AA, 4)
    buried = path.is_buried(path.s_m)
    thick = max(2, round(spec.pipeline.diameter_m * scale))
    cuts = np.flatnonzero(np.diff(buried.astype(np.int8)) != 0) + 1
    for run, hidden in zip(np.split(pts, cuts), np.split(buried, cuts), strict=True):
        if not hidden[0] and len(run) > 1:
            cv2.polylines(img, [run], False, _PIPE, thick, cv2.LINE_AA, 4)
    steps = result.steps[:upto_step]
    start = np.array(spec.vehicle.start_m, dtype=np.float64)
    trail = np.vstack([start[None], np.array([[s.x_m, s.y_m] for s in steps]).reshape(-1, 2)])
    cv2.polylines(img, [to_px(trail)], False, _PATH, 2, cv2.LINE_AA, 4)
    for s in steps:
        c = to_px(np.array([s.x_m, s.y_m]))
        cv2.circle(
            img,
            (int(c[0]), int(c[1])),
            3 * 16,
            _PATH if s.within_tolerance else _BAD,
            -1,
            cv2.LINE_AA,
            4,
        )
    # vehicle and camera footprint
    if steps:
        x, y, hd = steps[-1].x_m, steps[-1].y_m, steps[-1].heading_deg
    else:
        x, y, hd = float(start[0]), float(start[1]), spec.vehicle.heading_deg
    psi = np.radians(hd)
    fwd = np.array([np.sin(psi), np.cos(psi)])
    right = np.array([np.cos(psi), -np.sin(psi)])
    camera = CameraModel.from_spec(spec.camera)
    fp = _footprint(camera)
    patch = np.array([x, y]) + fp[:, :1] * right + fp[:, 1:] * fwd
    cv2.polylines(img, [to_px(patch)], True, _CAM, 1, cv2.LINE_AA, 4)
    tri = np.array([x, y]) + np.array(
        [0.09 * fwd, -0.05 * fwd + 0.05 * right, -0.05 * fwd - 0.05 * right]
    )
    cv2.fillConvexPoly(img, to_px(tri), (255, 255, 255), cv2.LINE_AA, 4)
    return img


def _camera_panel(rec: ImageRecord | None, shape: tuple[int, int]) -> NDArray[np.uint8]:
    h, w = shape
    if rec is None or rec.image is None:
        return np.zeros((h, w, 3), np.uint8)
    if rec.perception_result is not None and hasattr(rec.perception_result, "overlay"):
        panel: NDArray[np.uint8] = rec.perception_result.overlay(
            rec.image, set_points=np.asarray(rec.set_points)
        )
    else:
        panel = rec.image.copy()
    if panel.shape[:2] != (h, w):
        panel = np.asarray(cv2.resize(panel, (w, h), interpolation=cv2.INTER_AREA), np.uint8)
    return panel


def frame_caption(result: MissionResult, k: int) -> str:
    """The caption of video frame ``k`` (0 = the start, ``k`` = after step ``k``).

    Parameters
    ----------
    result
        The mission.
    k
        Steps done.

    Returns
    -------
    str
        Scenario, step, the step's error (:func:`pipetrack.sim.records.step_caption`)
        and mode; the last frame adds why the mission ended.
    """
    label = f"{result.scenario}  step {k}/{len(result.steps)}"
    if k > 0:
        s = result.steps[k - 1]
        label += f"  {step_caption(s)}  {s.mode}"
    if k == len(result.steps) and k > 0:
        label += f"  ({STOP_REASONS.get(result.stop_reason, result.stop_reason)})"
    return label


def mission_frames(result: MissionResult, *, height_px: int = 480) -> list[NDArray[np.uint8]]:
    """The video frames of a mission recorded with ``record_images=True``.

    Parameters
    ----------
    result
        The mission.
    height_px
        Frame height (the camera panel is scaled to it).

    Returns
    -------
    list of ndarray
        One BGR frame per step, plus one for the start.
    """
    if not result.images or result.images[0].image is None:
        raise ConfigError(
            "result: no recorded images; run the mission with run_mission(..., record_images=True)"
        )
    h0, w0 = result.images[0].image.shape[:2]
    cam_w = round(w0 * height_px / h0)
    by_index = {im.index: im for im in result.images}
    frames = []
    for k in range(len(result.steps) + 1):
        rec = by_index.get(result.steps[k - 1].image) if k > 0 else result.images[0]
        left = _camera_panel(rec, (height_px, cam_w))
        right = draw_map(result, upto_step=k, height_px=height_px)
        frame = np.hstack([left, right])
        label = frame_caption(result, k)
        cv2.putText(
            frame,
            label,
            (8, height_px - 10),
            cv2.FONT_HERSHEY_SIMPLEX,
            0.5,
            (255, 255, 255),
            1,
            cv2.LINE_AA,
        )
        frames.append(frame)
    # even frame sizes for the codec
    hh, ww = frames[0].shape[:2]
    if hh % 2 or ww % 2:
        frames = [f[: hh - hh % 2, : ww - ww % 2] for f in frames]
    return frames


def write_video(
    result: MissionResult, path: str | Path, *, fps: float = 4.0, height_px: int = 480
) -> Path:
    """Write the mission video (mp4, ``mp4v`` codec).

    Parameters
    ----------
    result
        A mission run with ``record_images=True``.
    path
        Output ``.mp4`` file.
    fps
        Frames (steps) per second.
    height_px
        Frame height.

    Returns
    -------
    Path
        The file written.

    Raises
    ------
    ConfigError
        No recorded images, or a bad fps.
    PipetrackRuntimeError
        OpenCV cannot open the video writer.
    """
    _checks.number("fps", fps, low=0, low_open=True)
    frames = mission_frames(result, height_px=height_px)
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    h, w = frames[0].shape[:2]
    writer = cv2.VideoWriter(str(out), cv2.VideoWriter.fourcc(*"mp4v"), float(fps), (w, h))
    if not writer.isOpened():
        raise PipetrackRuntimeError(f"{out}: OpenCV cannot open an mp4v video writer")
    try:
        for f in frames:
            writer.write(f)
    finally:
        writer.release()
    return out
