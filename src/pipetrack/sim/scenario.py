"""Declarative scenarios: pydantic models, TOML loading and the built-ins.

A :class:`Scenario` describes one simulated mission completely: the working
envelope, the pipeline (and distractor pipes), the seabed, the water, the
light, the camera, the vehicle, the mission schedule and the perception
options. It is an immutable, validated, picklable pydantic model, so a
process pool can ship it to workers. Every field has a documented default
(see ``docs/simulator.md``); a TOML file only states what differs.

Units are in the key names (``_m``, ``_deg``, ``_px``, ``_s``); colours are
(R, G, B) reflectances or light levels in ``[0, 1]``.

Every number must be finite and no number may be given as ``true`` /
``false``. Values that set how much work a mission is (the envelope, the
pipes, the seabed's objects, the texture, marine snow, blur) have upper
limits, :data:`LIMITS` (``docs/simulator.md``, "Limits"), so that a
scenario the simulator accepts builds its world in seconds and bounded
memory; a value beyond one is refused when the scenario is validated.
Errors read ``FILE[:LINE]: key: expected ..., got ...`` on one line.
"""

from __future__ import annotations

import functools
import math
import re
import tomllib
import typing
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    ValidationError,
    field_validator,
    model_validator,
)

from pipetrack import _checks
from pipetrack.errors import ConfigError, ScenarioError
from pipetrack.sim.pipeline import make_path

__all__ = [
    "BUILTIN_SCENARIOS",
    "HARD_SCENARIOS",
    "LIMITS",
    "CameraSpec",
    "EnvelopeSpec",
    "LightSpec",
    "MissionSpec",
    "ObjectSpec",
    "PerceptionSpec",
    "PipeSpec",
    "Scenario",
    "ScenarioLimits",
    "SeabedSpec",
    "VehicleSpec",
    "WaterSpec",
    "as_seed",
    "builtin_scenario",
    "load_scenario",
    "loads_scenario",
    "scenario_from_dict",
    "seabed_bounds_m",
]


@dataclass(frozen=True)
class ScenarioLimits:
    """Upper limits on the scenario values that set how much work a mission is.

    Chosen generous for real use and small enough that the world of any
    accepted scenario builds in seconds and well under a gigabyte
    (``docs/simulator.md``, "Limits", gives the reasons).

    Attributes
    ----------
    envelope_length_m, envelope_width_m
        The envelope: a pipeline run of a few kilometres, and room for it to
        wander across.
    pipe_length_m
        Metres of pipe in all (the pipeline and every distractor), along the
        control points: the pipe meshes take about 50 MB per kilometre.
    pipe_points, pipe_gaps
        Control points and buried intervals of one pipe.
    distractors
        Distractor pipes.
    objects_per_m2
        Each of ``rocks_per_m2``, ``weeds_per_m2``, ``debris_per_m2``: 300
        of these rocks (1.2 to 7 cm in radius, 32 cm2 on average) cover the
        sand about once over, a cobble bed.
    seabed_objects
        Objects (rocks, weed clumps and debris together, expected) on the
        seabed the world textures; each is drawn one by one (about 0.1 to
        0.5 ms).
    texture_px
        Texels of a texture whose ``texture_m_per_px`` is given (the
        automatic one stays near 2 Mpx).
    marine_snow
        Mean specks per frame.
    blur_px
        Blur sigma.
    max_steps
        ``mission.max_steps``: 22.5 km of 22.5 cm steps.
    objects, object_parts
        Objects above the seabed (``[[objects]]``: divers, fish schools,
        ropes) and the ellipsoid parts they make in all (a diver is 14, a
        fish 2, a rope one per 10 cm): each part is projected and filled on
        its own every frame (about 10 us).
    """

    envelope_length_m: float = 5_000.0
    envelope_width_m: float = 1_000.0
    pipe_length_m: float = 10_000.0
    pipe_points: int = 10_000
    pipe_gaps: int = 1_000
    distractors: int = 16
    objects_per_m2: float = 300.0
    seabed_objects: int = 100_000
    texture_px: int = 16_000_000
    marine_snow: float = 10_000.0
    blur_px: float = 20.0
    max_steps: int = 100_000
    objects: int = 64
    object_parts: int = 4_000


#: The limits every scenario is validated against.
LIMITS = ScenarioLimits()
_LIMIT_NOTE = "the simulator's limit, docs/simulator.md section Limits"

#: The seabed texture covers the envelope and this much beyond its sides
#: and far end (at most; less when the camera sees less far), plus
#: :data:`SEABED_PAD_M`, and 0.5 m behind its near end.
SEABED_REACH_M = 2.5
SEABED_PAD_M = 0.1
SEABED_BEHIND_M = 0.5


def seabed_bounds_m(
    width_m: float, length_m: float, *, reach_m: float = SEABED_REACH_M
) -> tuple[float, float, float, float]:
    """The rectangle ``(x0, y0, x1, y1)`` of seabed textured for an envelope.

    Parameters
    ----------
    width_m, length_m
        The envelope.
    reach_m
        How far beyond the envelope the camera sees (capped at
        :data:`SEABED_REACH_M`).

    Returns
    -------
    tuple of float
        Metres.
    """
    margin = min(reach_m, SEABED_REACH_M) + SEABED_PAD_M
    return (-margin, -SEABED_BEHIND_M, width_m + margin, length_m + margin)


class _BadValueError(ValueError):
    """A validation problem of one key: ``detail`` reads ``expected ..., got ...``.

    ``key`` is relative to the model that raised it (dotted, ``[i]`` for an
    index); empty for the key pydantic reports.
    """

    def __init__(self, key: str, detail: str) -> None:
        self.key = key
        self.detail = detail
        super().__init__(f"{key}: {detail}" if key else detail)


