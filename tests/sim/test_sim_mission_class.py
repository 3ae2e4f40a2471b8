"""The Mission object (issue 20, point 1): run_mission is Mission(...).run().

Its stages can be driven one by one and give the same records as the whole
run (the loop of docs/simulator.md, *Missions*).
"""

from __future__ import annotations

import dataclasses

from pipetrack.sim import Mission, builtin_scenario, run_mission


def _rows(result: object) -> list[dict[str, object]]:
    out = []
    for s in result.steps:  # type: ignore[attr-defined]
        row = dataclasses.asdict(s)
        row.pop("compute_ms")  # measured wall time, not part of the model
        out.append(row)
    return out


def test_run_mission_is_the_mission_run() -> None:
    sc = builtin_scenario("bend")
    a = run_mission(sc, seed=2, schedule="pipelined")
    b = Mission(sc, seed=2, schedule="pipelined").run()
    assert str(_rows(a)) == str(_rows(b))
    assert a.stop_reason == b.stop_reason


def test_stages_driven_one_by_one_give_the_same_records() -> None:
    sc = builtin_scenario("paper")
    whole = run_mission(sc, seed=0)
    mission = Mission(sc, seed=0)
    assert mission.clock_s == 0.0
    assert mission.steps == []
    rec, decision = mission.capture(mission.pose, mission.clock_s)
    assert len(mission.images) == 1
    assert rec.set_points == tuple(float(v) for v in decision.set_points)
    mission.clock_s += sc.mission.latency_s
    stop, upcoming = mission.cycle(rec)
    assert upcoming is None  # the paper's schedule captures between cycles
    assert len(mission.steps) == sc.mission.steps_per_image or stop is not None
    assert mission.clock_s > sc.mission.latency_s
    first = _rows(whole)[: len(mission.steps)]
    assert str([dataclasses.asdict(s) | {"compute_ms": None} for s in mission.steps]) == str(
        [r | {"compute_ms": None} for r in first]
    )
