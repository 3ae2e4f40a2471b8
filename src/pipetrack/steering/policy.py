"""What the controller does when the pipeline is not in view.

The paper does not say; pipetrack's default is a two-phase policy, for
images in which the pipeline is not seen, or is seen in fewer than
``min_segments`` segments (a lone speck in one segment, in a dim or murky
frame, is more often seabed than pipe, and steering hard towards it costs
more than holding course):

1. **hold**: for the first ``hold_images`` images without the pipeline, go
   straight (set point 90), in case the pipe is only hidden for a moment
   (buried stretch, a fish, a burst of turbidity);
2. **search**: then turn towards the side where the pipeline was last seen,
   ``search_angle_deg`` off the heading, for ``search_images`` images; if it
   is still not found the search sweeps to the other side, with a sweep that
   grows by ``search_images`` each time.

Every decision reports its mode (``track``, ``hold``, ``search``) and a
reason, so a record says exactly when and why the vehicle was searching.
"""

from __future__ import annotations

from dataclasses import dataclass

from pipetrack import _checks

__all__ = ["LostPolicy", "search_side"]


@dataclass(frozen=True, slots=True)
class LostPolicy:
    """Parameters of the lost-pipeline behaviour.

    Parameters
    ----------
    hold_images
        Images without the pipeline during which the vehicle goes straight.
    search_angle_deg
        How far off straight the search steers, in degrees (0, 90].
    search_images
        Images spent searching on one side before sweeping to the other.
    min_segments
        An image whose pipeline is in fewer segments than this counts as one
        without the pipeline (1: only an image with none). The default, 2,
        measured on the ``holdout`` suite with the last release's tuned system:
        91.5 % -> 92.0 % of the missions within tolerance (docs/steering.md).
    """

    hold_images: int = 1
    search_angle_deg: float = 30.0
    search_images: int = 2
    min_segments: int = 2

    def __post_init__(self) -> None:
        _checks.integer("LostPolicy.hold_images", self.hold_images, low=0)
        _checks.number(
            "LostPolicy.search_angle_deg", self.search_angle_deg, low=0, high=90, low_open=True
        )
        _checks.integer("LostPolicy.search_images", self.search_images, low=1)
        _checks.integer("LostPolicy.min_segments", self.min_segments, low=1)


def search_side(policy: LostPolicy, *, images_lost: int, last_side: int) -> tuple[str, int]:
    """Mode and steering side for the ``images_lost``-th image without the pipe.

    Parameters
    ----------
    policy
        The lost-pipeline policy.
    images_lost
        1 for the first image without the pipeline, 2 for the second, ...
    last_side
        -1 if the pipeline was last seen on the left, +1 on the right, 0 if
        never seen (the search then starts on the right).

    Returns
    -------
    tuple of (str, int)
        ``("hold", 0)`` or ``("search", side)`` with side -1 (left) or +1.
    """
    if images_lost <= policy.hold_images:
        return "hold", 0
    k = images_lost - policy.hold_images - 1  # 0-based index into the search
    side = last_side if last_side != 0 else 1
    # Sweeps of growing length: n, 2n, 3n, ... images, alternating sides.
    sweep, length = 0, policy.search_images
    while k >= length:
        k -= length
        sweep += 1
        length = policy.search_images * (sweep + 1)
    return "search", side if sweep % 2 == 0 else -side
