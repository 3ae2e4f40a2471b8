"""Objects above the seabed: divers, fish and ropes, as ellipsoid parts.

Every object of a scenario's ``[[objects]]`` (:class:`~pipetrack.sim.scenario.ObjectSpec`)
becomes a few ellipsoids (centre and three semi-axes, world metres), built
once per world with what the spec leaves open drawn from the world's seed:

- a **diver** (14 parts): head, torso, hips and a light tank on the back,
  upper arms and forearms reaching forward, thighs and shins in a flutter
  kick (a seeded phase) and two flat fins; a dark suit;
- a **fish** (2 parts each): a laterally flattened body and a flat tail,
  grey-silver; a school scatters ``count`` of them within ``spread_m``;
- a **rope** (one part per 10 cm): thin ellipsoids along its 3-D points.

Each frame (:func:`object_polygons`), every part's ellipsoid is sampled at
62 points of the unit sphere, put in the camera's axes and projected with
the same pinhole model as the seabed and the pipes (so it shrinks with
range and foreshortens with the camera's tilt); the convex hull of those
points is its silhouette (a perspective projection of a convex body is
convex). Parts that reach behind the camera's near plane (5 cm) or beyond
``camera.max_range_m`` are not drawn. Each part is filled twice: the whole
silhouette in its shaded tone, then the silhouette of its upper half in its
lit tone, so that bodies read as round. The tones are Lambertian under the
ambient light (``(1 + n_z) / 2`` with ``n_z`` = -0.2 below and 0.6 above)
and the lamp (``n . l`` = 0.5 and 0.8), put through the water model at the
part's own range: ``J t_d(d) + B_inf (1 - exp(-beta_b d))``, times the
exposure gain and the vignetting at the part's centre, as the pipe facets
(:mod:`pipetrack.sim.render`). The renderer sorts these polygons with the
pipe facets far to near (the painter's algorithm): a diver over the pipe
hides it. Objects cast no shadow and are not pipes: the pipeline's truth
(metrics, oracle) ignores them.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import cv2
import numpy as np
from numpy.typing import NDArray

from pipetrack.sim.camera import CameraModel, camera_axes, project
from pipetrack.sim.scenario import DIVER_PARTS, FISH_PARTS, ROPE_PART_M, ObjectSpec

__all__ = [
    "SHADE_COS_LAMP",
    "SHADE_NZ",
    "ObjectParts",
    "ObjectView",
    "build_objects",
    "object_polygons",
]

FloatArray = NDArray[np.float64]

#: A diver's template below spans this from head to fin tips (metres).
_DIVER_TEMPLATE_M = 2.35
_DIVER_LENGTH_M = 2.0
_FISH_LENGTH_M = 0.25
_NEAR_M = 0.05
#: Surface normal's z and the lamp's incidence cosine of the shaded and lit tones.
SHADE_NZ = (-0.2, 0.6)
SHADE_COS_LAMP = (0.5, 0.8)


def _unit_sphere() -> tuple[FloatArray, NDArray[np.bool_]]:
    """62 points of the unit sphere (5 latitude rings of 12 and the poles); the upper half."""
    lat = np.deg2rad(np.array([-60.0, -30.0, 0.0, 30.0, 60.0]))
    lon = np.deg2rad(np.arange(12) * 30.0)
    la, lo = np.meshgrid(lat, lon, indexing="ij")
    ring = np.stack([np.cos(la) * np.cos(lo), np.cos(la) * np.sin(lo), np.sin(la)], axis=-1)
    pts = np.concatenate([ring.reshape(-1, 3), [[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]]])
    return pts, pts[:, 2] >= -1e-9


_SPHERE, _UPPER = _unit_sphere()


@dataclass(frozen=True, eq=False)
class ObjectParts:
    """The ellipsoids of every object of a world.

    Attributes
    ----------
    centres_m
        ``(P, 3)`` centres (world metres, z up from the seabed) at frame 0.
    axes_m
        ``(P, 3, 3)`` the three semi-axes of each ellipsoid (rows, metres).
    albedo_bgr
        ``(P, 3)`` reflectance.
    velocity_m
        ``(P, 3)`` displacement per frame index.
    """

    centres_m: FloatArray
    axes_m: FloatArray
    albedo_bgr: FloatArray
    velocity_m: FloatArray


def _segments(
    p: FloatArray, q: FloatArray, radius_m: FloatArray, *, flat_m: FloatArray | None = None
) -> tuple[FloatArray, FloatArray]:
    """Ellipsoids from ``p`` to ``q`` (``(n, 3)``): centres and semi-axes.

    The long semi-axis reaches half a radius past each end (joints overlap);
    the second is horizontal, across; the third completes the frame. With
    ``flat_m`` the third (the thickness) is that instead of the radius.
    """
    d = q - p
    length = np.linalg.norm(d, axis=1)
    u = d / length[:, None]
    across = np.cross(u, [0.0, 0.0, 1.0])
    small = np.linalg.norm(across, axis=1) < 1e-6
    across[small] = np.cross(u[small], [1.0, 0.0, 0.0])
    across /= np.linalg.norm(across, axis=1, keepdims=True)
    third = np.cross(across, u)
    thick = radius_m if flat_m is None else flat_m
    axes = np.stack(
        [
            u * (length / 2 + radius_m / 2)[:, None],
            across * radius_m[:, None],
            third * thick[:, None],
        ],
        axis=1,
    )
    return (p + q) / 2, axes


def _body_rotation(heading_deg: float, pitch_deg: float, roll_deg: float) -> FloatArray:
    """Columns: the body's forward, left and up axes in world coordinates."""
    h, pt, r = (math.radians(a) for a in (heading_deg, pitch_deg, roll_deg))
    fwd = np.array([math.sin(h), math.cos(h), 0.0])
    left = np.array([-math.cos(h), math.sin(h), 0.0])
    up = np.array([0.0, 0.0, 1.0])
    base = np.column_stack([fwd, left, up])
    cp, sp, cr, sr = math.cos(pt), math.sin(pt), math.cos(r), math.sin(r)
    pitch = np.array([[cp, 0.0, -sp], [0.0, 1.0, 0.0], [sp, 0.0, cp]])  # nose up
    roll = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    out: FloatArray = base @ pitch @ roll
    return out


