"""The simulated world built from a scenario, with everything the renderer precomputes.

Building a :class:`World` generates the seabed texture, the pipe meshes,
the per-pixel seabed shading maps (the vehicle stays level at a fixed
height, so range, lamp fall-off, attenuation, backscatter and vignetting of
the seabed are the same in every frame and are computed once) and a bank
of sensor-noise samples. Reuse one world for every frame of a mission.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from pipetrack.sim.camera import CameraModel, GroundRays, ground_rays
from pipetrack.sim.objects import ObjectParts, build_objects
from pipetrack.sim.pipeline import PipePath, make_path, mirror_points, point_at
from pipetrack.sim.scenario import PipeSpec, Scenario, as_seed, seabed_bounds_m
from pipetrack.sim.seabed import SeabedTexture, make_seabed
from pipetrack.sim.water import (
    WaterOptics,
    ambient_irradiance,
    lamp_geometry,
    vignetting_factor,
)

__all__ = ["PIPE_ALBEDO_RGB", "PipeMesh", "World", "build_pipe_mesh", "cached_world"]

FloatArray = NDArray[np.float64]

#: Base reflectance (R, G, B) of each pipe appearance.
PIPE_ALBEDO_RGB: dict[str, tuple[float, float, float]] = {
    "pale": (0.90, 0.89, 0.85),
    "dark": (0.17, 0.16, 0.15),
    "weedy": (0.20, 0.22, 0.16),
}

_RENDER_SPACING_M = 0.04
_N_FACETS = 10
_NOISE_PAD_PX = 32


@dataclass(frozen=True, eq=False)
class PipeMesh:
    """A tube mesh: rings of vertices along the centreline, facets between them.

    Attributes
    ----------
    vertices_m
        ``(n, m + 1, 3)`` ring vertices (world metres).
    centres_m
        ``(n, 3)`` ring centres.
    quad_centres_m
        ``(n - 1, m, 3)`` facet centres.
    quad_normals
        ``(n - 1, m, 3)`` outward unit normals.
    quad_albedo_bgr
        ``(n - 1, m, 3)`` reflectance.
    quad_buried
        ``(n - 1,)`` whether the slice between rings i and i + 1 is buried.
    """

    vertices_m: FloatArray
    centres_m: FloatArray
    quad_centres_m: FloatArray
    quad_normals: FloatArray
    quad_albedo_bgr: FloatArray
    quad_buried: NDArray[np.bool_]


def build_pipe_mesh(
    path: PipePath,
    spec: PipeSpec,
    *,
    rng: np.random.Generator,
    spacing_m: float = _RENDER_SPACING_M,
    n_facets: int = _N_FACETS,
) -> PipeMesh:
    """Tube mesh of a pipe lying on (or sunk ``burial`` into) the seabed.

    Parameters
    ----------
    path
        The centreline.
    spec
        Diameter, appearance, burial.
    rng
        Source of the surface pattern.
    spacing_m
        Ring spacing along the pipe.
    n_facets
        Facets around the exposed part of the circumference.

    Returns
    -------
    PipeMesh
    """
    n = max(2, int(np.ceil(path.length_m / spacing_m)) + 1)
    s = np.linspace(0.0, path.length_m, n)
    xy, tangent = point_at(path, s)
    tangent = tangent / np.linalg.norm(tangent, axis=1, keepdims=True)
    r = spec.diameter_m / 2
    zc = r * (1.0 - 2.0 * spec.burial)
    centres = np.column_stack([xy, np.full(n, zc)])
    lateral = np.column_stack([tangent[:, 1], -tangent[:, 0], np.zeros(n)])
    up = np.array([0.0, 0.0, 1.0])
    # exposed arc: where the surface is above the sand (sin(phi) > -zc / r)
    phi_min = float(np.arcsin(np.clip(-zc / r, -1.0, 1.0)))
    phi = np.linspace(phi_min, np.pi - phi_min, n_facets + 1)
    ring = np.cos(phi)[None, :, None] * lateral[:, None, :] + np.sin(phi)[None, :, None] * up
    vertices = centres[:, None, :] + r * ring
    phi_mid = (phi[:-1] + phi[1:]) / 2
    lat_mid = (lateral[:-1] + lateral[1:]) / 2
    lat_mid /= np.linalg.norm(lat_mid, axis=1, keepdims=True)
    normals = (
        np.cos(phi_mid)[None, :, None] * lat_mid[:, None, :] + np.sin(phi_mid)[None, :, None] * up
    )
    qc = (vertices[:-1, :-1] + vertices[:-1, 1:] + vertices[1:, :-1] + vertices[1:, 1:]) / 4
    base = np.array((spec.albedo_rgb or PIPE_ALBEDO_RGB[spec.appearance])[::-1])
    shape = (n - 1, n_facets)
    pattern = rng.normal(0.0, 1.0, (max(2, n // 8 + 2), 4)).astype(np.float32)
    smooth = cv2.resize(pattern, (n_facets, n - 1), interpolation=cv2.INTER_CUBIC)
    albedo = np.broadcast_to(base, (*shape, 3)).copy()
    albedo *= (1.0 + 0.04 * smooth)[..., None]
    if spec.appearance == "weedy":
        weed = cv2.resize(
            rng.random((max(2, n // 4 + 2), 5)).astype(np.float32),
            (n_facets, n - 1),
            interpolation=cv2.INTER_CUBIC,
        )
        green = np.array([0.08, 0.30, 0.14])  # BGR
        fouling = np.array([0.38, 0.45, 0.48])
        w = np.clip((weed - 0.55) * 4.0, 0.0, 1.0)[..., None]
        f = np.clip((0.25 - weed) * 5.0, 0.0, 1.0)[..., None]
        albedo = albedo * (1 - w - f) + green * w + fouling * f
    s_mid = (s[:-1] + s[1:]) / 2
    return PipeMesh(
        vertices_m=vertices,
        centres_m=centres,
        quad_centres_m=qc,
        quad_normals=normals,
        quad_albedo_bgr=np.clip(albedo, 0.0, 1.0),
        quad_buried=path.is_buried(s_mid),
    )


def _paths(scenario: Scenario, *, canonical: bool) -> list[tuple[PipePath, PipeSpec]]:
    out = []
    specs = (scenario.pipeline, *scenario.distractors)
    for i, spec in enumerate(specs):
        pts = np.asarray(spec.points_m, dtype=np.float64)
        if canonical and scenario.mirror_render:
            pts = mirror_points(pts, scenario.envelope.width_m)
        key = "pipeline" if i == 0 else f"distractors[{i - 1}]"
        path = make_path(
            pts,
            shape=spec.shape,
            diameter_m=spec.diameter_m,
            gaps_m=spec.gaps_m,
            name=f"{key}.points_m",
            gaps_name=f"{key}.gaps_m",
        )
        out.append((path, spec))
    return out


@dataclass(frozen=True, eq=False)
class World:
    """A scenario made concrete: geometry, texture, meshes and shading maps.

    Build with :meth:`from_scenario`; render with
    :func:`pipetrack.sim.render_frame`.

    Attributes
    ----------
    scenario
        The scenario.
    seed
        The seed everything random derives from.
    path
        The tracked pipeline's centreline (scenario coordinates).
    distractor_paths
        Centrelines of the distractor pipes.
    camera
        Pinhole model.
    optics
        Water constants.
    texture
        Seabed texture (of the canonical, un-mirrored world).
    meshes
        Tube meshes (canonical world) of every pipe, tracked one first.
    rays
        Per-pixel ray geometry.
    seabed_gain
        ``(H, W, 3)`` uint8: output DN per texture DN for the seabed, in units
        of ``gain_scale / 255``.
    gain_scale
        The largest seabed gain (``seabed_gain == 255``).
    seabed_bias
        ``(H, W, 3)`` uint8: backscatter DN of the seabed pixels.
    vignette
        ``(H, W)`` lens fall-off.
    exposure_gain
        Sensor gain in use.
    ambient_bgr
        Ambient irradiance at the seabed.
    veiling_bgr
        Veiling light ``B_inf`` (before gain).
    noise_pos, noise_neg
        ``(H + pad, W + pad, 3)`` uint8: the positive and negative parts of
        standard-normal samples x 32, or ``None`` without sensor noise.
    noise_sigma_lut
        ``(1, 256)`` uint8: ``8 * sigma`` of the sensor noise at each level.
    warp_scale
        The seabed is warped at this fraction of the image size, then
        upsampled (0.5 when the texels are at least twice the nearest pixels).
    objects
        The ellipsoid parts of the scenario's objects above the seabed
        (canonical world; :mod:`pipetrack.sim.objects`), or ``None``.
    """

    scenario: Scenario
    seed: int
    path: PipePath
    distractor_paths: tuple[PipePath, ...]
    camera: CameraModel
    optics: WaterOptics
    texture: SeabedTexture
    meshes: tuple[PipeMesh, ...]
    rays: GroundRays
    seabed_gain: NDArray[np.uint8]
    gain_scale: float
    seabed_bias: NDArray[np.uint8]
    vignette: FloatArray
    exposure_gain: float
    ambient_bgr: FloatArray
    veiling_bgr: FloatArray
    noise_pos: NDArray[np.uint8] | None
    noise_neg: NDArray[np.uint8] | None
    noise_sigma_lut: NDArray[np.uint8]
    warp_scale: float
    objects: ObjectParts | None = None

    @classmethod
    def from_scenario(cls, scenario: Scenario, *, seed: int | None = None) -> World:
        """Build the world of a scenario.

        Parameters
        ----------
        scenario
            The scenario.
        seed
            Overrides ``scenario.seed`` (an integer >= 0).

        Returns
        -------
        World

        Raises
        ------
        ConfigError
            A seed that is not an integer >= 0.
        """
        seed = scenario.seed if seed is None else as_seed(seed)
        ss = np.random.SeedSequence([seed, 0x9E37])
        tex_seed, mesh_seed, noise_seed = (int(c.generate_state(1)[0]) for c in ss.spawn(3))
        if scenario.seabed.seed is not None:
            tex_seed = scenario.seabed.seed
        camera = CameraModel.from_spec(scenario.camera)
        optics = WaterOptics.from_values(
            jerlov=scenario.water.jerlov,
            beta_d_rgb_per_m=scenario.water.beta_d_rgb_per_m,
            beta_b_rgb_per_m=scenario.water.beta_b_rgb_per_m,
            veiling_rgb=scenario.water.veiling_rgb,
        )
        own = _paths(scenario, canonical=False)
        canon = _paths(scenario, canonical=True)
        rays = ground_rays(camera)
        bounds, res, warp_scale = _texture_plan(scenario, camera, rays)
        texture = make_seabed(
            scenario.seabed,
            bounds_m=bounds,
            m_per_px=res,
            seed=tex_seed,
            pipes=[(p, s.mound) for p, s in canon],
        )
        mesh_rng = np.random.default_rng(mesh_seed)
        meshes = tuple(build_pipe_mesh(p, s, rng=mesh_rng) for p, s in canon)
        # its own stream: the texture, meshes and noise stay as without objects
        env = scenario.envelope
        objects = build_objects(
            [o.mirrored(env.width_m) if scenario.mirror_render else o for o in scenario.objects],
            rng=np.random.default_rng(np.random.SeedSequence([seed, 0x0B1E])),
        )
        f32 = np.float32
        e_amb, b_inf, vig, gain_raw, bias_raw = _shading_maps(scenario, optics, camera, rays)
        g = _exposure_gain(scenario, texture, gain_raw, bias_raw)
        noise_pos, noise_neg, sigma_lut = _noise_banks(scenario, camera, noise_seed, g)
        gain = gain_raw * g
        gain_scale = max(float(np.max(gain)), 1e-6)
        return cls(
            scenario=scenario,
            seed=seed,
            path=own[0][0],
            distractor_paths=tuple(p for p, _ in own[1:]),
            camera=camera,
            optics=optics,
            texture=texture,
            meshes=meshes,
            rays=rays,
            seabed_gain=np.round(gain * f32(255.0 / gain_scale)).astype(np.uint8),
            gain_scale=gain_scale,
            seabed_bias=np.clip(np.round(bias_raw * g), 0, 255).astype(np.uint8),
            vignette=vig,
            exposure_gain=g,
            ambient_bgr=e_amb,
            veiling_bgr=b_inf,
            noise_pos=noise_pos,
            noise_neg=noise_neg,
            noise_sigma_lut=sigma_lut,
            warp_scale=warp_scale,
            objects=objects,
        )


def _texture_plan(
    scenario: Scenario, camera: CameraModel, rays: GroundRays
) -> tuple[tuple[float, float, float, float], float, float]:
    """The seabed texture's bounds (m), resolution (m per texel) and the warp scale."""
    # texture covering the envelope plus what the camera can see beyond it
    finite = rays.range_m[np.isfinite(rays.range_m)]
    far_m = float(np.max(finite)) if finite.size else 2.0
    env = scenario.envelope
    # the camera looks ahead: behind the start a short margin is enough
    bounds = seabed_bounds_m(env.width_m, env.length_m, reach_m=far_m)
    area = (bounds[2] - bounds[0]) * (bounds[3] - bounds[1])
    near = float(np.min(finite)) if finite.size else 1.0
    footprint = near / camera.fx  # the nearest pixel's size on the seabed
    if scenario.seabed.texture_m_per_px is not None:
        res = scenario.seabed.texture_m_per_px
    else:
        res = max(1.5 * footprint, float(np.sqrt(area / 2.0e6)), 0.001)
    # where texels are at least twice the nearest pixels, warping at half
    # the image size and upsampling loses nothing and saves 3/4 of the warp
    warp_scale = 0.5 if res >= 2.0 * footprint and camera.width_px >= 320 else 1.0
    return bounds, res, warp_scale


