"""The pinhole camera: intrinsics, pose, projection and the ground homography.

Frames
------
World: ``x`` across the envelope, ``y`` along it, ``z`` up, metres; the
seabed is ``z = 0``. The vehicle at heading ``psi`` (0 = +y, positive turns
right) has forward ``f = (sin psi, cos psi, 0)`` and right ``r = (cos psi,
-sin psi, 0)``. The camera sits ``height_m`` above the vehicle's position,
its optical axis pitched ``pitch_deg`` below the horizontal.

Camera coordinates follow OpenCV: ``x_c`` to the right of the image,
``y_c`` down the image, ``z_c`` along the optical axis::

    z_c = cos(pitch) f - sin(pitch) up
    y_c = -sin(pitch) f - cos(pitch) up
    x_c = r

Pixels: ``u = fx x_c / z_c + cx``, ``v = fy y_c / z_c + cy`` with the
principal point at the image centre, ``cx = (W - 1) / 2``, ``cy = (H - 1) /
2`` (integer pixel coordinates are pixel centres, OpenCV's convention), and
square pixels ``fx = fy = (H / 2) / tan(vfov / 2)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from pipetrack.sim.scenario import CameraSpec

__all__ = [
    "CameraModel",
    "GroundRays",
    "camera_axes",
    "ground_homography",
    "ground_point_of_pixel",
    "ground_rays",
    "project",
    "world_to_camera",
]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class CameraModel:
    """Pinhole intrinsics and the mounting of the camera on the vehicle.

    Attributes
    ----------
    width_px, height_px
        Image size.
    fx, fy, cx, cy
        Intrinsics in pixels (OpenCV convention).
    height_m
        Height of the optical centre above the seabed.
    pitch_deg
        Downward tilt of the optical axis.
    """

    width_px: int
    height_px: int
    fx: float
    fy: float
    cx: float
    cy: float
    height_m: float
    pitch_deg: float

    @classmethod
    def from_spec(cls, spec: CameraSpec) -> CameraModel:
        """Build from a scenario's camera section."""
        f = (spec.height_px / 2) / np.tan(np.radians(spec.vfov_deg) / 2)
        return cls(
            width_px=spec.width_px,
            height_px=spec.height_px,
            fx=float(f),
            fy=float(f),
            cx=(spec.width_px - 1) / 2,
            cy=(spec.height_px - 1) / 2,
            height_m=spec.height_m,
            pitch_deg=spec.pitch_deg,
        )

    @property
    def intrinsics(self) -> FloatArray:
        """3x3 intrinsic matrix ``K``."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def hfov_deg(self) -> float:
        """Horizontal field of view."""
        return float(np.degrees(2 * np.arctan((self.width_px / 2) / self.fx)))

    def ground_half_width_m(self, distance_m: float) -> float:
        """Half the width of seabed the image spans at a forward ground distance.

        A seabed line across the view, ``distance_m`` ahead of the vehicle,
        lies at depth ``z = d cos(pitch) + h sin(pitch)`` along the optical
        axis, so the image's half-width covers ``z (W / 2) / fx`` metres of it.
        Across such a line, image column and lateral ground offset are
        proportional (a pinhole looking at a plane).
        """
        pitch = np.radians(self.pitch_deg)
        depth = distance_m * np.cos(pitch) + self.height_m * np.sin(pitch)
        return float(depth * (self.width_px / 2) / self.fx)

    def ground_distance_of_row(self, row_px: float | FloatArray) -> FloatArray:
        """Ground distance ahead of the vehicle seen by an image row (centre column).

        Rows at or above the horizon give ``inf``.
        """
        v = np.asarray(row_px, dtype=np.float64)
        ang = np.radians(self.pitch_deg) + np.arctan((v - self.cy) / self.fy)
        with np.errstate(divide="ignore"):
            out: FloatArray = np.where(ang > 1e-9, self.height_m / np.tan(ang), np.inf)
        return out


def camera_axes(heading_deg: float, pitch_deg: float) -> tuple[FloatArray, FloatArray, FloatArray]:
    """World directions of the camera's x (right), y (down) and z (optical) axes."""
    psi, p = np.radians(heading_deg), np.radians(pitch_deg)
    f = np.array([np.sin(psi), np.cos(psi), 0.0])
    r = np.array([np.cos(psi), -np.sin(psi), 0.0])
    up = np.array([0.0, 0.0, 1.0])
    zc = np.cos(p) * f - np.sin(p) * up
    yc = -np.sin(p) * f - np.cos(p) * up
    return r, yc, zc


