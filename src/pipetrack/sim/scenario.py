"""Declarative scenarios: pydantic models, TOML loading and the built-ins.

A :class:`Scenario` describes one simulated mission completely: the working
envelope, the pipeline (and distractor pipes), the seabed, the water, the
light, the camera, the vehicle, the mission schedule and the perception
options. It is an immutable, validated, picklable pydantic model, so a
process pool can ship it to workers. Every field has a documented default
(see ``docs/simulator.md``); a TOML file only states what differs.

Units are in the key names (``_m``, ``_deg``, ``_px``, ``_s``); colours are
(R, G, B) reflectances or light levels in ``[0, 1]``.
"""

from __future__ import annotations

import functools
import re
import tomllib
from collections.abc import Mapping
from importlib import resources
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from pipetrack.errors import ScenarioError

__all__ = [
    "BUILTIN_SCENARIOS",
    "CameraSpec",
    "EnvelopeSpec",
    "LightSpec",
    "MissionSpec",
    "PerceptionSpec",
    "PipeSpec",
    "Scenario",
    "SeabedSpec",
    "VehicleSpec",
    "WaterSpec",
    "builtin_scenario",
    "load_scenario",
    "loads_scenario",
]

Unit = Annotated[float, Field(ge=0.0, le=1.0)]
RGB = tuple[Unit, Unit, Unit]
Vec2 = tuple[float, float]
Positive = Annotated[float, Field(gt=0.0)]
NonNegative = Annotated[float, Field(ge=0.0)]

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


