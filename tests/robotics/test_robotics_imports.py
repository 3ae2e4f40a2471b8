"""Optional extras are imported when used, not by importing pipetrack (docs/architecture.md)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

EXTRAS = ("rosbags", "mcap", "mcap_ros2", "dask", "distributed")


def test_importing_the_modules_loads_no_extra() -> None:
    statement = (
        "import pipetrack, pipetrack.io, pipetrack.io.bag, pipetrack.foxglove, "
        "pipetrack.cluster, pipetrack.analysis.batch, pipetrack.cli.analyze, pipetrack.cli.tune"
    )
    code = f"import sys, json\n{statement}\nprint(json.dumps(sorted(sys.modules)))"
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120
    )
    loaded = set(json.loads(out.stdout.strip().splitlines()[-1]))
    offenders = sorted(m for m in loaded if any(m == e or m.startswith(e + ".") for e in EXTRAS))
    assert offenders == []


def test_a_missing_extra_names_it(tmp_path: Path) -> None:
    code = (
        "import sys\n"
        "for name in ('rosbags', 'mcap_ros2', 'distributed'):\n"
        "    sys.modules[name] = None  # as if not installed\n"
        "from pipetrack.errors import MissingDependencyError\n"
        "from pipetrack.io.bag import image_topics\n"
        "from pipetrack.foxglove import McapWriter\n"
        "from pipetrack.cluster import dask_executor\n"
        "calls = (lambda: image_topics(sys.argv[1]), lambda: McapWriter(sys.argv[1] + '.m'),\n"
        "         lambda: dask_executor('local:1').__enter__())\n"
        "for call in calls:\n"
        "    try:\n"
        "        call()\n"
        "    except MissingDependencyError as exc:\n"
        "        print(exc)\n"
    )
    bag = tmp_path / "x.bag"
    bag.write_bytes(b"")
    out = subprocess.run(
        [sys.executable, "-c", code, str(bag)],
        capture_output=True,
        text=True,
        check=True,
        timeout=120,
    )
    lines = out.stdout.strip().splitlines()
    assert len(lines) == 3
    assert "pipetrack[ros]" in lines[0]
    assert "pipetrack[ros]" in lines[1]
    assert "pipetrack[distributed]" in lines[2]
