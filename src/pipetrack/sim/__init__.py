"""The underwater simulator: world, camera, vehicle, missions and metrics.

The paper (Section 3) tested its system in simulation: a 1.5 m x 2.0 m
working envelope, a pipeline placed on a grid, a drift tolerance of
+-8 cm, 22.5 cm steps, 5 decisions per image. This package reproduces that
experiment and generalises it: any pipe layout (polyline or smooth curve,
buried gaps, distractors), a procedural seabed, the underwater image
formation model with Jerlov water types, a pinhole camera with a true
perspective render, a vehicle with limits, current and noise, two capture
schedules, and the paper's metrics. See ``docs/simulator.md``.

>>> from pipetrack.sim import builtin_scenario, run_mission   # doctest: +SKIP
>>> result = run_mission(builtin_scenario("paper"))          # doctest: +SKIP
>>> result.table_rows()                                       # doctest: +SKIP

Imports NumPy, OpenCV and pydantic; perception and steering are loaded
when a mission runs; matplotlib only inside plotting calls.
"""

from __future__ import annotations

from pipetrack.sim.camera import CameraModel, ground_homography, project, world_to_camera
from pipetrack.sim.mission import Mission, make_perceiver, run_mission
from pipetrack.sim.pipeline import PipePath, make_path, project_points, x_at_y
from pipetrack.sim.random import RANDOM_KINDS, random_scenarios
from pipetrack.sim.records import CSV_COLUMNS, ImageRecord, StepRecord
from pipetrack.sim.render import render_frame
from pipetrack.sim.result import MissionResult, MissionResults
from pipetrack.sim.scenario import (
    BUILTIN_SCENARIOS,
    HARD_SCENARIOS,
    CameraSpec,
    EnvelopeSpec,
    LightSpec,
    MissionSpec,
    ObjectSpec,
    PerceptionSpec,
    PipeSpec,
    Scenario,
    SeabedSpec,
    VehicleSpec,
    WaterSpec,
    builtin_scenario,
    load_scenario,
    loads_scenario,
    scenario_from_dict,
)
from pipetrack.sim.summary import PAPER_MS_PER_IMAGE, MissionSummary
from pipetrack.sim.vehicle import Pose, execute_step
from pipetrack.sim.water import JERLOV_N_RGB, JERLOV_TYPES, WaterOptics
from pipetrack.sim.world import World, cached_world

__all__ = [
    "BUILTIN_SCENARIOS",
    "CSV_COLUMNS",
    "HARD_SCENARIOS",
    "JERLOV_N_RGB",
    "JERLOV_TYPES",
    "PAPER_MS_PER_IMAGE",
    "RANDOM_KINDS",
    "CameraModel",
    "CameraSpec",
    "EnvelopeSpec",
    "ImageRecord",
    "LightSpec",
    "Mission",
    "MissionResult",
    "MissionResults",
    "MissionSpec",
    "MissionSummary",
    "ObjectSpec",
    "PerceptionSpec",
    "PipePath",
    "PipeSpec",
    "Pose",
    "Scenario",
    "SeabedSpec",
    "StepRecord",
    "VehicleSpec",
    "WaterOptics",
    "WaterSpec",
    "World",
    "builtin_scenario",
    "cached_world",
    "execute_step",
    "ground_homography",
    "load_scenario",
    "loads_scenario",
    "make_path",
    "make_perceiver",
    "project",
    "project_points",
    "random_scenarios",
    "render_frame",
    "run_mission",
    "scenario_from_dict",
    "world_to_camera",
    "x_at_y",
]
