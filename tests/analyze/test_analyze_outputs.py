"""``pipetrack analyze`` outputs (issue 18): one path per output, nothing written on exit 2,
annotated single images and source names.

Every refused command is checked for the same three things: exit code 2, one
line on stderr naming the problem, and the working folder exactly as it was
(no new file or folder, no existing file changed).
"""

from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from pipetrack.analysis import ResultWriter, analyze
from pipetrack.cli import main
from pipetrack.io import ImageFolderWriter, VideoFileWriter


def run_main(*args: str) -> int:
    with pytest.raises(SystemExit) as info:
        main(["analyze", *args])
    code = info.value.code
    return code if isinstance(code, int) else 0


def snapshot(root: Path) -> dict[str, bytes | None]:
    """Every file (its bytes) and folder (``None``) under root."""
    return {
        str(p.relative_to(root)): (p.read_bytes() if p.is_file() else None)
        for p in sorted(root.rglob("*"))
    }


@pytest.fixture
def workdir(tmp_path: Path, media: dict[str, Path], monkeypatch: pytest.MonkeyPatch) -> Path:
    """A working folder holding a video, an image and an image folder; the cwd."""
    shutil.copy(media["mp4"], tmp_path / "clip.mp4")
    shutil.copy(media["folder"] / "frame1.png", tmp_path / "still.png")
    shutil.copytree(media["folder"], tmp_path / "stills")
    (tmp_path / "blocker").write_text("a file where a folder would have to be\n")
    monkeypatch.chdir(tmp_path)
    return tmp_path


def assert_refused(
    workdir: Path, capsys: pytest.CaptureFixture[str], args: list[str], *needles: str
) -> None:
    before = snapshot(workdir)
    assert run_main(*args) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith("pipetrack: error: ")
    for needle in needles:
        assert needle in lines[0]
    assert captured.out == ""  # no summary on stdout either
    assert snapshot(workdir) == before


# -- 1. two outputs on one path ---------------------------------------------------


@pytest.mark.parametrize(
    ("args", "needles"),
    [
        (["-o", "x.jsonl", "--summary", "x.jsonl"], ("--output", "--summary", "x.jsonl")),
        (["-o", "x.jsonl", "--summary", "./x.jsonl"], ("--output", "--summary", "./x.jsonl")),
        (["-o", "x.jsonl", "--annotate", "x.jsonl"], ("--output", "--annotate")),
        (["--annotate", "a.mp4", "--summary", "stills/../a.mp4"], ("--annotate", "--summary")),
        # the default summary path (run.summary.json, next to run.jsonl) counts too
        (["-o", "run.jsonl", "--annotate", "run.summary.json"], ("--annotate", "the summary")),
        (["-o", "-", "--summary", "-"], ("standard output",)),
    ],
)
def test_two_outputs_on_one_path_are_refused(
    workdir: Path,
    capsys: pytest.CaptureFixture[str],
    args: list[str],
    needles: tuple[str, ...],
) -> None:
    assert_refused(workdir, capsys, ["clip.mp4", *args, "-q"], *needles)


