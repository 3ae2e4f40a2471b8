"""``pipetrack tune`` end to end: a tiny closed-loop run, resume, expert record and fit."""

from __future__ import annotations

import hashlib
import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from pipetrack.cli import EXIT_USAGE, main
from pipetrack.fuzzy import dumps, load
from pipetrack.steering import load_steering_fis
from pipetrack.tuning.checkpoint import load_checkpoint
from pipetrack.tuning.demonstrations import load_demonstrations

TINY = ["--suite", "tiny", "--workers", "1", "--popsize", "4", "--init-budget", "3"]


def run(*args: str) -> int:
    with pytest.raises(SystemExit) as info:
        main(list(args))
    code = info.value.code
    return int(code) if isinstance(code, int) else 1


def test_tiny_run_writes_every_output_and_resumes(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    assert run("tune", *TINY, "--budget", "1", "--out", str(out)) == 0
    printed = capsys.readouterr().out
    assert "Table 1 (untuned) and Table 2 (tuned)" in printed
    assert "validation suite tiny-holdout" in printed
    # without a terminal, progress is one line per step: the expert warm start's fit
    # reports its own iterations, and the closed loop's generations come after it
    lines = printed.splitlines()
    fit = [i for i, line in enumerate(lines) if line.startswith("expert fit: iteration ")]
    gens = [i for i, line in enumerate(lines) if line.startswith("generation ")]
    assert fit
    assert gens
    assert max(fit) < min(gens)
    assert lines[fit[-1]].startswith("expert fit: iteration 3/3, cost ")
    assert [lines[i].split(":")[0] for i in gens] == ["generation 0/1", "generation 1/1"]
    for name in (
        "tuned.fis",
        "tuned.json",
        "best.fis",
        "checkpoint.pkl",
        "report.json",
        "report.md",
        "convergence.png",
        "init.fis",
        "expert.csv",
    ):
        assert (out / name).is_file(), name
    tuned_text = (out / "tuned.fis").read_text(encoding="utf-8")
    assert tuned_text.startswith("% Tuned by pipetrack tune")
    assert '% options: {"suite": "tiny", "fis": "paper", "budget": 1,' in tuned_text
    assert load(out / "tuned.fis").name == "paper_tuned"
    report = json.loads((out / "report.json").read_text(encoding="utf-8"))
    assert report["result"]["generations"] == 1
    assert {"training", "validation"} == set(report["figures"])
    # --resume continues the same run to a larger budget
    assert run("tune", *TINY, "--budget", "2", "--out", str(out), "--resume", "--no-validate") == 0
    record = json.loads((out / "tuned.json").read_text(encoding="utf-8"))
    assert record["generations"] == 2
    assert record["options"]["budget"] == 2
    # resuming with another seed is refused with a one-line error
    assert (
        run("tune", *TINY, "--budget", "3", "--seed", "9", "--out", str(out), "--resume")
        == EXIT_USAGE
    )
    assert "seed differ" in capsys.readouterr().err


def test_expert_record_then_fit(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    csv_path = tmp_path / "demos.csv"
    assert run("tune", "--suite", "paper", "--workers", "1", "--record-expert", str(csv_path)) == 0
    assert "demonstrations" in capsys.readouterr().out
    demos = load_demonstrations(csv_path)
    assert len(demos) >= 4
    out = tmp_path / "fit"
    assert (
        run(
            "tune",
            "--suite",
            "paper",
            "--validation",
            "tiny-holdout",
            "--workers",
            "1",
            "--expert",
            str(csv_path),
            "--budget",
            "3",
            "--popsize",
            "6",
            "--out",
            str(out),
        )
        == 0
    )
    record = json.loads((out / "tuned.json").read_text(encoding="utf-8"))
    assert record["settings"]["objective"]["kind"] == "demonstrations"
    assert record["cost"] <= record["initial_cost"]


def test_bad_input_is_a_one_line_error(tmp_path: Path) -> None:
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "pipetrack",
            "tune",
            "--suite",
            "no-such-suite",
            "--out",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
        timeout=120,
        stdin=subprocess.DEVNULL,
    )
    assert result.returncode == EXIT_USAGE
    assert "no-such-suite" in result.stderr
    assert "Traceback" not in result.stderr
    bad = tmp_path / "bad.csv"
    bad.write_text("x1,x2\n1,2\n", encoding="utf-8")
    assert (
        run("tune", "--suite", "tiny", "--expert", str(bad), "--out", str(tmp_path)) == EXIT_USAGE
    )


def test_ctrl_c_keeps_a_valid_best_system_and_resume_finishes(tmp_path: Path) -> None:
    from pipetrack.tuning.session import SessionOptions, run_session

    def ctrl_c(record: object) -> None:
        if getattr(record, "generation", 0) == 1:
            raise KeyboardInterrupt

    options = SessionOptions(
        suite="tiny",
        budget=2,
        workers=1,
        popsize=4,
        init="base",
        out_dir=tmp_path,
        validate=False,
    )
    outcome = run_session(options, on_generation=ctrl_c)
    assert outcome.result.interrupted
    assert outcome.tuned is None
    assert not (tmp_path / "tuned.fis").exists()
    best = load(tmp_path / "best.fis")  # complete and valid
    assert best.name == "paper"
    assert (
        run(
            "tune",
            "--suite",
            "tiny",
            "--budget",
            "2",
            "--workers",
            "1",
            "--popsize",
            "4",
            "--init",
            "base",
            "--out",
            str(tmp_path),
            "--resume",
            "--no-validate",
        )
        == 0
    )
    assert json.loads((tmp_path / "tuned.json").read_text(encoding="utf-8"))["generations"] == 2


def _parse(*args: str) -> dict[str, Any]:
    """The SessionOptions keywords ``pipetrack tune ARGS`` makes (the command is not run)."""
    from pipetrack.cli._dataclass_options import field_values
    from pipetrack.cli.tune import SPELLINGS, tune
    from pipetrack.tuning.session import SessionOptions

    ctx = tune.make_context("tune", list(args))
    return field_values(SessionOptions, SPELLINGS, ctx.params)


def _another_value(param: Any, tmp_path: Path) -> list[str]:
    """Command-line words that set ``param`` to something other than its default."""
    import click

    flag = param.opts[0]
    if getattr(param, "is_flag", False):
        return [param.secondary_opts[0] if param.default is True else flag]
    t = param.type
    if isinstance(t, click.Choice):
        return [flag, next(c for c in t.choices if c != param.default)]
    if isinstance(t, click.IntRange):
        return [flag, str((param.default or t.min or 0) + 1)]
    if isinstance(t, click.FloatRange):
        return [flag, "0.5" if param.default != 0.5 else "0.25"]
    if isinstance(t, click.Path) and not t.file_okay:
        return [flag, str(tmp_path / "out")]
    if isinstance(t, click.Path):
        f = tmp_path / "demos.csv"
        f.write_text("x\n", encoding="utf-8")
        return [flag, str(f)]
    return [flag, "x5,x6"]


def test_every_session_option_is_on_the_cli_with_its_default(tmp_path: Path) -> None:
    # `pipetrack tune` makes its options from SessionOptions (cli/_dataclass_options.py):
    # every field but the listed ones is an option whose default is the field's (the
    # shipped record is checked against SessionOptions, tests/tuning/test_tuning_shipped.py)
    import dataclasses

    from pipetrack.cli.tune import NOT_OPTIONS, SPELLINGS, tune
    from pipetrack.tuning.session import SessionOptions

    names = [f.name for f in dataclasses.fields(SessionOptions)]
    assert set(SPELLINGS) | set(NOT_OPTIONS) == set(names)
    assert not set(SPELLINGS) & set(NOT_OPTIONS)
    assert all(NOT_OPTIONS.values())  # each with its reason
    parsed = _parse()
    defaults = SessionOptions()
    # out_dir: the CLI adds the suite's name (pipetrack-out/tune/<suite>), said in its help
    for name in SPELLINGS:
        if name != "out_dir":
            assert parsed[name] == getattr(defaults, name), name
    assert parsed["out_dir"] is None
    # and each can be set: another value on the command line reaches the field
    import click

    params = {p.name: p for p in tune.get_params(click.Context(tune))}
    for name in SPELLINGS:
        words = _another_value(params[name], tmp_path)
        assert _parse(*words)[name] != parsed[name], (name, words)
    # the help is the field's docstring entry (written once, in SessionOptions)
    assert params["budget"].help is not None
    assert params["budget"].help.startswith("CMA-ES generations")
    assert params["validate"].help is not None
    assert params["validate"].help.startswith("Do not fly the before/after comparison")
    # tuning starts from the untuned system, whatever the other commands fly by default
    assert defaults.fis == "paper"


def test_the_options_load_without_numpy_or_the_simulator() -> None:
    # `pipetrack tune --help` makes the options from SessionOptions (tuning/options.py, the
    # standard library only; pipetrack.tuning loads the rest on first use)
    code = (
        "import sys, click\n"
        "from pipetrack.cli.tune import tune\n"
        "tune.get_params(click.Context(tune))\n"
        "print(sorted(m for m in sys.modules if m in ('numpy', 'cv2', 'pipetrack.sim')))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120
    )
    assert out.stdout.strip() == "[]"


def test_selection_suite_picks_the_result(tmp_path: Path) -> None:
    # --selection NAME: every generation's best is also flown on the selection suite (here
    # the paper scenario, disjoint from tiny and tiny-holdout); the report says which won
    out = tmp_path / "sel"
    args = ("tune", *TINY, "--budget", "2", "--selection", "paper", "--no-validate")
    assert run(*args, "--out", str(out)) == 0
    record = json.loads((out / "tuned.json").read_text(encoding="utf-8"))
    assert record["options"]["selection"] == "paper"
    assert record["settings"]["selection"]["suite"]["name"] == "paper"
    assert record["selection"]["suite"] == "paper"
    assert record["selection"]["cost"] <= record["selection"]["initial_cost"]
    assert "% selected on paper: generation" in (out / "tuned.fis").read_text(encoding="utf-8")
    checkpoint = load_checkpoint(out)
    assert checkpoint.selected is not None
    _, selection_cost, _, generation = checkpoint.selected
    history = checkpoint.history
    assert selection_cost == min(r.selection_cost for r in history)
    assert history[generation].selection_cost == selection_cost
    # a selection suite that shares missions with the training suite is refused
    assert run(*args[:-3], "--selection", "tiny", "--out", str(tmp_path / "x")) == EXIT_USAGE


def test_dagger_rounds_add_the_learners_states_to_the_demonstrations(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # --dagger 2: after the expert fit, each round flies the latest fit on --suite and the
    # expert labels its images (round 1, 2 in expert.csv); the warm start is the fit with
    # the lowest training cost, named in init.fis's header
    out = tmp_path / "dagger"
    args = ("tune", *TINY, "--budget", "0", "--dagger", "2", "--no-validate")
    assert run(*args, "--out", str(out)) == 0
    demos = load_demonstrations(out / "expert.csv")
    rounds = demos.extra["round"]
    assert set(rounds) == {"0", "1", "2"}
    assert list(rounds) == sorted(rounds)
    header = (out / "init.fis").read_text(encoding="utf-8").splitlines()[0]
    assert "DAgger: 2 rounds, training costs" in header
    assert "chosen" in header
    record = json.loads((out / "tuned.json").read_text(encoding="utf-8"))
    assert record["options"]["dagger_rounds"] == 2
    # DAgger refines the expert warm start: with --init base it is an error
    bad = ("tune", *TINY, "--budget", "0", "--dagger", "1", "--init", "base")
    assert run(*bad, "--out", str(tmp_path / "bad")) == EXIT_USAGE
    assert "dagger_rounds" in capsys.readouterr().err


def test_output_margin_widens_the_tuned_systems_output_universe(tmp_path: Path) -> None:
    # --output-margin 60: the tuned file's set-point universe is [-60, 240] and the record says
    # so; the report's "before" is still the base as given
    out = tmp_path / "wide"
    code = run("tune", *TINY, "--budget", "1", "--output-margin", "60", "--out", str(out))
    assert code == 0
    tuned = load(out / "tuned.fis")
    assert tuned.outputs[0].range == (-60.0, 240.0)
    record = json.loads((out / "tuned.json").read_text())
    assert record["options"]["output_margin_deg"] == 60.0
    paper_text = dumps(load_steering_fis("paper"), format="fis").encode("utf-8")
    assert record["base_sha256"] == hashlib.sha256(paper_text).hexdigest()
    # the tuner searched the widened system: its start is the paper's with the wider universe
    start = load(out / "init.fis")
    assert start.outputs[0].range == (-60.0, 240.0)


def test_expert_fit_progress_is_its_own(tmp_path: Path) -> None:
    # the warm start's fit reports every iteration through on_fit_generation (0..N), and
    # on_generation sees only the closed loop, which starts after it
    from pipetrack.tuning.session import SessionOptions, run_session

    events: list[tuple[str, int]] = []
    options = SessionOptions(
        suite="tiny",
        budget=1,
        workers=1,
        popsize=4,
        init_budget=3,
        out_dir=tmp_path,
        validate=False,
    )
    run_session(
        options,
        on_generation=lambda r: events.append(("loop", r.generation)),
        on_fit_generation=lambda r: events.append(("fit", r.generation)),
    )
    assert events == [("fit", 0), ("fit", 1), ("fit", 2), ("fit", 3), ("loop", 0), ("loop", 1)]
