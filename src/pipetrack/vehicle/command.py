"""From the controller's five set points to one MANUAL_CONTROL command.

The mapping (docs/vehicle.md, *The command*): yaw from the set point of the
current step, or a blend of the first ``lookahead_steps``,

    ``r = gain x (s - 90) / 90 x 1000``   (clipped to -1000..1000),

so a set point above 90 (the pipe to the right) yaws right (``r > 0``);
forward ``x`` constant while the pipe is tracked; ``z = 500`` always (the
autopilot holds depth in ALT_HOLD); no lateral ``y``. When the pipe is lost
(the controller's first image without it, or perception's
``low_confidence`` for longer than ``low_confidence_limit_s``) the command
is neutral, ``x = 0, r = 0, z = 500``; after that the lost-pipe policy
drives: ``hold`` stays neutral, ``search`` yaws towards the search side
while moving on (``search_forward``, by default the tracking ``forward``:
the simulator's search goes on stepping forward too, and a search in place
never reaches the pipe's next stretch).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from pipetrack.errors import ConfigError

__all__ = [
    "NEUTRAL",
    "CommandMapping",
    "CommandPolicy",
    "ManualControl",
    "command_for",
    "yaw_from_set_point",
]

#: MANUAL_CONTROL's axis range (x, y, r) and z's.
AXIS_MAX = 1000
Z_NEUTRAL = 500


@dataclass(frozen=True, slots=True)
class ManualControl:
    """One MANUAL_CONTROL command (MAVLink units).

    Attributes
    ----------
    x
        Forward, -1000..1000.
    y
        Lateral (right positive), -1000..1000.
    z
        Vertical thrust, 0..1000, 500 neutral (depth hold in ALT_HOLD).
    r
        Yaw (right positive), -1000..1000.
    reason
        Why this command: ``"track"``, ``"lost"``, ``"hold"``, ``"search"``,
        ``"stale"``, ``"stop"``, ...
    """

    x: int = 0
    y: int = 0
    z: int = Z_NEUTRAL
    r: int = 0
    reason: str = "neutral"

    def __post_init__(self) -> None:
        for name in ("x", "y", "r"):
            value = getattr(self, name)
            if not -AXIS_MAX <= value <= AXIS_MAX:
                raise ConfigError(f"ManualControl.{name}: expected -1000..1000, got {value}")
        if not 0 <= self.z <= AXIS_MAX:
            raise ConfigError(f"ManualControl.z: expected 0..1000, got {self.z}")

    @property
    def neutral(self) -> bool:
        """Whether the sticks are centred (x = y = r = 0, z = 500)."""
        return self.x == 0 and self.y == 0 and self.r == 0 and self.z == Z_NEUTRAL

    def with_reason(self, reason: str) -> ManualControl:
        """The same sticks with another reason."""
        return ManualControl(self.x, self.y, self.z, self.r, reason)

    def to_dict(self) -> dict[str, object]:
        """JSON-ready: ``{"x", "y", "z", "r", "reason"}``."""
        return {"x": self.x, "y": self.y, "z": self.z, "r": self.r, "reason": self.reason}


#: Centred sticks: no thrust, depth held.
NEUTRAL = ManualControl(reason="neutral")


@dataclass(frozen=True, slots=True)
class CommandMapping:
    """How set points become sticks (see the module's docstring).

    Parameters
    ----------
    gain
        Yaw gain: ``r = gain x (s - 90) / 90 x 1000``; > 0.
    forward
        Forward stick ``x`` while the pipe is tracked, 0..1000.
    lookahead_steps
        Set points averaged for the yaw (1: the current step's only), 1..5.
    low_confidence_limit_s
        Perception's ``low_confidence`` for longer than this counts as lost.
    search_forward
        Forward stick while the lost-pipe policy searches, 0..1000
        (``None``: ``forward``).
    """

    gain: float = 1.0
    forward: int = 500
    lookahead_steps: int = 1
    low_confidence_limit_s: float = 1.0
    search_forward: int | None = None

    def __post_init__(self) -> None:
        if not (math.isfinite(self.gain) and self.gain > 0):
            raise ConfigError(f"gain: expected a positive number, got {self.gain!r}")
        for name in ("forward", "search_forward"):
            value = getattr(self, name)
            if name == "search_forward" and value is None:
                continue
            if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value <= 1000:
                raise ConfigError(f"{name}: expected an integer in 0..1000, got {value!r}")
        if not (isinstance(self.lookahead_steps, int) and 1 <= self.lookahead_steps <= 5):
            raise ConfigError(
                f"lookahead_steps: expected an integer in 1..5, got {self.lookahead_steps!r}"
            )
        if not self.low_confidence_limit_s >= 0:  # inf: low confidence never counts as lost
            raise ConfigError(
                "low_confidence_limit_s: expected seconds >= 0 (inf for no limit), "
                f"got {self.low_confidence_limit_s!r}"
            )


def yaw_from_set_point(set_point: float, *, gain: float) -> int:
    """``r = gain x (s - 90) / 90 x 1000``, rounded and clipped to -1000..1000.

    Parameters
    ----------
    set_point
        In [0, 180]: 90 straight, > 90 the pipe is to the right.
    gain
        Yaw gain.

    Returns
    -------
    int
        Positive (yaw right) exactly when ``set_point > 90`` (and the product
        rounds to at least 1).
    """
    if not math.isfinite(set_point):
        raise ConfigError(f"set point: expected a finite number in [0, 180], got {set_point!r}")
    r = round(gain * (float(set_point) - 90.0) / 90.0 * AXIS_MAX)
    return max(-AXIS_MAX, min(AXIS_MAX, int(r)))


def command_for(
    set_points: Sequence[float] | None,
    *,
    mode: str,
    status: str,
    images_lost: int = 0,
    low_confidence_s: float = 0.0,
    mapping: CommandMapping = CommandMapping(),
) -> ManualControl:
    """The command for one decision (a pure function: the mapping of docs/vehicle.md).

    Parameters
    ----------
    set_points
        The decision's set points, nearest step first (``None``: a frame
        that could not be analysed).
    mode
        The decision's mode: ``"track"``, ``"hold"`` or ``"search"``.
    status
        Perception's status: ``"found"``, ``"low_confidence"``, ``"lost"``,
        ``"error"``.
    images_lost
        The controller's count of images without the pipe (1 on the first).
    low_confidence_s
        How long perception has said ``low_confidence`` without a break.
    mapping
        Gains and limits.

    Returns
    -------
    ManualControl
        Neutral with reason ``"error"`` for a frame without a decision,
        ``"lost"`` for the first image without the pipe or a long low
        confidence, ``"hold"`` while the policy holds; ``"search"`` yaws
        towards the search side while moving on; ``"track"`` yaws towards the pipe and
        moves forward.
    """
    if set_points is None or status == "error":
        return NEUTRAL.with_reason("error")
    if mode == "search" and images_lost > 1:
        r = yaw_from_set_point(float(set_points[0]), gain=mapping.gain)
        x = mapping.forward if mapping.search_forward is None else mapping.search_forward
        return ManualControl(x=x, r=r, reason="search")
    if mode != "track" or status == "lost":
        return NEUTRAL.with_reason("lost" if images_lost <= 1 else "hold")
    if status == "low_confidence" and low_confidence_s > mapping.low_confidence_limit_s:
        return NEUTRAL.with_reason("lost")
    k = min(mapping.lookahead_steps, len(set_points))
    s = sum(float(v) for v in set_points[:k]) / k
    return ManualControl(
        x=mapping.forward, r=yaw_from_set_point(s, gain=mapping.gain), reason="track"
    )


class CommandPolicy:
    """:func:`command_for` with the memory it needs: how long confidence has been low.

    Parameters
    ----------
    mapping
        Gains and limits.
    """

    def __init__(self, mapping: CommandMapping = CommandMapping()) -> None:
        self.mapping = mapping
        self._low_since_s: float | None = None

    def command(
        self,
        set_points: Sequence[float] | None,
        *,
        mode: str,
        status: str,
        images_lost: int,
        timestamp_s: float,
    ) -> ManualControl:
        """The command for a decision made on a frame of time ``timestamp_s`` (seconds)."""
        if status == "low_confidence":
            if self._low_since_s is None:
                self._low_since_s = timestamp_s
            low_s = timestamp_s - self._low_since_s
        else:
            self._low_since_s = None
            low_s = 0.0
        return command_for(
            set_points,
            mode=mode,
            status=status,
            images_lost=images_lost,
            low_confidence_s=low_s,
            mapping=self.mapping,
        )