def test_an_existing_file_named_twice_is_not_touched(
    workdir: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (workdir / "x.jsonl").write_text("earlier records\n")
    assert_refused(workdir, capsys, ["clip.mp4", "-o", "x.jsonl", "--summary", "x.jsonl"])


# -- 2. exit 2 writes nothing ------------------------------------------------------


@pytest.mark.parametrize(
    "annotate",
    [
        "blocker/annotated.mp4",  # its folder cannot be made: a file is in the way
        "blocker/frames",
        "blocker/one.png",
        "stills/frame1.png/x.avi",
    ],
)
def test_a_bad_annotate_target_leaves_no_records_and_no_summary(
    workdir: Path, capsys: pytest.CaptureFixture[str], annotate: str
) -> None:
    assert_refused(
        workdir,
        capsys,
        ["clip.mp4", "-o", "run.jsonl", "--annotate", annotate, "--max-frames", "1"],
    )


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="needs Linux's /proc")
def test_an_unwritable_video_target_is_found_before_the_first_frame(
    workdir: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # /proc takes no new files, not even for root: the writer used to fail at the
    # first frame, after the records file had a line, and the summary was written
    assert_refused(
        workdir, capsys, ["clip.mp4", "-o", "run.jsonl", "--annotate", "/proc/x.mp4"], "/proc"
    )


def test_a_bad_output_never_truncates_an_existing_records_file(
    workdir: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (workdir / "keep.jsonl").write_text('{"index": 0}\n')
    (workdir / "keep.summary.json").write_text("{}\n")
    assert_refused(
        workdir, capsys, ["clip.mp4", "-o", "keep.jsonl", "--annotate", "blocker/a.mp4"]
    )


def test_folders_the_run_made_are_removed_too(
    workdir: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    args = ["clip.mp4", "-o", "new/deep/run.jsonl", "--annotate", "blocker/a.mp4"]
    assert_refused(workdir, capsys, args)
    args = ["clip.mp4", "--annotate", "frames/new", "--summary", "blocker/s.json"]
    assert_refused(workdir, capsys, args)


def test_an_unreadable_source_writes_nothing(
    workdir: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    args = ["missing.mp4", "-o", "out/run.jsonl", "--annotate", "out/frames"]
    assert_refused(workdir, capsys, args, "missing.mp4")


def test_result_writer_discard_removes_only_what_it_created(
    media: dict[str, Path], tmp_path: Path
) -> None:
    folder = tmp_path / "annotated"
    folder.mkdir()
    (folder / "frame1.png").write_bytes(b"the user's file")  # overwritten by the run
    (folder / "notes.txt").write_text("the user's notes\n")
    records = tmp_path / "new" / "run.jsonl"
    with analyze(media["folder"], max_frames=3) as run:
        writer = ResultWriter(records=records, annotate=folder, frame_count=3)
        for result in run:
            writer.write(result)
        writer.close()
    assert sorted(p.name for p in folder.iterdir()) == [
        "frame1.png",
        "frame2.png",
        "frame3.png",
        "notes.txt",
    ]
    writer.discard()
    assert sorted(p.name for p in folder.iterdir()) == ["frame1.png", "notes.txt"]
    assert not (tmp_path / "new").exists()


def test_video_writer_discard_drops_the_video(tmp_path: Path) -> None:
    path = tmp_path / "sub" / "a.mp4"
    writer = VideoFileWriter(path, fps=10.0)
    assert sorted(p.name for p in tmp_path.rglob("*")) == ["sub"]  # the test-open left nothing
    writer.write(np.zeros((48, 64, 3), np.uint8))
    writer.close()
    assert path.exists()
    writer.discard()
    assert list(tmp_path.iterdir()) == []


# -- 3. a single annotated image; source names ------------------------------------


@pytest.mark.parametrize("name", ["out.png", "out.jpg", "deeper/out.png"])
def test_an_image_annotated_into_an_image_file(
    workdir: Path, capsys: pytest.CaptureFixture[str], name: str
) -> None:
    assert run_main("still.png", "--annotate", name, "--summary", "s.json", "-q") == 0
    image = cv2.imread(name)
    assert image is not None
    assert image.shape == (240, 320, 3)  # the source's size
    assert json.loads(Path("s.json").read_text())["records"] == 1


def test_one_frame_of_a_video_into_an_image_file(
    workdir: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert run_main("clip.mp4", "--annotate", "first.png", "--max-frames", "1", "-q") == 0
    assert cv2.imread("first.png").shape == (240, 320, 3)
    capsys.readouterr()
    # a whole video does not fit in one image: refused before anything is written
    assert_refused(
        workdir, capsys, ["clip.mp4", "-o", "r.jsonl", "--annotate", "all.png"], "40 frames"
    )


def test_annotated_frames_keep_their_source_names(
    workdir: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    jpegs = workdir / "jpegs"
    jpegs.mkdir()
    still = cv2.imread("still.png")
    assert cv2.imwrite(str(jpegs / "dive_a.jpg"), still)
    assert cv2.imwrite(str(jpegs / "dive_b.JPEG"), still)
    assert cv2.imwrite(str(jpegs / "scan.pgm"), cv2.cvtColor(still, cv2.COLOR_BGR2GRAY))
    assert run_main("jpegs", "--annotate", "annotated", "-q") == 0
    names = sorted(p.name for p in (workdir / "annotated").iterdir())
    # colour formats keep name and format; a gray-only format becomes a PNG
    assert names == ["dive_a.jpg", "dive_b.JPEG", "scan.png"]
    assert cv2.imread(str(workdir / "annotated" / "dive_b.JPEG")).shape == (240, 320, 3)


def test_one_name_from_two_folders_is_written_twice(
    workdir: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    for sub in ("a", "b"):
        (workdir / "tree" / sub).mkdir(parents=True)
        shutil.copy("still.png", workdir / "tree" / sub / "f.png")
    assert run_main("tree/**/*.png", "--annotate", "annotated", "-q") == 0
    assert sorted(p.name for p in (workdir / "annotated").iterdir()) == ["f.png", "f_000001.png"]


def test_annotating_into_the_input_folder_is_refused(
    workdir: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # the annotated frames would replace the input images of the same name
    assert_refused(workdir, capsys, ["stills", "--annotate", "stills"], "input images")
    assert_refused(workdir, capsys, ["stills", "--annotate", "./stills/"], "input images")


def test_image_folder_writer_names(tmp_path: Path) -> None:
    writer = ImageFolderWriter(tmp_path)
    image = np.zeros((8, 8, 3), np.uint8)
    assert writer.write(image, index=0, name="../../escape.png") == tmp_path / "escape.png"
    assert writer.write(image, index=1) == tmp_path / "frame_000001.png"
    assert writer.write(image, index=2, name="escape.png") == tmp_path / "escape_000002.png"