class _Model(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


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

    width_m: Positive = 1.5
    length_m: Positive = 2.0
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

    points_m: tuple[Vec2, ...] = Field(min_length=2)
    shape: Literal["polyline", "smooth"] = "polyline"
    diameter_m: Annotated[float, Field(gt=0.0, le=2.0)] = 0.08
    appearance: Literal["pale", "dark", "weedy"] = "pale"
    albedo_rgb: RGB | None = None
    gaps_m: tuple[Vec2, ...] = ()
    mound: bool = True
    burial: Annotated[float, Field(ge=0.0, le=0.9)] = 0.0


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

    seed: int | None = None
    sand_rgb: RGB = (0.72, 0.64, 0.50)
    variation: Annotated[float, Field(ge=0.0, le=1.0)] = 0.10
    ripple_amplitude: Annotated[float, Field(ge=0.0, le=1.0)] = 0.08
    ripple_wavelength_m: Positive = 0.09
    ripple_direction_deg: float = 20.0
    rocks_per_m2: NonNegative = 0.8
    weeds_per_m2: NonNegative = 0.3
    debris_per_m2: NonNegative = 0.0
    texture_m_per_px: Annotated[float, Field(gt=0.0005, le=0.05)] | None = None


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
    lamp_cone_deg: Annotated[float, Field(gt=1.0, le=120.0)] = 40.0
    lamp_backscatter: NonNegative = 0.3
    vignetting: Annotated[float, Field(ge=0.0, le=1.0)] = 0.3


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

    width_px: Annotated[int, Field(ge=32, le=4096)] = 640
    height_px: Annotated[int, Field(ge=24, le=4096)] = 480
    height_m: Positive = 0.7
    pitch_deg: Annotated[float, Field(gt=0.0, le=90.0)] = 49.5
    vfov_deg: Annotated[float, Field(gt=5.0, lt=150.0)] = 49.0
    exposure: Literal["auto"] | Positive = "auto"
    target_level: Annotated[float, Field(gt=0.0, lt=1.0)] = 0.45
    max_gain: Positive = 6.0
    read_noise_dn: NonNegative = 1.5
    shot_noise: NonNegative = 0.3
    marine_snow: NonNegative = 20.0
    blur_px: NonNegative = 0.0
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
    heading_deg: Annotated[float, Field(ge=-180.0, le=180.0)] = 0.0
    step_m: Annotated[float, Field(gt=0.0, le=5.0)] = 0.225
    max_step_angle_deg: Annotated[float, Field(gt=0.0, lt=90.0)] = 60.0
    max_turn_deg_per_step: Annotated[float, Field(gt=0.0, le=180.0)] = 60.0
    current_m_per_step: Vec2 = (0.0, 0.0)
    noise_angle_deg: NonNegative = 0.0
    noise_step_frac: Annotated[float, Field(ge=0.0, le=0.5)] = 0.0
    speed_m_per_s: Positive = 0.25
    set_point_mode: Literal["lateral", "heading", "bearing"] = "lateral"
    guidance: Literal["plan", "greedy"] = "plan"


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
    steps_per_image: Annotated[int, Field(ge=1, le=20)] = 5
    overlap_steps: Annotated[int, Field(ge=0, le=19)] = 2
    max_images: Annotated[int, Field(ge=1)] | None = None
    max_steps: Annotated[int, Field(ge=1, le=100_000)] = 400
    latency_s: NonNegative = 0.5
    stop_at_pipe_end: bool = True

    @model_validator(mode="after")
    def _check_overlap(self) -> MissionSpec:
        if self.overlap_steps >= self.steps_per_image:
            raise ValueError(
                f"overlap_steps ({self.overlap_steps}) must be less than "
                f"steps_per_image ({self.steps_per_image})"
            )
        return self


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
    """

    band: (
        tuple[Annotated[int, Field(ge=0, le=255)], Annotated[int, Field(ge=0, le=255)]] | None
    ) = None
    polarity: Literal["auto", "light", "dark"] = "auto"
    segmentation: Literal["equal-height", "equal-ground", "steps"] = "steps"
    memory: bool = False
    n_segments: Annotated[int, Field(ge=1, le=20)] = 5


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
    mirror_render
        Internal to :meth:`mirrored`: render the mirror image of the
        un-mirrored world (exact mirror symmetry of the images).
    """

    name: Annotated[str, Field(min_length=1, max_length=80)]
    description: str = ""
    seed: Annotated[int, Field(ge=0)] = 0
    envelope: EnvelopeSpec = EnvelopeSpec()
    pipeline: PipeSpec
    distractors: tuple[PipeSpec, ...] = ()
    seabed: SeabedSpec = SeabedSpec()
    water: WaterSpec = WaterSpec()
    light: LightSpec = LightSpec()
    camera: CameraSpec = CameraSpec()
    vehicle: VehicleSpec = VehicleSpec()
    mission: MissionSpec = MissionSpec()
    perception: PerceptionSpec = PerceptionSpec()
    mirror_render: bool = False

    @model_validator(mode="after")
    def _check_name(self) -> Scenario:
        if not re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9_.+-]*", self.name):
            raise ValueError(
                f"name {self.name!r}: expected letters, digits and '_.+-' (used in file names)"
            )
        return self

    def updated(self, changes: Mapping[str, Any]) -> Scenario:
        """A validated copy with dotted keys replaced.

        Parameters
        ----------
        changes
            ``{"camera.width_px": 160, "water.jerlov": "5C", ...}``.

        Returns
        -------
        Scenario

        Raises
        ------
        ScenarioError
            Unknown key or invalid value.
        """
        data = self.model_dump()
        for key, value in changes.items():
            node: Any = data
            parts = key.split(".")
            for part in parts[:-1]:
                if not isinstance(node, dict) or part not in node:
                    raise ScenarioError(f"updated(): unknown key {key!r}")
                node = node[part]
                if node is None:
                    raise ScenarioError(f"updated(): key {key!r} goes through an unset value")
            if not isinstance(node, dict) or parts[-1] not in node:
                raise ScenarioError(f"updated(): unknown key {key!r}")
            node[parts[-1]] = value
        return scenario_from_dict(data, source="<updated>")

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
                "vehicle": veh,
                "mirror_render": not self.mirror_render,
            }
        )


# --------------------------------------------------------------------------- loading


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


def _format_validation(exc: ValidationError, *, source: str, text: str | None) -> str:
    parts: list[str] = []
    for err in exc.errors(include_url=False):
        loc = tuple(err.get("loc", ()))
        dotted = ".".join(str(p) for p in loc) or "<top level>"
        where = source
        if text is not None:
            line = _key_line(text, loc)
            if line is not None:
                where = f"{source}:{line}"
        msg = str(err.get("msg", "invalid value"))
        if msg.startswith("Value error, "):
            msg = msg[len("Value error, ") :]
        got = err.get("input")
        got_text = (
            "" if isinstance(got, dict) or err.get("type") == "missing" else f" (got {got!r})"
        )
        parts.append(f"{where}: key '{dotted}': {msg}{got_text}")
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
        ``"gap"``, ``"turbid"``, ``"dim"``.

    Returns
    -------
    Scenario

    Raises
    ------
    ScenarioError
        Unknown name.
    """
    if name not in BUILTIN_SCENARIOS:
        raise ScenarioError(
            f"scenario {name!r}: not a built-in; expected one of {', '.join(BUILTIN_SCENARIOS)}"
            " or a path to a .toml file"
        )
    return _builtin(name)
