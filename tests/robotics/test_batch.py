"""``pipetrack analyze --batch``: many sources, one records file and summary each, resumable."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from robotics_helpers import (
    compressed_msg,
    pipe_image,
    records_without_timings,
    typestore,
    write_bag,
    write_video,
)

from pipetrack.analysis.batch import (
    BatchOptions,
    assign_names,
    expand_sources,
    run_batch,
)
from pipetrack.cli import main
from pipetrack.errors import SourceError


def run_cli(*args: str) -> int:
    with pytest.raises(SystemExit) as info:
        main(list(args))
    code = info.value.code
    return code if isinstance(code, int) else 0


@pytest.fixture
def survey(tmp_path: Path) -> Path:
    """dive1.mp4 (6 frames), dive2.mp4 (4), broken.mp4 (garbage), a ROS 2 bag and a ROS 1 bag."""
    root = tmp_path / "survey"
    root.mkdir()
    write_video(root / "dive1.mp4", 6)
    write_video(root / "dive2.mp4", 4)
    (root / "broken.mp4").write_bytes(b"not a video" * 50)
    ts2, ts1 = typestore(2), typestore(1)
    write_bag(
        root / "dive3", {"/cam": [compressed_msg(ts2, i, pipe_image(i)) for i in range(3)]}, ros=2
    )
    write_bag(
        root / "dive4.bag",
        {"/cam": [compressed_msg(ts1, i, pipe_image(i)) for i in range(2)]},
        ros=1,
    )
    (root / "notes.md").write_text("not a source\n")
    return root


def test_expand_a_folder_a_glob_and_a_list(survey: Path, tmp_path: Path) -> None:
    in_folder = expand_sources([str(survey)])
    assert in_folder == [
        str(survey / "broken.mp4"),
        str(survey / "dive1.mp4"),
        str(survey / "dive2.mp4"),
        f"bag:{survey / 'dive3'}",
        f"bag:{survey / 'dive4.bag'}",
    ]
    assert expand_sources([str(survey / "dive*.mp4")]) == in_folder[1:3]
    listing = tmp_path / "list.txt"
    listing.write_text(
        "# the good ones\nsurvey/dive2.mp4\n\nsurvey/dive3  # a ROS 2 bag\n"
        "bag:survey/dive4.bag:/cam\n"
    )
    assert expand_sources([str(listing), str(survey / "dive2.mp4")]) == [
        str(survey / "dive2.mp4"),
        f"bag:{survey / 'dive3'}",
        f"bag:{survey / 'dive4.bag'}:/cam",  # relative to the list's folder
    ]
    images = tmp_path / "frames"
    images.mkdir()
    (images / "a.png").write_bytes(b"")
    assert expand_sources([str(images)]) == [str(images)]  # a folder of images is one source


def test_expand_errors_name_the_item(tmp_path: Path) -> None:
    with pytest.raises(SourceError, match="no such file or folder"):
        expand_sources([str(tmp_path / "nope.mp4")])
    with pytest.raises(SourceError, match="matches nothing"):
        expand_sources([str(tmp_path / "*.mp4")])
    listing = tmp_path / "l.txt"
    listing.write_text("ok\nmissing.mp4\n")
    (tmp_path / "ok").mkdir()
    (tmp_path / "ok" / "a.png").write_bytes(b"")
    with pytest.raises(SourceError, match=r"l\.txt:2: missing\.mp4"):
        expand_sources([str(listing)])


def test_names_are_unique_and_kept() -> None:
    names = assign_names(["a/dive.mp4", "b/dive.mp4", "bag:c/dive.bag:/cam/image"])
    assert names == {
        "a/dive.mp4": "dive",
        "b/dive.mp4": "dive-2",
        "bag:c/dive.bag:/cam/image": "dive_cam_image",
    }
    # a re-run with a new source first keeps the earlier names
    again = assign_names(["z/dive.mp4", *names], names)
    assert again["z/dive.mp4"] == "dive-3"
    assert {k: again[k] for k in names} == names


def test_batch_cli_writes_every_source_records_failures_and_resumes(
    survey: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    assert run_cli("analyze", str(survey), "--batch", str(out)) == 1
    err = capsys.readouterr().err
    assert "1 source(s) failed" in err
    combined = json.loads((out / "batch.summary.json").read_text())
    assert combined["sources"] == 5
    assert combined["sources_failed"] == 1
    assert combined["records"] == 6 + 4 + 3 + 2
    states = {s["name"]: s["state"] for s in combined["per_source"]}
    assert states == {
        "broken": "failed",
        "dive1": "done",
        "dive2": "done",
        "dive3": "done",
        "dive4": "done",
    }
    assert "broken.mp4" in json.loads((out / "broken.error.json").read_text())["error"]
    for name, n in (("dive1", 6), ("dive2", 4), ("dive3", 3), ("dive4", 2)):
        assert len((out / f"{name}.jsonl").read_text().splitlines()) == n
        assert json.loads((out / f"{name}.summary.json").read_text())["records"] == n
        assert json.loads((out / f"{name}.done.json").read_text())["state"] == "done"
    # each source's records are those of analysing it alone
    alone = tmp_path / "alone.jsonl"
    assert run_cli("analyze", str(survey / "dive1.mp4"), "-o", str(alone), "-q") == 0
    assert records_without_timings(out / "dive1.jsonl") == records_without_timings(alone)

    # a re-run skips what is finished and tries the failed source again
    before = (out / "dive1.jsonl").stat().st_mtime_ns
    assert run_cli("analyze", str(survey), "--batch", str(out), "-q") == 1
    combined = json.loads((out / "batch.summary.json").read_text())
    states = {s["name"]: s["state"] for s in combined["per_source"]}
    assert states["broken"] == "failed"
    assert {states[k] for k in ("dive1", "dive2", "dive3", "dive4")} == {"skipped"}
    assert combined["records"] == 15  # the skipped sources still count
    assert (out / "dive1.jsonl").stat().st_mtime_ns == before


def test_a_source_without_its_marker_is_analysed_again(survey: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    sources = [str(survey / "dive1.mp4"), str(survey / "dive2.mp4")]
    first = run_batch(sources, out)
    assert [s.state for s in first.sources] == ["done", "done"]
    # a run stopped while dive2 was written: records but no completion marker
    (out / "dive2.done.json").unlink()
    (out / "dive2.jsonl").write_text('{"truncated": ')
    second = run_batch(sources, out)
    assert [s.state for s in second.sources] == ["skipped", "done"]
    assert len((out / "dive2.jsonl").read_text().splitlines()) == 4
    assert second.exit_code == 0
    assert not list(out.glob(".*.partial"))


def test_batch_options_reach_every_source(survey: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    outcome = run_batch(
        [str(survey / "dive1.mp4")], out, options=BatchOptions(max_frames=2, fmt="csv")
    )
    assert outcome.sources[0].records == 2
    assert len((out / "dive1.csv").read_text().splitlines()) == 3  # header + 2


def test_process_pool_batch_gives_the_serial_records(survey: Path, tmp_path: Path) -> None:
    sources = ["--batch", str(tmp_path / "pool"), str(survey / "dive1.mp4")]
    assert run_cli("analyze", *sources, str(survey / "dive3"), "--workers", "2", "-q") == 0
    assert (
        run_cli(
            "analyze",
            "--batch",
            str(tmp_path / "serial"),
            str(survey / "dive1.mp4"),
            str(survey / "dive3"),
            "-q",
        )
        == 0
    )
    for name in ("dive1", "dive3"):
        assert records_without_timings(tmp_path / "pool" / f"{name}.jsonl") == (
            records_without_timings(tmp_path / "serial" / f"{name}.jsonl")
        )


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["-o", "x.jsonl"], "--output: not with --batch"),
        (["--mcap", "x.mcap"], "--mcap: not with --batch"),
        (["--scheduler", "local:0"], "expected local:N"),
        (["--scheduler", "local:1", "--workers", "2"], "--workers: not with --scheduler"),
    ],
)
def test_batch_usage_errors_exit_2(
    survey: Path, tmp_path: Path, args: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    assert run_cli("analyze", str(survey / "dive1.mp4"), "--batch", str(out), *args) == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


def test_scheduler_and_workers_need_a_batch(
    survey: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert run_cli("analyze", str(survey / "dive1.mp4"), "--workers", "2") == 2
    assert "only with --batch" in capsys.readouterr().err
