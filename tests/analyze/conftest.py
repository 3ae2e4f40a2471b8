"""Generated footage for the analyze tests: pipe videos, image folders, damaged files.

A frame is a pipe drawn as a thick straight line on a noisy sand-coloured
background (OpenCV drawing), optionally moving sideways from frame to frame,
so the expected geometry is known exactly.
"""

from __future__ import annotations

import functools
import http.server
import threading
from collections.abc import Callable, Iterator
from pathlib import Path
from types import SimpleNamespace

import cv2
import numpy as np
import numpy.typing as npt
import pytest

Image = npt.NDArray[np.uint8]


def pipe_frame(
    height: int = 240,
    width: int = 320,
    *,
    bottom_col: float | None = None,
    top_col: float | None = None,
    pipe_px: int = 28,
    pipe: bool = True,
    seed: int = 0,
) -> Image:
    """A light pipe from (bottom_col at the bottom) to (top_col at the top) on dark sand."""
    rng = np.random.default_rng(seed)
    image = rng.normal(70.0, 12.0, (height, width, 3))
    image[..., 0] += 10.0  # a slightly blue cast
    image = np.clip(image, 0, 255).astype(np.uint8)
    if pipe:
        b = width * 0.5 if bottom_col is None else bottom_col
        t = b if top_col is None else top_col
        cv2.line(
            image,
            (round(b), height - 1),
            (round(t), 0),
            (200, 205, 210),
            pipe_px,
            cv2.LINE_AA,
        )
    return image


def moving_pipe_frames(
    n: int, height: int = 240, width: int = 320, *, lost: frozenset[int] = frozenset()
) -> Iterator[Image]:
    """``n`` frames of a pipe drifting right by 1 px per frame; frames in ``lost`` show none."""
    for i in range(n):
        bottom = width * 0.35 + (i % 80)
        yield pipe_frame(
            height,
            width,
            bottom_col=bottom,
            top_col=bottom + width * 0.1,
            pipe=i not in lost,
            seed=i,
        )


def write_video(
    path: Path,
    n: int,
    *,
    fps: float = 25.0,
    height: int = 240,
    width: int = 320,
    lost: frozenset[int] = frozenset(),
) -> Path:
    """Write ``n`` moving-pipe frames as a video (mp4v for .mp4/.mkv, MJPG for .avi)."""
    fourcc = "MJPG" if path.suffix == ".avi" else "mp4v"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter.fourcc(*fourcc), fps, (width, height))
    assert writer.isOpened(), path
    for image in moving_pipe_frames(n, height, width, lost=lost):
        writer.write(image)
    writer.release()
    return path


def write_image_folder(folder: Path, n: int, *, corrupt: frozenset[int] = frozenset()) -> Path:
    """Write ``frame1.png .. frame<n>.png`` (unpadded: natural order matters).

    Files whose 0-based index is in ``corrupt`` get garbage after a PNG signature.
    """
    folder.mkdir(parents=True, exist_ok=True)
    for i, image in enumerate(moving_pipe_frames(n)):
        path = folder / f"frame{i + 1}.png"
        if i in corrupt:
            path.write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(range(256)) * 4)
        else:
            assert cv2.imwrite(str(path), image)
    (folder / "notes.txt").write_text("not an image: ignored by the folder source\n")
    return folder


def truncate(path: Path, fraction: float, out: Path) -> Path:
    """Copy the first ``fraction`` of the bytes of ``path`` into ``out``."""
    data = path.read_bytes()
    out.write_bytes(data[: int(len(data) * fraction)])
    return out


def damage_frame(path: Path, out: Path, frame: int) -> Path:
    """Copy an mp4v video with the whole packet of one frame overwritten by 0xFF bytes.

    MPEG-4 part 2 starts every frame (VOP) with the start code 00 00 01 B6; the
    bytes from the ``frame``-th start code to the next are replaced, so the
    decoder rejects that frame's header and the frames after it still decode.
    """
    data = bytearray(path.read_bytes())
    starts = []
    at = data.find(b"\x00\x00\x01\xb6")
    while at >= 0:
        starts.append(at)
        at = data.find(b"\x00\x00\x01\xb6", at + 4)
    begin, end = starts[frame], starts[frame + 1]
    data[begin:end] = b"\xff" * (end - begin)
    out.write_bytes(bytes(data))
    return out


@pytest.fixture(scope="session")
def media(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Generated footage shared by the tests (read-only: copy before changing)."""
    root = tmp_path_factory.mktemp("media")
    out = {
        "mp4": write_video(root / "pipe.mp4", 40),
        "avi": write_video(root / "pipe.avi", 40),
        "mkv": write_video(root / "pipe.mkv", 20),
        "lost_mp4": write_video(root / "lost.mp4", 30, lost=frozenset(range(10, 16))),
        "folder": write_image_folder(root / "frames", 12),
        "bad_folder": write_image_folder(root / "bad_frames", 8, corrupt=frozenset({4})),
    }
    out["truncated_avi"] = truncate(out["avi"], 0.5, root / "truncated.avi")
    out["truncated_mp4"] = truncate(out["mp4"], 0.5, root / "truncated.mp4")
    out["damaged_mp4"] = damage_frame(out["mp4"], root / "damaged.mp4", 20)
    return out


class _QuietHandler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, format: str, *args: object) -> None:
        pass


@pytest.fixture
def http_server(tmp_path: Path) -> Iterator[tuple[str, Path]]:
    """A local HTTP server on 127.0.0.1 serving ``tmp_path``: (base URL, folder)."""
    handler = functools.partial(_QuietHandler, directory=str(tmp_path))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}", tmp_path
    finally:
        server.shutdown()
        server.server_close()
        thread.join(5)


@pytest.fixture
def video_factory(tmp_path: Path) -> Callable[..., Path]:
    """Write a fresh video into tmp_path: ``video_factory("name.mp4", n, ...)``."""

    def make(name: str, n: int, **options: object) -> Path:
        return write_video(tmp_path / name, n, **options)  # type: ignore[arg-type]

    return make


@pytest.fixture(scope="session")
def gen() -> SimpleNamespace:
    """The generators above, for tests that draw their own footage."""
    return SimpleNamespace(
        pipe_frame=pipe_frame,
        moving_pipe_frames=moving_pipe_frames,
        write_video=write_video,
        write_image_folder=write_image_folder,
        truncate=truncate,
        damage_frame=damage_frame,
    )
