"""Every option of perception, once: a frozen tree of option groups.

:class:`VisionOptions` holds the method and ten groups, one per stage of
:func:`~pipetrack.vision.perceive` (docs/vision.md, *Options*):

========== ========================= ==========================================
group      class                     stage
========== ========================= ==========================================
input      :class:`InputOptions`     colour order, working size, letterbox cut
threshold  :class:`ThresholdOptions` the paper's band, or the automatic one
mask       :class:`MaskOptions`      opening and closing
region     :class:`RegionOptions`    labelling and the kept region's shape checks
recovery   :class:`RecoveryOptions`  the heuristics that recover a weak pipe
segments   :class:`SegmentOptions`   the paper's 5 x 6 features
status     :class:`StatusOptions`    found / low_confidence / lost
learned    :class:`LearnedOptions`   the ONNX segmenter (``method="learned"``)
band_fit   :class:`BandOptions`      the learned mask straightened into a band
lines      :class:`LineOptions`      the line method (``method="lines"``)
========== ========================= ==========================================

Each default is written once, in its group's field, with where it comes from
(the paper, a measurement, or a choice on the development suites; none was
chosen on ``holdout`` or on the realset's test split). Option names are
unique across the groups, so every option also has a *flat* name, the
keyword of :func:`~pipetrack.vision.perceive` and
:class:`~pipetrack.vision.Tracker`: ``perceive(image, band=(100, 200))`` is
``perceive(image, VisionOptions.from_flat(band=(100, 200)))``.

A TOML file sets any of them, as group tables or flat keys
(:meth:`VisionOptions.from_toml`, ``pipetrack analyze --vision FILE``)::

    method = "threshold"
    [threshold]
    polarity = "dark"
    [recovery]
    far_hysteresis = false   # false switches a recovery heuristic off

The recovery heuristics are listed in :data:`RECOVERIES`, each with the
function that implements it and the option that switches it off
(:meth:`VisionOptions.without`), so a benchmark can ablate them one by one.
"""

from __future__ import annotations

import tomllib
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path
from typing import Any, Literal, NamedTuple, TypedDict

import numpy as np

from pipetrack import _checks
from pipetrack.errors import ConfigError
from pipetrack.vision.band import BandOptions
from pipetrack.vision.geometry import CameraGeometry, Segmentation, validate_ground_range
from pipetrack.vision.image import ColorOrder
from pipetrack.vision.lines import LineOptions
from pipetrack.vision.morphology import validate_kernel_px
from pipetrack.vision.regions import validate_label_downscale
from pipetrack.vision.threshold import AUTO_METHODS, AutoMethod, PolarityOption, validate_band

__all__ = [
    "FAR_HYSTERESIS",
    "GRAY_METHODS",
    "GROUPS",
    "METHODS",
    "RECOVERIES",
    "InputOptions",
    "LearnedOptions",
    "MaskOptions",
    "Method",
    "RecoveryOptions",
    "RegionOptions",
    "SegmentOptions",
    "StatusOptions",
    "ThresholdOptions",
    "VisionKeywords",
    "VisionOptions",
    "flat_names",
]

#: ``"threshold"``: the paper's gray-level band (automatic or given);
#: ``"learned"``: the ONNX segmenter (:mod:`.learned`); ``"auto"``: the
#: learned result where the network is confident, else the threshold method;
#: ``"lines"``: the band between the pipe's straight edges (:mod:`.lines`);
#: ``"hybrid"``: the threshold result when ``"found"``, else the lines method.
Method = Literal["threshold", "learned", "auto", "lines", "hybrid"]
METHODS: tuple[Method, ...] = ("threshold", "learned", "auto", "lines", "hybrid")
#: The methods that look at the gray picture only: a gray frame (a video
#: decoded to luma, :class:`pipetrack.io.VideoFileSource`) serves them as well
#: as a colour one. The network and the line method read colour.
GRAY_METHODS: tuple[Method, ...] = ("threshold",)
#: How ``method="auto"`` combines the threshold method and the network.
AutoOrder = Literal["threshold-first", "learned-first"]
AUTO_ORDERS: tuple[AutoOrder, ...] = ("threshold-first", "learned-first")