def _show(value: Any) -> str:
    """A value as the user wrote it (TOML-like), kept short."""
    if isinstance(value, bool):
        text = "true" if value else "false"
    elif value is None:
        text = "nothing"
    elif isinstance(value, float):
        text = repr(value)
    elif isinstance(value, Mapping):
        text = "a table"
    elif isinstance(value, (list, tuple)):
        text = "[" + ", ".join(_show(v) for v in value) + "]"
    else:
        text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def _refuse_bool_for(kind: str) -> Any:
    """A before-validator: pydantic would read ``true`` as 1; refuse it."""

    def refuse(value: Any) -> Any:
        if isinstance(value, bool):
            raise _BadValueError("", f"expected {kind}, got {_show(value)}")
        return value

    return refuse


def as_seed(value: object, *, name: str = "seed") -> int:
    """Check a seed: an integer >= 0 (not a bool).

    Parameters
    ----------
    value
        The seed.
    name
        The parameter named in the error.

    Returns
    -------
    int

    Raises
    ------
    ConfigError
        ``value`` is a bool, not an integer, or negative.
    """
    return _checks.integer(name, value, low=0)


Float = Annotated[float, BeforeValidator(_refuse_bool_for("a number"))]
Int = Annotated[int, BeforeValidator(_refuse_bool_for("an integer"))]
Unit = Annotated[Float, Field(ge=0.0, le=1.0)]
RGB = tuple[Unit, Unit, Unit]
Vec2 = tuple[Float, Float]
Positive = Annotated[Float, Field(gt=0.0)]
NonNegative = Annotated[Float, Field(ge=0.0)]
PerM2 = Annotated[Float, Field(ge=0.0, le=LIMITS.objects_per_m2)]

#: Names of the built-in scenarios, in the order ``pipetrack demo`` shows them.
BUILTIN_SCENARIOS: tuple[str, ...] = (
    "paper",
    "straight",
    "bend",
    "s-curve",
    "gap",
    "turbid",
    "dim",
)
#: Harder named scenarios (issue 19): the looks of real footage the renderer
#: can draw, for reporting how perception and steering hold up. They are not
#: in :data:`BUILTIN_SCENARIOS` (the demo and the ``builtin`` suite), so the
#: figures measured on those stay comparable; :func:`builtin_scenario` and
#: ``pipetrack simulate --scenario`` take them by name.
HARD_SCENARIOS: tuple[str, ...] = ("fouled", "oblique", "seagrass", "diver")


class _Model(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)


class EnvelopeSpec(_Model):
    """The working envelope: the rectangle ``[0, width_m] x [0, length_m]``.

    Attributes
    ----------
    width_m
        Extent across (x).
    length_m
        Extent along (y).
    tolerance_cm
        The drift tolerance (the paper's +-8.0 cm).
    """

    width_m: Annotated[Float, Field(gt=0.0, le=LIMITS.envelope_width_m)] = 1.5
    length_m: Annotated[Float, Field(gt=0.0, le=LIMITS.envelope_length_m)] = 2.0
    tolerance_cm: Positive = 8.0


class PipeSpec(_Model):
    """A pipe lying on the seabed.

    Attributes
    ----------
    points_m
        Control points ``[[x, y], ...]`` of the centreline (>= 2).
    shape
        ``"polyline"`` or ``"smooth"`` (Catmull-Rom through the points).
    diameter_m
        Outer diameter.
    appearance
        ``"pale"`` (lighter than sand, concrete-coated), ``"dark"`` (dark
        coating) or ``"weedy"`` (dark with weed patches).
    albedo_rgb
        Override of the appearance's base reflectance.
    gaps_m
        Arc-length intervals ``[start, end]`` where the pipe is buried.
    mound
        Draw a sand mound over buried sections.
    burial
        Fraction of the diameter sunk into the sand everywhere, ``[0, 0.9]``.
    """

    points_m: tuple[Vec2, ...] = Field(min_length=2, max_length=LIMITS.pipe_points)
    shape: Literal["polyline", "smooth"] = "polyline"
    diameter_m: Annotated[Float, Field(gt=0.0, le=2.0)] = 0.08
    appearance: Literal["pale", "dark", "weedy"] = "pale"
    albedo_rgb: RGB | None = None
    gaps_m: tuple[Vec2, ...] = Field(default=(), max_length=LIMITS.pipe_gaps)
    mound: bool = True
    burial: Annotated[Float, Field(ge=0.0, le=0.9)] = 0.0

    @property
    def control_length_m(self) -> float:
        """Length of the polyline through the control points (what :data:`LIMITS` bounds)."""
        return float(
            sum(
                math.dist(a, b) for a, b in zip(self.points_m[:-1], self.points_m[1:], strict=True)
            )
        )

    @model_validator(mode="after")
    def _check_geometry(self) -> PipeSpec:
        length = self.control_length_m
        if length > LIMITS.pipe_length_m:
            raise _BadValueError(
                "points_m",
                f"a pipe at most {LIMITS.pipe_length_m:g} m long ({_LIMIT_NOTE}), "
                f"got {length:.6g} m",
            )
        try:
            make_path(
                self.points_m,
                shape=self.shape,
                diameter_m=self.diameter_m,
                gaps_m=self.gaps_m,
                name="points_m",
                gaps_name="gaps_m",
            )
        except ScenarioError as exc:
            key, _, detail = str(exc).partition(": ")
            raise _BadValueError(key, detail) from None
        return self


