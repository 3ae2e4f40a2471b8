"""Perspective rendering of the world from a vehicle pose.

Per frame:

1. the seabed texture is warped into the image with the ground-plane
   homography (``cv2.warpPerspective``; at half size and upsampled when the
   texels are coarser than twice the nearest pixels) and shaded with the precomputed
   per-pixel maps: ``I = J * gain + bias`` (attenuation, lamp, ambient light,
   backscatter, vignetting, exposure; see :mod:`pipetrack.sim.water`);
2. each pipe's tube mesh is projected with the pinhole model, back faces
   are culled, and the facets are filled far to near with
   ``cv2.fillConvexPoly`` (the painter's algorithm gives occlusion), each
   Lambertian-shaded under the ambient light and the lamp and put through
   the water model at its own range; buried parts are not drawn;
3. objects above the seabed (divers, fish, ropes; :mod:`pipetrack.sim.objects`):
   each ellipsoid part's projected silhouette, shaded like the facets and
   through the water at its own range, sorted with the pipe facets far to
   near; nothing is drawn (and nothing changes) without objects;
4. marine snow: specks between the camera and the scene, lit by the lamp
   and attenuated with their own range;
5. optional Gaussian blur (forward scatter), then Poisson-Gaussian sensor
   noise ``sigma^2 = g * shot_noise * I + (g * read_noise_dn)^2``.

All randomness is seeded by ``(world.seed, frame_index)``.
"""

from __future__ import annotations

from typing import Literal, overload

import cv2
import numpy as np
from numpy.typing import NDArray

from pipetrack import _checks
from pipetrack.sim.camera import camera_axes, ground_homography, project
from pipetrack.sim.objects import SHADE_COS_LAMP, SHADE_NZ, object_polygons
from pipetrack.sim.scenario import Scenario
from pipetrack.sim.vehicle import Pose
from pipetrack.sim.water import lamp_irradiance
from pipetrack.sim.world import _NOISE_PAD_PX, PipeMesh, World

__all__ = ["as_pose", "render_frame"]

FloatArray = NDArray[np.float64]


def as_pose(pose: Pose | tuple[float, float, float] | list[float]) -> Pose:
    """Accept a :class:`Pose` or ``(x_m, y_m, heading_deg)``."""
    if isinstance(pose, Pose):
        return pose
    vals = list(pose)
    if len(vals) != 3:
        _checks.fail("pose", "(x_m, y_m, heading_deg)", pose)
    return Pose(float(vals[0]), float(vals[1]), float(vals[2]))