#: Default ``far_hysteresis``: the weak level beyond the kept region's far end
#: is this fraction of the way from the seabed to the frame's threshold.
#: Chosen on development suites, not ``holdout`` (docs/vision.md).
FAR_HYSTERESIS = 0.5


@dataclass(frozen=True)
class InputOptions:
    """The ``convert`` stage: the frame to a gray working picture.

    Attributes
    ----------
    color_order
        ``"bgr"`` (OpenCV's, default) or ``"rgb"`` for colour input.
    max_width_px
        Frames wider than this are halved (area averaging) until at most this
        wide (1920 x 1080 -> 480 x 270); ``None`` never shrinks. Default 480:
        measured, the features change by less than their noise below it and
        the cost falls with the area (docs/vision.md, *Speed*).
    letterbox
        Find and cut off letterbox and pillarbox bars (default ``True``: a
        black bar is darker than any seabed and would win a dark band).
    """

    color_order: ColorOrder = "bgr"
    max_width_px: int | None = 480
    letterbox: bool = True

    def __post_init__(self) -> None:
        _checks.choice("color_order", self.color_order, ("bgr", "rgb"))
        w = self.max_width_px
        if w is not None and (
            isinstance(w, bool) or not isinstance(w, int | np.integer) or not 16 <= w <= 16384
        ):
            raise ConfigError(
                f"max_width_px: expected None or an integer in [16, 16384], got {w!r}"
            )
        _checks.flag("letterbox", self.letterbox)


@dataclass(frozen=True)
class ThresholdOptions:
    """The ``threshold`` stage: the paper's Eq. (1), with a given or an automatic band.

    Attributes
    ----------
    band
        ``(T1, T2)``: pipe where ``T1 < F <= T2`` on the gray image (the
        paper's Eq. (1)), ``-1 <= T1 < T2 <= 255``; ``None`` (default) picks
        band and polarity per frame.
    polarity
        ``"auto"`` (default), ``"light"`` or ``"dark"``: whether the pipe is
        lighter or darker than the seabed.
    auto_method
        The automatic mode's background estimate: ``"flatten"`` (default,
        the best on the development suites, docs/vision.md compares them),
        ``"tophat"``, ``"adaptive"``, ``"clahe"`` or ``"otsu"``.
    """

    band: tuple[int, int] | None = None
    polarity: PolarityOption = "auto"
    auto_method: AutoMethod = "flatten"

    def __post_init__(self) -> None:
        if self.band is not None:
            object.__setattr__(self, "band", validate_band(self.band))
        _checks.choice("polarity", self.polarity, ("auto", "light", "dark"))
        _checks.choice("auto_method", self.auto_method, AUTO_METHODS)


@dataclass(frozen=True)
class MaskOptions:
    """The ``morphology`` stage: opening then closing of the threshold mask.

    Attributes
    ----------
    open_px, close_px
        Side of the square kernels in working pixels (0 or 1: off). Default
        3 each: the smallest that removes single-pixel speckle and closes
        one-pixel cracks at the 480-pixel working width.
    """

    open_px: int = 3
    close_px: int = 3

    def __post_init__(self) -> None:
        validate_kernel_px(self.open_px, name="open_px")
        validate_kernel_px(self.close_px, name="close_px")


@dataclass(frozen=True)
class RegionOptions:
    """The ``label`` stage: 8-connected regions and the one kept.

    Attributes
    ----------
    shape_checks
        Keep the largest *pipe-like* region (default ``True``) or simply the
        largest (``False``: the paper).
    min_area_frac
        Shape check: smallest area as a fraction of the picture (default
        0.005, a pipe of 1/40 of the width over 1/5 of the height).
    min_elongation
        Shape check: smallest ratio of the principal axes (default 1.6,
        chosen on the development suites).
    label_downscale
        OR-pooling factor before labelling: 1, 2, 4 (default, measured the
        fastest with unchanged features) or 8.
    """

    shape_checks: bool = True
    min_area_frac: float = 0.005
    min_elongation: float = 1.6
    label_downscale: int = 4

    def __post_init__(self) -> None:
        _checks.flag("shape_checks", self.shape_checks)
        _checks.number("min_area_frac", self.min_area_frac, low=0.0, high=1.0)
        _checks.number("min_elongation", self.min_elongation, low=0.0, high=1e6)
        validate_label_downscale(self.label_downscale)


