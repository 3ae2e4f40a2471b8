"""Seeded random scenarios for suites (tuning, validation, statistics).

:func:`random_scenarios` draws layouts of four kinds:

* ``"straight"``: a straight pipe at up to ``+-max_angle_deg`` off the
  vehicle's forward axis, crossing the first image at up to
  ``+-max_offset_m`` from its centre line;
* ``"bend"``: straight, then one circular bend of 20-60 deg (radius 0.6-1.5 m);
* ``"s-curve"``: two opposite bends;
* ``"gap"``: a straight pipe (up to +-20 deg) with a buried stretch of
  0.3-0.6 m;

in the water types and light conditions asked for (Jerlov I to 9C, a
fraction of dim scenes), with pale, dark or weedy pipes of 6-14 cm, and a
randomised seabed. Scenario ``i`` of a call depends only on ``(seed, i)``
and the options, so suites are reproducible and disjoint seeds give
disjoint suites.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from pipetrack import _checks
from pipetrack.sim.scenario import Scenario, scenario_from_dict
from pipetrack.sim.water import JERLOV_TYPES

__all__ = ["RANDOM_KINDS", "random_scenarios"]

RANDOM_KINDS: tuple[str, ...] = ("straight", "bend", "s-curve", "gap")
_APPEARANCES = ("pale", "dark", "weedy")


def _trace(
    start: tuple[float, float], heading_deg: float, pieces: Sequence[tuple[float, float]]
) -> np.ndarray:
    """Points along a path of (length_m, turn_deg) pieces: straight if turn is 0, else an arc."""
    pts = [np.array(start, dtype=np.float64)]
    psi = np.radians(heading_deg)
    for length, turn_deg in pieces:
        n = max(1, int(np.ceil(length / 0.05)))
        dpsi = np.radians(turn_deg) / n
        ds = length / n
        for _ in range(n):
            psi += dpsi / 2
            pts.append(pts[-1] + ds * np.array([np.sin(psi), np.cos(psi)]))
            psi += dpsi / 2
    return np.array(pts)


def _clip_to_envelope(pts: np.ndarray, width_m: float, length_m: float) -> np.ndarray:
    """Cut the polyline where it first leaves ``[0.05, w - 0.05] x [-1, length + 0.5]``."""
    inside = (
        (pts[:, 0] >= 0.05)
        & (pts[:, 0] <= width_m - 0.05)
        & (pts[:, 1] >= -1.0)
        & (pts[:, 1] <= length_m + 0.5)
    )
    first_out = np.flatnonzero(~inside[1:])
    end = first_out[0] + 1 if first_out.size else len(pts)
    return pts[: max(end, 2)]


def _layout(
    kind: str,
    rng: np.random.Generator,
    *,
    width_m: float,
    length_m: float,
    max_angle_deg: float,
    max_offset_m: float,
) -> tuple[np.ndarray, list[list[float]]]:
    """Centreline points and buried gaps of one layout."""
    x_mid = width_m / 2
    y_ref = 0.45  # the row the offset is measured on, inside the first image
    back = 0.6  # start the pipe this far behind the reference row
    if kind in ("straight", "gap"):
        lim = max_angle_deg if kind == "straight" else min(max_angle_deg, 20.0)
        angle = float(rng.uniform(-lim, lim))
        offset = float(rng.uniform(-max_offset_m, max_offset_m))
        a = np.radians(angle)
        start = (x_mid + offset - back * np.tan(a), y_ref - back)
        total = (length_m + 1.5) / max(np.cos(a), 0.3)
        pts = _trace(start, angle, [(total, 0.0)])
    elif kind in ("bend", "s-curve"):
        angle = float(rng.uniform(-20.0, 20.0))
        offset = float(rng.uniform(-max_offset_m, max_offset_m))
        a = np.radians(angle)
        start = (x_mid + offset - back * np.tan(a), y_ref - back)
        straight = float(rng.uniform(0.8, 1.5))
        side = 1.0 if rng.random() < 0.5 else -1.0
        turn = side * float(rng.uniform(20.0, 60.0))
        radius = float(rng.uniform(0.6, 1.5))
        arc = radius * np.radians(abs(turn))
        pieces = [(straight + back, 0.0), (arc, turn)]
        if kind == "s-curve":
            mid = float(rng.uniform(0.3, 0.8))
            turn2 = -side * float(rng.uniform(20.0, 60.0)) - turn * 0.5
            radius2 = float(rng.uniform(0.6, 1.5))
            pieces += [(mid, 0.0), (radius2 * np.radians(abs(turn2)), turn2)]
        pieces.append((length_m + 1.0, 0.0))
        pts = _trace(start, angle, pieces)
    else:
        _checks.fail("kinds", "one of " + ", ".join(repr(k) for k in RANDOM_KINDS), kind)
    pts = _clip_to_envelope(pts, width_m, length_m)
    gaps: list[list[float]] = []
    if kind == "gap":
        seg = np.hypot(*np.diff(pts, axis=0).T)
        total_len = float(seg.sum())
        g0 = back + float(rng.uniform(0.9, 1.8))
        g1 = g0 + float(rng.uniform(0.3, 0.6))
        if g1 < total_len - 0.1:
            gaps.append([round(g0, 4), round(g1, 4)])
    return pts, gaps


def random_scenarios(  # over 80 lines: 35 are the docstring; draws in fixed stream order
    n: int,
    *,
    seed: int,
    kinds: Sequence[str] = RANDOM_KINDS,
    water: Sequence[str] = JERLOV_TYPES,
    dim_fraction: float = 0.2,
    appearances: Sequence[str] = _APPEARANCES,
    max_angle_deg: float = 45.0,
    max_offset_m: float = 0.15,
    length_m: float = 3.0,
    width_m: float = 3.0,
    image_size_px: tuple[int, int] = (640, 480),
    max_images: int | None = None,
    set_point_mode: str | None = None,
    name_prefix: str = "random",
    first: int = 0,
) -> list[Scenario]:
    """Draw ``n`` reproducible random scenarios.

    Parameters
    ----------
    n
        How many.
    seed
        Suite seed: scenario ``i`` depends only on ``(seed, i)`` and the options.
    kinds
        Layout kinds to draw from, uniformly: any of :data:`RANDOM_KINDS`.
    water
        Jerlov types to draw from, uniformly.
    dim_fraction
        Share of scenes with weak ambient light (lamp only).
    appearances
        Pipe appearances to draw from (``"pale"``, ``"dark"``, ``"weedy"``).
    max_angle_deg
        Largest angle of straight pipes off the forward axis (up to 60).
    max_offset_m
        Largest lateral offset of the pipe from the vehicle at 0.45 m ahead.
    length_m, width_m
        The envelope (the vehicle starts at the middle of its near edge).
    image_size_px
        ``(width, height)`` of the camera image; smaller is cheaper.
    max_images
        Image limit per mission; ``None`` runs to the end of the pipe or envelope.
    set_point_mode
        Overrides the vehicle's ``set_point_mode`` (``None`` = default).
    name_prefix
        Names are ``{prefix}-{seed}-{i:04d}-{kind}``.
    first
        Index of the first scenario: the call gives scenarios ``first`` to
        ``first + n - 1`` of the suite, the same as those of a call from 0.

    Returns
    -------
    list of Scenario
    """
    _checks.integer("n", n, low=0)
    for name, values, allowed, what in (
        ("kinds", kinds, RANDOM_KINDS, "a kind"),
        ("water", water, JERLOV_TYPES, "a Jerlov type"),
        ("appearances", appearances, _APPEARANCES, "an appearance"),
    ):
        expected = f"{what}, one of " + ", ".join(repr(a) for a in allowed)
        for v in values:
            _checks.choice(name, v, allowed, expected=expected)
    for name, values in (("kinds", kinds), ("water", water), ("appearances", appearances)):
        if not values:
            _checks.fail(name, "at least one value", values)
    _checks.number("dim_fraction", dim_fraction, low=0, high=1)
    _checks.number("max_angle_deg", max_angle_deg, low=0, high=60)
    _checks.integer("seed", seed, low=0)
    _checks.integer("first", first, low=0)
    out: list[Scenario] = []
    for i in range(int(first), int(first) + n):
        # what SeedSequence([seed, 0x5C3A]).spawn(...)[i] gives, without the i before it
        child = np.random.SeedSequence([int(seed), 0x5C3A], spawn_key=(i,))
        rng = np.random.default_rng(child)
        kind = str(kinds[int(rng.integers(len(kinds)))])
        pts, gaps = _layout(
            kind,
            rng,
            width_m=width_m,
            length_m=length_m,
            max_angle_deg=max_angle_deg,
            max_offset_m=max_offset_m,
        )
        jerlov = str(water[int(rng.integers(len(water)))])
        dim = bool(rng.random() < dim_fraction)
        appearance = str(appearances[int(rng.integers(len(appearances)))])
        tone = float(rng.uniform(0.85, 1.1))
        sand = [
            round(min(1.0, 0.72 * tone), 4),
            round(min(1.0, 0.64 * tone), 4),
            round(min(1.0, 0.50 * tone * float(rng.uniform(0.85, 1.1))), 4),
        ]
        data = {
            "name": f"{name_prefix}-{seed}-{i:04d}-{kind}",
            "description": f"random {kind}, Jerlov {jerlov}, {appearance} pipe"
            + (", dim light" if dim else ""),
            "seed": int(child.generate_state(1)[0]),
            "envelope": {"width_m": width_m, "length_m": length_m},
            "pipeline": {
                "points_m": [[round(float(x), 5), round(float(y), 5)] for x, y in pts],
                "diameter_m": round(float(rng.uniform(0.06, 0.14)), 4),
                "appearance": appearance,
                "gaps_m": gaps,
            },
            "seabed": {
                "sand_rgb": sand,
                "ripple_amplitude": round(float(rng.uniform(0.0, 0.15)), 4),
                "ripple_direction_deg": round(float(rng.uniform(-90, 90)), 2),
                "rocks_per_m2": round(float(rng.uniform(0.0, 2.0)), 3),
                "weeds_per_m2": round(float(rng.uniform(0.0, 0.8)), 3),
                "debris_per_m2": round(float(rng.uniform(0.0, 0.3)), 3),
            },
            "water": {"jerlov": jerlov, "depth_m": round(float(rng.uniform(0.5, 4.0)), 2)},
            "light": (
                {"ambient": 0.03, "lamp": 0.5, "vignetting": 0.5, "lamp_cone_deg": 30.0}
                if dim
                else {"ambient": round(float(rng.uniform(0.6, 1.2)), 3)}
            ),
            "camera": {
                "width_px": int(image_size_px[0]),
                "height_px": int(image_size_px[1]),
                "blur_px": 1.0 if jerlov == "9C" else 0.0,
                "marine_snow": round(float(rng.uniform(0, 60)), 1),
            },
            "vehicle": {"start_m": [width_m / 2, 0.0]},
            "mission": {"max_images": max_images, "max_steps": 200},
        }
        if set_point_mode is not None:
            data["vehicle"]["set_point_mode"] = set_point_mode  # type: ignore[index]
        out.append(scenario_from_dict(data, source=f"random_scenarios(seed={seed})[{i}]"))
    return out