class SeabedSpec(_Model):
    """The procedural seabed texture (see :mod:`pipetrack.sim.seabed`).

    Attributes
    ----------
    seed
        Texture seed; ``None`` derives it from the scenario's seed.
    sand_rgb
        Mean sand reflectance.
    variation
        Relative amplitude of the multi-scale brightness noise.
    ripple_amplitude
        Relative amplitude of sand ripples.
    ripple_wavelength_m
        Crest-to-crest distance of the ripples.
    ripple_direction_deg
        Direction of the crests (0 = crests along y).
    rocks_per_m2, weeds_per_m2, debris_per_m2
        Densities of rocks, weed clumps and flat debris.
    texture_m_per_px
        Texture resolution; ``None`` picks it from the camera's nearest
        ground footprint (coarser where needed to keep the texture near 2 Mpx).
    """

    seed: Annotated[Int, Field(ge=0)] | None = None
    sand_rgb: RGB = (0.72, 0.64, 0.50)
    variation: Annotated[Float, Field(ge=0.0, le=1.0)] = 0.10
    ripple_amplitude: Annotated[Float, Field(ge=0.0, le=1.0)] = 0.08
    ripple_wavelength_m: Positive = 0.09
    ripple_direction_deg: Float = 20.0
    rocks_per_m2: PerM2 = 0.8
    weeds_per_m2: PerM2 = 0.3
    debris_per_m2: PerM2 = 0.0
    texture_m_per_px: Annotated[Float, Field(gt=0.0005, le=0.05)] | None = None


class WaterSpec(_Model):
    """The water body (see :mod:`pipetrack.sim.water`).

    Attributes
    ----------
    jerlov
        Jerlov water type preset: ``"I"``, ``"III"``, ``"3C"``, ``"5C"``, ``"9C"``.
    beta_d_rgb_per_m, beta_b_rgb_per_m
        Overrides of the direct and backscatter coefficients (per metre, R G B).
    veiling_rgb
        Override of the veiling-light colour.
    depth_m
        Water above the seabed; filters the ambient light.
    """

    jerlov: Literal["I", "III", "3C", "5C", "9C"] = "I"
    beta_d_rgb_per_m: tuple[NonNegative, NonNegative, NonNegative] | None = None
    beta_b_rgb_per_m: tuple[NonNegative, NonNegative, NonNegative] | None = None
    veiling_rgb: RGB | None = None
    depth_m: NonNegative = 2.0


class LightSpec(_Model):
    """Ambient light, the vehicle's lamp and the lens.

    Attributes
    ----------
    ambient
        Downwelling light at the surface (1 = bright day).
    lamp
        Lamp irradiance at 1 m on its axis, same units.
    lamp_cone_deg
        Off-axis angle where the lamp falls to 1/e.
    lamp_backscatter
        Share of the lamp that lights the water column (veiling light).
    vignetting
        Lens fall-off at the image corners, ``[0, 1]``.
    """

    ambient: NonNegative = 1.0
    lamp: NonNegative = 0.3
    lamp_cone_deg: Annotated[Float, Field(gt=1.0, le=120.0)] = 40.0
    lamp_backscatter: NonNegative = 0.3
    vignetting: Annotated[Float, Field(ge=0.0, le=1.0)] = 0.3


class CameraSpec(_Model):
    """The forward-looking pinhole camera and its sensor.

    The default geometry (0.7 m above the seabed, 49.5 deg down, 49 deg
    vertical field of view) is chosen so that each of the 5 equal-height
    image segments sees the ground row its step lands on (0.225 k m ahead)
    as well as a pinhole allows; ``docs/simulator.md`` gives the numbers.

    Attributes
    ----------
    width_px, height_px
        Image size (smaller sizes make suites cheaper).
    height_m
        Camera height above the seabed.
    pitch_deg
        Downward tilt of the optical axis from the horizontal.
    vfov_deg
        Vertical field of view (square pixels: the horizontal follows).
    exposure
        ``"auto"`` (gain so the seabed's mean level is ``target_level``,
        at most ``max_gain``) or a fixed gain.
    target_level, max_gain
        Auto-exposure target (fraction of full scale) and gain limit.
    read_noise_dn
        Read noise (DN, at gain 1).
    shot_noise
        Shot-noise variance per DN of signal (at gain 1): Poisson-Gaussian.
    marine_snow
        Mean number of marine-snow specks per frame.
    blur_px
        Gaussian blur sigma (forward scatter, defocus); 0 = none.
    max_range_m
        Rays longer than this see only water.
    """

    width_px: Annotated[Int, Field(ge=32, le=4096)] = 640
    height_px: Annotated[Int, Field(ge=24, le=4096)] = 480
    height_m: Positive = 0.7
    pitch_deg: Annotated[Float, Field(gt=0.0, le=90.0)] = 49.5
    vfov_deg: Annotated[Float, Field(gt=5.0, lt=150.0)] = 49.0
    exposure: Literal["auto"] | Positive = "auto"
    target_level: Annotated[Float, Field(gt=0.0, lt=1.0)] = 0.45
    max_gain: Positive = 6.0
    read_noise_dn: NonNegative = 1.5
    shot_noise: NonNegative = 0.3
    marine_snow: Annotated[Float, Field(ge=0.0, le=LIMITS.marine_snow)] = 20.0
    blur_px: Annotated[Float, Field(ge=0.0, le=LIMITS.blur_px)] = 0.0
    max_range_m: Positive = 30.0


