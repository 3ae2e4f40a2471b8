"""Analysis results (``analyze``, ``follow``) to MCAP: :class:`ResultMcapWriter`."""

from __future__ import annotations

import os
from typing import TYPE_CHECKING, Any, Literal

from pipetrack.foxglove.overlay import overlay_annotations
from pipetrack.foxglove.writer import DEFAULT_STEP_M, McapWriter
from pipetrack.io.closing import Closing

if TYPE_CHECKING:  # pragma: no cover
    from pipetrack.analysis import FrameResult

__all__ = ["ResultMcapWriter", "diagnostic_level"]


def diagnostic_level(status: str) -> Literal["ok", "warn", "error"]:
    """The diagnostics level of a record status.

    Parameters
    ----------
    status
        A record's status: ``"found"``, ``"low_confidence"``, ``"lost"`` or ``"error"``.

    Returns
    -------
    str
        ``"ok"`` for found, ``"warn"`` for low confidence, else ``"error"``.
    """
    return "ok" if status == "found" else "warn" if status == "low_confidence" else "error"


class ResultMcapWriter(Closing):
    """Write every :class:`~pipetrack.analysis.FrameResult` of a run to an MCAP file.

    Per frame, at the frame's ``timestamp_s``: the camera image (JPEG,
    ``/camera/image/compressed``), perception's overlay
    (``/pipetrack/annotations``), the 5 set points as a planned path in the
    vehicle frame (``/pipetrack/planned_path``, poses ``step_m`` apart), the
    record as JSON (``/pipetrack/status``: status, set points, mode,
    timings, error) and a diagnostics status with the stage timings
    (``/diagnostics``). A frame that could not be read writes its status and
    diagnostics only.

    Parameters
    ----------
    path
        The ``.mcap`` file.
    step_m
        Distance between the planned poses.
    **writer_options
        Passed to :class:`~pipetrack.foxglove.McapWriter` (frames, JPEG
        quality, topics).

    Examples
    --------
    >>> import pipetrack
    >>> from pipetrack.foxglove import ResultMcapWriter
    >>> with ResultMcapWriter("run.mcap") as mcap:  # doctest: +SKIP
    ...     for result in pipetrack.analyze("survey.mp4"):
    ...         mcap.write(result)
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        step_m: float = DEFAULT_STEP_M,
        **writer_options: Any,
    ) -> None:
        self.step_m = step_m
        self.writer = McapWriter(path, **writer_options)

    @property
    def path(self) -> os.PathLike[str]:
        """The file written."""
        return self.writer.path

    def write(self, result: FrameResult, *, status_extra: dict[str, Any] | None = None) -> None:
        """Write one frame's messages.

        Parameters
        ----------
        result
            The frame's result.
        status_extra
            More keys for the status JSON (e.g. a vehicle's state in ``follow``).
        """
        t_s = result.timestamp_s
        record = result.record
        w = self.writer
        if result.frame.image is not None:
            w.write_image(t_s, result.frame.image)
        if result.perception is not None and result.decision is not None:
            set_points = [float(v) for v in result.decision.set_points]
            shapes, labels = overlay_annotations(
                result.perception,
                set_points=set_points,
                caption=f"#{record.index} set {set_points[0]:.1f} {result.decision.mode}",
            )
            w.write_annotations(t_s, shapes=shapes, labels=labels)
            w.write_planned_path(t_s, set_points, step_m=self.step_m)
        status = {k: v for k, v in record.to_dict().items() if k not in ("features", "visible")}
        if status_extra:
            status.update(status_extra)
        w.write_status(t_s, status)
        w.write_diagnostics(
            t_s,
            level=diagnostic_level(record.status),
            message=record.error or record.reason or record.status,
            values={
                "status": record.status,
                "mode": record.mode or "",
                "set_point": record.set_point if record.set_point is not None else "",
                **{f"{k}_ms": float(v) for k, v in record.timings_ms.items()},
            },
        )

    def close(self) -> None:
        """Finish the file (idempotent)."""
        self.writer.close()