def _pipe_facets(
    world: World, mesh: PipeMesh, pose: Pose
) -> tuple[NDArray[np.int32], FloatArray, FloatArray] | None:
    """Projected facets of one pipe: polygons (k, 4, 2) fixed-point, colours (k, 3), ranges."""
    cam = world.camera
    xc, yc, zc = camera_axes(pose.heading_deg, cam.pitch_deg)
    rot = np.stack([xc, yc, zc])
    origin = np.array([pose.x_m, pose.y_m, cam.height_m])
    c_cam = (mesh.centres_m - origin) @ rot.T
    z = c_cam[:, 2]
    tan_h = (cam.width_px / 2) / cam.fx * 1.2
    tan_v = (cam.height_px / 2) / cam.fy * 1.2
    pad = 0.5 * float(np.max(np.abs(mesh.vertices_m[0, :, :2] - mesh.centres_m[0, :2]))) + 0.05
    keep = (
        (z > 0.05)
        & (np.abs(c_cam[:, 0]) < tan_h * z + pad)
        & (np.abs(c_cam[:, 1]) < tan_v * z + pad)
        & (z < world.scenario.camera.max_range_m)
    )
    qok = keep[:-1] & keep[1:] & ~mesh.quad_buried
    idx = np.flatnonzero(qok)
    if idx.size == 0:
        return None
    qc = mesh.quad_centres_m[idx]  # (k, m, 3)
    nrm = mesh.quad_normals[idx]
    to_cam = origin - qc
    dist = np.linalg.norm(to_cam, axis=-1)
    cos_inc = np.einsum("kmj,kmj->km", nrm, to_cam) / dist
    front = cos_inc > 1e-6
    if not np.any(front):
        return None
    ki, mi = np.nonzero(front)
    ring = idx[ki]
    v = mesh.vertices_m
    quad = np.stack(
        [v[ring, mi], v[ring, mi + 1], v[ring + 1, mi + 1], v[ring + 1, mi]], axis=1
    )  # (q, 4, 3)
    q_cam = (quad - origin) @ rot.T
    if np.any(q_cam[..., 2] <= 1e-3):
        ok = np.all(q_cam[..., 2] > 1e-3, axis=1)
        q_cam, ki, mi, ring = q_cam[ok], ki[ok], mi[ok], ring[ok]
        if q_cam.shape[0] == 0:
            return None
    px = project(q_cam, cam)
    polys = np.round(px * 16.0).astype(np.int32)

    # shading and water at each facet's own range
    dist_q = dist[ki, mi]
    cosq = cos_inc[ki, mi]
    nz = nrm[ki, mi, 2]
    off_axis = np.arccos(np.clip((qc[ki, mi] - origin) @ zc / dist_q, -1.0, 1.0))
    light = world.scenario.light
    optics = world.optics
    e_lamp = lamp_irradiance(
        dist_q,
        off_axis,
        cosq,
        lamp=light.lamp,
        cone_deg=light.lamp_cone_deg,
        beta_d=optics.beta_d,
    )
    irr = world.ambient_bgr[None, :] * ((1.0 + nz) / 2)[:, None] + e_lamp
    radiance = mesh.quad_albedo_bgr[ring, mi] * irr
    t_d = np.exp(-dist_q[:, None] * optics.beta_d)
    back = world.veiling_bgr * (1.0 - np.exp(-dist_q[:, None] * optics.beta_b))
    centre_px = px.mean(axis=1)
    col = np.clip(np.round(centre_px[:, 0]).astype(np.int64), 0, cam.width_px - 1)
    row = np.clip(np.round(centre_px[:, 1]).astype(np.int64), 0, cam.height_px - 1)
    vig = world.vignette[row, col]
    colours = 255.0 * world.exposure_gain * (radiance * t_d + back) * vig[:, None]
    return polys, colours, dist_q


def _object_facets(
    world: World, pose: Pose, frame_index: int
) -> tuple[list[NDArray[np.int32]], FloatArray, FloatArray] | None:
    """Polygons, colours and ranges of the objects in view (two tones a part)."""
    if world.objects is None:
        return None
    cam = world.camera
    view = object_polygons(
        world.objects,
        camera=cam,
        origin_m=np.array([pose.x_m, pose.y_m, cam.height_m]),
        heading_deg=pose.heading_deg,
        frame_index=frame_index,
        max_range_m=world.scenario.camera.max_range_m,
    )
    if view is None:
        return None
    light = world.scenario.light
    optics = world.optics
    d = view.range_m
    t_d = np.exp(-d[:, None] * optics.beta_d)
    back = world.veiling_bgr * (1.0 - np.exp(-d[:, None] * optics.beta_b))
    col = np.clip(np.round(view.centre_px[:, 0]).astype(np.int64), 0, cam.width_px - 1)
    row = np.clip(np.round(view.centre_px[:, 1]).astype(np.int64), 0, cam.height_px - 1)
    vig = world.vignette[row, col]
    tones = []
    for nz, cos_lamp in zip(SHADE_NZ, SHADE_COS_LAMP, strict=True):
        e_lamp = lamp_irradiance(
            d,
            view.off_axis_rad,
            np.full(d.shape, cos_lamp),
            lamp=light.lamp,
            cone_deg=light.lamp_cone_deg,
            beta_d=optics.beta_d,
        )
        irr = world.ambient_bgr[None, :] * ((1.0 + nz) / 2) + e_lamp
        tones.append(
            255.0 * world.exposure_gain * (view.albedo_bgr * irr * t_d + back) * vig[:, None]
        )
    colours = np.stack(tones, axis=1).reshape(-1, 3)
    # the lit half a micrometre nearer: drawn right after its part's silhouette
    ranges = np.stack([d, d - 1e-6], axis=1).reshape(-1)
    return view.polygons, colours, ranges