class VehicleSpec(_Model):
    """The vehicle's start pose and its motion model (see :mod:`pipetrack.sim.vehicle`).

    Attributes
    ----------
    start_m
        Start position ``[x, y]``.
    heading_deg
        Start heading (0 = +y, positive turns right, towards +x).
    step_m
        Forward advance per step along the heading at capture.
    max_step_angle_deg
        Limit of ``|set point - 90|``.
    max_turn_deg_per_step
        Limit of the change of travel direction from one step to the next.
    current_m_per_step
        Water current: displacement ``[dx, dy]`` added to every step.
    noise_angle_deg, noise_step_frac
        Actuator noise: sigma of the travel direction and of the relative
        step length (seeded).
    speed_m_per_s
        Cruise speed, for the mission timeline.
    set_point_mode
        How a set point becomes a step (see :mod:`pipetrack.sim.vehicle`):
        ``"lateral"`` (default: the set point says where across the step's
        row the vehicle goes, ``(s - 90) / 90`` of the half-width the camera
        sees there), ``"bearing"`` (the bearing, from the capture position,
        of that point) or ``"heading"`` (the step's direction of travel
        relative to the capture heading).
    guidance
        How the steps of one image reach their rows' targets
        (:mod:`pipetrack.sim.guidance`): ``"plan"`` (default: the autopilot
        plans all the image's steps at once within the limits) or
        ``"greedy"`` (each step heads for its own row, then the limits clip
        it). ``"heading"`` set points are directions, not targets: always
        greedy.
    """

    start_m: Vec2 = (0.75, 0.0)
    heading_deg: Annotated[Float, Field(ge=-180.0, le=180.0)] = 0.0
    step_m: Annotated[Float, Field(gt=0.0, le=5.0)] = 0.225
    max_step_angle_deg: Annotated[Float, Field(gt=0.0, lt=90.0)] = 60.0
    max_turn_deg_per_step: Annotated[Float, Field(gt=0.0, le=180.0)] = 60.0
    current_m_per_step: Vec2 = (0.0, 0.0)
    noise_angle_deg: NonNegative = 0.0
    noise_step_frac: Annotated[Float, Field(ge=0.0, le=0.5)] = 0.0
    speed_m_per_s: Positive = 0.25
    set_point_mode: Literal["lateral", "heading", "bearing"] = "lateral"
    guidance: Literal["plan", "greedy"] = "plan"


Vec3 = tuple[Float, Float, Float]

#: Ellipsoid parts of one diver and of one fish (see :mod:`pipetrack.sim.objects`);
#: a rope has one per :data:`ROPE_PART_M` of its length.
DIVER_PARTS = 14
FISH_PARTS = 2
ROPE_PART_M = 0.1