def _shading_maps(
    scenario: Scenario, optics: WaterOptics, camera: CameraModel, rays: GroundRays
) -> tuple[FloatArray, FloatArray, FloatArray, np.ndarray, np.ndarray]:
    """Seabed shading maps, constant over the mission.

    Returns the ambient irradiance and veiling light (BGR), the vignetting
    factor, and the float32 per-pixel gain and bias before exposure.
    """
    light = scenario.light
    beta_d = optics.beta_d
    e_amb = ambient_irradiance(light.ambient, scenario.water.depth_m, beta_d)
    amb_level = light.ambient * float(np.exp(-np.mean(beta_d) * scenario.water.depth_m))
    b_inf = optics.veiling * (amb_level + light.lamp_backscatter * light.lamp)
    vig = vignetting_factor(camera.height_px, camera.width_px, light.vignetting)
    hits = rays.hits & (rays.range_m <= scenario.camera.max_range_m)
    f32 = np.float32
    rng_m = np.where(hits, rays.range_m, 1.0).astype(f32)
    geom = lamp_geometry(
        rng_m,
        rays.off_axis_rad.astype(f32),
        rays.cos_incidence.astype(f32),
        lamp=light.lamp,
        cone_deg=light.lamp_cone_deg,
    )
    # one path through the water for the ambient light, two for the lamp's
    t_direct = np.exp(-rng_m[..., None] * beta_d.astype(f32))
    gain_raw = (e_amb.astype(f32) + geom[..., None] * t_direct) * t_direct
    gain_raw *= vig.astype(f32)[..., None]
    gain_raw[~hits] = 0.0
    back = np.exp(-rng_m[..., None] * optics.beta_b.astype(f32))
    np.subtract(f32(1.0), back, out=back)
    back[~hits] = 1.0
    bias_raw = (255.0 * b_inf).astype(f32) * back * vig.astype(f32)[..., None]
    return e_amb, b_inf, vig, gain_raw, bias_raw


