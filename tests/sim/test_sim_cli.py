"""``pipetrack simulate`` and ``pipetrack demo``."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from pipetrack.cli import main


def run(args: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as info:
        main(args)
    out, err = capsys.readouterr()
    return int(info.value.code or 0), out, err


def test_simulate_prints_the_paper_table_and_writes_files(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, out, _ = run(
        [
            "simulate",
            "--out",
            str(tmp_path),
            "--set",
            "camera.width_px=160",
            "--set",
            "camera.height_px=120",
        ],
        capsys,
    )
    assert code == 0
    for text in ("pipeline x", "vehicle x", "drift", "91.9", "80.8", "69.6", "58.5", "47.5"):
        assert text in out
    assert {p.name for p in tmp_path.iterdir()} == {"steps.csv", "summary.json", "path.png"}
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["scenario"] == "paper"
    assert len(summary["steps"]) == 5


def test_simulate_json_prints_only_json(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, out, _ = run(
        [
            "simulate",
            "--scenario",
            "straight",
            "--json",
            "--no-plot",
            "--out",
            str(tmp_path),
            "--set",
            "camera.width_px=160",
            "--set",
            "camera.height_px=120",
            "--set",
            "mission.max_images=2",
        ],
        capsys,
    )
    assert code == 0
    summary = json.loads(out)
    assert summary["scenario"] == "straight"
    assert summary["n_steps"] == 10
    for key in (
        "max_abs_drift_cm",
        "mean_abs_drift_cm",
        "rms_cross_track_cm",
        "within_tolerance",
        "lost_events",
        "decision_ms_median",
    ):
        assert key in summary


def test_simulate_animate_writes_a_video(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, _, _ = run(
        [
            "simulate",
            "--animate",
            "--no-plot",
            "--out",
            str(tmp_path),
            "--set",
            "camera.width_px=160",
            "--set",
            "camera.height_px=120",
        ],
        capsys,
    )
    assert code == 0
    video = tmp_path / "mission.mp4"
    assert video.stat().st_size > 1000
    import cv2

    cap = cv2.VideoCapture(str(video))
    n = 0
    while cap.read()[0]:
        n += 1
    cap.release()
    assert n == 6  # the start and one frame per step


def test_bad_scenario_file_exits_2_naming_file_and_key(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text(
        'name = "b"\n[pipeline]\npoints_m = [[0, 0], [0, 1]]\n[camera]\npitch_deg = 120\n'
    )
    code, out, err = run(["simulate", "--scenario", str(bad)], capsys)
    assert code == 2
    assert out == ""
    assert str(bad) in err
    assert "camera.pitch_deg" in err
    assert "120" in err
    code, _, err = run(["simulate", "--scenario", "nowhere"], capsys)
    assert code == 2
    assert "--scenario: expected a built-in (paper, " in err
    assert "got 'nowhere'" in err
    code, _, err = run(["simulate", "--fis", str(tmp_path / "none.fis")], capsys)
    assert code == 2
    assert "none.fis" in err
    code, _, err = run(["simulate", "--set", "camera.nope=1"], capsys)
    assert code == 2
    assert "camera.nope" in err


MINIMAL = 'name = "b"\n[pipeline]\npoints_m = [[0.75, 0.0], [0.75, 2.0]]\n'


@pytest.mark.parametrize(
    ("toml", "args", "wanted"),
    [
        ("[envelope]\nlength_m = inf\n", [], "b.toml:5: envelope.length_m: expected a finite"),
        ("[envelope]\nwidth_m = inf\n", [], "b.toml:5: envelope.width_m: expected a finite"),
        ("seed = true\n", [], "b.toml:1: seed: expected an integer, got true"),
        ("seed = -5\n", [], "b.toml:1: seed: expected a value >= 0, got -5"),
        ("[vehicle]\nstart_m = [3.0, 0.0]\n", [], "b.toml:5: vehicle.start_m: expected a point"),
        ("[envelope]\nlength_m = 1e5\n", [], "b.toml:5: envelope.length_m: expected a value <="),
        ("[seabed]\nrocks_per_m2 = 1e9\n", [], "b.toml:5: seabed.rocks_per_m2: expected a value"),
        ("", ["--set", "envelope.length_m=inf"], "b.toml with --set: envelope.length_m: expected"),
        ("", ["--set", "envelope.width_m=inf"], "b.toml with --set: envelope.width_m: expected"),
        ("", ["--set", "seed=true"], "b.toml with --set: seed: expected an integer, got true"),
        ("", ["--seed", "-1"], "--seed: expected an integer >= 0, got -1"),
    ],
)
def test_bad_scenario_input_is_one_line_exit_2_and_nothing_written(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], toml: str, args: list[str], wanted: str
) -> None:
    scenario = tmp_path / "b.toml"
    # top-level keys before the tables
    scenario.write_text(MINIMAL + toml if toml.startswith("[") else toml + MINIMAL)
    out_dir = tmp_path / "out"
    code, out, err = run(
        ["simulate", "--scenario", str(scenario), "--out", str(out_dir), *args], capsys
    )
    assert code == 2
    assert out == ""
    assert err.startswith("pipetrack: error: ")
    assert err.count("\n") == 1  # one line, no traceback
    assert wanted in err
    assert not out_dir.exists()


def test_demo_runs_and_writes_plots(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(["demo", "--out", str(tmp_path), "--scenarios", "straight"], capsys)
    assert code == 0
    assert "Tables 1-2" in out
    assert "Where to look" in out
    assert (tmp_path / "paper.png").is_file()
    assert (tmp_path / "straight.png").is_file()
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert "untuned" in summary["paper"]
    assert [s["pipeline_x_cm"] for s in summary["paper"]["untuned"]["steps"]] == [
        91.9,
        80.8,
        69.6,
        58.5,
        47.5,
    ]
