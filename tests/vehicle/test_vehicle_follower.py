"""``Follower`` in process against the mock ArduSub: what holds from the very start."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from conftest import wait_for

from pipetrack.vehicle import Vehicle
from pipetrack.vehicle.follow import Follower, FollowOptions
from pipetrack.vehicle.mock import MockArduSub


class _NoFrames:
    """Stands in for the analysis: ``start()`` reads no frame; ``close()`` ends it."""

    def stop(self, reason: str = "") -> None:
        pass

    def close(self) -> None:
        pass


def _follower(vehicle: Vehicle, **options: Any) -> Follower:
    return Follower(_NoFrames(), vehicle, options=FollowOptions(neutral_s=0.0, **options))  # type: ignore[arg-type]


def test_require_gcs_holds_neutral_before_the_first_frame(
    make_mock: Callable[..., MockArduSub], connect: Callable[..., Vehicle]
) -> None:
    # no topside heard yet: the hold is in place when start() returns, so a frame analysed
    # before the watchdog's first turn cannot stream a moving command (a race CI once hit)
    follower = _follower(connect(make_mock()), require_gcs=True)
    try:
        follower.start()
        assert follower.held == "no topside"
    finally:
        follower.close()


def test_require_gcs_releases_once_a_topside_is_heard(
    make_mock: Callable[..., MockArduSub], connect: Callable[..., Vehicle]
) -> None:
    mock = make_mock()
    mock.relay_topside(True)
    follower = _follower(connect(mock), require_gcs=True)
    try:
        follower.start()
        wait_for(lambda: follower.held is None, what="the topside's heartbeat")
    finally:
        follower.close()


def test_without_require_gcs_nothing_holds(
    make_mock: Callable[..., MockArduSub], connect: Callable[..., Vehicle]
) -> None:
    follower = _follower(connect(make_mock()))
    try:
        follower.start()
        assert follower.held is None
    finally:
        follower.close()