class ObjectSpec(_Model):
    """An object above the seabed (``[[objects]]``; see :mod:`pipetrack.sim.objects`).

    Objects are drawn over the seabed and the pipes with the same camera and
    water model, hide what is behind them and cast no shadow; they are not
    pipes (the metrics and the oracle know only the pipeline). What is not
    given (a diver's kick and suit, each fish's place, size and shade) is
    drawn from the scenario's seed.

    Attributes
    ----------
    kind
        ``"diver"`` (a swimmer: body, head, a light tank, arms, legs and
        fins, dark suit), ``"fish"`` (a school of ``count``) or ``"rope"``
        (a line through ``points_m``).
    position_m
        Diver: the body's centre ``[x, y]`` (scenario metres); fish: the
        school's centre.
    altitude_m
        Height of that centre above the seabed.
    heading_deg
        Direction the diver or the school swims (0 = +y, positive towards +x).
    length_m
        A diver's length from head to fin tips (default 2.0 m: 1.75 m tall
        with fins); a fish's body length (default 0.25 m; each fish 0.6-1.4x).
    speed_m_per_frame
        Swimming speed along ``heading_deg``: the object is at
        ``position_m + speed_m_per_frame * frame_index`` in frame
        ``frame_index`` (a mission's frame index: 0 for its first image).
    count, spread_m
        Fish in the school, scattered within ``spread_m`` of its centre
        (and half that up and down).
    rgb
        Diver: the suit; fish: the body; rope: the rope. ``None`` draws it
        from the seed (a dark suit; grey-silver fish; a yellow or orange rope).
    tank_rgb
        The diver's tank (``None``: a light grey or yellow, from the seed).
    points_m
        Rope: ``[[x, y, height above the seabed], ...]`` (>= 2 points).
    diameter_m
        Rope thickness.
    """

    kind: Literal["diver", "fish", "rope"]
    position_m: Vec2 = (0.75, 1.0)
    altitude_m: Annotated[Float, Field(ge=0.0, le=100.0)] = 0.5
    heading_deg: Float = 0.0
    length_m: Annotated[Float, Field(gt=0.0, le=5.0)] | None = None
    speed_m_per_frame: Annotated[Float, Field(ge=-10.0, le=10.0)] = 0.0
    count: Annotated[Int, Field(ge=1, le=LIMITS.object_parts // FISH_PARTS)] = 1
    spread_m: Annotated[Float, Field(ge=0.0, le=100.0)] = 0.5
    rgb: RGB | None = None
    tank_rgb: RGB | None = None
    points_m: tuple[Vec3, ...] = Field(default=(), max_length=LIMITS.object_parts)
    diameter_m: Annotated[Float, Field(gt=0.0, le=0.5)] = 0.02

    @property
    def n_parts(self) -> int:
        """Ellipsoid parts this object is drawn with (what :data:`LIMITS` bounds)."""
        if self.kind == "diver":
            return DIVER_PARTS
        if self.kind == "fish":
            return FISH_PARTS * self.count
        return sum(
            max(1, math.ceil(math.dist(a, b) / ROPE_PART_M))
            for a, b in zip(self.points_m[:-1], self.points_m[1:], strict=True)
        )

    def mirrored(self, width_m: float) -> ObjectSpec:
        """The mirror image about ``x = width_m / 2`` (see :meth:`Scenario.mirrored`)."""
        return self.model_copy(
            update={
                "position_m": (width_m - self.position_m[0], self.position_m[1]),
                "heading_deg": -self.heading_deg,
                "points_m": tuple((width_m - x, y, z) for x, y, z in self.points_m),
            }
        )

    @model_validator(mode="after")
    def _check_kind(self) -> ObjectSpec:
        if self.kind == "rope" and len(self.points_m) < 2:
            raise _BadValueError(
                "points_m",
                f"at least 2 points [x, y, height] for a rope, got {len(self.points_m)}",
            )
        if self.kind != "rope" and self.points_m:
            raise _BadValueError(
                "points_m", f"no points for a {self.kind} (only a rope has them), got some"
            )
        if self.kind != "fish" and self.count != 1:
            raise _BadValueError("count", f"1 for a {self.kind} (a school of fish has a count)")
        if self.kind != "diver" and self.tank_rgb is not None:
            raise _BadValueError("tank_rgb", f"no tank for a {self.kind} (only a diver has one)")
        if self.kind == "rope" and self.length_m is not None:
            raise _BadValueError("length_m", "no length for a rope (its points_m give it)")
        if self.kind == "rope" and any(
            a == b for a, b in zip(self.points_m[:-1], self.points_m[1:], strict=True)
        ):
            raise _BadValueError(
                "points_m", "consecutive rope points that differ, got a point repeated"
            )
        return self


class MissionSpec(_Model):
    """The mission loop (see :mod:`pipetrack.sim.mission`).

    Attributes
    ----------
    schedule
        ``"paper"`` (capture, decide, run 5 steps, repeat) or ``"pipelined"``
        (the paper's Fig. 11: the next image is captured before the last
        ``overlap_steps`` steps and processed while they run).
    steps_per_image
        Steps driven by one image (the paper's 5; at most the number of
        image segments).
    overlap_steps
        Steps of overlap in the pipelined schedule (Fig. 11: 2).
    max_images
        Stop after this many images (the paper's experiment: 1).
    max_steps
        Safety limit on the number of steps.
    latency_s
        Modelled processing time per image, for the timeline.
    stop_at_pipe_end
        End the mission when the vehicle has passed the end of the pipe.
    """

    schedule: Literal["paper", "pipelined"] = "paper"
    steps_per_image: Annotated[Int, Field(ge=1, le=20)] = 5
    overlap_steps: Annotated[Int, Field(ge=0, le=19)] = 2
    max_images: Annotated[Int, Field(ge=1)] | None = None
    max_steps: Annotated[Int, Field(ge=1, le=LIMITS.max_steps)] = 400
    latency_s: NonNegative = 0.5
    stop_at_pipe_end: bool = True

    @model_validator(mode="after")
    def _check_overlap(self) -> MissionSpec:
        if self.overlap_steps >= self.steps_per_image:
            raise _BadValueError(
                "overlap_steps",
                f"less than steps_per_image ({self.steps_per_image}), got {self.overlap_steps}",
            )
        return self


#: Vision options that a scenario sets with its own keys (perception.band, ...).
_SCENARIO_VISION_KEYS = {
    "band": "band",
    "polarity": "polarity",
    "n_segments": "n_segments",
    "segmentation": "segmentation",
    "camera": "segmentation and the scenario's camera",
    "ground_range_m": "segmentation",
}


class PerceptionSpec(_Model):
    """Options passed to :func:`pipetrack.vision.perceive`.

    Attributes
    ----------
    band
        ``[T1, T2]`` grey band of Eq. (1); ``None`` = automatic.
    polarity
        ``"auto"``, ``"light"`` or ``"dark"``.
    segmentation
        ``"equal-height"`` (the paper's cut of the picture), ``"equal-ground"``
        (equal ground distances over all the camera sees) or ``"steps"``
        (equal-ground segments centred on the step rows, segment ``k`` spanning
        ``(k - 1/2)`` to ``(k + 1/2)`` steps ahead: the cut between its halves
        is on the row its step lands on; uses the camera and the step).
    memory
        Use the stateful :class:`pipetrack.vision.Tracker` instead of ``perceive``.
    n_segments
        Image segments (the paper's 5).
    options
        Every other perception option, as a TOML table of
        :class:`pipetrack.vision.VisionOptions` group tables or flat keys
        (``[perception.options.recovery] far_hysteresis = false``,
        ``[perception.options] method = "learned"``; docs/vision.md,
        *Options*). Held as sorted ``(flat name, value)`` pairs, the
        non-default ones. The band, polarity, segments and camera are set by
        the keys above and the scenario's camera, not here.
    """

    band: (
        tuple[Annotated[Int, Field(ge=0, le=255)], Annotated[Int, Field(ge=0, le=255)]] | None
    ) = None
    polarity: Literal["auto", "light", "dark"] = "auto"
    segmentation: Literal["equal-height", "equal-ground", "steps"] = "steps"
    memory: bool = False
    n_segments: Annotated[Int, Field(ge=1, le=20)] = 5
    # Left out of dumps while empty, so that the fingerprints of suites made
    # before this key existed (paper_tuned.json) still hold.
    options: tuple[tuple[str, Any], ...] = Field(default=(), exclude_if=lambda v: not v)

    @field_validator("options", mode="before")
    @classmethod
    def _check_options(cls, value: object) -> tuple[tuple[str, Any], ...]:
        from pipetrack.vision import VisionOptions

        if isinstance(value, tuple | list) and all(
            isinstance(item, tuple | list) and len(item) == 2 for item in value
        ):
            value = {str(k): v for k, v in value}
        if not isinstance(value, Mapping):
            raise _BadValueError("", f"expected a table of vision options, got {_show(value)}")
        try:
            options = VisionOptions.from_mapping(value, source="options")
        except ConfigError as exc:
            detail = str(exc).removeprefix("options: ")
            raise _BadValueError("", detail) from None
        flat, default = options.flat(), VisionOptions().flat()
        for name in _SCENARIO_VISION_KEYS:
            if flat[name] != default[name]:
                raise _BadValueError(
                    name, f"set by perception.{_SCENARIO_VISION_KEYS[name]}, not in options"
                )
        return tuple(sorted((k, v) for k, v in flat.items() if v != default[k]))


class Scenario(_Model):
    """One complete simulated mission.

    Attributes
    ----------
    name
        Short name (used for output folders).
    description
        One line for tables and docs.
    seed
        Master seed: seabed, sensor noise, marine snow and actuator noise
        derive from it (``run_mission(seed=...)`` overrides it).
    envelope, pipeline, distractors, seabed, water, light, camera, vehicle, mission, perception
        The parts; see each spec class.
    objects
        Objects above the seabed (divers, fish, ropes), :class:`ObjectSpec`.
    mirror_render
        Internal to :meth:`mirrored`: render the mirror image of the
        un-mirrored world (exact mirror symmetry of the images).
    """

    name: Annotated[str, Field(min_length=1, max_length=80)]
    description: str = ""
    seed: Annotated[Int, Field(ge=0)] = 0
    envelope: EnvelopeSpec = EnvelopeSpec()
    pipeline: PipeSpec
    distractors: tuple[PipeSpec, ...] = Field(default=(), max_length=LIMITS.distractors)
    seabed: SeabedSpec = SeabedSpec()
    water: WaterSpec = WaterSpec()
    light: LightSpec = LightSpec()
    camera: CameraSpec = CameraSpec()
    vehicle: VehicleSpec = VehicleSpec()
    mission: MissionSpec = MissionSpec()
    perception: PerceptionSpec = PerceptionSpec()
    # Left out of dumps while empty, so that the fingerprints of suites made
    # before this key existed (paper_tuned.json) still hold.
    objects: tuple[ObjectSpec, ...] = Field(
        default=(), max_length=LIMITS.objects, exclude_if=lambda v: not v
    )
    mirror_render: bool = False

    @model_validator(mode="after")
    def _check_name(self) -> Scenario:
        if not re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9_.+-]*", self.name):
            raise _BadValueError(
                "name",
                f"letters, digits and '_.+-' (used in file names), got {_show(self.name)}",
            )
        return self

    @model_validator(mode="after")
    def _check_parts_agree(self) -> Scenario:
        n_segments = self.perception.n_segments
        if self.mission.steps_per_image > n_segments:
            raise _BadValueError(
                "mission.steps_per_image",
                f"expected at most perception.n_segments ({n_segments}): each step needs its "
                f"own image segment, got {self.mission.steps_per_image}",
            )
        env = self.envelope
        x, y = self.vehicle.start_m
        if not (0.0 <= x <= env.width_m and 0.0 <= y <= env.length_m):
            raise _BadValueError(
                "vehicle.start_m",
                f"expected a point inside the envelope [0, {env.width_m:g}] x "
                f"[0, {env.length_m:g}] m, got {_show(self.vehicle.start_m)}",
            )
        _check_pipes(self)
        _check_seabed(self)
        _check_objects(self)
        return self

    def updated(self, changes: Mapping[str, Any], *, source: str = "<updated>") -> Scenario:
        """A validated copy with dotted keys replaced.

        Parameters
        ----------
        changes
            ``{"camera.width_px": 160, "water.jerlov": "5C", ...}``.
        source
            Named in error messages (e.g. ``"paper.toml with --set"``).

        Returns
        -------
        Scenario

        Raises
        ------
        ScenarioError
            Unknown key or invalid value: ``SOURCE: key: expected ..., got ...``.
        """
        data = self.model_dump()
        for key, value in changes.items():
            node: Any = data
            parts = key.split(".")
            for depth, part in enumerate(parts):
                if not isinstance(node, dict) or part not in node:
                    raise ScenarioError(f"{source}: {key}: {_unknown_key(parts[:depth], part)}")
                if depth == len(parts) - 1:
                    node[part] = value
                else:
                    node = node[part]
        return scenario_from_dict(data, source=source)

    def mirrored(self) -> Scenario:
        """The left-right mirror image about the envelope's centre line.

        Every x coordinate ``x`` becomes ``width - x``, headings and the
        current's x component change sign, and rendering becomes the exact
        mirror image of the original world's (``mirror_render`` toggles: the
        renderer draws the un-mirrored world, seabed texture included, and
        flips the image). A mission in the mirrored
        scenario should follow the mirror image of the original path.
        """
        w = self.envelope.width_m

        def pipe(p: PipeSpec) -> PipeSpec:
            pts = tuple((w - x, y) for x, y in p.points_m)
            return p.model_copy(update={"points_m": pts})

        veh = self.vehicle.model_copy(
            update={
                "start_m": (w - self.vehicle.start_m[0], self.vehicle.start_m[1]),
                "heading_deg": -self.vehicle.heading_deg,
                "current_m_per_step": (
                    -self.vehicle.current_m_per_step[0],
                    self.vehicle.current_m_per_step[1],
                ),
            }
        )
        return self.model_copy(
            update={
                "name": f"{self.name}-mirrored",
                "pipeline": pipe(self.pipeline),
                "distractors": tuple(pipe(p) for p in self.distractors),
                "objects": tuple(o.mirrored(w) for o in self.objects),
                "vehicle": veh,
                "mirror_render": not self.mirror_render,
            }
        )


# --------------------------------------------------------------------------- loading


def _pipes(scenario: Scenario) -> list[tuple[str, PipeSpec]]:
    return [("pipeline", scenario.pipeline)] + [
        (f"distractors[{i}]", d) for i, d in enumerate(scenario.distractors)
    ]


def _check_pipes(scenario: Scenario) -> None:
    """All pipes together within the length limit."""
    total = 0.0
    for key, pipe in _pipes(scenario):
        total += pipe.control_length_m
        if total > LIMITS.pipe_length_m:
            raise _BadValueError(
                f"{key}.points_m",
                f"expected at most {LIMITS.pipe_length_m:g} m of pipe in all, pipeline and "
                f"distractors ({_LIMIT_NOTE}), got {total:.6g} m up to this pipe",
            )


def _check_seabed(scenario: Scenario) -> None:
    """The seabed's objects and an explicit texture within the limits."""
    env, bed = scenario.envelope, scenario.seabed
    x0, y0, x1, y1 = seabed_bounds_m(env.width_m, env.length_m)
    area = (x1 - x0) * (y1 - y0)
    densities = {
        "rocks_per_m2": bed.rocks_per_m2,
        "weeds_per_m2": bed.weeds_per_m2,
        "debris_per_m2": bed.debris_per_m2,
    }
    count = sum(densities.values()) * area
    if count > LIMITS.seabed_objects:
        key = max(densities, key=lambda k: densities[k])
        sum_text = " + ".join(f"{v:g}" for v in densities.values())
        raise _BadValueError(
            f"seabed.{key}",
            f"expected at most {LIMITS.seabed_objects:,} rocks, weed clumps and debris in all "
            f"on the {area:,.0f} m2 of seabed this envelope textures ({_LIMIT_NOTE}; lower "
            "the densities or the envelope), "
            f"got ({sum_text}) per m2, about {count:,.0f}",
        )
    res = bed.texture_m_per_px
    if res is not None and area / res**2 > LIMITS.texture_px:
        raise _BadValueError(
            "seabed.texture_m_per_px",
            f"expected at least {math.sqrt(area / LIMITS.texture_px):.4g} m per texel over the "
            f"{area:,.0f} m2 of seabed this envelope textures (at most "
            f"{LIMITS.texture_px:,} texels, {_LIMIT_NOTE}), got {res:g}",
        )


def _check_objects(scenario: Scenario) -> None:
    """All objects' parts together within the limit."""
    total = 0
    for i, obj in enumerate(scenario.objects):
        total += obj.n_parts
        if total > LIMITS.object_parts:
            raise _BadValueError(
                f"objects[{i}]",
                f"expected at most {LIMITS.object_parts:,} object parts in all ({_LIMIT_NOTE}: "
                "a diver is 14, a fish 2, a rope one per 10 cm), "
                f"got {total:,} up to this object",
            )


def _key_line(text: str, loc: tuple[int | str, ...]) -> int | None:
    """Best-effort 1-based line of a dotted key in TOML text."""
    lines = text.splitlines()
    names = [p for p in loc if isinstance(p, str)]
    if not names:
        return None
    start = 0
    # find the innermost table header that matches a prefix of the key
    for depth in range(len(names) - 1, 0, -1):
        header = re.compile(r"^\s*\[\[?\s*" + re.escape(".".join(names[:depth])) + r"\s*\]\]?\s*$")
        for i, line in enumerate(lines):
            if header.match(line):
                start = i
                break
        else:
            continue
        break
    key = re.compile(r"^\s*(" + re.escape(names[-1]) + r"|\"" + re.escape(names[-1]) + r"\")\s*=")
    for i in range(start, len(lines)):
        if key.match(lines[i]):
            return i + 1
    return start + 1 if start else None


def _model_at(parts: Sequence[int | str]) -> type[BaseModel] | None:
    """The model class holding the keys under ``parts`` (None if not a table)."""
    model: type[BaseModel] = Scenario
    for part in parts:
        if isinstance(part, int):
            continue
        field = model.model_fields.get(part)
        if field is None:
            return None
        found = _model_in(field.annotation)
        if found is None:
            return None
        model = found
    return model


def _model_in(annotation: Any) -> type[BaseModel] | None:
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    for arg in typing.get_args(annotation):
        found = _model_in(arg)
        if found is not None:
            return found
    return None


def _unknown_key(parents: Sequence[int | str], name: str) -> str:
    model = _model_at(parents)
    where = "the scenario's top level" if not parents else f"[{_dotted(parents)}]"
    if model is None:
        return f"expected a table at {_dotted(parents)}, got the key {name!r} under a value"
    known = ", ".join(model.model_fields)
    return f"expected a key of {where} ({known}), got the unknown key {name!r}"


def _dotted(loc: Sequence[int | str]) -> str:
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else part)
    return out