@dataclass(frozen=True)
class RecoveryOptions:
    """The heuristics that recover a weak pipe (each in :data:`RECOVERIES`).

    Attributes
    ----------
    retry_min_contrast
        Polarity retry: a frame lost with ``polarity="auto"`` is perceived
        again with the other polarity, and kept if not lost at this contrast
        floor (default 2.0, chosen on the development suites: a dark pipe
        carrying light weed, a lamp's lobe outshining a pale pipe). ``None``:
        off.
    far_hysteresis
        Far-end growth: the kept region takes the pixels above its top row
        connected to it at a weaker threshold, this fraction of the way from
        the seabed to the threshold; in (0, 1), default
        :data:`FAR_HYSTERESIS`; ``None``: off.
    join_collinear
        Collinear join: also keep the regions that continue the kept one
        along its axis (a pipe broken by weed or a buried stretch; default
        ``True``; ``False``: one region, as the paper).
    """

    retry_min_contrast: float | None = 2.0
    far_hysteresis: float | None = FAR_HYSTERESIS
    join_collinear: bool = True

    def __post_init__(self) -> None:
        if self.retry_min_contrast is not None:
            _checks.number("retry_min_contrast", self.retry_min_contrast, low=0.0, high=1e6)
        if self.far_hysteresis is not None:
            h = _checks.number("far_hysteresis", self.far_hysteresis, low=0.0, high=1.0)
            if not 0.0 < h < 1.0:
                raise ConfigError(
                    f"far_hysteresis: expected None or a number in (0, 1), got {h!r}"
                )
        _checks.flag("join_collinear", self.join_collinear)


@dataclass(frozen=True)
class SegmentOptions:
    """The ``features`` stage: the paper's segments and sub-segments.

    Attributes
    ----------
    n_segments
        Horizontal segments, bottom to top, one per vehicle step (the paper:
        5).
    segmentation
        ``"equal-height"`` (the paper, default) or ``"equal-ground"`` (needs
        ``camera``; :mod:`pipetrack.vision.geometry`).
    camera
        :class:`~pipetrack.vision.CameraGeometry` for ``"equal-ground"``.
    ground_range_m
        With ``"equal-ground"``: ``(near_m, far_m)``, the stretch of seabed
        the segments share out; ``None``: all the picture sees.
    """

    n_segments: int = 5
    segmentation: Segmentation = "equal-height"
    camera: CameraGeometry | None = None
    ground_range_m: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        n = self.n_segments
        if isinstance(n, bool) or not isinstance(n, int | np.integer) or not 1 <= n <= 50:
            raise ConfigError(f"n_segments: expected an integer in [1, 50], got {n!r}")
        _checks.choice("segmentation", self.segmentation, ("equal-height", "equal-ground"))
        if self.camera is not None and not isinstance(self.camera, CameraGeometry):
            raise ConfigError(f"camera: expected a CameraGeometry, got {self.camera!r}")
        if self.segmentation == "equal-ground" and self.camera is None:
            raise ConfigError(
                "camera: segmentation='equal-ground' needs camera=CameraGeometry(height_m, "
                "pitch_deg, vfov_deg); got None"
            )
        if self.ground_range_m is not None:
            object.__setattr__(self, "ground_range_m", validate_ground_range(self.ground_range_m))
            if self.segmentation != "equal-ground":
                raise ConfigError(
                    "ground_range_m: only with segmentation='equal-ground', got "
                    f"{self.segmentation!r}"
                )


@dataclass(frozen=True)
class StatusOptions:
    """The status of the threshold method (docs/vision.md, *Status*).

    Attributes
    ----------
    min_contrast
        Automatic mode: below this d-prime of the threshold the pipe counts
        as lost, below 1.5 times it as low confidence (default 3.0, chosen on
        the development suites).
    """

    min_contrast: float = 3.0

    def __post_init__(self) -> None:
        _checks.number("min_contrast", self.min_contrast, low=0.0, high=1e6)