def _place(
    centres: FloatArray, axes: FloatArray, rot: FloatArray, origin: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Body-frame ellipsoids to world coordinates."""
    return centres @ rot.T + origin, axes @ rot.T


#: Centres, semi-axes and albedo (RGB) of an object's parts.
Parts = tuple[FloatArray, FloatArray, FloatArray]


def _diver(spec: ObjectSpec, rng: np.random.Generator) -> Parts:
    """The 14 parts of a diver: centres, axes, albedo (RGB)."""
    s = (spec.length_m or _DIVER_LENGTH_M) / _DIVER_TEMPLATE_M
    phase = rng.uniform(0.0, 2 * np.pi)
    kick = np.array([math.sin(phase), -math.sin(phase)])  # left, right legs opposite
    side = np.array([1.0, -1.0])
    suit = (
        np.array(spec.rgb)
        if spec.rgb is not None
        else rng.uniform(0.03, 0.10) * np.array([1.0, 1.0, 1.0]) + rng.uniform(0.0, 0.05, 3)
    )
    if spec.tank_rgb is not None:
        tank = np.array(spec.tank_rgb)
    elif rng.random() < 0.6:
        tank = np.full(3, rng.uniform(0.62, 0.85))  # aluminium, light grey
    else:
        tank = np.array([0.88, 0.74, 0.18]) * rng.uniform(0.85, 1.0)  # yellow
    fin = [np.full(3, 0.05), np.array([0.10, 0.22, 0.55]), np.array([0.85, 0.75, 0.15])][
        int(rng.integers(0, 3))
    ]
    # trunk: head, torso, hips, tank (centres, semi-axes along body x, y, z)
    trunk_c = np.array(
        [[0.78, 0.0, 0.02], [0.22, 0.0, 0.0], [-0.18, 0.0, -0.01], [0.20, 0.0, 0.19]]
    )
    trunk_r = np.array(
        [[0.12, 0.10, 0.11], [0.33, 0.19, 0.12], [0.16, 0.16, 0.11], [0.33, 0.085, 0.085]]
    )
    trunk_axes = trunk_r[:, :, None] * np.eye(3)[None]
    # limbs, left then right: upper arms, forearms, thighs, shins, fins
    shoulder = np.column_stack([np.full(2, 0.48), 0.20 * side, np.zeros(2)])
    elbow = np.column_stack([np.full(2, 0.64), 0.30 * side, np.full(2, -0.12)])
    wrist = np.column_stack([np.full(2, 0.86), 0.20 * side, np.full(2, -0.16)])
    hip = np.column_stack([np.full(2, -0.30), 0.10 * side, np.zeros(2)])
    knee = np.column_stack([np.full(2, -0.72), 0.11 * side, 0.02 + 0.07 * kick])
    ankle = np.column_stack([np.full(2, -1.12), 0.11 * side, 0.05 + 0.12 * kick])
    tip = np.column_stack([np.full(2, -1.42), 0.12 * side, ankle[:, 2] + 0.16 * kick])
    p = np.concatenate([shoulder, elbow, hip, knee, ankle])
    q = np.concatenate([elbow, wrist, knee, ankle, tip])
    radius = np.repeat([0.05, 0.045, 0.075, 0.055, 0.10], 2)
    flat = radius.copy()
    flat[8:] = 0.012
    limb_c, limb_axes = _segments(p, q, radius, flat_m=flat)
    centres = np.concatenate([trunk_c, limb_c]) * s
    axes = np.concatenate([trunk_axes, limb_axes]) * s
    albedo = np.concatenate([[suit, suit, suit, tank], np.repeat([suit], 8, axis=0), [fin, fin]])
    assert centres.shape[0] == DIVER_PARTS
    rot = _body_rotation(spec.heading_deg, rng.uniform(-6.0, 6.0), rng.uniform(-6.0, 6.0))
    origin = np.array([*spec.position_m, spec.altitude_m])
    c, a = _place(centres, axes, rot, origin)
    return c, a, albedo


def _fish(spec: ObjectSpec, rng: np.random.Generator) -> Parts:
    """A school: 2 parts per fish (body, tail)."""
    n = spec.count
    base_len = spec.length_m or _FISH_LENGTH_M
    radius = spec.spread_m * np.sqrt(rng.random(n))
    angle = rng.uniform(0.0, 2 * np.pi, n)
    x = spec.position_m[0] + radius * np.cos(angle)
    y = spec.position_m[1] + radius * np.sin(angle)
    z = spec.altitude_m + rng.uniform(-0.5, 0.5, n) * spec.spread_m
    length = base_len * rng.uniform(0.6, 1.4, n)
    z = np.maximum(z, 0.3 * length)
    heading = spec.heading_deg + rng.uniform(-25.0, 25.0, n)
    shade = rng.uniform(0.45, 0.75, n)
    colour = (
        np.broadcast_to(np.array(spec.rgb), (n, 3))
        if spec.rgb is not None
        else shade[:, None] * np.array([0.92, 0.97, 1.0]) + rng.uniform(-0.04, 0.04, (n, 3))
    )
    c_out, a_out, al_out = [], [], []
    for i in range(n):
        L = float(length[i])
        cb = np.array([[0.0, 0.0, 0.0], [-0.55 * L, 0.0, 0.0]])
        ab = np.array(
            [np.diag([0.5 * L, 0.09 * L, 0.16 * L]), np.diag([0.14 * L, 0.012 * L, 0.14 * L])]
        )
        rot = _body_rotation(float(heading[i]), rng.uniform(-8.0, 8.0), 0.0)
        c, a = _place(cb, ab, rot, np.array([x[i], y[i], z[i]]))
        c_out.append(c)
        a_out.append(a)
        al_out.append(np.stack([colour[i], 0.8 * colour[i]]))
    centres = np.concatenate(c_out)
    assert centres.shape[0] == FISH_PARTS * n
    return centres, np.concatenate(a_out), np.concatenate(al_out)


def _rope(spec: ObjectSpec, rng: np.random.Generator) -> Parts:
    """One thin ellipsoid per 10 cm along the rope's points."""
    pts = np.asarray(spec.points_m, dtype=np.float64)
    p_out, q_out = [], []
    for a, b in itertools.pairwise(pts):
        k = max(1, math.ceil(float(np.linalg.norm(b - a)) / ROPE_PART_M))
        t = np.linspace(0.0, 1.0, k + 1)[:, None]
        seg = a + t * (b - a)
        p_out.append(seg[:-1])
        q_out.append(seg[1:])
    p, q = np.concatenate(p_out), np.concatenate(q_out)
    r = np.full(p.shape[0], spec.diameter_m / 2)
    c, axes = _segments(p, q, r)
    colour = (
        np.array(spec.rgb)
        if spec.rgb is not None
        else np.array([0.95, rng.uniform(0.45, 0.8), 0.10])
    )
    return c, axes, np.broadcast_to(colour, (p.shape[0], 3))


_BUILDERS = {"diver": _diver, "fish": _fish, "rope": _rope}


def build_objects(specs: Sequence[ObjectSpec], *, rng: np.random.Generator) -> ObjectParts | None:
    """The ellipsoid parts of every object (``None`` without objects).

    Parameters
    ----------
    specs
        The scenario's objects (in the world's canonical coordinates).
    rng
        Source of what the specs leave open (kick, colours, fish places).

    Returns
    -------
    ObjectParts or None
    """
    if not specs:
        return None
    cs, axs, als, vs = [], [], [], []
    for spec in specs:
        c, a, al = _BUILDERS[spec.kind](spec, rng)
        h = math.radians(spec.heading_deg)
        v = spec.speed_m_per_frame * np.array([math.sin(h), math.cos(h), 0.0])
        cs.append(c)
        axs.append(a)
        als.append(np.asarray(al, dtype=np.float64)[:, ::-1])  # RGB -> BGR
        vs.append(np.broadcast_to(v, c.shape))
    return ObjectParts(
        centres_m=np.concatenate(cs),
        axes_m=np.concatenate(axs),
        albedo_bgr=np.clip(np.concatenate(als), 0.0, 1.0),
        velocity_m=np.concatenate(vs),
    )


class ObjectView(NamedTuple):
    """The parts in view in one frame.

    Attributes
    ----------
    polygons
        Two a part, fixed point (4 fractional bits): its whole silhouette,
        then the silhouette of its upper half.
    albedo_bgr
        ``(n, 3)`` reflectance of each part in view.
    range_m
        ``(n,)`` camera-to-centre distance.
    off_axis_rad
        ``(n,)`` angle of the centre off the optical axis.
    centre_px
        ``(n, 2)`` the centre's pixel ``(u, v)``.
    """

    polygons: list[NDArray[np.int32]]
    albedo_bgr: FloatArray
    range_m: FloatArray
    off_axis_rad: FloatArray
    centre_px: FloatArray


def object_polygons(
    parts: ObjectParts,
    *,
    camera: CameraModel,
    origin_m: FloatArray,
    heading_deg: float,
    frame_index: int,
    max_range_m: float,
) -> ObjectView | None:
    """Silhouettes of the parts in view, with what shading them needs.

    Parameters
    ----------
    parts
        The world's objects.
    camera
        The pinhole model.
    origin_m
        The camera's position (world metres).
    heading_deg
        The vehicle's heading.
    frame_index
        Moves the objects by ``velocity_m * frame_index``.
    max_range_m
        Parts farther than this are not drawn.

    Returns
    -------
    ObjectView or None
        ``None`` when no part is in view.
    """
    xc, yc, zc = camera_axes(heading_deg, camera.pitch_deg)
    rot = np.stack([xc, yc, zc])
    centres = parts.centres_m + parts.velocity_m * float(frame_index)
    to_c = centres - origin_m
    dist = np.linalg.norm(to_c, axis=1)
    # a part whose bounding sphere is beyond the range or behind the camera is out
    reach = np.linalg.norm(parts.axes_m, axis=(1, 2))
    near = (dist - reach < max_range_m) & (to_c @ zc + reach > _NEAR_M)
    cand = np.flatnonzero(near)
    # camera axes: centre plus the unit sphere through the semi-axes
    cam_pts = (to_c[cand] @ rot.T)[:, None, :] + _SPHERE @ (parts.axes_m[cand] @ rot.T)
    keep = np.all(cam_pts[..., 2] > _NEAR_M, axis=1) & (dist[cand] < max_range_m)
    idx = cand[keep]
    if idx.size == 0:
        return None
    px = project(cam_pts[keep], camera)  # (n, K, 2)
    lo, hi = px.min(axis=1), px.max(axis=1)
    inside = (
        (hi[:, 0] >= 0)
        & (lo[:, 0] < camera.width_px)
        & (hi[:, 1] >= 0)
        & (lo[:, 1] < camera.height_px)
    )
    idx, px = idx[inside], px[inside]
    if idx.size == 0:
        return None
    fixed = np.round(px * 16.0).astype(np.int32)
    polys: list[NDArray[np.int32]] = []
    for k in range(idx.size):
        polys.append(cv2.convexHull(fixed[k]).reshape(-1, 2))
        polys.append(cv2.convexHull(fixed[k][_UPPER]).reshape(-1, 2))
    d = dist[idx]
    return ObjectView(
        polygons=polys,
        albedo_bgr=parts.albedo_bgr[idx],
        range_m=d,
        off_axis_rad=np.arccos(np.clip(to_c[idx] @ zc / d, -1.0, 1.0)),
        centre_px=project(to_c[idx] @ rot.T, camera),
    )
