"""The command streamer: MANUAL_CONTROL at a fixed rate from the latest decision.

Perception and the vehicle run at their own paces. :class:`CommandStreamer`
sends on a thread of its own, every ``1 / rate_hz`` seconds, whatever
command is newest: it never waits for perception, so a slow frame repeats
the last command, and a command older than ``stale_s`` (perception stuck,
the camera gone) becomes neutral. :meth:`~CommandStreamer.override` forces
neutral (a topside that went silent, the stop sequence).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

from pipetrack.errors import ConfigError
from pipetrack.vehicle.command import NEUTRAL, ManualControl

__all__ = ["CommandStreamer", "Sent", "StreamStats"]


@dataclass(frozen=True, slots=True)
class Sent:
    """One command as sent.

    Attributes
    ----------
    t_s
        When it was sent (``time.perf_counter`` seconds).
    command
        What was sent.
    captured_s
        The capture time of the frame it came from (``None`` for neutral
        fillers and overrides).
    """

    t_s: float
    command: ManualControl
    captured_s: float | None


@dataclass(frozen=True, slots=True)
class StreamStats:
    """What the streamer has done so far.

    Attributes
    ----------
    sent
        Commands sent.
    max_gap_s
        Longest time between two sends.
    rate_hz
        Mean rate from the first send to the last.
    latencies_s
        For each decision, frame capture to its first send.
    send_errors
        Sends that raised ``OSError`` (the link down).
    """

    sent: int
    max_gap_s: float
    rate_hz: float
    latencies_s: tuple[float, ...]
    send_errors: int


class CommandStreamer:
    """Send the newest command at a fixed rate on a background thread.

    Parameters
    ----------
    send
        Sends one command (``Vehicle.send_manual_control``).
    rate_hz
        Commands per second (ArduSub wants 10-20 Hz).
    stale_s
        A command whose frame was captured longer ago than this is replaced
        by neutral (reason ``"stale"``).
    keep
        How many sends :attr:`history` keeps.
    """

    def __init__(
        self,
        send: Callable[[ManualControl], None],
        *,
        rate_hz: float = 10.0,
        stale_s: float = 1.0,
        keep: int = 100_000,
    ) -> None:
        if not (rate_hz > 0 and rate_hz <= 100):
            raise ConfigError(f"rate_hz: expected a rate in (0, 100] Hz, got {rate_hz!r}")
        if not stale_s > 0:
            raise ConfigError(f"stale_s: expected a positive number of seconds, got {stale_s!r}")
        self._send = send
        self.rate_hz = float(rate_hz)
        self.stale_s = float(stale_s)
        self._keep = keep
        self._lock = threading.Lock()
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._command: ManualControl = NEUTRAL.with_reason("start")
        self._captured_s: float | None = None
        self._fresh = False
        self._override: ManualControl | None = None
        self.history: list[Sent] = []
        self._latencies: list[float] = []
        self._gaps_max = 0.0
        self._first_s: float | None = None
        self._last_s: float | None = None
        self._count = 0
        self._errors = 0
        self._thread = threading.Thread(target=self._run, name="pipetrack-commands", daemon=True)

    # -- inputs ------------------------------------------------------------------
    def update(self, command: ManualControl, *, captured_s: float) -> None:
        """Make ``command`` the one to send, from a frame captured at ``captured_s``.

        ``captured_s`` is ``time.perf_counter()`` seconds (``Frame.capture_s``).
        A neutral command is sent at once rather than at the next tick, so a
        lost pipe is neutral within one period at worst.
        """
        with self._lock:
            self._command = command
            self._captured_s = captured_s
            self._fresh = True
        if command.neutral:
            self._wake.set()

    def override(self, command: ManualControl | None) -> None:
        """Send ``command`` instead of the decisions until ``override(None)``."""
        with self._lock:
            self._override = command
        self._wake.set()

    # -- the thread ---------------------------------------------------------------
    def start(self) -> CommandStreamer:
        """Start sending. Returns ``self``."""
        self._thread.start()
        return self

    def current(self, now_s: float | None = None) -> tuple[ManualControl, float | None, bool]:
        """What would be sent now: the command, its frame's capture time, whether fresh."""
        now = time.perf_counter() if now_s is None else now_s
        with self._lock:
            if self._override is not None:
                return self._override, None, False
            command, captured, fresh = self._command, self._captured_s, self._fresh
            self._fresh = False
        if captured is not None and now - captured > self.stale_s:
            return NEUTRAL.with_reason("stale"), None, False
        return command, captured, fresh

    def _tick(self) -> None:
        now = time.perf_counter()
        command, captured, fresh = self.current(now)
        try:
            self._send(command)
        except OSError:
            self._errors += 1
            return
        with self._lock:
            if self._last_s is not None:
                self._gaps_max = max(self._gaps_max, now - self._last_s)
            if self._first_s is None:
                self._first_s = now
            self._last_s = now
            self._count += 1
            if fresh and captured is not None:
                self._latencies.append(now - captured)
            if len(self.history) < self._keep:
                self.history.append(Sent(now, command, captured))

    def _run(self) -> None:
        period_s = 1.0 / self.rate_hz
        next_s = time.perf_counter()
        while not self._stop.is_set():
            self._tick()
            next_s += period_s
            now = time.perf_counter()
            if next_s < now - period_s:  # fell behind (a stalled machine): do not burst
                next_s = now
            if self._wake.wait(max(0.0, next_s - now)):
                self._wake.clear()
                next_s = time.perf_counter()  # a neutral went out now: the period restarts

    def stop(self, *, timeout_s: float = 2.0) -> None:
        """Stop sending (the thread ends after its current send)."""
        self._stop.set()
        self._wake.set()
        if self._thread.is_alive():
            self._thread.join(timeout_s)

    @property
    def last_sent(self) -> Sent | None:
        """The last command sent, or ``None``."""
        with self._lock:
            return self.history[-1] if self.history else None

    @property
    def stats(self) -> StreamStats:
        """Counts, rate, the longest gap and the latencies so far."""
        with self._lock:
            span = (self._last_s or 0.0) - (self._first_s or 0.0)
            rate = (self._count - 1) / span if self._count > 1 and span > 0 else 0.0
            return StreamStats(
                sent=self._count,
                max_gap_s=self._gaps_max,
                rate_hz=rate,
                latencies_s=tuple(self._latencies),
                send_errors=self._errors,
            )
