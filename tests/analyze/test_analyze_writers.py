"""Writers (pipetrack.io.writers): flushed records, atomic images, finalised videos."""

from __future__ import annotations

import io
import json
import math
from pathlib import Path

import cv2
import numpy as np
import pytest

from pipetrack.errors import ConfigError
from pipetrack.io import (
    CsvWriter,
    ImageFileWriter,
    ImageFolderWriter,
    JsonlWriter,
    OutputError,
    VideoFileWriter,
    open_image_writer,
)
from pipetrack.io.writers import json_ready


def _frame(value: int, height: int = 48, width: int = 64) -> np.ndarray:
    image = np.full((height, width, 3), value, np.uint8)
    cv2.rectangle(image, (4, 4), (20, 20), (255, 255, 255), -1)
    return image


def test_jsonl_lines_are_on_disk_before_close(tmp_path: Path) -> None:
    path = tmp_path / "out" / "records.jsonl"  # parent folder created
    writer = JsonlWriter(path)
    writer.write({"index": 0, "value": np.float64(1.5), "flags": np.array([True, False])})
    # another reader sees the complete line while the writer is still open
    assert path.read_text().splitlines() == ['{"index":0,"value":1.5,"flags":[true,false]}']
    writer.write({"index": 1, "value": math.nan})
    assert json.loads(path.read_text().splitlines()[1]) == {"index": 1, "value": None}
    writer.close()
    assert writer.count == 2


def test_jsonl_to_a_stream() -> None:
    buffer = io.StringIO()
    with JsonlWriter(buffer) as writer:
        writer.write({"a": (1, 2)})
    assert buffer.getvalue() == '{"a":[1,2]}\n'


def test_csv_rows_are_flushed_and_checked(tmp_path: Path) -> None:
    path = tmp_path / "rows.csv"
    writer = CsvWriter(path, fieldnames=["index", "x", "note"])
    assert path.read_text() == "index,x,note\n"
    writer.write({"index": 0, "x": np.float32(0.25), "note": None})
    assert path.read_text().splitlines()[1] == "0,0.25,"
    with pytest.raises(ConfigError, match="not in the header"):
        writer.write({"index": 1, "y": 2})
    writer.close()


def test_json_ready_converts_numpy_and_non_finite() -> None:
    data = {"a": np.arange(3), "b": np.int64(7), "c": (np.float32(0.5), math.inf), "d": "x"}
    assert json_ready(data) == {"a": [0, 1, 2], "b": 7, "c": [0.5, None], "d": "x"}


def test_writer_refuses_a_folder_as_file(tmp_path: Path) -> None:
    with pytest.raises(OutputError, match="is a folder"):
        JsonlWriter(tmp_path)


def test_image_folder_writer(tmp_path: Path) -> None:
    folder = tmp_path / "annotated"
    writer = ImageFolderWriter(folder)
    path = writer.write(_frame(30), index=7)
    assert path == folder / "frame_000007.png"
    assert np.array_equal(cv2.imread(str(path)), _frame(30))  # PNG is lossless
    assert sorted(p.name for p in folder.iterdir()) == ["frame_000007.png"]  # no partial left
    with pytest.raises(ConfigError, match="index"):
        ImageFolderWriter(folder, pattern="frame.png")
    with pytest.raises(ConfigError, match="image extension"):
        ImageFolderWriter(folder, pattern="f{index}.mp4")


@pytest.mark.parametrize("suffix", [".mp4", ".avi", ".mkv"])
def test_video_writer_finalises_at_close(tmp_path: Path, suffix: str) -> None:
    path = tmp_path / f"annotated{suffix}"
    writer = VideoFileWriter(path, fps=12.5)
    for k in range(9):
        writer.write(_frame(20 * k))
    assert not path.exists(), "the target only appears once the video is complete"
    writer.write(_frame(200, 60, 80))  # another size: resized to the first
    writer.close()
    writer.close()  # idempotent
    assert not writer.partial_path.exists()
    cap = cv2.VideoCapture(str(path))
    assert cap.isOpened()
    assert int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == 10
    assert cap.get(cv2.CAP_PROP_FPS) == pytest.approx(12.5)
    ok, first = cap.read()
    assert ok
    assert first.shape == (48, 64, 3)
    n = 1
    while cap.read()[0]:
        n += 1
    assert n == 10
    cap.release()


def test_video_writer_refuses_unknown_extensions(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="no video codec"):
        VideoFileWriter(tmp_path / "a.webm", fps=25.0)
    with pytest.raises(ConfigError, match="fps"):
        VideoFileWriter(tmp_path / "a.mp4", fps=0.0)


def test_open_image_writer_picks_by_name(tmp_path: Path) -> None:
    assert isinstance(
        open_image_writer(tmp_path / "a.mp4", fps=25.0, video_codec="mp4v"), VideoFileWriter
    )
    assert isinstance(open_image_writer(tmp_path / "a.avi", fps=25.0), VideoFileWriter)  # MJPG
    assert isinstance(open_image_writer(tmp_path / "frames", fps=25.0), ImageFolderWriter)
    assert isinstance(
        open_image_writer(tmp_path / "one.png", fps=25.0, frame_count=1), ImageFileWriter
    )
    with pytest.raises(ConfigError, match="holds one annotated frame, but 2 frames"):
        open_image_writer(tmp_path / "one.png", fps=25.0, frame_count=2)
    with pytest.raises(ConfigError, match="an unknown number of frames"):
        open_image_writer(tmp_path / "one.png", fps=25.0)
    with pytest.raises(ConfigError, match="a folder, an image or a video file"):
        open_image_writer(tmp_path / "clip.webm", fps=25.0)
    # the folder writer made its folder; the video writer's test-open left nothing
    assert [p.name for p in tmp_path.iterdir()] == ["frames"]


def test_output_under_a_file_is_an_output_error(tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(OutputError, match="cannot be"):
        JsonlWriter(blocker / "records.jsonl")
    with pytest.raises(OutputError):
        ImageFolderWriter(blocker / "frames")