@dataclass(frozen=True)
class LearnedOptions:
    """The learned segmenter (``method="learned"`` or ``"auto"``, :mod:`.learned`).

    Attributes
    ----------
    model
        Path of an ONNX model from ``pipetrack vision train``; ``None``
        (default): the shipped one.
    learned_confidence
        Presence probability, in [0.5, 1], from which the network counts as
        confident (below it a pipe is ``"low_confidence"``; with ``"auto"``,
        presences between ``1 - c`` and ``c`` go to the threshold method).
        Default 0.8.
    auto_order
        How ``method="auto"`` combines the two: ``"threshold-first"``
        (default) keeps the threshold method's result where it is
        ``"found"`` and asks the network only otherwise (the network's
        result where it is confident, else the threshold method's);
        ``"learned-first"`` runs the network on every frame and the
        threshold method where the network is unsure. The default was
        chosen on realset dev (5 of 8 images ok either way) and the
        simulator's development suites, where the network does not yet see
        the renders (docs/vision.md, *The learned method*); it also keeps
        ``auto`` as cheap as the threshold method where that is confident.
    """

    model: str | None = None
    learned_confidence: float = 0.8
    auto_order: AutoOrder = "threshold-first"

    def __post_init__(self) -> None:
        if self.model is not None and not isinstance(self.model, str):
            raise ConfigError(f"model: expected None or a path string, got {self.model!r}")
        c = _checks.number("learned_confidence", self.learned_confidence, low=0.5, high=1.0)
        object.__setattr__(self, "learned_confidence", c)
        _checks.choice("auto_order", self.auto_order, AUTO_ORDERS)


#: The groups of :class:`VisionOptions`, by attribute name, in stage order.
GROUPS: dict[str, type] = {
    "input": InputOptions,
    "threshold": ThresholdOptions,
    "mask": MaskOptions,
    "region": RegionOptions,
    "recovery": RecoveryOptions,
    "segments": SegmentOptions,
    "status": StatusOptions,
    "learned": LearnedOptions,
    "band_fit": BandOptions,
    "lines": LineOptions,
}


class Recovery(NamedTuple):
    """A recovery heuristic: what implements it and which option switches it off.

    Attributes
    ----------
    function
        Dotted path of the function that implements it.
    option
        Flat name of the option that switches it off.
    off
        The value that does.
    """

    function: str
    option: str
    off: object


#: The recovery heuristics, in the order they act, each switched off by
#: setting its option to ``off`` (:meth:`VisionOptions.without`).
RECOVERIES: dict[str, Recovery] = {
    "polarity_retry": Recovery(
        "pipetrack.vision.perceive.retry_other_polarity", "retry_min_contrast", None
    ),
    "collinear_join": Recovery("pipetrack.vision.regions.select_region", "join_collinear", False),
    "far_growth": Recovery("pipetrack.vision.regions.grow_far_end", "far_hysteresis", None),
}


def flat_names() -> dict[str, str]:
    """Every option's flat name and the group that holds it (plus ``method``)."""
    out = {"method": ""}
    for group, cls in GROUPS.items():
        for f in fields(cls):
            out[f.name] = group
    return out


class VisionKeywords(TypedDict, total=False):
    """The flat keywords of :func:`~pipetrack.vision.perceive` (types only; defaults live
    in the groups)."""

    method: Method
    color_order: ColorOrder
    max_width_px: int | None
    letterbox: bool
    band: tuple[int, int] | None
    polarity: PolarityOption
    auto_method: AutoMethod
    open_px: int
    close_px: int
    shape_checks: bool
    min_area_frac: float
    min_elongation: float
    label_downscale: int
    retry_min_contrast: float | None
    far_hysteresis: float | None
    join_collinear: bool
    n_segments: int
    segmentation: Segmentation
    camera: CameraGeometry | None
    ground_range_m: tuple[float, float] | None
    min_contrast: float
    model: str | None
    learned_confidence: float
    auto_order: AutoOrder
    straighten: bool
    n_slices: int
    edge_percentile: float
    min_agreement: float
    snap_slope: float
    snap_offset_frac: float
    snap_blur_frac: float
    fit_width_px: int
    end_mads: float
    end_floor_frac: float
    grow_frac: float
    search_width_px: int
    median_px: int
    blur_sigma_px: float
    canny_percentile: float
    canny_low_ratio: float
    border_px: int
    hough_votes_frac: float
    max_lines: int
    nms_rho_px: float
    nms_theta_deg: float
    support_tol_px: float
    max_gap_frac: float
    strip_px: tuple[int, int]
    min_support: float
    min_partner_support: float
    min_step_contrast: float
    min_stretch_frac: float
    border_frac: float
    border_angle_deg: float
    max_pair_angle_deg: float
    min_band_px: float
    min_ridge_contrast: float
    max_ridge_step: float
    ridge_half_px: float
    ridge_join_deg: float
    ridge_join_frac: float
    min_side_frac: float
    max_side_frac: float


