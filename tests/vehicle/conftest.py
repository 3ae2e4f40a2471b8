"""Fixtures: a mock ArduSub on a free loopback UDP port, and a client for it."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from typing import Any

import pytest

pytest.importorskip("pymavlink")

from pipetrack.vehicle import Vehicle
from pipetrack.vehicle.mock import MockArduSub

#: Generous: a loaded 2-core machine can stall a thread for seconds.
WAIT_S = 20.0


def wait_for(test: Callable[[], Any], *, timeout_s: float = WAIT_S, what: str = "") -> Any:
    """Poll ``test`` until it is truthy; fail after ``timeout_s``."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        value = test()
        if value:
            return value
        time.sleep(0.02)
    raise AssertionError(f"timed out after {timeout_s} s waiting for {what or test}")


@pytest.fixture
def make_mock() -> Iterator[Callable[..., MockArduSub]]:
    made: list[MockArduSub] = []

    def make(**kwargs: Any) -> MockArduSub:
        mock = MockArduSub("udpin:127.0.0.1:0", **kwargs).start()
        made.append(mock)
        return mock

    yield make
    for mock in made:
        mock.close()


@pytest.fixture
def mock(make_mock: Callable[..., MockArduSub]) -> MockArduSub:
    return make_mock()


@pytest.fixture
def connect() -> Iterator[Callable[..., Vehicle]]:
    made: list[Vehicle] = []

    def make(mock: MockArduSub, **kwargs: Any) -> Vehicle:
        vehicle = Vehicle(f"udpout:127.0.0.1:{mock.port}", **kwargs)
        made.append(vehicle)
        return vehicle

    yield make
    for vehicle in made:
        vehicle.close()
