"""Frame sources and record writers for footage: images, video, cameras, streams.

Every source yields :class:`Frame` objects through one interface
(:class:`FrameSource`); :func:`open_source` picks the right one for a path,
glob pattern, URL or camera index. Writers put per-frame records into JSON
Lines or CSV (flushed line by line) and annotated images into a folder or a
video file. See ``docs/analyze.md``.

This package imports NumPy, OpenCV and :mod:`pipetrack.errors` only.
"""

from pipetrack.io.bag import BagSource
from pipetrack.io.frame import Frame
from pipetrack.io.h264 import H264VideoWriter
from pipetrack.io.luma import LumaLevels, measure_levels
from pipetrack.io.naming import IMAGE_EXTENSIONS, VIDEO_EXTENSIONS, natural_key, natural_sorted
from pipetrack.io.sources import (
    DECODINGS,
    STREAM_TIMEOUT_S,
    CameraSource,
    FrameSource,
    ImageFileSource,
    ImageSequenceSource,
    IterableSource,
    PacedSource,
    SourceSpec,
    StreamSource,
    VideoFileSource,
    decode_image_file,
    open_source,
)
from pipetrack.io.writers import (
    VIDEO_CODECS,
    CreatedPaths,
    CsvWriter,
    ImageFileWriter,
    ImageFolderWriter,
    JsonlWriter,
    OutputClosedError,
    OutputError,
    VideoCodec,
    VideoFileWriter,
    check_output_file,
    open_image_writer,
    open_video_writer,
)

__all__ = [
    "DECODINGS",
    "IMAGE_EXTENSIONS",
    "STREAM_TIMEOUT_S",
    "VIDEO_CODECS",
    "VIDEO_EXTENSIONS",
    "BagSource",
    "CameraSource",
    "CreatedPaths",
    "CsvWriter",
    "Frame",
    "FrameSource",
    "H264VideoWriter",
    "ImageFileSource",
    "ImageFileWriter",
    "ImageFolderWriter",
    "ImageSequenceSource",
    "IterableSource",
    "JsonlWriter",
    "LumaLevels",
    "OutputClosedError",
    "OutputError",
    "PacedSource",
    "SourceSpec",
    "StreamSource",
    "VideoCodec",
    "VideoFileSource",
    "VideoFileWriter",
    "check_output_file",
    "decode_image_file",
    "measure_levels",
    "natural_key",
    "natural_sorted",
    "open_image_writer",
    "open_source",
    "open_video_writer",
]