@dataclass(frozen=True)
class VisionOptions:
    """All options of perception, validated once: the method and ten groups.

    Build it from groups (``VisionOptions(threshold=ThresholdOptions(band=(0,
    80)))``), from flat names (:meth:`from_flat`), from a mapping or a TOML
    file (:meth:`from_mapping`, :meth:`from_toml`); change it with
    :meth:`updated`; read an option as ``options.threshold.band``.

    Attributes
    ----------
    method
        ``"threshold"`` (default), ``"learned"``, ``"auto"``, ``"lines"`` or
        ``"hybrid"`` (:data:`METHODS`).
    input, threshold, mask, region, recovery, segments, status, learned, band_fit, lines
        The option groups (:data:`GROUPS`), each at its defaults unless given.

    Raises
    ------
    ConfigError
        If an option is invalid; the message names it, the bad value and what
        was expected.
    """

    method: Method = "threshold"
    input: InputOptions = field(default_factory=InputOptions)
    threshold: ThresholdOptions = field(default_factory=ThresholdOptions)
    mask: MaskOptions = field(default_factory=MaskOptions)
    region: RegionOptions = field(default_factory=RegionOptions)
    recovery: RecoveryOptions = field(default_factory=RecoveryOptions)
    segments: SegmentOptions = field(default_factory=SegmentOptions)
    status: StatusOptions = field(default_factory=StatusOptions)
    learned: LearnedOptions = field(default_factory=LearnedOptions)
    band_fit: BandOptions = field(default_factory=BandOptions)
    lines: LineOptions = field(default_factory=LineOptions)

    @property
    def gray_only(self) -> bool:
        """Whether the method looks at the gray picture only (:data:`GRAY_METHODS`)."""
        return self.method in GRAY_METHODS

    def __post_init__(self) -> None:
        _checks.choice("method", self.method, METHODS)
        for name, cls in GROUPS.items():
            value = getattr(self, name)
            if not isinstance(value, cls):
                raise ConfigError(f"{name}: expected a {cls.__name__}, got {type(value).__name__}")

    @classmethod
    def from_flat(cls, **options: Any) -> VisionOptions:
        """The options with the given flat names set, the rest at their defaults."""
        return cls().updated(**options)

    def updated(self, **options: Any) -> VisionOptions:
        """A copy with the given flat names set (``updated(band=(0, 80))``)."""
        names = flat_names()
        per_group: dict[str, dict[str, Any]] = {}
        method = self.method
        for key, value in options.items():
            group = names.get(key)
            if group is None:
                raise ConfigError(f"{key}: not a vision option; expected one of {sorted(names)}")
            if group == "":
                method = value
            else:
                per_group.setdefault(group, {})[key] = value
        groups = {g: replace(getattr(self, g), **kw) for g, kw in per_group.items()}
        return replace(self, method=method, **groups)

    def without(self, recovery: str) -> VisionOptions:
        """A copy with one recovery heuristic of :data:`RECOVERIES` switched off."""
        if recovery not in RECOVERIES:
            raise ConfigError(f"recovery: expected one of {tuple(RECOVERIES)}, got {recovery!r}")
        entry = RECOVERIES[recovery]
        return self.updated(**{entry.option: entry.off})

    def flat(self) -> dict[str, Any]:
        """Every option by its flat name (the keywords of ``perceive``)."""
        out: dict[str, Any] = {"method": self.method}
        for group in GROUPS:
            out.update(
                {f.name: getattr(getattr(self, group), f.name) for f in fields(GROUPS[group])}
            )
        return out

    def to_dict(self) -> dict[str, Any]:
        """The tree as plain data (groups as dicts; a camera as its fields)."""
        return asdict(self)

    @classmethod
    def from_mapping(
        cls, data: Mapping[str, Any], *, source: str = "vision options"
    ) -> VisionOptions:
        """Options from a mapping of group tables and/or flat keys (TOML's shape).

        ``false`` for an option whose off value is ``None`` (``far_hysteresis
        = false``) switches it off, as TOML has no null; lists become tuples;
        a ``camera`` table becomes a :class:`~pipetrack.vision.CameraGeometry`.
        The defaults are the rest (:meth:`updated_from` on ``cls()``).

        Raises
        ------
        ConfigError
            ``"<source>: <key>: ..."`` for an unknown key or a bad value.
        """
        return cls().updated_from(data, source=source)

    def updated_from(
        self, data: Mapping[str, Any], *, source: str = "vision options"
    ) -> VisionOptions:
        """A copy with the options of a mapping set (read as :meth:`from_mapping` reads it).

        ``pipetrack analyze --vision FILE --vision-set GROUP.FIELD=VALUE``
        reads the file, then sets the ``--vision-set`` values on top of it
        this way.

        Parameters
        ----------
        data
            Group tables (``{"threshold": {"polarity": "dark"}}``) and/or
            flat keys, with TOML's values.
        source
            Named first in error messages (a file, ``--vision-set``).

        Returns
        -------
        VisionOptions

        Raises
        ------
        ConfigError
            ``"<source>: <key>: ..."`` for an unknown key or a bad value.
        """
        if not isinstance(data, Mapping):
            raise ConfigError(f"{source}: expected a table of options, got {type(data).__name__}")
        names = flat_names()
        flat: dict[str, Any] = {}
        for key, value in data.items():
            if key in GROUPS:
                if not isinstance(value, Mapping):
                    raise ConfigError(f"{source}: [{key}]: expected a table, got {value!r}")
                for sub, sub_value in value.items():
                    if names.get(sub) != key:
                        known = [f.name for f in fields(GROUPS[key])]
                        raise ConfigError(
                            f"{source}: {key}.{sub}: not an option of [{key}]; expected one "
                            f"of {known}"
                        )
                    flat[sub] = sub_value
            elif key in names:
                flat[key] = value
            else:
                raise ConfigError(
                    f"{source}: {key}: not a vision option or group; expected one of "
                    f"{sorted([*GROUPS, *names])}"
                )
        try:
            return self.updated(**{k: _from_plain(k, v) for k, v in flat.items()})
        except ConfigError as exc:
            raise ConfigError(f"{source}: {exc}") from None

    @classmethod
    def from_toml(cls, path: str | Path) -> VisionOptions:
        """Options from a TOML file (:meth:`from_mapping`; errors name the file).

        Raises
        ------
        ConfigError
            If the file cannot be read or parsed, or an option is invalid.
        """
        p = Path(path)
        try:
            text = p.read_bytes().decode("utf-8-sig")
        except OSError as exc:
            raise ConfigError(f"{p}: cannot read vision options: {exc.strerror}") from None
        except UnicodeDecodeError:
            raise ConfigError(f"{p}: expected UTF-8 TOML text") from None
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise ConfigError(f"{p}: {exc}") from None
        return cls.from_mapping(data, source=str(p))


_NONE_WHEN_FALSE = {"retry_min_contrast", "far_hysteresis", "max_width_px", "band", "model",
                    "camera", "ground_range_m"}  # fmt: skip


def _from_plain(name: str, value: Any) -> Any:
    """A TOML value as the option's Python value (lists -> tuples, false -> None)."""
    if value is False and name in _NONE_WHEN_FALSE:
        return None
    if isinstance(value, list):
        return tuple(value)
    if name == "camera" and isinstance(value, Mapping):
        try:
            return CameraGeometry(**value)
        except TypeError as exc:
            raise ConfigError(f"camera: {exc}") from None
    return value
