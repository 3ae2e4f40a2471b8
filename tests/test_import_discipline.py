"""Import discipline (docs/architecture.md, "Who may import whom").

Each check runs in a fresh interpreter so that modules other tests imported
cannot hide a violation. A top-level ``import matplotlib`` added anywhere in
``pipetrack.fuzzy`` makes ``test_light_imports[pipetrack.fuzzy]`` fail.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

HEAVY = ("matplotlib", "rich", "click", "pipetrack.cli", "pipetrack.sim", "pipetrack.plots")


def _loaded_after(statement: str) -> set[str]:
    code = f"import sys, json\n{statement}\nprint(json.dumps(sorted(sys.modules)))"
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=60
    )
    return set(json.loads(out.stdout.strip().splitlines()[-1]))


def _offenders(loaded: set[str], banned: tuple[str, ...]) -> list[str]:
    return sorted(m for m in loaded if any(m == b or m.startswith(b + ".") for b in banned))


@pytest.mark.parametrize("module", ["pipetrack", "pipetrack.fuzzy", "pipetrack.vision"])
def test_light_imports(module: str) -> None:
    loaded = _loaded_after(f"import {module}")
    assert _offenders(loaded, HEAVY) == []


def test_fuzzy_does_not_import_opencv() -> None:
    loaded = _loaded_after("import pipetrack.fuzzy")
    assert _offenders(loaded, ("cv2", "scipy", "skfuzzy")) == []


def test_steering_stays_off_the_simulator_and_plots() -> None:
    loaded = _loaded_after("import pipetrack.steering")
    assert _offenders(loaded, HEAVY) == []


def test_help_imports_no_subcommand() -> None:
    statement = (
        "from pipetrack.cli import main\ntry:\n    main(['--help'])\nexcept SystemExit:\n    pass"
    )
    loaded = _loaded_after(statement)
    banned = ("numpy", "cv2", "matplotlib", "pipetrack.fuzzy", "pipetrack.sim", "rich")
    assert _offenders(loaded, (*banned, "pipetrack.vehicle", "pymavlink")) == []


def test_vision_never_loads_the_scene_generator_or_training() -> None:
    # docs/architecture.md: vision does not render; PyTorch only inside training functions
    loaded = _loaded_after("import pipetrack.vision\nimport pipetrack.vision.learned")
    assert _offenders(loaded, ("pipetrack.synth", "pipetrack.learn", "torch")) == []


def test_training_modules_load_torch_only_when_training() -> None:
    loaded = _loaded_after("import pipetrack.learn.train\nimport pipetrack.synth")
    assert _offenders(loaded, ("torch", "onnx", *HEAVY)) == []


def test_vehicle_loads_pymavlink_only_when_connecting() -> None:
    # docs/architecture.md: the [mavlink] extra is imported inside functions only; the
    # vehicle layer sits above steering and analysis and never loads the CLI or plots
    loaded = _loaded_after("import pipetrack.vehicle\nimport pipetrack.vehicle.follow")
    assert _offenders(loaded, ("pymavlink", "pipetrack.sim", *HEAVY)) == []


def test_lower_layers_never_load_the_vehicle() -> None:
    statement = "import pipetrack.analysis\nimport pipetrack.steering\nimport pipetrack.sim"
    assert _offenders(_loaded_after(statement), ("pipetrack.vehicle", "pymavlink")) == []
