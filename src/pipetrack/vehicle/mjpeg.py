"""An MJPEG-over-HTTP camera: the simulated vehicle's images as a network stream.

:class:`MjpegServer` serves the newest JPEG it was given to every client as
``multipart/x-mixed-replace`` (the format of IP cameras and BlueOS' MJPEG
streams), which OpenCV's FFmpeg backend reads like any camera URL
(``cv2.VideoCapture("http://127.0.0.1:PORT/")``) and so does
``pipetrack follow``. Loopback only by default.
"""

from __future__ import annotations

import contextlib
import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt

from pipetrack.errors import ConfigError
from pipetrack.io.closing import Closing

__all__ = ["MjpegServer"]

_BOUNDARY = "pipetrackframe"


class _Handler(BaseHTTPRequestHandler):
    server: _Server

    def log_message(self, format: str, *args: Any) -> None:
        return  # no access log on stderr

    def do_GET(self) -> None:
        camera = self.server.camera
        self.send_response(200)
        self.send_header("Content-Type", f"multipart/x-mixed-replace; boundary={_BOUNDARY}")
        self.send_header("Cache-Control", "no-cache")
        self.send_header("Connection", "close")
        self.end_headers()
        seen = -1
        with contextlib.suppress(OSError):  # the client left
            while True:
                jpeg, seen = camera.wait_next(seen)
                if jpeg is None:
                    return  # the camera was closed: the stream ends
                self.wfile.write(
                    f"--{_BOUNDARY}\r\nContent-Type: image/jpeg\r\n"
                    f"Content-Length: {len(jpeg)}\r\n\r\n".encode("ascii")
                )
                self.wfile.write(jpeg)
                self.wfile.write(b"\r\n")
                self.wfile.flush()


class _Server(ThreadingHTTPServer):
    daemon_threads = True
    camera: MjpegServer


class MjpegServer(Closing):
    """Serve the newest image as an MJPEG stream over HTTP.

    Parameters
    ----------
    host, port
        Where to listen; port 0 takes a free one (:attr:`port`).
    quality
        JPEG quality, 1..100.
    """

    def __init__(self, host: str = "127.0.0.1", port: int = 0, *, quality: int = 85) -> None:
        if not 1 <= quality <= 100:
            raise ConfigError(f"quality: expected 1..100, got {quality!r}")
        self.quality = quality
        self._cond = threading.Condition()
        self._jpeg: bytes | None = None
        self._count = 0
        self._closed = False
        try:
            self._server = _Server((host, port), _Handler)
        except OSError as exc:
            raise ConfigError(f"--camera http://{host}:{port}/: cannot listen ({exc})") from None
        self._server.camera = self
        self._thread = threading.Thread(
            target=self._server.serve_forever, name="pipetrack-mjpeg", daemon=True
        )

    @property
    def port(self) -> int:
        """The port served."""
        return int(self._server.server_address[1])

    @property
    def url(self) -> str:
        """``http://HOST:PORT/``."""
        host = self._server.server_address[0]
        return f"http://{host!s}:{self.port}/"

    def start(self) -> MjpegServer:
        """Start serving. Returns ``self``."""
        self._thread.start()
        return self

    def publish(self, image: npt.NDArray[np.uint8]) -> None:
        """Encode ``image`` (BGR) and make it the frame every client gets next."""
        ok, data = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, self.quality])
        if not ok:
            raise ConfigError("MjpegServer.publish: the image could not be encoded as JPEG")
        with self._cond:
            self._jpeg = data.tobytes()
            self._count += 1
            self._cond.notify_all()

    def wait_next(self, seen: int, timeout_s: float = 1.0) -> tuple[bytes | None, int]:
        """The newest frame after frame number ``seen`` (``None`` once closed)."""
        with self._cond:
            while not self._closed and (self._jpeg is None or self._count == seen):
                if not self._cond.wait(timeout_s) and self._jpeg is not None:
                    break  # nothing new for a while: repeat the last frame (a live camera)
            if self._closed:
                return None, seen
            return self._jpeg, self._count

    @property
    def published(self) -> int:
        """Frames published so far."""
        with self._cond:
            return self._count

    def close(self) -> None:
        """End every stream and stop serving (idempotent)."""
        with self._cond:
            self._closed = True
            self._cond.notify_all()
        if self._thread.is_alive():
            self._server.shutdown()
        self._server.server_close()