def _clean_loc(loc: Sequence[int | str]) -> tuple[int | str, ...]:
    """Drop the union members pydantic names in a location (``literal['auto']``, ``float``)."""
    tags = {"int", "float", "str", "bool", "none", "tuple", "list", "dict"}
    return tuple(
        p
        for p in loc
        if isinstance(p, int) or (re.fullmatch(r"[a-z][a-z0-9_]*", p) and p not in tags)
    )


#: Keys whose upper bound is one of :data:`LIMITS` (``[i]`` indices dropped).
_LIMITED_KEYS = frozenset(
    {
        "envelope.width_m",
        "envelope.length_m",
        "seabed.rocks_per_m2",
        "seabed.weeds_per_m2",
        "seabed.debris_per_m2",
        "camera.marine_snow",
        "camera.blur_px",
        "mission.max_steps",
        "pipeline.points_m",
        "pipeline.gaps_m",
        "distractors",
        "distractors.points_m",
        "distractors.gaps_m",
        "objects",
        "objects.count",
        "objects.points_m",
    }
)


def _expected(err: Mapping[str, Any], dotted: str) -> str:
    """What pydantic's error says was expected, as ``expected ...``."""
    kind = str(err.get("type", ""))
    ctx = err.get("ctx") or {}
    bounds = {
        "greater_than": (">", "gt"),
        "greater_than_equal": (">=", "ge"),
        "less_than": ("<", "lt"),
        "less_than_equal": ("<=", "le"),
    }
    if kind in bounds:
        symbol, name = bounds[kind]
        limit = ctx.get(name)
        shown = f"{limit:g}" if isinstance(limit, (int, float)) else _show(limit)
        text = f"a value {symbol} {shown}"
    elif kind == "finite_number":
        text = "a finite number"
    elif kind.startswith("int_"):
        text = "an integer"
    elif kind.startswith("float_"):
        text = "a number"
    elif kind.startswith("bool_"):
        text = "true or false"
    elif kind.startswith("string_type"):
        text = "a string"
    elif kind == "string_too_short":
        text = f"at least {ctx.get('min_length')} characters"
    elif kind == "string_too_long":
        text = f"at most {ctx.get('max_length')} characters"
    elif kind == "literal_error":
        text = f"one of {ctx.get('expected')}"
    elif kind == "too_short":
        text = f"at least {ctx.get('min_length')} items"
    elif kind == "too_long":
        text = f"at most {ctx.get('max_length')} items"
    elif kind in ("tuple_type", "list_type"):
        text = "a list"
    elif kind in ("model_type", "dict_type", "model_attributes_type"):
        text = "a table"
    elif kind == "missing":
        text = "a value (the key is required)"
    else:
        text = str(err.get("msg", "a valid value"))
    generic = re.sub(r"\[\d+\]", "", dotted)
    if kind in ("less_than_equal", "too_long") and generic in _LIMITED_KEYS:
        text += f" ({_LIMIT_NOTE})"
    return text