def world_to_camera(
    points_m: FloatArray, *, x_m: float, y_m: float, heading_deg: float, camera: CameraModel
) -> FloatArray:
    """Camera coordinates of world points ``(..., 3)``.

    Parameters
    ----------
    points_m
        World points ``(..., 3)``, metres (z up from the seabed).
    x_m, y_m, heading_deg
        The vehicle's pose (the camera is above it at ``camera.height_m``).
    camera
        The camera model (its pitch and height).

    Returns
    -------
    numpy.ndarray
        The points in camera axes ``(..., 3)``: x right, y down, z forward.
    """
    xc, yc, zc = camera_axes(heading_deg, camera.pitch_deg)
    rot = np.stack([xc, yc, zc])  # rows: camera axes in world coordinates
    centre = np.array([x_m, y_m, camera.height_m])
    out: FloatArray = (np.asarray(points_m, dtype=np.float64) - centre) @ rot.T
    return out


def project(points_cam: FloatArray, camera: CameraModel) -> FloatArray:
    """Pixel coordinates ``(..., 2)`` as OpenCV ``(u, v)`` = (col, row) of camera points.

    Parameters
    ----------
    points_cam
        Points in camera axes ``(..., 3)`` (:func:`world_to_camera`), in
        front of the camera (z > 0).
    camera
        The pinhole model (focal lengths and principal point, pixels).

    Returns
    -------
    numpy.ndarray
        ``(..., 2)`` pixel coordinates.
    """
    p = np.asarray(points_cam, dtype=np.float64)
    z = p[..., 2]
    out = np.empty((*p.shape[:-1], 2), dtype=np.float64)
    out[..., 0] = camera.fx * p[..., 0] / z + camera.cx
    out[..., 1] = camera.fy * p[..., 1] / z + camera.cy
    return out


def ground_homography(
    texel_to_world: FloatArray,
    *,
    x_m: float,
    y_m: float,
    heading_deg: float,
    camera: CameraModel,
) -> FloatArray:
    """Homography from texture texels ``(col, row, 1)`` to image pixels ``(u, v, 1)``.

    Parameters
    ----------
    texel_to_world
        3x3 affine from texel coordinates to world ``(x, y, 1)`` on ``z = 0``.
    x_m, y_m, heading_deg
        The vehicle's pose.
    camera
        The camera.

    Returns
    -------
    ndarray
        3x3, for ``cv2.warpPerspective(texture, H, (W, H))``.
    """
    xc, yc, zc = camera_axes(heading_deg, camera.pitch_deg)
    centre = np.array([x_m, y_m, camera.height_m])
    m = np.array(
        [
            [xc[0], xc[1], -centre @ xc],
            [yc[0], yc[1], -centre @ yc],
            [zc[0], zc[1], -centre @ zc],
        ]
    )
    out: FloatArray = camera.intrinsics @ m @ texel_to_world
    return out


@dataclass(frozen=True, eq=False)
class GroundRays:
    """Per-pixel geometry of the rays to the seabed (independent of the pose).

    Attributes
    ----------
    range_m
        ``(H, W)`` distance from the camera to the seabed along each ray
        (``inf`` for rays at or above the horizon).
    off_axis_rad
        ``(H, W)`` angle between each ray and the optical axis.
    cos_incidence
        ``(H, W)`` cosine between the seabed normal and the ray back to the
        camera (where the lamp is).
    hits
        ``(H, W)`` bool, the ray meets the seabed.
    """

    range_m: FloatArray
    off_axis_rad: FloatArray
    cos_incidence: FloatArray
    hits: NDArray[np.bool_]


def ground_rays(camera: CameraModel) -> GroundRays:
    """Ray-plane intersection for every pixel (the vehicle is level, so this is fixed)."""
    u = np.arange(camera.width_px, dtype=np.float64)
    v = np.arange(camera.height_px, dtype=np.float64)
    x = ((u - camera.cx) / camera.fx)[None, :]
    y = ((v - camera.cy) / camera.fy)[:, None]
    p = np.radians(camera.pitch_deg)
    dz = -y * np.cos(p) - np.sin(p) + 0.0 * x
    norm = np.sqrt(x**2 + y**2 + 1.0)
    hits = dz < -1e-9
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(hits, camera.height_m / -dz, np.inf)
        rng = t * norm
        cos_inc = np.where(hits, -dz / norm, 0.0)
    off_axis = np.arccos(1.0 / norm)
    return GroundRays(range_m=rng, off_axis_rad=off_axis, cos_incidence=cos_inc, hits=hits)


def ground_point_of_pixel(camera: CameraModel, u_px: float, v_px: float) -> FloatArray | None:
    """Where a pixel's ray meets the seabed, in the vehicle frame ``(right_m, forward_m)``.

    Returns ``None`` for rays at or above the horizon.
    """
    x = (u_px - camera.cx) / camera.fx
    y = (v_px - camera.cy) / camera.fy
    p = np.radians(camera.pitch_deg)
    dz = -y * np.cos(p) - np.sin(p)
    if dz >= -1e-9:
        return None
    t = camera.height_m / -dz
    forward = t * (-y * np.sin(p) + np.cos(p))
    return np.array([t * x, forward])