def _exposure_gain(
    scenario: Scenario, texture: SeabedTexture, gain_raw: np.ndarray, bias_raw: np.ndarray
) -> float:
    """The camera's exposure gain: fixed, or auto to the target mean level."""
    if scenario.camera.exposure == "auto":
        mean_tex = float(np.mean(texture.image))
        level = float(np.mean(gain_raw * mean_tex + bias_raw))
        g = scenario.camera.target_level * 255.0 / max(level, 1e-6)
        return float(min(g, scenario.camera.max_gain))
    return float(scenario.camera.exposure)


def _noise_banks(
    scenario: Scenario, camera: CameraModel, noise_seed: int, g: float
) -> tuple[np.ndarray | None, np.ndarray | None, np.ndarray]:
    """The signed uint8 noise banks (``None`` without noise) and the sigma LUT."""
    cam = scenario.camera
    noise_pos = noise_neg = None
    if cam.read_noise_dn > 0 or cam.shot_noise > 0:
        bank = np.random.default_rng(noise_seed).standard_normal(
            (camera.height_px + _NOISE_PAD_PX, camera.width_px + _NOISE_PAD_PX, 3),
            dtype=np.float32,
        )
        bank *= np.float32(32.0)
        noise_pos = np.clip(bank, 0, 255).astype(np.uint8)
        np.negative(bank, out=bank)
        noise_neg = np.clip(bank, 0, 255).astype(np.uint8)
    level_dn = np.arange(256, dtype=np.float64)
    sigma = np.sqrt(g * cam.shot_noise * level_dn + (g * cam.read_noise_dn) ** 2)
    sigma_lut = np.clip(np.round(8.0 * sigma), 0, 255).astype(np.uint8).reshape(1, 256)
    return noise_pos, noise_neg, sigma_lut


@functools.lru_cache(maxsize=16)
def cached_world(scenario: Scenario, seed: int | None = None) -> World:
    """:meth:`World.from_scenario` with a small per-process cache (16 worlds).

    Building a world (texture, maps) costs more than a short mission; a
    tuner that flies the same suite for every candidate system can pass
    ``world=cached_world(scenario)`` to :func:`pipetrack.sim.run_mission`.
    Scenarios are frozen and hashable, so equal scenarios share a world.

    Parameters
    ----------
    scenario
        The scenario.
    seed
        Overrides ``scenario.seed``.

    Returns
    -------
    World
    """
    return World.from_scenario(scenario, seed=seed)
