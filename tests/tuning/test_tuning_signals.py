"""SIGTERM and Ctrl-C end ``pipetrack`` cleanly (issue 18, points 1, 2 and 5).

``pipetrack tune`` runs as a real subprocess in a session of its own with
two workers; once it has reported its first generation it gets SIGTERM. It
must exit 143 with one line on stderr, leave no process of its own behind
(workers, forkserver, resource tracker: none may be re-parented to PID 1),
and ``--resume`` must then write the very ``tuned.fis`` an uninterrupted
run writes. A signal while a command is still importing its modules must
give the same one line, not a traceback. Linux only: the checks read /proc.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
from contextlib import suppress
from pathlib import Path

import pytest

from pipetrack.cli import EXIT_INTERRUPTED, EXIT_TERMINATED, main
from pipetrack.steering import PAPER_FIS
from pipetrack.tuning.checkpoint import load_checkpoint

pytestmark = pytest.mark.skipif(
    not sys.platform.startswith("linux"), reason="reads the process table in /proc"
)

#: Tiny closed-loop runs: 2 missions per candidate, 4 candidates, a 3-iteration expert fit.
TINY = ["tune", "--suite", "tiny", "--popsize", "4", "--init-budget", "3", "--no-validate"]


def run(*args: str) -> int:
    with pytest.raises(SystemExit) as info:
        main(list(args))
    code = info.value.code
    return int(code) if isinstance(code, int) else 1


def start(*args: str) -> subprocess.Popen[str]:
    """``python -m pipetrack ARGS`` in a new session (its process group id is its pid)."""
    # faulthandler on: a watchdog's SIGABRT makes a hung child print every thread's stack
    return subprocess.Popen(
        [sys.executable, "-m", "pipetrack", *args],
        env={**os.environ, "PYTHONFAULTHANDLER": "1"},
        stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )


def living_relatives(pid: int) -> list[str]:
    """Processes other than ``pid`` whose parent or process group is ``pid`` and that live.

    A zombie has exited already (its parent, maybe PID 1, has not reaped it yet).
    """
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit() or int(entry.name) == pid:
            continue
        try:
            stat = (entry / "stat").read_text()
            cmdline = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode()
        except OSError:  # it exited while we looked
            continue
        state, ppid, pgrp = stat.rsplit(")", 1)[1].split()[:3]
        if state != "Z" and pid in (int(ppid), int(pgrp)):
            found.append(f"{entry.name} (parent {ppid}): {cmdline[:80]}")
    return found


def catches(pid: int, sig: signal.Signals) -> bool:
    """Whether process ``pid`` has a handler installed for ``sig`` (its SigCgt mask)."""
    status = Path(f"/proc/{pid}/status").read_text()
    mask = int(next(ln for ln in status.splitlines() if ln.startswith("SigCgt:")).split()[1], 16)
    return bool(mask >> (int(sig) - 1) & 1)


def kill_group_later(proc: subprocess.Popen[str], timeout_s: float) -> threading.Timer:
    """A watchdog: SIGKILL the whole group if the test has not finished by then.

    The process itself first gets SIGABRT, so that a hang shows where it hung: the
    child runs with faulthandler on (:func:`start`), which prints the stack of every
    thread to stderr, and the failing assertion shows that stderr.
    """

    def kill() -> None:
        with suppress(ProcessLookupError):
            os.kill(proc.pid, signal.SIGABRT)
            threading.Event().wait(3.0)
        with suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)

    timer = threading.Timer(timeout_s, kill)
    timer.start()
    return timer


def test_sigterm_stops_tune_and_its_workers_and_resume_writes_the_same_file(
    tmp_path: Path,
) -> None:
    out, ref = tmp_path / "cut", tmp_path / "whole"
    # a budget it never reaches: the signal always lands in a running generation
    proc = start(*TINY, "--workers", "2", "--budget", "1000", "--out", str(out))
    watchdog = kill_group_later(proc, 240)
    try:
        assert proc.stdout is not None
        printed = []
        for line in proc.stdout:  # without a terminal: one line per generation
            printed.append(line)
            if line.startswith("generation 1/"):
                break
        assert printed, "no output"
        assert printed[-1].startswith("generation 1/"), "".join(printed)
        pool = living_relatives(proc.pid)
        assert len(pool) >= 4, pool  # 2 workers, the forkserver, the resource tracker
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=180)  # generous: a loaded machine
        survivors = living_relatives(proc.pid)
    finally:
        watchdog.cancel()
        with suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == EXIT_TERMINATED == 143, err
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("pipetrack: interrupted (SIGTERM) after generation "), err
    assert "continue with --resume" in lines[0]
    assert survivors == []
    # the checkpoint of the last complete generation is there; resume to one more
    done = load_checkpoint(out).generation
    assert done >= 1
    budget = str(done + 1)
    assert run(*TINY, "--workers", "1", "--budget", budget, "--out", str(out), "--resume") == 0
    assert run(*TINY, "--workers", "1", "--budget", budget, "--out", str(ref)) == 0
    # the header records the options, not the command line: the same bytes
    resumed, whole = (out / "tuned.fis").read_bytes(), (ref / "tuned.fis").read_bytes()
    assert resumed == whole
    assert b"% options: " in whole
    assert b"% command:" not in whole


@pytest.mark.parametrize(
    ("args", "sig", "status", "label"),
    [
        (["tune", "--suite", "tiny", "--workers", "1"], signal.SIGINT, EXIT_INTERRUPTED, "Ctrl-C"),
        (
            ["tune", "--suite", "tiny", "--workers", "1"],
            signal.SIGTERM,
            EXIT_TERMINATED,
            "SIGTERM",
        ),
        (["simulate", "--scenario", "bend"], signal.SIGTERM, EXIT_TERMINATED, "SIGTERM"),
        (["demo", "--scenarios", ""], signal.SIGTERM, EXIT_TERMINATED, "SIGTERM"),
        (["fis", "plot", str(PAPER_FIS), "--surface", "x5,x6"], signal.SIGTERM, 143, "SIGTERM"),
    ],
    ids=["tune-SIGINT", "tune-SIGTERM", "simulate", "demo", "fis-plot"],
)
def test_a_signal_while_the_command_starts_is_one_line(
    tmp_path: Path, args: list[str], sig: signal.Signals, status: int, label: str
) -> None:
    # the signal comes as soon as the handlers are installed, while the command's modules
    # (click, NumPy, OpenCV, matplotlib, rich) are still importing; 130 and 143 are the
    # shell's 128 + SIGINT and 128 + SIGTERM (docs/cli/index.md)
    assert (EXIT_INTERRUPTED, EXIT_TERMINATED) == (130, 143)
    proc = start(*args, "--out", str(tmp_path / "out"))
    watchdog = kill_group_later(proc, 120)
    try:
        while proc.poll() is None and not catches(proc.pid, signal.SIGTERM):
            threading.Event().wait(0.002)
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=180)  # generous: a loaded machine
    finally:
        watchdog.cancel()
        with suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == status, err
    assert "Traceback" not in err
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith(f"pipetrack: interrupted ({label})"), err