def _format_validation(exc: ValidationError, *, source: str, text: str | None) -> str:
    problems: dict[str, tuple[tuple[int | str, ...], list[str], str]] = {}
    for err in exc.errors(include_url=False):
        loc = _clean_loc(tuple(err.get("loc", ())))
        ctx_error = (err.get("ctx") or {}).get("error")
        kind = err.get("type")
        if isinstance(ctx_error, _BadValueError):
            if ctx_error.key:
                extra = re.findall(r"[^.\[\]]+|\[\d+\]", ctx_error.key)
                loc = loc + tuple(int(p[1:-1]) if p.startswith("[") else p for p in extra)
            detail = ctx_error.detail
            expected, _, got = detail.removeprefix("expected ").rpartition(", got ")
            if not expected:
                expected, got = detail, ""
        elif kind == "extra_forbidden":
            expected = _unknown_key(loc[:-1], str(loc[-1])).removeprefix("expected ")
            expected, _, got = expected.rpartition(", got ")
        else:
            expected = _expected(err, _dotted(loc))
            got = "nothing" if kind == "missing" else _show(err.get("input"))
        key = _dotted(loc) or "<top level>"
        entry = problems.setdefault(key, (loc, [], got))
        if expected not in entry[1]:
            entry[1].append(expected)
    # a list with a bad item is also reported too short (pydantic drops the item): keep the item
    for key in [k for k in problems if any(o != k and o.startswith(k + "[") for o in problems)]:
        del problems[key]
    parts: list[str] = []
    for key, (loc, expected_list, got) in problems.items():
        where = source
        if text is not None:
            line = _key_line(text, loc)
            if line is not None:
                where = f"{source}:{line}"
        detail = f"expected {' or '.join(expected_list)}"
        if got:
            detail += f", got {got}"
        parts.append(f"{where}: {key}: {detail}")
    return "; ".join(parts)