def _marine_snow(world: World, img: NDArray[np.uint8], rng: np.random.Generator) -> None:
    mean = world.scenario.camera.marine_snow
    if mean <= 0:
        return
    count = int(rng.poisson(mean))
    if count == 0:
        return
    cam = world.camera
    h, w = img.shape[:2]
    cols = rng.uniform(0, w, count)
    rows = rng.uniform(0, h, count)
    rng_m = rng.uniform(0.25, 2.5, count)
    size_m = rng.uniform(0.0005, 0.002, count)
    ri = np.clip(rows.astype(np.int64), 0, h - 1)
    ci = np.clip(cols.astype(np.int64), 0, w - 1)
    scene_range = world.rays.range_m[ri, ci]
    off_axis = world.rays.off_axis_rad[ri, ci]
    light = world.scenario.light
    optics = world.optics
    e = world.ambient_bgr[None, :] * 0.5 + lamp_irradiance(
        rng_m,
        off_axis,
        np.ones(count),
        lamp=light.lamp,
        cone_deg=light.lamp_cone_deg,
        beta_d=optics.beta_d,
    )
    t_d = np.exp(-rng_m[:, None] * optics.beta_d)
    back = world.veiling_bgr * (1.0 - np.exp(-rng_m[:, None] * optics.beta_b))
    vig = world.vignette[ri, ci]
    colours = 255.0 * world.exposure_gain * (0.85 * e * t_d + back) * vig[:, None]
    radius = np.maximum(size_m * cam.fx / rng_m, 0.5)
    for k in np.flatnonzero(rng_m < scene_range):
        centre = (round(cols[k] * 16), round(rows[k] * 16))
        cv2.circle(img, centre, round(radius[k] * 16), colours[k].tolist(), -1, cv2.LINE_8, 4)


def _paint(
    img: NDArray[np.uint8],
    mask: NDArray[np.uint8] | None,
    parts: list[tuple[NDArray[np.int32], FloatArray, FloatArray]],
    objects: tuple[list[NDArray[np.int32]], FloatArray, FloatArray] | None,
) -> None:
    """Fill pipe facets and object parts far to near: pipes set ``mask``, objects clear it."""
    if not parts and objects is None:
        return
    colours = [f[1] for f in parts]
    ranges = [f[2] for f in parts]
    # pipes alone: one (k, 4, 2) array; with objects (polygons of any length) a list
    polys: NDArray[np.int32] | list[NDArray[np.int32]]
    if objects is None:
        polys = np.concatenate([f[0] for f in parts])
        n_pipe = len(polys)
    else:
        polys = [poly for f in parts for poly in f[0]]
        n_pipe = len(polys)
        polys += objects[0]
        colours.append(objects[1])
        ranges.append(objects[2])
    all_colours = np.concatenate(colours).tolist()
    for k in np.argsort(-np.concatenate(ranges), kind="stable"):
        cv2.fillConvexPoly(img, polys[k], all_colours[k], cv2.LINE_8, 4)
        if mask is not None:
            cv2.fillConvexPoly(mask, polys[k], 1 if k < n_pipe else 0, cv2.LINE_8, 4)


@overload
def render_frame(
    world_or_scenario: World | Scenario,
    pose: Pose | tuple[float, float, float],
    *,
    frame_index: int = ...,
    noise: bool = ...,
    with_mask: Literal[False] = ...,
) -> NDArray[np.uint8]: ...


@overload
def render_frame(
    world_or_scenario: World | Scenario,
    pose: Pose | tuple[float, float, float],
    *,
    frame_index: int = ...,
    noise: bool = ...,
    with_mask: Literal[True],
) -> tuple[NDArray[np.uint8], NDArray[np.bool_]]: ...


