"""Benchmark: ``pipetrack follow``'s command stream against the mock ArduSub (issue 21).

Targets (issue 21, *Goals*), over loopback UDP against
:class:`pipetrack.vehicle.mock.MockArduSub`, while perception runs on the
shipped sample clip paced at its own frame rate (25 fps, as a camera):

- MANUAL_CONTROL at the set rate (10 Hz), no gap over 0.3 s, measured at
  the sender (the streamer's send times) and at the mock (receive times);
- frame capture to the first command made of that frame: median and p95
  (perception + decision + the wait for the next command tick);
- neutral within one command period of a lost pipe: the time from a lost
  decision to the first neutral send;
- a vehicle that goes silent detected within 3.5 s (its heartbeat is 1 Hz,
  the limit 3 s).

Run alone with ``.venv/bin/python benchmarks/bench_vehicle.py``.
"""

from __future__ import annotations

import itertools
import statistics
import sys
import time

RATE_HZ = 10.0


def _pct(values: list[float], q: float) -> float:
    if not values:
        return float("nan")
    s = sorted(values)
    return s[min(len(s) - 1, round(q * (len(s) - 1)))]


def main() -> int:
    import pipetrack
    from pipetrack.data import sample_clip
    from pipetrack.vehicle import NEUTRAL, CommandStreamer, ManualControl, Vehicle
    from pipetrack.vehicle.follow import Follower, FollowOptions
    from pipetrack.vehicle.mock import MockArduSub

    ok = True
    # 1. the stream while perception runs
    mock = MockArduSub().start()
    run = pipetrack.analyze(str(sample_clip()), realtime=True)
    vehicle = Vehicle(f"udpout:127.0.0.1:{mock.port}")
    follower = Follower(run, vehicle, options=FollowOptions(arm=True, rate_hz=RATE_HZ))
    with follower:
        follower.start()
        frames = sum(1 for _ in follower.steps())
        follower.stop_safely()
        stats = follower.streamer.stats
    mock.close()
    received = [t for t, kind, _, _ in mock.received if kind == "MANUAL_CONTROL"]
    rx_gaps = [b - a for a, b in itertools.pairwise(received)]
    lat_ms = [1e3 * v for v in stats.latencies_s]
    print(f"follow over the sample clip ({frames} frames at 25 fps), {RATE_HZ:g} Hz requested")
    print(f"{'measure':<52}{'value':>10}  target")
    print(f"{'command rate at the sender (Hz)':<52}{stats.rate_hz:>10.2f}  {RATE_HZ:g}")
    rx_rate = (len(received) - 1) / (received[-1] - received[0]) if len(received) > 1 else 0.0
    print(f"{'command rate at the mock (Hz)':<52}{rx_rate:>10.2f}  {RATE_HZ:g}")
    print(f"{'longest gap at the sender (ms)':<52}{1e3 * stats.max_gap_s:>10.1f}  <= 300")
    rx_max = 1e3 * max(rx_gaps) if rx_gaps else float("nan")
    print(f"{'longest gap at the mock (ms)':<52}{rx_max:>10.1f}  <= 300")
    print(f"{'frame capture -> command, median (ms)':<52}{statistics.median(lat_ms):>10.1f}")
    print(f"{'frame capture -> command, p95 (ms)':<52}{_pct(lat_ms, 0.95):>10.1f}")
    ok &= stats.max_gap_s <= 0.3 and rx_max <= 300 and abs(stats.rate_hz - RATE_HZ) < 1.0

    # 2. neutral after a lost pipe, and 3. a silent vehicle
    mock = MockArduSub().start()
    vehicle = Vehicle(f"udpout:127.0.0.1:{mock.port}")
    vehicle.start()
    streamer = CommandStreamer(vehicle.send_manual_control, rate_hz=RATE_HZ).start()
    delays = []
    for _ in range(20):
        streamer.update(
            ManualControl(x=500, r=200, reason="track"), captured_s=time.perf_counter()
        )
        time.sleep(0.25)
        lost_at = time.perf_counter()
        streamer.update(NEUTRAL.with_reason("lost"), captured_s=lost_at)
        while True:
            sent = streamer.last_sent
            if sent is not None and sent.t_s >= lost_at and sent.command.neutral:
                delays.append(sent.t_s - lost_at)
                break
            time.sleep(0.001)
    streamer.stop()
    worst = 1e3 * max(delays)
    print(f"{'lost pipe -> first neutral sent, worst of 20 (ms)':<52}{worst:>10.1f}  <= 100")
    ok &= worst <= 1e3 / RATE_HZ
    mock.go_silent()
    silent_at = time.monotonic()
    while vehicle.vehicle_silent_s() <= 3.0:
        time.sleep(0.01)
    detect_s = time.monotonic() - silent_at
    print(f"{'silent vehicle detected after (s)':<52}{detect_s:>10.2f}  <= 3.5")
    ok &= detect_s <= 3.5
    vehicle.close()
    mock.close()
    print(f"targets: {'met' if ok else 'NOT met'}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
