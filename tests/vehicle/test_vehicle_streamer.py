"""The command streamer: newest command at a fixed rate, stale -> neutral, neutral at once."""

from __future__ import annotations

import threading
import time

import pytest
from conftest import wait_for

from pipetrack.errors import ConfigError
from pipetrack.vehicle import NEUTRAL, CommandStreamer, ManualControl

TRACK = ManualControl(x=500, r=250, reason="track")


class Recorder:
    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.sent: list[ManualControl] = []

    def __call__(self, command: ManualControl) -> None:
        with self.lock:
            self.sent.append(command)

    def reasons(self) -> list[str]:
        with self.lock:
            return [c.reason for c in self.sent]


def test_sends_neutral_until_the_first_decision_then_repeats_it() -> None:
    rec = Recorder()
    streamer = CommandStreamer(rec, rate_hz=20, stale_s=60).start()
    try:
        wait_for(lambda: len(rec.sent) >= 2, what="neutral fillers")
        assert all(c.neutral for c in rec.sent)
        streamer.update(TRACK, captured_s=time.perf_counter())
        wait_for(lambda: rec.reasons().count("track") >= 3, what="the decision, repeated")
    finally:
        streamer.stop()
    first = rec.reasons().index("track")
    assert all(c == TRACK for c in rec.sent[first:])  # a slow frame repeats the last command
    assert streamer.stats.latencies_s  # capture -> first send measured once per decision
    assert len(streamer.stats.latencies_s) == 1


def test_a_stale_command_becomes_neutral() -> None:
    rec = Recorder()
    streamer = CommandStreamer(rec, rate_hz=20, stale_s=0.5).start()
    try:
        streamer.update(TRACK, captured_s=time.perf_counter())
        wait_for(lambda: "track" in rec.reasons(), what="the decision")
        wait_for(lambda: "stale" in rec.reasons(), what="the stale neutral")
    finally:
        streamer.stop()
    reasons = rec.reasons()
    after = reasons[reasons.index("stale") :]
    assert set(after) == {"stale"}
    assert all(c.neutral for c in rec.sent if c.reason == "stale")


def test_a_neutral_decision_goes_out_before_the_next_tick() -> None:
    rec = Recorder()
    # 1 Hz: the next tick is up to a second away, the neutral must not wait for it
    streamer = CommandStreamer(rec, rate_hz=1, stale_s=60).start()
    try:
        streamer.update(TRACK, captured_s=time.perf_counter())
        wait_for(lambda: "track" in rec.reasons(), what="the decision")
        n = len(rec.sent)
        streamer.update(NEUTRAL.with_reason("lost"), captured_s=time.perf_counter())
        wait_for(lambda: "lost" in rec.reasons(), what="the neutral")
    finally:
        streamer.stop()
    assert rec.reasons()[n] == "lost"


def test_override_holds_neutral_until_released() -> None:
    rec = Recorder()
    streamer = CommandStreamer(rec, rate_hz=20, stale_s=60).start()
    try:
        streamer.update(TRACK, captured_s=time.perf_counter() + 60)
        wait_for(lambda: "track" in rec.reasons(), what="the decision")
        streamer.override(NEUTRAL.with_reason("no topside"))
        wait_for(lambda: rec.reasons().count("no topside") >= 2, what="the hold")
        streamer.override(None)
        k = len(rec.sent)
        wait_for(lambda: "track" in rec.reasons()[k:], what="driving again")
    finally:
        streamer.stop()
    reasons = rec.reasons()
    held = reasons.index("no topside")
    back = reasons.index("track", held)
    assert set(reasons[held:back]) == {"no topside"}


def test_bad_rates_are_refused() -> None:
    with pytest.raises(ConfigError, match="rate_hz"):
        CommandStreamer(Recorder(), rate_hz=0)
    with pytest.raises(ConfigError, match="stale_s"):
        CommandStreamer(Recorder(), stale_s=0)
