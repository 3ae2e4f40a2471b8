"""Synthetic pipeline scenes with known geometry, drawn with OpenCV.

Used by the tests, the benchmark and the documentation pictures, and handy to
try perception options. A scene is a straight pipe drawn as a tapering
polygon (wide near the vehicle at the bottom of the image, narrow far away),
on a textured seabed, under a light field (vignetting, hot spot, gradient),
in water (haze towards a water colour, growing with range, i.e. towards the
top of the image), blurred, with sensor noise, marine snow, fish, a second
parallel pipe, a text overlay and letterbox bars as options.

The ground truth is exact by construction: the pipe's axis (near and far end
points, angle) and its rasterised polygon (``truth_mask``), both in the
output image's pixels. This is not the simulator's camera
(``pipetrack.sim.camera``): it has no world, only image geometry.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Literal

import cv2
import numpy as np

from pipetrack.errors import ConfigError

__all__ = ["SCENE_PRESETS", "Scene", "SceneSpec", "render_scene", "scene_preset"]

Light = Literal["flat", "vignette", "hotspot", "gradient"]

_SHIFT = 4  # fixed-point bits for sub-pixel polygon corners
_ONE = 1 << _SHIFT


@dataclass(frozen=True)
class SceneSpec:
    """Parameters of a synthetic scene (all keyword arguments have defaults).

    Parameters
    ----------
    shape
        ``(rows, cols)`` of the image in pixels.
    angle_deg
        Pipe direction in the image: 0 = straight up, positive = leaning right
        at the top (the convention of ``Perception.direction_deg``).
    offset_frac
        Column of the pipe axis at the bottom edge, as a fraction of the half
        width from the centre: -1 = left edge, 0 = centre, +1 = right edge.
    far_row_frac
        Row of the far end as a fraction of the height (0 = the top edge, where
        the pipe leaves the image; 0.4 = the pipe ends 40 % down the image).
    width_near_px, width_far_px
        Pipe width perpendicular to its axis at the bottom edge and at the far
        end.
    pipe_bgr, seabed_bgr
        Colours of the pipe and the seabed before light and water.
    texture_amp
        Amplitude (gray levels) of the low-frequency seabed texture.
    ripple_amp
        Amplitude of sand ripples (stripes across the image).
    weed_frac
        Fraction of the pipe covered by weed blobs.
    weed_bgr
        Colour of the weed blobs.
    light
        Light field: ``"flat"``, ``"vignette"`` (falls to ``1 - light_strength``
        in the corners), ``"hotspot"`` (``1 + light_strength`` at a spot below
        and right of the centre) or ``"gradient"`` (bright bottom, dark top).
    light_strength
        Strength of the light field's variation (see ``light``).
    haze
        Fraction of the water colour mixed in at the top of the image (range
        grows towards the top); 0 = clear water.
    water_bgr
        The veiling light (colour of distant water).
    blur_px
        Gaussian blur sigma in pixels (forward scatter, focus).
    noise_sigma
        Gaussian sensor noise, gray levels.
    snow
        Number of marine-snow specks.
    fish
        Number of fish (dark ellipses).
    parallel_offset_frac
        If not ``None``, a second, thinner pipe parallel to the first, offset by
        this fraction of the width (a distractor; not in the truth mask).
    text
        Text overlay drawn at the top left (white with a black outline).
    letterbox_px, pillarbox_px
        Height of black bars at the top and bottom, width of bars at the sides.
    seed
        Seed of the random generator (texture, noise, weeds, snow, fish).
    """

    shape: tuple[int, int] = (480, 640)
    angle_deg: float = 0.0
    offset_frac: float = 0.0
    far_row_frac: float = 0.0
    width_near_px: float = 90.0
    width_far_px: float = 40.0
    pipe_bgr: tuple[int, int, int] = (200, 200, 190)
    seabed_bgr: tuple[int, int, int] = (90, 110, 100)
    texture_amp: float = 8.0
    ripple_amp: float = 0.0
    weed_frac: float = 0.0
    weed_bgr: tuple[int, int, int] = (40, 90, 60)
    light: Light = "flat"
    light_strength: float = 0.5
    haze: float = 0.0
    water_bgr: tuple[int, int, int] = (170, 140, 60)
    blur_px: float = 1.0
    noise_sigma: float = 4.0
    snow: int = 0
    fish: int = 0
    parallel_offset_frac: float | None = None
    text: str | None = None
    letterbox_px: int = 0
    pillarbox_px: int = 0
    seed: int = 0


@dataclass(frozen=True)
class Scene:
    """A rendered scene and its ground truth.

    Attributes
    ----------
    image
        BGR uint8 image of shape ``spec.shape + (3,)``.
    truth_mask
        (rows, cols) bool: the pipe polygon (inside the picture, bars excluded).
    near_rc, far_rc
        The pipe axis at the near end (last row of the picture) and at the far
        end (first row of the picture, or the pipe's end), ``(row, col)`` in
        pixel coordinates (pixel centres at integers).
    angle_deg
        The axis direction (``spec.angle_deg``).
    spec
        The parameters.
    """

    image: np.ndarray
    truth_mask: np.ndarray
    near_rc: tuple[float, float]
    far_rc: tuple[float, float]
    angle_deg: float
    spec: SceneSpec


def _pipe_polygon(
    spec: SceneSpec,
    *,
    offset_frac: float,
    far_edge_row: float,
    ends_inside: bool,
    last_row: int,
) -> tuple[np.ndarray, tuple[float, float], tuple[float, float]]:
    """Corners (x, y) of the pipe polygon in pixel-edge coordinates, and the axis ends.

    ``far_edge_row`` is the far end (or the top of the picture) in edge
    coordinates (the top edge of row r is r); ``last_row`` is the last row of
    the picture. The end points come back in pixel-centre coordinates.
    """
    rows, cols = spec.shape
    theta = math.radians(spec.angle_deg)
    direction = np.array([math.sin(theta), -math.cos(theta)])  # (x, y), up the image
    normal = np.array([math.cos(theta), math.sin(theta)])
    base = np.array([cols / 2.0 * (1.0 + offset_frac), float(rows)])  # on the bottom edge

    def along(y_edge: float) -> float:
        """Axis parameter s where the axis crosses the row edge y."""
        return (rows - y_edge) / math.cos(theta)

    s_top = along(far_edge_row)
    margin = 0.25 * rows / math.cos(theta)
    s_near = -margin
    s_far = s_top if ends_inside else s_top + margin

    def half_width(s: float) -> float:
        frac = s / s_top
        return 0.5 * (spec.width_near_px + (spec.width_far_px - spec.width_near_px) * frac)

    p_near = base + direction * s_near
    p_far = base + direction * s_far
    w_near, w_far = half_width(s_near), max(half_width(s_far), 0.5)
    corners = np.array(
        [
            p_near - normal * w_near,
            p_far - normal * w_far,
            p_far + normal * w_far,
            p_near + normal * w_near,
        ]
    )
    near_xy = base + direction * along(last_row + 0.5)
    far_xy = base + direction * (s_top if ends_inside else along(far_edge_row + 0.5))
    near_rc = (float(near_xy[1] - 0.5), float(near_xy[0] - 0.5))
    far_rc = (float(far_xy[1] - 0.5), float(far_xy[0] - 0.5))
    return corners, near_rc, far_rc


def _fill(shape: tuple[int, int], corners: np.ndarray) -> np.ndarray:
    out = np.zeros(shape, np.uint8)
    pts = np.round(corners * _ONE).astype(np.int32).reshape(-1, 1, 2)
    cv2.fillPoly(out, [pts], 255, lineType=cv2.LINE_8, shift=_SHIFT)
    return out > 0


def _smooth_noise(rng: np.random.Generator, shape: tuple[int, int], cell_px: int) -> np.ndarray:
    rows, cols = shape
    small = rng.standard_normal((max(2, rows // cell_px), max(2, cols // cell_px)))
    big = cv2.resize(small.astype(np.float32), (cols, rows), interpolation=cv2.INTER_CUBIC)
    return big / max(float(big.std()), 1e-6)


def _light_field(spec: SceneSpec) -> np.ndarray:
    rows, cols = spec.shape
    rr, cc = np.mgrid[0:rows, 0:cols].astype(np.float32)
    field: np.ndarray
    if spec.light == "flat":
        return np.ones((rows, cols), np.float32)
    if spec.light == "vignette":
        rad2 = ((rr - rows / 2) / (rows / 2)) ** 2 + ((cc - cols / 2) / (cols / 2)) ** 2
        field = np.asarray(1.0 - spec.light_strength * rad2 / 2.0, dtype=np.float32)
        return field
    if spec.light == "hotspot":
        sigma = 0.25 * cols
        d2 = (rr - 0.6 * rows) ** 2 + (cc - 0.6 * cols) ** 2
        field = np.asarray(
            0.75 + spec.light_strength * np.exp(-d2 / (2 * sigma**2)), dtype=np.float32
        )
        return field
    if spec.light == "gradient":
        field = np.asarray(1.0 - spec.light_strength * (1.0 - rr / rows), dtype=np.float32)
        return field
    raise ConfigError(
        f"light: expected 'flat', 'vignette', 'hotspot' or 'gradient', got {spec.light!r}"
    )


def render_scene(  # over 80 lines: a flat drawing of one test scene's parts
    spec: SceneSpec | None = None,
) -> Scene:
    """Draw the scene described by ``spec``.

    Parameters
    ----------
    spec
        The scene parameters; ``None`` uses the defaults (a light pipe straight
        up the middle of a 640 x 480 frame).

    Returns
    -------
    Scene
        The BGR image and the ground truth.

    Raises
    ------
    ConfigError
        If a parameter is out of range (shape too small, angle not in
        (-80, 80) degrees, bars covering the picture).
    """
    spec = SceneSpec() if spec is None else spec
    rows, cols = spec.shape
    if rows < 16 or cols < 16:
        raise ConfigError(f"shape: expected at least 16 x 16 pixels, got {spec.shape}")
    if not -80.0 < spec.angle_deg < 80.0:
        raise ConfigError(f"angle_deg: expected a value in (-80, 80), got {spec.angle_deg}")
    if 2 * spec.letterbox_px >= rows - 16 or 2 * spec.pillarbox_px >= cols - 16:
        raise ConfigError(
            f"letterbox_px/pillarbox_px: bars {spec.letterbox_px}/{spec.pillarbox_px} leave "
            f"less than 16 pixels of picture in {spec.shape}"
        )
    rng = np.random.default_rng(spec.seed)
    top, bottom = spec.letterbox_px, rows - 1 - spec.letterbox_px
    far_row = top + spec.far_row_frac * (bottom + 1 - top)
    inside = spec.far_row_frac > 0
    corners, near_rc, far_rc = _pipe_polygon(
        spec,
        offset_frac=spec.offset_frac,
        far_edge_row=far_row,
        ends_inside=inside,
        last_row=bottom,
    )
    pipe = _fill(spec.shape, corners)

    seabed = np.empty((rows, cols, 3), np.float32)
    seabed[:] = np.array(spec.seabed_bgr, np.float32)
    texture = spec.texture_amp * _smooth_noise(rng, spec.shape, 24)
    if spec.ripple_amp > 0:
        rr, cc = np.mgrid[0:rows, 0:cols].astype(np.float32)
        phase = 2 * math.pi * (cc * 0.35 + rr) / 26.0 + _smooth_noise(rng, spec.shape, 80)
        texture = texture + spec.ripple_amp * np.sin(phase)
    seabed += texture[:, :, None]
    scene: np.ndarray = seabed
    if spec.parallel_offset_frac is not None:
        shifted = replace(
            spec, width_near_px=0.5 * spec.width_near_px, width_far_px=0.5 * spec.width_far_px
        )
        other, _, _ = _pipe_polygon(
            shifted,
            offset_frac=spec.offset_frac + spec.parallel_offset_frac,
            far_edge_row=far_row,
            ends_inside=inside,
            last_row=bottom,
        )
        second = _fill(spec.shape, other)
        scene[second] = np.array(spec.pipe_bgr, np.float32) + 0.5 * texture[second][:, None]
    pipe_colour = np.array(spec.pipe_bgr, np.float32) + 0.5 * texture[pipe][:, None]
    scene[pipe] = pipe_colour
    if spec.weed_frac > 0:
        weeds = _smooth_noise(rng, spec.shape, 10) > _quantile_gauss(1.0 - spec.weed_frac)
        weedy = weeds & pipe
        scene[weedy] = np.array(spec.weed_bgr, np.float32) + texture[weedy][:, None]
    for _ in range(spec.fish):
        centre = (int(rng.integers(0, cols)), int(rng.integers(0, rows // 2)))
        axes = (int(rng.integers(8, 22)), int(rng.integers(3, 7)))
        cv2.ellipse(
            scene, centre, axes, float(rng.uniform(0, 180)), 0, 360, (40.0, 45.0, 50.0), -1
        )

    scene *= _light_field(spec)[:, :, None]
    if spec.haze > 0:
        rr = np.arange(rows, dtype=np.float32)[:, None, None]
        mix = spec.haze * (0.35 + 0.65 * (1.0 - rr / rows))
        scene = scene * (1.0 - mix) + np.array(spec.water_bgr, np.float32) * mix
    if spec.blur_px > 0:
        scene = cv2.GaussianBlur(scene, (0, 0), spec.blur_px)
    for _ in range(spec.snow):
        centre = (int(rng.integers(0, cols)), int(rng.integers(0, rows)))
        level = float(rng.uniform(200, 255))
        cv2.circle(scene, centre, int(rng.integers(1, 3)), (level, level, level), -1)
    if spec.noise_sigma > 0:
        scene += rng.normal(0.0, spec.noise_sigma, scene.shape).astype(np.float32)
    image = np.clip(np.rint(scene), 0, 255).astype(np.uint8)
    if spec.text:
        for colour, thick in (((0, 0, 0), 4), ((255, 255, 255), 2)):
            cv2.putText(
                image,
                spec.text,
                (12 + spec.pillarbox_px, 34 + spec.letterbox_px),
                cv2.FONT_HERSHEY_SIMPLEX,
                0.9 * cols / 640,
                colour,
                thick,
                cv2.LINE_AA,
            )
    truth = pipe.copy()
    if spec.letterbox_px:
        image[: spec.letterbox_px] = 0
        image[rows - spec.letterbox_px :] = 0
        truth[: spec.letterbox_px] = False
        truth[rows - spec.letterbox_px :] = False
    if spec.pillarbox_px:
        image[:, : spec.pillarbox_px] = 0
        image[:, cols - spec.pillarbox_px :] = 0
        truth[:, : spec.pillarbox_px] = False
        truth[:, cols - spec.pillarbox_px :] = False
    return Scene(
        image=image,
        truth_mask=truth,
        near_rc=near_rc,
        far_rc=far_rc,
        angle_deg=spec.angle_deg,
        spec=spec,
    )


def _quantile_gauss(p: float) -> float:
    """Standard-normal quantile (Acklam's rational approximation is overkill here)."""
    # Bisection on the error function: accurate to 1e-6, called once per scene.
    lo, hi = -8.0, 8.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if 0.5 * (1.0 + math.erf(mid / math.sqrt(2.0))) < p:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


#: Named scenes standing for the footage described in domain-facts.md.
SCENE_PRESETS: dict[str, SceneSpec] = {
    # The paper's staged scene: a light pipe on a darker floor, even light.
    "staged": SceneSpec(angle_deg=-20.0, offset_frac=0.25),
    # Pale, low-contrast pipe in blue water, blurred by scattering.
    "haze": SceneSpec(
        angle_deg=12.0,
        offset_frac=-0.1,
        pipe_bgr=(175, 170, 150),
        seabed_bgr=(150, 140, 115),
        haze=0.55,
        blur_px=3.0,
        noise_sigma=3.0,
        texture_amp=4.0,
    ),
    # Dark, weed-covered pipe on light rippled sand, green coastal water.
    "weedy": SceneSpec(
        angle_deg=-8.0,
        offset_frac=0.15,
        pipe_bgr=(45, 60, 55),
        seabed_bgr=(150, 185, 190),
        weed_frac=0.25,
        weed_bgr=(60, 110, 80),
        ripple_amp=10.0,
        texture_amp=10.0,
        haze=0.25,
        water_bgr=(120, 150, 90),
    ),
    # Artificial light: strong vignetting.
    "vignette": SceneSpec(angle_deg=25.0, offset_frac=-0.35, light="vignette", light_strength=0.8),
    # Artificial light: a hot spot brighter than the pipe next to it.
    "hotspot": SceneSpec(
        angle_deg=-15.0,
        offset_frac=-0.2,
        light="hotspot",
        light_strength=0.6,
        pipe_bgr=(150, 150, 140),
    ),
    # Letterboxed broadcast footage with a text overlay.
    "letterbox": SceneSpec(angle_deg=10.0, letterbox_px=60, text="ROV-2 DIVE 14 21:03:55"),
    # Marine snow and fish.
    "snow_fish": SceneSpec(angle_deg=-5.0, offset_frac=0.1, snow=120, fish=5),
    # A second, thinner pipe alongside.
    "parallel": SceneSpec(angle_deg=5.0, offset_frac=-0.3, parallel_offset_frac=0.9),
}


def scene_preset(name: str, **changes: object) -> SceneSpec:
    """A preset scene, with some fields changed.

    Parameters
    ----------
    name
        A key of :data:`SCENE_PRESETS`.
    **changes
        Fields of :class:`SceneSpec` to replace (checked by
        ``dataclasses.replace``: an unknown field raises ``TypeError``).

    Returns
    -------
    SceneSpec
        The changed copy.

    Raises
    ------
    ConfigError
        If ``name`` is not a preset.
    """
    if name not in SCENE_PRESETS:
        raise ConfigError(
            f"name: unknown scene preset {name!r}; expected one of {sorted(SCENE_PRESETS)}"
        )
    return replace(SCENE_PRESETS[name], **changes)  # type: ignore[arg-type]
