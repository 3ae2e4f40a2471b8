"""The segmenter's network: a small U-Net with a pipe-presence head (PyTorch, imported lazily).

``build_net()`` returns a ``torch.nn.Module`` taking BGR in [0, 1], shape
``(N, 3, H, W)`` with ``H`` and ``W`` multiples of 16, and returning
``(mask_logits (N, 1, H/2, W/2), presence_logit (N, 1, 1, 1))``. The
network first standardises each input channel over the image (zero mean,
unit deviation, :data:`STANDARDISE_EPS` added to the variance), so that a
colour cast, a white-balance error, brightness and contrast, which real
footage varies without end, do not reach the weights at all; then a stride-2
stem, an encoder of :data:`CHANNELS`, a light decoder (a 1x1 lateral
convolution, nearest upsampling, an added skip, one 3x3 convolution per
level) and a presence head on the pooled bottleneck (mean and max). Only
standard ONNX operators (ReduceMean, Sub, Mul, Div, Sqrt, Conv, Relu,
MaxPool, Resize, Add, Concat, global pooling) so that OpenCV's ``cv2.dnn`` runs it.
"""

from __future__ import annotations

from typing import Any

from pipetrack.errors import MissingDependencyError
from pipetrack.vision.learned import INPUT_SHAPE  # the run time's input size, defined once

__all__ = ["CHANNELS", "INPUT_SHAPE", "STANDARDISE_EPS", "build_net", "import_torch"]

#: Channels per level of the encoder, after a stride-2 stem (the decoder mirrors them).
CHANNELS = (16, 32, 64, 96)
#: Added to each channel's variance (inputs in [0, 1]) before dividing: a flat
#: channel (deviation about 0.03, 8 gray levels, or less) is not blown up into noise.
STANDARDISE_EPS = 1e-3


def import_torch() -> Any:
    """``torch``, or a :class:`MissingDependencyError` naming the extra to install."""
    try:
        import torch
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise MissingDependencyError(
            "training the learned segmenter needs PyTorch: install pipetrack[train] "
            "(pip install 'pipetrack[train]')"
        ) from exc
    return torch


def build_net(*, channels: tuple[int, ...] = CHANNELS) -> Any:
    """A fresh U-Net (random weights from torch's current seed).

    Parameters
    ----------
    channels
        Channels per encoder level; the input side is divided by ``2 **
        (len(channels) - 1)``.

    Returns
    -------
    torch.nn.Module
        The network.
    """
    torch = import_torch()
    nn = torch.nn

    def conv(c_in: int, c_out: int, stride: int = 1) -> Any:
        return nn.Sequential(
            nn.Conv2d(c_in, c_out, 3, stride=stride, padding=1, bias=False),
            nn.BatchNorm2d(c_out),
            nn.ReLU(inplace=True),
        )

    class UNet(nn.Module):  # type: ignore[misc,name-defined]
        def __init__(self) -> None:
            super().__init__()
            self.stem = conv(3, channels[0], stride=2)
            self.down = nn.ModuleList()
            c_prev = channels[0]
            for i, c in enumerate(channels):
                self.down.append(nn.Sequential(conv(c_prev, c), conv(c, c)) if i else conv(c, c))
                c_prev = c
            self.pool = nn.MaxPool2d(2)
            self.lateral = nn.ModuleList()
            self.up = nn.ModuleList()
            for c_skip in reversed(channels[:-1]):
                self.lateral.append(nn.Conv2d(c_prev, c_skip, 1))
                self.up.append(conv(c_skip, c_skip))
                c_prev = c_skip
            self.head = nn.Conv2d(c_prev, 1, 1)
            self.presence = nn.Conv2d(2 * channels[-1], 1, 1)

        def forward(self, x: Any) -> tuple[Any, Any]:
            mean = x.mean(dim=(2, 3), keepdim=True)
            var = ((x - mean) * (x - mean)).mean(dim=(2, 3), keepdim=True)
            x = self.stem((x - mean) / torch.sqrt(var + STANDARDISE_EPS))
            skips = []
            for i, blk in enumerate(self.down):
                if i:
                    x = self.pool(x)
                x = blk(x)
                skips.append(x)
            pooled = torch.cat(
                [nn.functional.adaptive_avg_pool2d(x, 1), nn.functional.adaptive_max_pool2d(x, 1)],
                1,
            )
            presence = self.presence(pooled)
            for lat, blk, skip in zip(self.lateral, self.up, reversed(skips[:-1]), strict=True):
                x = nn.functional.interpolate(lat(x), scale_factor=2.0, mode="nearest")
                x = blk(x + skip)
            return self.head(x), presence

    return UNet()