def render_frame(  # over 80 lines: one frame's render passes in painter's order
    world_or_scenario: World | Scenario,
    pose: Pose | tuple[float, float, float],
    *,
    frame_index: int = 0,
    noise: bool = True,
    with_mask: bool = False,
) -> NDArray[np.uint8] | tuple[NDArray[np.uint8], NDArray[np.bool_]]:
    """Render the camera image seen from a vehicle pose.

    Parameters
    ----------
    world_or_scenario
        A :class:`World` (reuse it across frames) or a :class:`Scenario`
        (a world is built for this one call, which is much slower).
    pose
        The vehicle's pose, a :class:`~pipetrack.sim.vehicle.Pose` or
        ``(x_m, y_m, heading_deg)``.
    frame_index
        Seeds this frame's sensor noise and marine snow (with the world's
        seed), and places moving objects (``speed_m_per_frame``): the same
        world, pose and index give the same image.
    noise
        ``False`` renders without sensor noise and marine snow (for tests
        and figures).
    with_mask
        Also return the exact pipe mask: the pixels the pipes' facets fill
        in the same painter's pass (every pipe of the world, the tracked one
        and any distractor pipe), less those an object in front covers;
        buried parts are absent, as in the image. Blur, snow and noise
        leave it alone.

    Returns
    -------
    ndarray or tuple of ndarray
        ``(H, W, 3)`` BGR ``uint8``; with ``with_mask``, ``(image, mask)``
        with ``mask`` bool ``(H, W)``.
    """
    world = (
        world_or_scenario
        if isinstance(world_or_scenario, World)
        else World.from_scenario(world_or_scenario)
    )
    p = as_pose(pose)
    sc = world.scenario
    if sc.mirror_render:
        p = p.mirrored(sc.envelope.width_m)
    cam = world.camera
    size = (cam.width_px, cam.height_px)
    hom = ground_homography(
        world.texture.world_to_texel(),
        x_m=p.x_m,
        y_m=p.y_m,
        heading_deg=p.heading_deg,
        camera=cam,
    )
    s = world.warp_scale
    if s == 1.0:
        ground = cv2.warpPerspective(
            world.texture.image, hom, size, flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE
        )
    else:
        # warp at a fraction of the size (pixel centres: u_s = s (u + 0.5) - 0.5), upsample
        shrink = np.array([[s, 0.0, 0.5 * s - 0.5], [0.0, s, 0.5 * s - 0.5], [0.0, 0.0, 1.0]])
        small = cv2.warpPerspective(
            world.texture.image,
            shrink @ hom,
            (round(size[0] * s), round(size[1] * s)),
            flags=cv2.INTER_LINEAR,
            borderMode=cv2.BORDER_REPLICATE,
        )
        ground = cv2.resize(small, size, interpolation=cv2.INTER_LINEAR)
    img = np.asarray(
        cv2.multiply(ground, world.seabed_gain, scale=world.gain_scale / 255.0), dtype=np.uint8
    )
    cv2.add(img, world.seabed_bias, img)

    # pipes and objects, far to near (the painter's algorithm)
    parts = [f for f in (_pipe_facets(world, m, p) for m in world.meshes) if f is not None]
    objects = _object_facets(world, p, int(frame_index))
    mask = np.zeros((cam.height_px, cam.width_px), np.uint8) if with_mask else None
    _paint(img, mask, parts, objects)

    rng = np.random.default_rng(np.random.SeedSequence([world.seed, int(frame_index), 0xF4A3]))
    if noise:
        _marine_snow(world, img, rng)
    if sc.camera.blur_px > 0:
        img = np.asarray(cv2.GaussianBlur(img, (0, 0), sc.camera.blur_px), dtype=np.uint8)
    if noise and world.noise_pos is not None and world.noise_neg is not None:
        # Poisson-Gaussian: sigma depends on the noise-free level (a LUT);
        # the bank holds 32 x |N(0, 1)| split by sign, so uint8 saturating
        # arithmetic adds sigma * n without a float pass.
        sigma8 = cv2.LUT(img, world.noise_sigma_lut)
        dy, dx = (int(v) for v in rng.integers(0, _NOISE_PAD_PX + 1, 2))
        win = (slice(dy, dy + cam.height_px), slice(dx, dx + cam.width_px))
        cv2.add(img, cv2.multiply(world.noise_pos[win], sigma8, scale=1 / 256), img)
        cv2.subtract(img, cv2.multiply(world.noise_neg[win], sigma8, scale=1 / 256), img)
    out: NDArray[np.uint8] = img
    if sc.mirror_render:
        out = np.asarray(cv2.flip(out, 1), dtype=np.uint8)
        mask = None if mask is None else np.asarray(cv2.flip(mask, 1), dtype=np.uint8)
    if mask is None:
        return out
    return out, mask.astype(bool)
