"""Train the learned segmenter on synthetic scenes and export it to ONNX (PyTorch only here).

:func:`train_segmenter` is what ``pipetrack vision train`` runs. PyTorch is
imported inside the functions, so ``import pipetrack`` never imports it; when
it is missing the error says to install ``pipetrack[train]``.
"""

from __future__ import annotations

import json
import math
import time
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from pipetrack.errors import ConfigError
from pipetrack.learn.data import load_dataset
from pipetrack.learn.net import CHANNELS, INPUT_SHAPE, build_net, import_torch

__all__ = ["export_onnx", "train_segmenter"]

#: Share of the dataset (its last samples) held out to score the network.
HOLDOUT_FRAC = 0.05
_PRESENT_FRAC = 0.002  # a sample whose mask covers more than this is "pipe in view"


def _augment(torch: Any, x: Any, y: Any, gen: Any) -> tuple[Any, Any]:
    """Random zoom/shift/rotation, mirror, colour, gamma, gray, blur and noise on a batch."""
    F = torch.nn.functional
    n = x.shape[0]

    def u(*shape: int) -> Any:
        return torch.rand(*shape, generator=gen)

    scale = 1.0 - 0.3 * u(n)  # zoom in up to 1/0.7
    angle = (u(n) - 0.5) * 0.35
    flip = torch.where(u(n) < 0.5, -1.0, 1.0)
    tx = (u(n) * 2 - 1) * (1 - scale)
    ty = (u(n) * 2 - 1) * (1 - scale)
    cos, sin = torch.cos(angle) * scale, torch.sin(angle) * scale
    theta = torch.stack(
        [torch.stack([cos * flip, -sin, tx], 1), torch.stack([sin * flip, cos, ty], 1)], 1
    )
    grid = F.affine_grid(theta, list(x.shape), align_corners=False)
    x = F.grid_sample(x, grid, mode="bilinear", padding_mode="reflection", align_corners=False)
    grid_y = F.affine_grid(theta, list(y.shape), align_corners=False)
    y = F.grid_sample(y, grid_y, mode="bilinear", padding_mode="zeros", align_corners=False)
    gain = torch.exp(torch.randn(n, 3, 1, 1, generator=gen) * 0.2)
    x = x * gain * torch.exp(torch.randn(n, 1, 1, 1, generator=gen) * 0.25)
    mean = x.mean(dim=(1, 2, 3), keepdim=True)
    x = (x - mean) * torch.exp(torch.randn(n, 1, 1, 1, generator=gen) * 0.25) + mean
    x = x.clamp(0.0, 1.0) ** torch.exp(torch.randn(n, 1, 1, 1, generator=gen) * 0.25)
    gray = (u(n, 1, 1, 1) < 0.1).float()
    x = gray * x.mean(1, keepdim=True).expand_as(x) + (1 - gray) * x
    blur = (u(n, 1, 1, 1) < 0.2).float()
    x = blur * F.avg_pool2d(x, 3, stride=1, padding=1, count_include_pad=False) + (1 - blur) * x
    x = x + torch.randn(x.shape, generator=gen) * (u(n, 1, 1, 1) * 0.04)
    return x.clamp(0.0, 1.0), y


def _loss(torch: Any, logits: Any, presence: Any, y: Any) -> Any:
    F = torch.nn.functional
    weight = 1.0 + 2.0 * y  # pipes are a small share of the pixels
    bce = F.binary_cross_entropy_with_logits(logits, y, weight=weight)
    p = torch.sigmoid(logits)
    inter = (p * y).sum(dim=(1, 2, 3))
    union = p.sum(dim=(1, 2, 3)) + y.sum(dim=(1, 2, 3))
    has = (y.mean(dim=(1, 2, 3)) > _PRESENT_FRAC).float()
    dice = 1 - (2 * inter + 1) / (union + 1)
    dice = (dice * has).sum() / has.sum().clamp(min=1.0)
    pres = F.binary_cross_entropy_with_logits(presence.flatten(), has)
    return bce + dice + 0.5 * pres


def _iou(torch: Any, net: Any, xs: np.ndarray, ys: np.ndarray) -> float:
    """Mean IoU of the predicted (p >= 0.5) and true (>= 0.5) masks over samples with a pipe."""
    net.eval()
    scores = []
    with torch.no_grad():
        for i in range(0, len(xs), 32):
            x = torch.from_numpy(xs[i : i + 32]).permute(0, 3, 1, 2).float() / 255.0
            logits, _ = net(x)
            pred = (logits[:, 0] >= 0).numpy()
            truth = ys[i : i + 32] >= 0.5
            for p, t in zip(pred, truth, strict=True):
                if t.mean() > _PRESENT_FRAC:
                    scores.append((p & t).sum() / max((p | t).sum(), 1))
    net.train()
    return float(np.mean(scores)) if scores else math.nan