def scenario_from_dict(
    data: Mapping[str, Any], *, source: str = "<dict>", text: str | None = None
) -> Scenario:
    """Validate a plain mapping into a :class:`Scenario`.

    Parameters
    ----------
    data
        The parsed TOML (or any mapping of the same shape).
    source
        Named in error messages (a file path).
    text
        The original text, to report line numbers.

    Raises
    ------
    ScenarioError
        Naming the source, the key, the bad value and what was expected.
    """
    try:
        return Scenario.model_validate(dict(data))
    except ValidationError as exc:
        raise ScenarioError(_format_validation(exc, source=source, text=text)) from None


def loads_scenario(text: str, *, source: str = "<text>") -> Scenario:
    """Parse scenario TOML text.

    Parameters
    ----------
    text
        TOML.
    source
        Named in error messages.

    Raises
    ------
    ScenarioError
        TOML syntax errors (with line and column) and invalid values.
    """
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{source}: TOML syntax error: {exc}") from None
    return scenario_from_dict(data, source=source, text=text)


def load_scenario(path: str | Path) -> Scenario:
    """Load a scenario TOML file.

    Parameters
    ----------
    path
        The file.

    Returns
    -------
    Scenario

    Raises
    ------
    ScenarioError
        When the file is missing, not TOML, or has an invalid or unknown key;
        the message names the file (and line) and the key.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ScenarioError(f"{p}: scenario file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"{p}: cannot read scenario file: {exc}") from None
    return loads_scenario(text, source=str(p))


@functools.cache
def _builtin(name: str) -> Scenario:
    res = resources.files("pipetrack.sim").joinpath("scenarios").joinpath(f"{name}.toml")
    text = res.read_text(encoding="utf-8")
    return loads_scenario(text, source=f"<builtin {name}>")


def builtin_scenario(name: str) -> Scenario:
    """A built-in named scenario.

    Parameters
    ----------
    name
        One of :data:`BUILTIN_SCENARIOS`: ``"paper"`` (the layout of the
        paper's Tables 1-2), ``"straight"``, ``"bend"``, ``"s-curve"``,
        ``"gap"``, ``"turbid"``, ``"dim"``; or of :data:`HARD_SCENARIOS`:
        ``"fouled"`` (a weed-fouled, partly buried pipe barely darker than
        the mud), ``"oblique"`` (a camera 30 degrees below the horizon, the
        far field fading into the water), ``"seagrass"`` (a pale pipe through
        a dense dark weed meadow), ``"diver"`` (a diver swimming along and
        over the pipe through part of the mission, and a school of fish).

    Returns
    -------
    Scenario

    Raises
    ------
    ScenarioError
        Unknown name.
    """
    if name not in BUILTIN_SCENARIOS + HARD_SCENARIOS:
        names = ", ".join(BUILTIN_SCENARIOS + HARD_SCENARIOS)
        raise ScenarioError(
            f"scenario: expected a built-in ({names}; or load a .toml file with "
            f"load_scenario), got {name!r}"
        )
    return _builtin(name)
