"""Every command of the README runs as written (issue 18).

The README's Python block and each line of its shell block are run in a
fresh folder, with this interpreter's ``bin`` folder first on ``PATH`` as
after ``source .venv/bin/activate``. The shell lines run in order in one
folder, since the first copies the sample clip that later ones read.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"


def _blocks(lang: str) -> list[str]:
    text = README.read_text(encoding="utf-8")
    return re.findall(rf"^```{lang}\n(.*?)^```", text, flags=re.S | re.M)


def _shell_lines() -> list[str]:
    (block,) = [b for b in _blocks("sh") if "pipetrack simulate" in b]
    return [ln.split("  #", 1)[0].strip() for ln in block.splitlines() if ln.strip()]


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}"
    env["MPLBACKEND"] = "Agg"
    return env


@pytest.fixture(scope="module")
def workdir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("readme")


def test_the_python_example_runs(tmp_path: Path) -> None:
    (block,) = [b for b in _blocks("python") if "perceive" in b]
    done = subprocess.run(
        [sys.executable, "-c", block],
        cwd=tmp_path,
        env=_env(),
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    assert "found" in done.stdout


@pytest.mark.slow
@pytest.mark.parametrize("line", _shell_lines())
def test_each_shell_command_runs_as_written(line: str, workdir: Path) -> None:
    done = subprocess.run(
        ["bash", "-c", line],
        cwd=workdir,
        env=_env(),
        capture_output=True,
        text=True,
        timeout=600,
        stdin=subprocess.DEVNULL,
    )
    assert done.returncode == 0, f"{line}: exit {done.returncode}: {done.stderr[-2000:]}"
