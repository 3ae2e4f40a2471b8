"""The real-time capture thread: newest frame only, stale frames dropped and counted.

No camera is needed: a generator that sleeps between frames plays the camera.
"""

from __future__ import annotations

import time
from collections.abc import Iterator

import numpy as np
import pytest

from pipetrack.analysis import FramePrefetcher, LatestFrameGrabber
from pipetrack.errors import PipetrackRuntimeError, SourceError
from pipetrack.io import IterableSource

IMAGE = np.zeros((24, 32, 3), np.uint8)


def camera(n: int | None, *, period_s: float) -> Iterator[np.ndarray]:
    """A fake camera: ``n`` frames (None = endless), one every ``period_s``."""
    k = 0
    while n is None or k < n:
        time.sleep(period_s)
        yield IMAGE
        k += 1


def test_slow_consumer_gets_the_newest_frames_and_drops_are_counted() -> None:
    source = IterableSource(camera(60, period_s=0.002), live=True)
    grabber = LatestFrameGrabber(source).start()
    taken = []
    while True:
        grabbed = grabber.take(timeout_s=1.0)
        if grabbed is None:
            assert grabber.exhausted
            break
        taken.append(grabbed)
        time.sleep(0.012)  # a consumer ~6x slower than the camera
    assert grabber.stop()
    indices = [g.frame.index for g in taken]
    assert indices == sorted(set(indices)), "frames come out in order, never twice"
    # every frame captured between two takes and not taken was dropped, and said so
    previous = -1
    for g in taken:
        assert g.dropped_before == g.frame.index - previous - 1
        previous = g.frame.index
    assert grabber.captured == 60
    assert grabber.taken == len(taken)
    assert grabber.dropped == 60 - len(taken)
    assert grabber.dropped > 10  # ~6x slower: most frames are stale
    assert indices[-1] == 59, "the last frame is not dropped: nothing newer replaced it"


def test_fast_consumer_drops_nothing() -> None:
    # A consumer that takes every frame before the next one arrives. The
    # camera waits for each take (a handshake, not a race against the clock),
    # so the test does not depend on how loaded the machine is.
    taken: list[int] = []

    def lockstep_camera(n: int) -> Iterator[np.ndarray]:
        for k in range(n):
            deadline = time.monotonic() + 10.0
            while len(taken) < k and time.monotonic() < deadline:
                time.sleep(0.001)
            yield IMAGE

    grabber = LatestFrameGrabber(IterableSource(lockstep_camera(15), live=True)).start()
    while (grabbed := grabber.take(timeout_s=5.0)) is not None:
        taken.append(grabbed.frame.index)
    assert taken == list(range(15))
    assert grabber.dropped == 0


def test_stop_ends_an_endless_capture() -> None:
    grabber = LatestFrameGrabber(IterableSource(camera(None, period_s=0.005), live=True)).start()
    assert grabber.take(timeout_s=1.0) is not None
    start = time.perf_counter()
    assert grabber.stop(timeout_s=2.0)
    assert time.perf_counter() - start < 2.0


def test_take_times_out_without_frames() -> None:
    grabber = LatestFrameGrabber(IterableSource(camera(1, period_s=0.3), live=True)).start()
    start = time.perf_counter()
    assert grabber.take(timeout_s=0.05) is None
    assert 0.04 <= time.perf_counter() - start < 1.0
    assert not grabber.exhausted
    grabber.stop()


def _failing() -> Iterator[np.ndarray]:
    yield IMAGE
    raise RuntimeError("driver crashed")


def _source_error() -> Iterator[np.ndarray]:
    yield IMAGE
    raise SourceError("camera 0: unplugged")


def test_capture_errors_reach_the_consumer_after_the_last_frame() -> None:
    grabber = LatestFrameGrabber(IterableSource(_failing(), live=True)).start()
    time.sleep(0.05)
    assert grabber.take(timeout_s=1.0) is not None  # the frame before the failure
    with pytest.raises(PipetrackRuntimeError, match="driver crashed"):
        grabber.take(timeout_s=1.0)
    grabber = LatestFrameGrabber(IterableSource(_source_error(), live=True)).start()
    time.sleep(0.05)
    grabber.take(timeout_s=1.0)
    with pytest.raises(SourceError, match="unplugged"):
        grabber.take(timeout_s=1.0)


def test_prefetcher_keeps_every_frame_in_order() -> None:
    items = [np.full((16, 16, 3), k, np.uint8) for k in range(30)]
    prefetcher = FramePrefetcher(IterableSource(items), depth=2).start()
    seen = []
    while (frame := prefetcher.get(timeout_s=1.0)) is not None:
        seen.append(frame.index)
        assert frame.image is not None
        assert int(frame.image[0, 0, 0]) == frame.index
        time.sleep(0.001)  # a consumer slower than the reader: the reader waits, never drops
    assert prefetcher.ended
    assert seen == list(range(30))
    assert prefetcher.stop()


def test_prefetcher_stop_mid_way_and_errors() -> None:
    prefetcher = FramePrefetcher(IterableSource(camera(None, period_s=0.001)), depth=2).start()
    assert prefetcher.get(timeout_s=1.0) is not None
    assert prefetcher.stop(timeout_s=2.0)
    prefetcher = FramePrefetcher(IterableSource(_failing()), depth=1).start()
    assert prefetcher.get(timeout_s=1.0) is not None
    with pytest.raises(PipetrackRuntimeError, match="driver crashed"):
        prefetcher.get(timeout_s=1.0)