def _optimiser(torch: Any, net: Any, *, lr: float, total_steps: int) -> tuple[Any, Any]:
    """AdamW and its one-cycle schedule (15 % warm-up) over ``total_steps``."""
    opt = torch.optim.AdamW(net.parameters(), lr=lr, weight_decay=1e-4)
    sched = torch.optim.lr_scheduler.OneCycleLR(
        opt, max_lr=lr, total_steps=total_steps, pct_start=0.15
    )
    return opt, sched


def _restore(torch: Any, ckpt: Path, net: Any, opt: Any, sched: Any, gen: Any) -> int:
    """Load a checkpoint into the training state; the number of epochs it had done."""
    state = torch.load(ckpt, weights_only=False)
    net.load_state_dict(state["net"])
    opt.load_state_dict(state["opt"])
    sched.load_state_dict(state["sched"])
    gen.set_state(state["gen"])
    return int(state["epoch"])


def _step(
    torch: Any,
    net: Any,
    opt: Any,
    images: np.ndarray,
    masks: np.ndarray,
    gen: Any,
    *,
    crop: tuple[int, int] | None,
) -> float:
    """One optimiser step on a batch: augment, crop a random window, loss, update; the loss."""
    x = torch.from_numpy(images).permute(0, 3, 1, 2).float() / 255.0
    y = torch.from_numpy(masks)[:, None]
    x, y = _augment(torch, x, y, gen)
    if crop is not None:  # a random window: cheaper steps, same network
        r0 = int(torch.randint(0, (INPUT_SHAPE[0] - crop[0]) // 2 + 1, (1,), generator=gen))
        c0 = int(torch.randint(0, (INPUT_SHAPE[1] - crop[1]) // 2 + 1, (1,), generator=gen))
        x = x[:, :, 2 * r0 : 2 * r0 + crop[0], 2 * c0 : 2 * c0 + crop[1]]
        y = y[:, :, r0 : r0 + crop[0] // 2, c0 : c0 + crop[1] // 2]
    logits, presence = net(x)
    loss = _loss(torch, logits, presence, y)
    opt.zero_grad()
    loss.backward()
    opt.step()
    return float(loss.item())


def _epoch(
    torch: Any,
    net: Any,
    optimiser: tuple[Any, Any],
    images: np.ndarray,
    masks: np.ndarray,
    gen: Any,
    *,
    batch_size: int,
    crop: tuple[int, int] | None,
) -> float:
    """One pass over the training samples in a random order; the mean loss of its steps."""
    opt, sched = optimiser
    order = torch.randperm(len(images), generator=gen).numpy()
    steps = max(1, math.ceil(len(images) / batch_size))
    total = 0.0
    for k in range(steps):
        idx = np.sort(order[k * batch_size : (k + 1) * batch_size])
        total += _step(torch, net, opt, images[idx], masks[idx], gen, crop=crop)
        sched.step()
    return total / steps


def _network_record(net: Any) -> dict[str, Any]:
    """What the JSON beside the model says about the network."""
    return {
        "kind": "U-Net, per-channel input standardisation, stride-2 stem, additive skips, "
        "presence head",
        "channels": list(CHANNELS),
        "input_shape": list(INPUT_SHAPE),
        "parameters": int(sum(p.numel() for p in net.parameters())),
    }


def _record(
    net: Any,
    out: Path,
    *,
    data: str | Path,
    samples: tuple[int, int, int],
    meta: dict[str, Any],
    history: list[dict[str, float]],
    settings: dict[str, Any],
) -> dict[str, Any]:
    """The JSON record written beside the model: network, data, training, history."""
    n, n_train, n_hold = samples
    return {
        "model": out.name,
        "network": _network_record(net),
        "data": {
            "folder": str(data),
            "n": n,
            "train": n_train,
            "holdout": n_hold,
            "seed": meta.get("seed"),
            "negatives": meta.get("negatives"),
            "generated_n": meta.get("n"),
            "sim_frac": meta.get("sim_frac", 0.0),
        },
        "training": settings,
        "history": history,
        "holdout_iou": history[-1]["holdout_iou"] if history else math.nan,
    }


def export_onnx(net: Any, path: str | Path) -> Path:
    """Export ``net`` (eval mode) to ONNX for ``cv2.dnn``.

    The input is ``image`` (1, 3, rows, cols), the outputs ``mask`` and ``presence`` (logits).
    """
    torch = import_torch()
    net.eval()
    dummy = torch.zeros(1, 3, *INPUT_SHAPE)
    out = Path(path)
    with warnings.catch_warnings():  # the TorchScript exporter warns that it is deprecated
        warnings.simplefilter("ignore")
        torch.onnx.export(
            net,
            (dummy,),
            str(out),
            dynamo=False,
            input_names=["image"],
            output_names=["mask", "presence"],
            opset_version=13,
        )
    return out


def train_segmenter(  # over 80 lines: 65 are the docstring of 14 parameters
    data: str | Path,
    out: str | Path,
    *,
    epochs: int = 14,
    seed: int = 0,
    minutes: float | None = None,
    batch_size: int = 16,
    lr: float = 4e-3,
    threads: int | None = None,
    limit: int | None = None,
    resume: bool = False,
    crop: tuple[int, int] | None = (64, 96),
    init: str | Path | None = None,
    log: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Train the U-Net on the dataset in ``data``, export ``out`` (ONNX) and ``out``'s JSON.

    Parameters
    ----------
    data
        A folder written by ``pipetrack dataset``.
    out
        The ONNX file to write; ``<out>.json`` (same stem) records how it
        was made, and ``<out>.ckpt.pt`` checkpoints every epoch.
    epochs
        Passes over the training samples (the learning rate follows a cosine
        over them).
    seed
        Seed of the weights, the batch order and the augmentation.
    minutes
        Stop after the epoch during which this wall time is passed
        (``None``: no limit); the JSON says when it stopped early.
    batch_size, lr
        Mini-batch size and peak learning rate (AdamW).
    threads
        PyTorch's CPU threads (``None``: its default).
    limit
        Use at most this many samples of ``data``.
    resume
        Continue from ``<out>.ckpt.pt`` if it exists.
    crop
        Train on random ``(rows, cols)`` windows (multiples of 16) of the
        augmented input, or on the whole input (``None``).
    init
        Start from the weights of this checkpoint (``<model>.ckpt.pt`` of an
        earlier run) with a fresh optimiser and schedule (``None``: random
        weights).
    log
        Called with one line per epoch.

    Returns
    -------
    dict
        The record written beside the model.

    Raises
    ------
    ConfigError
        If an argument is out of range.
    MissingDependencyError
        If PyTorch is not installed (install ``pipetrack[train]``).
    """
    if isinstance(epochs, bool) or not isinstance(epochs, int) or epochs < 1:
        raise ConfigError(f"epochs: expected an integer >= 1, got {epochs!r}")
    if minutes is not None and not minutes > 0:
        raise ConfigError(f"minutes: expected a positive number or None, got {minutes!r}")
    torch = import_torch()
    if threads is not None:
        torch.set_num_threads(threads)
    start = time.perf_counter()
    xs, ys, meta = load_dataset(data, input_shape=INPUT_SHAPE, limit=limit)
    n_hold = max(1, round(len(xs) * HOLDOUT_FRAC)) if len(xs) > 1 else 0
    x_tr, y_tr = xs[: len(xs) - n_hold], ys[: len(ys) - n_hold]
    x_ho, y_ho = xs[len(xs) - n_hold :], ys[len(ys) - n_hold :]
    torch.manual_seed(seed)
    gen = torch.Generator().manual_seed(seed)
    net = build_net()
    if init is not None:
        net.load_state_dict(torch.load(Path(init), weights_only=False)["net"])
    steps_per_epoch = max(1, math.ceil(len(x_tr) / batch_size))
    opt, sched = _optimiser(torch, net, lr=lr, total_steps=epochs * steps_per_epoch)
    out = Path(out)
    ckpt = out.with_suffix(".ckpt.pt")
    first_epoch = 0
    if resume and ckpt.exists():
        first_epoch = _restore(torch, ckpt, net, opt, sched, gen)
    history: list[dict[str, float]] = []
    stopped_early = False
    net.train()
    for epoch in range(first_epoch, epochs):
        total = _epoch(torch, net, (opt, sched), x_tr, y_tr, gen, batch_size=batch_size, crop=crop)
        held = _iou(torch, net, x_ho, y_ho) if n_hold else math.nan
        wall = time.perf_counter() - start
        history.append({"epoch": epoch + 1, "loss": round(total, 4),
                        "holdout_iou": round(held, 4), "wall_s": round(wall, 1)})  # fmt: skip
        torch.save({"net": net.state_dict(), "opt": opt.state_dict(), "sched": sched.state_dict(),
                    "gen": gen.get_state(), "epoch": epoch + 1}, ckpt)  # fmt: skip
        if log is not None:
            log(f"epoch {epoch + 1}/{epochs}: loss {total:.4f}, "
                f"held-out synthetic IoU {held:.3f}, {wall / 60:.1f} min")  # fmt: skip
        if minutes is not None and wall > minutes * 60 and epoch + 1 < epochs:
            stopped_early = True
            break
    export_onnx(net, out)
    record = _record(
        net,
        out,
        data=data,
        samples=(len(xs), len(x_tr), n_hold),
        meta=meta,
        history=history,
        settings={
            "epochs": epochs,
            "epochs_done": len(history) + first_epoch,
            "stopped_early": stopped_early,
            "seed": seed,
            "batch_size": batch_size,
            "init": None if init is None else str(init),
            "lr": lr,
            "crop": None if crop is None else list(crop),
            "threads": torch.get_num_threads(),
            "wall_time_s": round(time.perf_counter() - start, 1),
            "torch": str(torch.__version__),
        },
    )
    out.with_suffix(".json").write_text(json.dumps(record, indent=1) + "\n", encoding="utf-8")
    return record
