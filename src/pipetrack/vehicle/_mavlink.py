"""Import pymavlink (the ``[mavlink]`` extra) lazily, speaking MAVLink 2 from the first packet."""

from __future__ import annotations

import os
from typing import Any

from pipetrack.errors import MissingDependencyError

__all__ = ["mavutil", "open_link"]


def mavutil() -> Any:
    """``pymavlink.mavutil``, with ``MAVLINK20=1`` set before pymavlink is first imported.

    Raises
    ------
    MissingDependencyError
        If pymavlink is not installed (``pip install 'pipetrack[mavlink]'``).
    """
    os.environ["MAVLINK20"] = "1"
    try:
        from pymavlink import mavutil as module  # type: ignore[import-untyped]
    except ImportError as exc:
        raise MissingDependencyError(
            "driving a vehicle over MAVLink needs pymavlink: pip install 'pipetrack[mavlink]'"
        ) from exc
    return module


def open_link(url: str, *, source_system: int, source_component: int) -> Any:
    """Open a pymavlink connection (``udpout:HOST:PORT``, ``udpin:...``, ``tcp:...``, a device).

    Raises
    ------
    ConfigError
        If pymavlink cannot open ``url`` (names it and the reason).
    """
    from pipetrack.errors import ConfigError

    mu = mavutil()
    try:
        link = mu.mavlink_connection(
            url,
            source_system=source_system,
            source_component=source_component,
            autoreconnect=True,
        )
    except (OSError, ValueError) as exc:
        raise ConfigError(f"--mavlink {url}: cannot open ({exc})") from None
    if not link.mavlink20():
        raise ConfigError(f"--mavlink {url}: pymavlink did not start in MAVLink 2")
    return link
