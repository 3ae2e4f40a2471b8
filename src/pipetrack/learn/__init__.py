"""Training the learned segmenter (issue 19): data, network, training loop, ONNX export.

PyTorch is an optional dependency (``pip install 'pipetrack[train]'``),
imported only inside :mod:`pipetrack.learn.net` and
:mod:`pipetrack.learn.train` functions; the trained ONNX model runs without
it, through OpenCV (:mod:`pipetrack.vision.learned`).
"""

from __future__ import annotations

__all__: list[str] = []
